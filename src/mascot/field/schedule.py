"""The robot's control schedule: one period every ``dt`` on a monotonic clock, drift-free.

Period ``k`` is due at ``start + k dt`` (products, not sums: no drift however long the
run). :meth:`Schedule.wait` sleeps until the next period is due and returns it. A period
that starts more than ``late_after`` after it was due is *late*: it is counted and
logged. A period whose successor is already due when it starts is *missed*: the schedule
goes on with the period that is due now (commands are never bunched to catch up), and
the periods passed over are counted and logged. The clock and the sleep are given, so
that tests drive the schedule with a fake clock.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

__all__ = ["Schedule"]

log = logging.getLogger(__name__)


class Schedule:
    """Periods ``k = 0, 1, ...`` due at ``start + k dt`` on ``clock``.

    Parameters
    ----------
    dt
        The control period (s, on ``clock``).
    start
        When period 0 is due (on ``clock``).
    clock
        A monotonic clock (s).
    sleep
        Sleeps the given seconds.
    late_after
        How late a period may start and still be on time (s); default ``dt / 2``.
    name
        Who runs the schedule (for the log).
    """

    def __init__(
        self,
        dt: float,
        start: float,
        clock: Callable[[], float],
        sleep: Callable[[float], None],
        *,
        late_after: float | None = None,
        name: str = "robot",
    ) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        self.dt = float(dt)
        self.start = float(start)
        self.clock = clock
        self.sleep = sleep
        self.late_after = self.dt / 2 if late_after is None else float(late_after)
        self.name = name
        self.next_k = 0
        self.late = 0
        """Periods that started late."""
        self.missed = 0
        """Periods passed over because a later one was already due."""
        self.max_lateness = 0.0
        """The largest lateness of a period's start (s)."""

    def due(self, k: int) -> float:
        """When period ``k`` is due (on the clock).

        Parameters
        ----------
        k
            The period's number.
        """
        return self.start + k * self.dt

    def resume_at(self, k: int) -> None:
        """Continue with period ``k`` (after a restart replayed the periods before it).

        Parameters
        ----------
        k
            The period's number.
        """
        self.next_k = k

    def wait(self) -> int:
        """Sleep until the next period is due; return its number (late ones counted)."""
        k = self.next_k
        now = self.clock()
        left = self.due(k) - now
        if left > 0:
            self.sleep(left)
            now = self.clock()
        behind = math.floor((now - self.start) / self.dt + 1e-9)
        if behind > k:
            skipped = behind - k
            self.missed += skipped
            log.warning(
                "%s: periods %d..%d passed while period %d was late; continuing with %d",
                self.name,
                k,
                behind - 1,
                k,
                behind,
            )
            k = behind
        lateness = now - self.due(k)
        self.max_lateness = max(self.max_lateness, lateness)
        if lateness > self.late_after:
            self.late += 1
            if self.late <= 20 or self.late % 1000 == 0:
                log.warning(
                    "%s: period %d started %.1f ms late (%d late so far)",
                    self.name,
                    k,
                    1e3 * lateness,
                    self.late,
                )
        self.next_k = k + 1
        return k
