"""The passive recorder (``mascot record SCENARIO --out RUN --team T``): it keeps a copy
of every robot's journal from what the robots publish, on any machine of the network.

Every robot publishes each line of its journal after writing it, with the journal's head
(``field/<id>/log``, :class:`~mascot.field.wire.LogWire`). The recorder takes no part in
the run: it only listens. :class:`Heard` (pure: no sockets, no files, no clock) judges
each line as :func:`~mascot.field.journal.read_journal` judges a journal's (the head of a
field journal of an agent of the scenario, one run, period entries or the end line) and
keeps each period once (it holds a digest of each period's line, not the line: a long run
must not fill the recorder's memory); :class:`Recorder` is its shell: a Zenoh session, the team's
secret (every payload unsealed and passed through the schema gate, as the robots' own),
and the copies it writes, line-flushed, to ``<out>/heard/robot-<id>.jsonl`` in the
journal format (the head, then the lines in the order they arrived).

A copy starts where the recorder joined and has a gap wherever the recorder was cut off
from a robot; the robots' own journals fill it: ``mascot record --merge`` takes both, and
:func:`~mascot.field.journal.union_journals` makes them one (a period two copies hold
differently is an error, never a silent choice).

The recorder ends when every robot of the scenario has published its end line, when
nothing has arrived for ``idle`` seconds after the first line, or on SIGINT / SIGTERM.
"""

from __future__ import annotations

import hashlib
import json
import logging
import queue
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import MascotError
from ..runtime.auth import NO_SECRET, unseal
from ..runtime.bus import Bus, BusConfig
from ..runtime.keys import KeyExprError
from ..runtime.wire import WireError, decode, should_log
from ..scenario import Scenario
from .journal import FieldJournal, JournalData, entry_error, head_error, read_journal
from .wire import FieldKeys, LogWire

__all__ = ["Heard", "RecorderOptions", "Recorder", "HEARD_DIR"]

log = logging.getLogger(__name__)

HEARD_DIR = "heard"
"""The run directory's sub-directory of the recorder's copies of the journals."""


class Heard:
    """What a recorder has heard of each robot's journal (the functional core).

    Parameters
    ----------
    scenario
        The scenario the robots run.
    run
        The run to record (None: the first run heard; lines of any other are refused).
    """

    def __init__(self, scenario: Scenario, run: str | None = None) -> None:
        self.ids = [a.id for a in scenario.agents]
        self.run = run
        self.heads: dict[str, dict[str, Any]] = {}
        self.periods: dict[str, dict[int, bytes]] = {}
        self.ends: dict[str, dict[str, Any]] = {}

    def take(self, robot: str, w: LogWire) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
        """Take a line robot ``robot`` published; return what its copy gains: ``(head,
        line)``, the head the first time the robot is heard and the line unless it is
        held already (None where nothing is gained).

        Parameters
        ----------
        robot
            The robot of the key the line arrived on.
        w
            The published line with its head.

        Raises
        ------
        WireError
            A head that is not a field journal's, of another robot, agent or run, or a
            line that is neither a period entry nor an end line, or that contradicts the
            copy of its period already held.
        """
        head = w.head
        why = head_error(head)
        if why is not None:
            raise WireError(f"line of {robot!r}: {why}")
        if head["agent"] != robot:
            raise WireError(f"journal of {head['agent']!r} on the key of {robot!r}")
        if robot not in self.ids:
            raise WireError(f"journal of {robot!r}, not an agent of the scenario")
        if self.run is None:
            self.run = head["run"]
            log.info("recording run %s", self.run)
        if head["run"] != self.run:
            raise WireError(f"journal of {robot!r} of run {head['run']!r}, not of {self.run!r}")
        line = w.line
        if line is not None:
            why = entry_error(line)
            if why is not None:
                raise WireError(f"line of {robot!r}: {why}")
        new_head: dict[str, Any] | None = None
        known = self.heads.get(robot)
        if known is None:
            new_head = self.heads[robot] = dict(head)
            self.periods[robot] = {}
        elif known != head:
            raise WireError(f"head of {robot!r} changed within run {self.run!r}")
        if line is None:
            return new_head, None
        if isinstance(line.get("end"), dict):
            if robot in self.ends:
                return new_head, None
            self.ends[robot] = line["end"]
            return new_head, line
        k = line["k"]
        digest = _digest(line)
        held = self.periods[robot].get(k)
        if held is not None:
            if held != digest:
                raise WireError(f"period {k} of {robot!r} differs from the copy held")
            return new_head, None
        self.periods[robot][k] = digest
        return new_head, line

    @property
    def done(self) -> bool:
        """Every robot of the scenario has published its end line."""
        return all(a in self.ends for a in self.ids)

    def gaps(self) -> dict[str, int]:
        """Per robot heard, the periods missing between its first and last heard."""
        out: dict[str, int] = {}
        for a, ps in self.periods.items():
            if ps:
                out[a] = (max(ps) - min(ps) + 1) - len(ps)
        return out


def _digest(line: dict[str, Any]) -> bytes:
    """A digest of a journal line's content (keys in order: equal lines, equal digests)."""
    text = json.dumps(line, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.blake2b(text.encode(), digest_size=16).digest()


@dataclass(frozen=True)
class RecorderOptions:
    """How the recorder runs.

    Attributes
    ----------
    team
        The team namespace.
    bus
        The Zenoh session's configuration.
    out
        The run directory; the copies go to ``<out>/heard/``.
    secret
        The team's secret (None: nothing is authenticated).
    run
        The run to record (None: the first heard).
    idle
        Seconds without a line, once one has arrived, after which the recording ends.
    wait
        Seconds to wait for the first line.
    """

    team: str
    bus: BusConfig
    out: Path
    secret: bytes | None = field(default=None, repr=False)
    run: str | None = None
    idle: float = 10.0
    wait: float = 120.0


class Recorder:
    """Records the journals of the robots of ``scenario`` from the network.

    Parameters
    ----------
    scenario
        The scenario the robots run.
    options
        How to record.
    """

    def __init__(self, scenario: Scenario, options: RecorderOptions) -> None:
        self.scenario = scenario
        self.options = options
        self.keys = FieldKeys(options.team)
        self.heard = Heard(scenario, options.run)
        self.rejected: Counter[str] = Counter()
        self.lines = 0
        self._q: queue.Queue[tuple[str, bytes]] = queue.Queue()
        self._copies: dict[str, FieldJournal] = {}

    def copy_of(self, aid: str) -> Path:
        """Where the copy of robot ``aid``'s journal is written.

        Parameters
        ----------
        aid
            The robot's agent id.
        """
        return self.options.out / HEARD_DIR / f"robot-{aid}.jsonl"

    def run(self, stop: threading.Event, ready: threading.Event | None = None) -> list[JournalData]:
        """Record until every robot has ended, the network is idle, or ``stop`` is set;
        return the copies heard.

        Parameters
        ----------
        stop
            Set (e.g. by a signal handler) to stop.
        ready
            Set once the recorder listens.

        Raises
        ------
        MascotError
            Nothing arrived within ``options.wait`` seconds.
        """
        if self.options.secret is None:
            log.warning(NO_SECRET)
        bus = Bus(self.options.bus)
        try:
            bus.subscribe(self.keys.all_logs, lambda k, p: self._q.put((k, p)))
            if ready is not None:
                ready.set()
            log.info("recorder of team %s listening", self.options.team)
            t0 = time.monotonic()
            last: float | None = None
            while not stop.is_set() and not self.heard.done:
                try:
                    key, payload = self._q.get(timeout=0.05)
                except queue.Empty:
                    now = time.monotonic()
                    if last is None and now - t0 > self.options.wait:
                        raise MascotError(
                            f"recorder: nothing heard from team {self.options.team} "
                            f"within {self.options.wait:g} s"
                        ) from None
                    if last is not None and now - last > self.options.idle:
                        log.warning("recorder: nothing heard for %g s; ending", self.options.idle)
                        break
                    continue
                last = time.monotonic()
                self._take(key, payload)
        finally:
            for c in self._copies.values():
                c.close()
            bus.close()
        log.info(
            "recorder: %d lines of %d robots heard; gaps %s; rejected %s",
            self.lines,
            len(self.heard.heads),
            self.heard.gaps(),
            dict(self.rejected),
        )
        return [read_journal(self.copy_of(a)) for a in self.heard.ids if a in self.heard.heads]

    def _take(self, key: str, payload: bytes) -> None:
        try:
            robot, channel, _ = self.keys.parse(key)
            if channel != "log":
                raise WireError(f"not a journal line on {key!r}")
            data = unseal(self.options.secret, key, payload)
            head, line = self.heard.take(robot, decode(LogWire, data))
        except (WireError, KeyExprError) as err:
            self._reject(key, err)
            return
        except Exception as err:  # nothing a peer sends may stop the recording
            log.exception("recorder: payload on %s failed", key)
            self._reject(key, err)
            return
        if head is not None:  # the robot is first heard: its copy begins
            copy = FieldJournal(self.copy_of(robot), robot)
            copy.open(head, keep=False)
            self._copies[robot] = copy
        if line is not None:
            self._copies[robot].append(line)
            self.lines += 1

    def _reject(self, key: str, err: Exception) -> None:
        self.rejected["line"] += 1
        if should_log(self.rejected["line"]):
            log.warning("recorder rejected a line on %s: %s", key, err)
