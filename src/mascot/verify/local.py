"""Check 1: the local task ``phi_i^1`` on the agent's region trace (Eq. (7)).

* The whole task gets the three-valued finite-trace verdict of Spot
  (:func:`~mascot.spot_adapter.prefix_verdict`) on the trace derived with the dwell rule.
* Safety: a region ``R`` is *forbidden by safety* when the task implies ``G !R`` (Spot
  finds no trace of ``task & F R``, :func:`~mascot.spot_adapter.forbidden_by_safety`).
  Every logged sample inside such a region is checked, not only dwell-time entries, and
  so is every sample outside the workspace ``pi_B``; each maximal run of such samples is
  one violation with its deepest penetration (m) as the amount.
* Co-safe top-level conjuncts (Manna-Pnueli class guarantee) not met by the end of the run
  are open obligations (``pending``, not violations: the finite run cannot decide them).
* No step between two samples passes through a forbidden region
  (:func:`segment_intrusions`).
* Recurrence conjuncts ``G F psi``: how many times ``psi`` was completed on the horizon,
  restarting after each completion (:func:`recurrence_count`).
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Sequence

import numpy as np

from .. import spot_adapter as sa
from .context import RunContext
from .report import CheckResult, Violation, status_of
from .trace import runs_of
from .trace_monitor import trace_monitor

__all__ = [
    "check_local_task",
    "recurrence_count",
    "region_intrusions",
    "segment_intrusions",
    "forbidden_regions",
]

log = logging.getLogger(__name__)

_SHOWN = 40  # letters of the trace shown in the summary line (data["trace"] has all)

_CLASS = {
    "B": "state / safety-guarantee",
    "S": "safety",
    "G": "co-safe",
    "O": "obligation",
    "R": "recurrence",
    "P": "persistence",
    "T": "reactivity",
}


def recurrence_count(labels: Sequence[str | None], times: Sequence[float], psi: str) -> list[float]:
    """Times at which ``psi`` was completed along the trace, restarting after each.

    From position ``s`` (initially 0) the smallest ``k`` with ``labels[s..k]`` a good
    prefix of ``F psi`` (Spot's verdict ``satisfied``) is one completion; the search then
    restarts at ``k + 1``. For ``G F psi`` on an infinite trace this count grows without
    bound; on the finite horizon it is what can be reported.

    Parameters
    ----------
    labels
        The finite trace, one region name (or ``None``) per position.
    times
        The time of each label (s).
    psi
        The body of the recurrence conjunct ``G F psi``.

    Returns
    -------
    list of float
        The time of each completion (its length is the count).
    """
    mon = trace_monitor(f"F({psi})")
    out: list[float] = []
    s = 0
    while s < len(labels):
        k = mon.first(labels, "satisfied", s)
        if k is None:
            break
        out.append(times[k])
        s = k + 1
    return out


def region_intrusions(
    t: np.ndarray, x: np.ndarray, y: np.ndarray, center: Sequence[float], radius: float
) -> list[tuple[int, int, float, int]]:
    """Runs of samples inside the closed disk ``B(center, radius)`` (Eq. (2)).

    Parameters
    ----------
    t
        Sample times (s).
    x
        Sample x coordinates (m).
    y
        Sample y coordinates (m).
    center
        The disk's centre (m).
    radius
        The disk's radius (m).

    Returns
    -------
    list of (start, end, depth, deepest)
        Sample index range ``[start, end)``, the largest penetration depth
        ``radius - ||p - center||`` (m) and the index where it is reached.
    """
    d = np.hypot(x - center[0], y - center[1])
    out = []
    for s, e in runs_of(d <= radius):
        k = s + int(np.argmin(d[s:e]))
        out.append((s, e, float(radius - d[k]), k))
    return out


@functools.lru_cache(maxsize=256)
def forbidden_regions(task: str, start: str | None, regions: tuple[str, ...]) -> tuple[str, ...]:
    """The regions ``task`` forbids by safety for an agent starting at label ``start``.

    :func:`~mascot.spot_adapter.forbidden_by_safety` from the start; when the task cannot
    be met from there at all (e.g. the agent starts inside a region its task forbids),
    from any start, so that such a start is still reported. Cached per task.
    """
    found = sa.forbidden_by_safety(task, start, regions)
    if not found and not sa.satisfiable_on(task, start, regions):
        found = sa.forbidden_by_safety(task, None, regions, any_first=True)
    return found


def segment_intrusions(
    x: np.ndarray, y: np.ndarray, center: Sequence[float], radius: float
) -> list[tuple[int, int, float, int]]:
    """Runs of steps whose segment ``p_k p_k+1`` enters the open disk ``B(center, radius)``
    while neither end lies in the closed disk (a jump across a region between two samples;
    samples inside are :func:`region_intrusions`).

    Parameters
    ----------
    x
        Sample x coordinates (m).
    y
        Sample y coordinates (m).
    center
        The disk's centre (m).
    radius
        The disk's radius (m).

    Returns
    -------
    list of (start, end, depth, deepest)
        Step index range ``[start, end)`` (step ``k`` joins samples ``k`` and ``k + 1``),
        the largest depth ``radius - (closest distance)`` (m) and the step where it is.
    """
    if x.shape[0] < 2:
        return []
    px, py = x[:-1] - center[0], y[:-1] - center[1]
    dx, dy = np.diff(x), np.diff(y)
    ll = dx * dx + dy * dy
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(ll > 0, np.clip(-(px * dx + py * dy) / ll, 0.0, 1.0), 0.0)
    closest = np.hypot(px + s * dx, py + s * dy)
    ends_out = (np.hypot(px, py) > radius) & (np.hypot(px + dx, py + dy) > radius)
    out = []
    for a, b in runs_of((closest < radius) & ends_out):
        k = a + int(np.argmin(closest[a:b]))
        out.append((a, b, float(radius - closest[k]), k))
    return out


def _outside_bound(ctx: RunContext, agent: str) -> list[Violation]:
    tr = ctx.run.trajectories[agent]
    cx, cy = ctx.regions.bound_center
    rb = ctx.regions.bound_radius
    if not np.isfinite(rb):
        return []
    d = np.hypot(tr.x - cx, tr.y - cy)
    out = []
    for s, e in runs_of(d > rb):
        k = s + int(np.argmax(d[s:e]))
        out.append(
            Violation(
                agent,
                float(tr.t[s]),
                "sample outside the workspace",
                float(d[k] - rb),
                f"{e - s} sample(s) outside pi_B = B({cx:g}, {cy:g}; {rb:g}) from {tr.t[s]:.3f} "
                f"to {tr.t[e - 1]:.3f} s, farthest {d[k] - rb:.4f} m out at {tr.t[k]:.3f} s",
            )
        )
    return out


def _forbidden_samples(ctx: RunContext, agent: str, forbidden: Sequence[str]) -> list[Violation]:
    tr = ctx.run.trajectories[agent]
    out = []
    for name in forbidden:
        i = ctx.regions.index(name)
        c, r = ctx.regions.centers[i], float(ctx.regions.radii[i])
        for s, e, depth, k in region_intrusions(tr.t, tr.x, tr.y, c, r):
            out.append(
                Violation(
                    agent,
                    float(tr.t[s]),
                    "sample in forbidden region",
                    depth,
                    f"{e - s} sample(s) inside {name} (the task implies G !{name}) from "
                    f"{tr.t[s]:.3f} to {tr.t[e - 1]:.3f} s, deepest {depth:.4f} m at "
                    f"{tr.t[k]:.3f} s, mode {tr.mode[k]}",
                )
            )
        for s, e, depth, k in segment_intrusions(tr.x, tr.y, c, r):
            out.append(
                Violation(
                    agent,
                    float(tr.t[s]),
                    "segment through forbidden region",
                    depth,
                    f"{e - s} step(s) between samples outside {name} pass through it (the "
                    f"task implies G !{name}), the first from {tr.t[s]:.3f} s; deepest "
                    f"{depth:.4f} m from {tr.t[k]:.3f} to {tr.t[k + 1]:.3f} s",
                )
            )
    return out


def check_local_task(ctx: RunContext, agent: str) -> CheckResult:
    """Judge ``phi_i^1`` of ``agent`` on its trace (Section III-C, Eq. (7)).

    Parameters
    ----------
    ctx
        The run.
    agent
        The agent id.

    Returns
    -------
    CheckResult
        ``local task``: ``pass`` when the trace is a good prefix of the task, ``pending``
        when nothing is violated but the finite trace cannot decide it (e.g. ``GF``), and
        ``fail`` with the violations: a bad prefix, samples in (or steps through) forbidden
        regions, samples outside the workspace. Co-safe conjuncts not met at the end are
        ``open`` (status ``pending``).

    References
    ----------
    Section II-A (sc-LTL, good prefixes), Section IV-B (a) (dwell time), Eq. (2) (regions).
    """
    task = ctx.tasks[agent]
    trace = ctx.traces[agent]
    labels, times = trace.letters()
    verdict = sa.prefix_verdict(task, labels)
    violations: list[Violation] = []
    opened: list[Violation] = []
    details: list[str] = []
    data: dict[str, object] = {"task": task, "trace": list(labels), "times": list(times)}

    conj_verdicts: dict[str, str] = {}
    recurrences: dict[str, int] = {}
    for part in sa.top_conjuncts(task):
        mon = trace_monitor(part)
        v = mon.verdict(labels)
        conj_verdicts[part] = v
        body = sa.recurrence_body(part)
        cls = sa.mp_class(part)
        if body is not None:
            at = recurrence_count(labels, times, body)
            recurrences[part] = len(at)
            when = ", ".join(f"{x:.2f}" for x in at)
            details.append(
                f"recurrence {part}: {body} met {len(at)} time(s)"
                + (f" (at {when} s)" if at else "")
            )
        elif cls in ("G", "B"):
            k = mon.first(labels, "satisfied")
            if k is not None:
                details.append(f"co-safe {part}: met at {times[k]:.2f} s")
            elif v == "violated":
                details.append(f"co-safe {part}: violated")
            else:
                details.append(f"co-safe {part}: PENDING at the end")
                opened.append(
                    Violation(
                        agent,
                        ctx.t_end,
                        "co-safe obligation pending at the end",
                        None,
                        f"{part} of the local task is not met by the trace "
                        f"{' '.join(str(x) for x in labels)} up to {ctx.t_end:.2f} s",
                    )
                )
        else:
            k = mon.first(labels, "violated")
            state = (
                f"violated at {times[k]:.2f} s"
                if k is not None
                else (
                    "holds on the trace" if cls == "S" else f"{v} (not decidable on a finite trace)"
                )
            )
            details.append(f"{_CLASS.get(cls, cls)} {part}: {state}")
    data["conjuncts"] = conj_verdicts
    data["recurrence_counts"] = recurrences

    if verdict == "violated":
        k = trace_monitor(task).first(labels, "violated")
        k = len(labels) - 1 if k is None else k
        bad = [p for p, v in conj_verdicts.items() if v == "violated"]
        what = f"entering {labels[k]}" if k > 0 else f"starting in {labels[0]}"
        violations.append(
            Violation(
                agent,
                times[k],
                "local task violated",
                None,
                f"{what} made {task} unsatisfiable (a bad prefix); "
                f"violated: {', '.join(bad) or 'the conjunction'}",
            )
        )

    forbidden = forbidden_regions(task, trace.start, ctx.regions.names)
    data["forbidden_regions"] = list(forbidden)
    samples = _forbidden_samples(ctx, agent, forbidden)
    violations += samples
    violations += _outside_bound(ctx, agent)
    details.append(
        "safety: forbidden regions "
        + (", ".join(forbidden) if forbidden else "none")
        + (f"; {len(samples)} intrusion(s)" if samples else "; no sample inside")
    )

    word = " ".join("-" if x is None else x for x in labels[:_SHOWN])
    if len(labels) > _SHOWN:
        word += f" ... ({len(labels)} letters)"
    summary = f"{task}: {verdict} on the trace {word}"
    return CheckResult(
        name="local task",
        status=status_of(violations, verdict == "satisfied", opened),
        summary=summary,
        details=tuple(details),
        violations=tuple(sorted(violations, key=lambda v: v.t)),
        data=data,
        open=tuple(opened),
    )
