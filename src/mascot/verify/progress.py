"""When a contingent (sc-LTL) task became satisfied on a trace segment (events (c), (d)).

A service or formation task received at ``t0`` is judged on the trace from ``t0``: the
label where the agent is then, then every region entered (Section IV-B (c)-(d)). The
task is *met* at the first letter after which the segment is a good prefix (Spot's
verdict ``satisfied``); that is the earliest finish a correct agent can report.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..epsilons import TIME_EPS
from .trace import RegionTrace
from .trace_monitor import trace_monitor

__all__ = ["TaskProgress", "task_progress", "distinct_times"]


@dataclass(frozen=True)
class TaskProgress:
    """The three-valued history of a task on a trace segment.

    Attributes
    ----------
    task
        The formula.
    t0
        Where the segment starts (the receipt).
    labels, times
        The segment's letters and their times.
    met_at
        Time of the first letter after which the segment is a good prefix, or ``None``.
    violated_at
        Time of the first letter after which it is a bad prefix, or ``None``.
    verdict
        The verdict of the whole segment (up to the end of the run).
    """

    task: str
    t0: float
    labels: tuple[str | None, ...]
    times: tuple[float, ...]
    met_at: float | None
    violated_at: float | None
    verdict: str

    def verdict_at(self, t: float, eps: float = TIME_EPS) -> str:
        """The verdict of the segment cut at ``t`` (letters up to ``t`` included).

        Parameters
        ----------
        t
            The time the segment is cut at (s).
        eps
            Tolerance on event times (s).
        """
        k = sum(1 for x in self.times if x <= t + eps)
        return trace_monitor(self.task).verdict(list(self.labels[: max(k, 1)]))

    def word(self) -> str:
        """The segment as text (``-`` for no region)."""
        return " ".join("-" if x is None else x for x in self.labels)


def task_progress(
    trace: RegionTrace, task: str, t0: float, *, eps: float = TIME_EPS
) -> TaskProgress:
    """Judge ``task`` on ``trace`` from ``t0`` (letter by letter, one Spot monitor pass).

    Parameters
    ----------
    trace
        The agent's region trace.
    task
        The task ``phi``, an LTL formula in Spot syntax.
    t0
        The time the task was received, ``t_0`` (s).
    eps
        Tolerance on event times (s).

    References
    ----------
    Section IV-B (c) and (d) of the paper: ``phi`` is satisfied at ``t_f >= t_0`` when the
    trajectory ``p_i([t_0, t_f])`` satisfies it.
    """
    labels, times = trace.segment(t0, eps=eps)
    vs = trace_monitor(task).verdicts(labels)
    met = next((times[k] for k, v in enumerate(vs) if v == "satisfied"), None)
    bad = next((times[k] for k, v in enumerate(vs) if v == "violated"), None)
    return TaskProgress(
        task=task,
        t0=t0,
        labels=tuple(labels),
        times=tuple(times),
        met_at=met,
        violated_at=bad,
        verdict=vs[-1] if vs else "pending",
    )


def distinct_times(pairs: Sequence[tuple[str, float]], eps: float) -> list[tuple[str, float]]:
    """Merge reported times closer than ``eps`` (their sources joined by ``" and "``).

    Parameters
    ----------
    pairs
        ``(source, time)`` pairs, time in s.
    eps
        Times closer than this are merged (s).
    """
    out: list[tuple[str, float]] = []
    for src, t in sorted(pairs, key=lambda p: p[1]):
        if out and abs(out[-1][1] - t) <= eps:
            out[-1] = (f"{out[-1][0]} and {src}", out[-1][1])
        else:
            out.append((src, t))
    return out
