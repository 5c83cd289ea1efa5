"""Cross-checks of the logged files against each other (reported apart from (7)-(9)).

What the run says it did must agree with what the trajectories show, else one of the
files is wrong (a recorder bug, an edited file, clocks out of step). Per agent:

* its ``region_enter`` / ``region_leave`` events against the crossings derived from its
  trajectory with the dwell rule (:mod:`mascot.verify.trace`);
* the ``distance`` logged with its protocol events against the trajectories;
* for each formation it led, formation.csv's ``mu``, ``rho`` and ``h`` against their
  recomputation (Eq. (3)-(6)), and that the file has rows for it;
* summary.json's ``sent_at`` / ``confirmed_at`` / ``finished_at`` of its requests against
  the events, and every round it sent or had confirmed listed there exactly once;
* formation.csv's rows of its formations inside their confirmed rounds, one per period;
* trajectory.csv's ``mode`` (``form`` exactly while it follows) and ``goal``.

:func:`check_reported_faults` turns the agent's own ``task_violated`` / ``agent_error``
events into findings.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from ..run.record import FormationTrace
from .context import RunContext
from .formations import FormationWindow, formation_error, formation_windows, performance
from .report import CheckResult, Violation, status_of
from .rounds import round_key, same_round

__all__ = ["check_consistency", "check_reported_faults"]

log = logging.getLogger(__name__)

_DISAGREE = "log inconsistency"


def _regions(ctx: RunContext, agent: str) -> list[Violation]:
    # a field robot's event may be a sample gap plus the clock bound off the samples
    eps = ctx.tol.time_eps + ctx.time_slack(agent)
    derived = [(c.kind, c.region, c.t) for c in ctx.traces[agent].crossings]
    logged = [
        (e["type"][len("region_") :], str(e.get("region")), e["t"])
        for e in ctx.events_of_agent(agent)
        if e["type"] in ("region_enter", "region_leave")
    ]
    for k, (a, b) in enumerate(zip(derived, logged, strict=False)):
        if a[:2] == b[:2] and _rounding_shift(ctx, agent, str(a[1]), a[2], b[2]):
            continue
        if a[0] != b[0] or a[1] != b[1] or abs(a[2] - b[2]) > eps:
            t = min(a[2], b[2])
            return [
                Violation(
                    agent,
                    t,
                    _DISAGREE,
                    abs(a[2] - b[2]) if a[:2] == b[:2] else None,
                    f"events.jsonl region event #{k + 1} is {b[0]} {b[1]} at {b[2]:.3f} s; the "
                    f"trajectory with the dwell rule gives {a[0]} {a[1]} at {a[2]:.3f} s",
                )
            ]
    if len(derived) != len(logged):
        longer = derived if len(derived) > len(logged) else logged
        x = longer[min(len(derived), len(logged))]
        src = "the trajectory gives" if longer is derived else "events.jsonl logs"
        return [
            Violation(
                agent,
                x[2],
                _DISAGREE,
                None,
                f"{len(logged)} region events logged, {len(derived)} derived from the "
                f"trajectory; first extra: {src} {x[0]} {x[1]} at {x[2]:.3f} s",
            )
        ]
    return []


def _rounding_shift(ctx: RunContext, agent: str, region: str, t0: float, t1: float) -> bool:
    """Whether a crossing of ``region`` derived at ``t0`` but logged at ``t1`` (or the
    other way round) is explained by the rounding of the logged positions: every sample
    of ``agent`` whose label decides between the two (``delta_d`` before them, the dwell
    rule) lies within the rounding of the region's boundary, so the robot's exact
    position may have been on either side."""
    eps = ctx.tol.time_eps
    if abs(t0 - t1) <= eps:
        return True
    q = ctx.precision.position * np.sqrt(2.0)
    if q <= 0.0:
        return False
    try:
        k = ctx.regions.index(region)
    except (KeyError, ValueError):
        return False
    tr = ctx.run.trajectories[agent]
    c, r = ctx.regions.centers[k], ctx.regions.radii[k]
    # the dwell rule reports a crossing delta_d after the sample whose label changed
    lo, hi = min(t0, t1) - ctx.dwell, max(t0, t1) - ctx.dwell
    rows = (tr.t >= lo - eps) & (tr.t < hi - eps)
    if not rows.any():
        return False
    gap = np.abs(np.hypot(tr.x[rows] - c[0], tr.y[rows] - c[1]) - r)
    return bool(np.all(gap <= q + ctx.tol.numeric))


def _distances(ctx: RunContext, agent: str) -> list[Violation]:
    worst: tuple[float, dict[str, Any], float] | None = None
    pre = ctx.precision
    for e in ctx.events_of_agent(agent):
        if "distance" not in e or e.get("peer") not in ctx.run.trajectories:
            continue
        logged = e["distance"]
        if not isinstance(logged, int | float) or isinstance(logged, bool):
            continue
        d = ctx.distance(agent, str(e["peer"]), e["t"])
        diff = abs(d - float(logged))
        # a field run's distance is known within the two robots' slack at t (verify.field)
        field = float(ctx.pair_slack(agent, str(e["peer"]), e["t"]))
        slack = ctx.tol.numeric * max(1.0, d) + pre.position_difference + pre.distance + field
        if diff > slack and (worst is None or diff > worst[0]):
            worst = (diff, e, d)
    if worst is None:
        return []
    diff, e, d = worst
    return [
        Violation(
            agent,
            e["t"],
            _DISAGREE,
            diff,
            f"{e['type']} to {e['peer']} logs distance {_num(e['distance'], d)} m, the "
            f"trajectories give {_num(d, e['distance'])} m (largest disagreement of this "
            "agent's events)",
        )
    ]


def _formation_csv(ctx: RunContext, agent: str) -> list[Violation]:
    out = []
    num = ctx.tol.numeric
    eps = ctx.tol.time_eps
    windows: dict[str, list[FormationWindow]] = {}
    every = formation_windows(ctx)
    for w in every:
        windows.setdefault(w.name, []).append(w)
    for name, rows_of in ctx.run.formations.items():
        if rows_of.leader == agent:
            out += _formation_rows(ctx, agent, rows_of, windows.get(name, []))
    for q, w in zip(ctx.obligations("formation"), every, strict=True):
        if q.get("from") != agent:
            continue
        ft = ctx.run.formations.get(w.name)
        rows = (
            np.zeros(0, dtype=bool) if ft is None else (ft.t >= w.t_c - eps) & (ft.t <= w.end + eps)
        )
        if ft is None or not rows.any():
            out.append(
                Violation(agent, w.t_c, _DISAGREE, None, f"formation.csv has no rows for {w.key}")
            )
            continue
        if not w.has_parameters:
            continue
        t = ft.t[rows]
        times, mu = formation_error(ctx, w.leader, w.follower, w.offset, w.t_c, w.end)
        mu_at = np.interp(t, times, mu) if times.size else np.full(t.shape, np.nan)
        rho = performance(t, w.t_c, w.rho0, w.rho_inf, w.rate)
        d_mu = np.abs(ft.mu[rows] - mu_at)
        d_rho = np.abs(ft.rho[rows] - rho)
        pre = ctx.precision
        bad_mu = d_mu > num * np.maximum(1.0, np.abs(mu_at)) + pre.mu_slack(mu_at) + _field_mu(
            ctx, w, t, mu_at
        )
        bad_rho = d_rho > num * np.maximum(1.0, rho) + pre.rho_slack(w.rate, w.rho0, w.rho_inf, rho)
        bad_h = (ft.h[rows] != (ft.mu[rows] < ft.rho[rows])) & ~pre.h_undecided(
            ft.mu[rows], ft.rho[rows]
        )
        bad = bad_mu | bad_rho | bad_h
        if bad.any():
            k = int(np.argmax(bad))
            out.append(
                Violation(
                    agent,
                    float(t[k]),
                    _DISAGREE,
                    float(max(d_mu.max(), d_rho.max())),
                    f"formation.csv disagrees with the trajectories for {w.key} on "
                    f"{int(bad.sum())} row(s), first at {t[k]:.3f} s: logged mu = "
                    f"{_num(ft.mu[rows][k], mu_at[k])}, rho = {_num(ft.rho[rows][k], rho[k])}, "
                    f"h = {str(bool(ft.h[rows][k])).lower()}; recomputed mu = "
                    f"{_num(mu_at[k], ft.mu[rows][k])}, rho = {_num(rho[k], ft.rho[rows][k])}",
                )
            )
    return out


def _field_mu(ctx: RunContext, w: FormationWindow, t: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """The slack of a recomputed ``mu`` (Eq. (3)) at the rows' times ``t`` in a field run:
    ``2 sqrt(mu) d + d^2`` with ``d`` the leader's and the follower's position slack at
    each row (:meth:`~mascot.verify.context.RunContext.pair_slack`; 0 in a lockstep run)."""
    if ctx.field is None:
        return np.zeros_like(mu)
    d = np.asarray(ctx.pair_slack(w.leader, w.follower, t))
    return 2.0 * np.sqrt(np.abs(mu)) * d + d * d


def _num(value: float, other: float) -> str:
    """``value`` with enough significant digits to differ from ``other`` when the two
    differ (at least 6, at most 17: a difference reported is a difference shown)."""
    v, o = float(value), float(other)
    for digits in range(6, 18):
        if f"{v:.{digits}g}" != f"{o:.{digits}g}" or v == o:
            return f"{v:.{digits}g}"
    return repr(v)


def _formation_rows(
    ctx: RunContext, agent: str, ft: FormationTrace, windows: list[FormationWindow]
) -> list[Violation]:
    """formation.csv's rows of one request: each inside a confirmed round of it, with that
    round's leader and follower, one per log period over the whole round. The follower
    logs rows until it hears the release (its ``release_received``), which under a message
    delay comes after the leader's ``release_sent``: a row up to that receipt is inside."""
    eps = ctx.tol.time_eps
    inside = np.zeros(len(ft), dtype=bool)
    out = []
    for w in windows:
        rows = (ft.t >= w.t_c - eps) & (ft.t <= w.end + eps)
        heard = [t1 for t0, t1 in _following(ctx, w.follower) if abs(t0 - w.t_c) <= eps]
        if heard and heard[0] > w.end:
            inside |= (ft.t >= w.t_c - eps) & (ft.t <= heard[0] + eps)
        inside |= rows
        if (w.leader, w.follower) != (ft.leader, ft.follower) and rows.any():
            out.append(
                Violation(
                    agent,
                    w.t_c,
                    _DISAGREE,
                    None,
                    f"formation.csv rows of {w.key} name leader {ft.leader}, follower "
                    f"{ft.follower}; the round's are {w.leader} and {w.follower}",
                )
            )
        expected = int(round((w.end - w.t_c) / ctx.dt)) + 1
        # a field follower logs a row per sample of its own, not per period of a grid
        if ctx.field is None and 0 < int(rows.sum()) < expected:
            out.append(
                Violation(
                    agent,
                    w.t_c,
                    _DISAGREE,
                    float(expected - int(rows.sum())),
                    f"formation.csv has {int(rows.sum())} row(s) for {w.key} on "
                    f"[{w.t_c:.3f}, {w.end:.3f}] s, one per period gives {expected}",
                )
            )
    if not inside.all():
        k = int(np.argmin(inside))
        out.append(
            Violation(
                agent,
                float(ft.t[k]),
                _DISAGREE,
                None,
                f"formation.csv has {int((~inside).sum())} row(s) of {ft.request} outside "
                f"every confirmed round of it, the first at {ft.t[k]:.3f} s",
            )
        )
    return out


def _following(ctx: RunContext, agent: str) -> list[tuple[float, float]]:
    """``[from, until)`` intervals in which ``agent`` follows a formation: from its
    confirmation to its ``release_received`` / ``formation_abandoned``."""
    out: list[tuple[float, float]] = []
    start: float | None = None
    for e in ctx.events_of_agent(agent):
        if e["type"] == "request_confirmed" and e.get("kind") == "formation":
            start = float(e["t"]) if start is None else start
        elif e["type"] in ("release_received", "formation_abandoned") and start is not None:
            out.append((start, float(e["t"])))
            start = None
    if start is not None:
        out.append((start, np.inf))
    return out


def _modes(ctx: RunContext, agent: str) -> list[Violation]:
    """trajectory.csv's ``mode`` is ``form`` exactly while the agent follows a formation
    (Figure 2), and ``goal`` names a region of the scenario (or none) in ``nav``, none in
    ``form``."""
    tr = ctx.run.trajectories[agent]
    eps = ctx.tol.time_eps
    # in a field run a sample within the time slack of a switch may show either mode
    late = ctx.time_slack(agent)
    follows = np.zeros(len(tr), dtype=bool)
    surely = np.zeros(len(tr), dtype=bool)
    maybe = np.zeros(len(tr), dtype=bool)
    for t0, t1 in _following(ctx, agent):
        follows |= (tr.t >= t0 - eps) & (tr.t < t1 - eps)
        surely |= (tr.t >= t0 + late - eps) & (tr.t < t1 - late - eps)
        maybe |= (tr.t >= t0 - late - eps) & (tr.t < t1 + late - eps)
    form = tr.mode == "form"
    out = []
    bad = (form & ~maybe) | (~form & surely)
    if bad.any():
        k = int(np.argmax(bad))
        out.append(
            Violation(
                agent,
                float(tr.t[k]),
                _DISAGREE,
                None,
                f"trajectory.csv logs mode {tr.mode[k]} on {int(bad.sum())} sample(s), the first "
                f"at {tr.t[k]:.3f} s, where the events show the agent "
                + ("following a formation" if follows[k] else "following no formation"),
            )
        )
    names = set(ctx.regions.names)
    goal_ok = np.where(form, tr.goal == "", np.isin(tr.goal, sorted(names | {""})))
    if not goal_ok.all():
        k = int(np.argmin(goal_ok))
        out.append(
            Violation(
                agent,
                float(tr.t[k]),
                _DISAGREE,
                None,
                f"trajectory.csv goal {str(tr.goal[k])!r} in mode {tr.mode[k]} at {tr.t[k]:.3f} s "
                f"({int((~goal_ok).sum())} sample(s)): a navigating agent's goal is a region "
                "of the scenario (or none), a follower has none",
            )
        )
    return out


def _unlisted(ctx: RunContext, agent: str) -> list[Violation]:
    """Rounds ``agent`` sent or confirmed per events.jsonl that summary.json does not list,
    and rounds summary.json lists twice."""
    out = []
    seen: set[str] = set()
    for e in ctx.run.events:
        if e["type"] not in ("request_sent", "request_confirmed") or e.get("peer") is None:
            continue
        requester = e["agent"] if e["type"] == "request_sent" else str(e["peer"])
        key = round_key(e)
        if requester != agent or key in seen:
            continue
        seen.add(key)
        if not any(same_round(q, e) for q in ctx.run.requests):
            out.append(
                Violation(
                    agent,
                    float(e["t"]),
                    _DISAGREE,
                    None,
                    f"events.jsonl shows {key} {e['type'].split('_')[1]} at {e['t']:.3f} s; "
                    "summary.json lists no such round",
                )
            )
    keys = [round_key(q) for q in ctx.run.requests if q.get("from") == agent]
    for key in sorted({k for k in keys if keys.count(k) > 1}):
        out.append(Violation(agent, 0.0, _DISAGREE, None, f"summary.json lists round {key} twice"))
    return out


_FINISH = {"service": ("service_done",), "formation": ("formation_done", "release_sent")}


def _summary(ctx: RunContext, agent: str) -> list[Violation]:
    out = []
    eps = ctx.tol.time_eps
    for q in ctx.run.requests:
        if q.get("from") != agent:
            continue
        kind = str(q.get("kind"))
        who = {
            "sent_at": (("request_sent",), q.get("from")),
            "confirmed_at": (("request_confirmed",), q.get("to")),
            "finished_at": (
                _FINISH.get(kind, ()),
                q.get("to") if kind == "service" else q.get("from"),
            ),
        }
        for field, (types, actor) in who.items():
            times = sorted(
                e["t"]
                for type_ in types
                for e in ctx.events_of_type(type_)
                if e["agent"] == actor and same_round(q, e)
            )
            first = times[0] if times else None
            v = q.get(field)
            if (v is None) != (first is None) or (
                v is not None and first is not None and abs(v - first) > eps
            ):
                name = q.get("round") or q.get("name")
                out.append(
                    Violation(
                        agent,
                        float(v) if v is not None else float(first or 0.0),
                        _DISAGREE,
                        None,
                        f"summary.json {name}.{field} = {v}, events.jsonl gives "
                        f"{'none' if first is None else f'{first:.6g}'} "
                        f"({'/'.join(types)} of agent {actor})",
                    )
                )
    return out


def check_consistency(ctx: RunContext, agent: str) -> CheckResult:
    """The ``log consistency`` check of ``agent`` (see the module docstring).

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.
    agent
        The agent id.
    """
    v = (
        _regions(ctx, agent)
        + _distances(ctx, agent)
        + _formation_csv(ctx, agent)
        + _modes(ctx, agent)
        + _summary(ctx, agent)
        + _unlisted(ctx, agent)
    )
    parts = ["region events", "event distances", "formation.csv", "modes", "summary.json"]
    return CheckResult(
        "log consistency",
        status_of(v, True),
        ("agree: " if not v else "checked: ")
        + ", ".join(parts)
        + " against the trajectories and events",
        violations=tuple(sorted(v, key=lambda x: x.t)),
    )


_FAULTS = {
    "task_violated": "agent reported its task violated",
    "agent_error": "agent reported an error",
}


def check_reported_faults(ctx: RunContext, agent: str) -> CheckResult:
    """The ``reported faults`` check: every ``task_violated`` or ``agent_error`` event the
    agent logged is a finding (the agent itself says it could not keep its specification).

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.
    agent
        The agent id.
    """
    v = [
        Violation(
            agent,
            float(e["t"]),
            _FAULTS[e["type"]],
            None,
            f"{e['type']} at {e['t']:.3f} s: {e.get('reason', 'no reason given')}",
        )
        for e in ctx.events_of_agent(agent)
        if e["type"] in _FAULTS
    ]
    return CheckResult(
        "reported faults",
        status_of(v, True),
        f"{len(v)} task_violated / agent_error event(s)" if v else "none logged",
        violations=tuple(v),
    )
