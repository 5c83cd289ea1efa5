"""Check 3: every confirmed formation against Eq. (9), ``G(o^f -> (phi^f & (h U z)))``.

For each summary.json round of kind ``formation`` with a ``confirmed_at`` (its leader
``i`` is the requester, its follower ``j`` the confirmer):

* ``h_ij`` (Eq. (6)) on ``[confirmation, release]``, recomputed from the two logged
  trajectories, never from formation.csv: ``mu_ij = ||p_i - p_j - c_ij||^2`` (Eq. (3)-(4))
  at every follower sample, against ``rho_ij(t)`` of Eq. (5) with ``rho0``, ``rho_inf`` and
  the rate ``l`` of the scenario in summary.json and ``t0`` the confirmation time. Every
  maximal run of samples with ``mu >= rho`` is one violation (amount: the largest
  ``mu / rho``); the largest ``mu / rho`` is reported either way.
* The leader's formation task ``phi_ij^f`` on the leader's trace from the moment it
  received the confirmation (``confirm_received``, its ``o^f_ji``, exact in any runtime)
  must be met at the release (the release ``z_ij`` is sent when it was met, not before and
  not more than ``finish_slack`` after); a receipt outside ``[confirmation, release]`` is a
  finding. Records written before ``confirm_received`` was logged start the trace at the
  confirmation or one ``latency`` later; both are accepted.
* A confirmed formation not released by the end of the run (and not yet met) is an open
  obligation (``pending``); an abandoned one (``formation_abandoned``) breaks ``h U z``.
* A note, not a violation: every period of the window in which the follower moved while
  its leader was beyond ``r`` (bodies farther apart than the communication radius). The
  follower then knows its leader only from memory (docs/control.md section 9.7: dead
  reckoning for 0.5 s, then holding still); the periods are counted in the check's data
  (``moved_out_of_range``) and named in its details.

For a unicycle (summary.json's agent has ``robot.model = "unicycle"`` and trajectory.csv a
``theta``) ``mu`` is computed at the control points ``(x, y) + b (cos theta, sin theta)``,
which the formation law steers.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from .context import RunContext
from .progress import task_progress
from .report import CheckResult, Violation, status_of
from .rounds import same_round
from .trace import positions_at, runs_of

__all__ = [
    "check_formations",
    "check_formation",
    "performance",
    "formation_error",
    "FormationWindow",
    "formation_windows",
    "moved_out_of_range",
]

log = logging.getLogger(__name__)


def performance(t: np.ndarray, t0: float, rho0: float, rho_inf: float, rate: float) -> np.ndarray:
    """``rho_ij(t) = (rho0 - rho_inf) exp(-l (t - t0)) + rho_inf`` (Eq. (5)).

    Parameters
    ----------
    t
        Times (s).
    t0
        The start of the formation, ``t_0`` (s).
    rho0
        ``rho_ij,0``, the bound at ``t0`` (m^2).
    rho_inf
        ``rho_ij,inf``, the bound reached in the end (m^2).
    rate
        ``l_ij``, the rate of decay (1/s).
    """
    return (rho0 - rho_inf) * np.exp(-rate * (np.asarray(t, dtype=float) - t0)) + rho_inf


def formation_error(
    ctx: RunContext, leader: str, follower: str, offset: tuple[float, float], t0: float, t1: float
) -> tuple[np.ndarray, np.ndarray]:
    """Times (the follower's samples in ``[t0, t1]``) and ``mu_ij`` there (Eq. (3)).

    The leader's position is interpolated at the follower's sample times (at a common log
    time it is the logged sample).

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.
    leader
        The leader's id, ``i``.
    follower
        The follower's id, ``j``.
    offset
        The desired offset ``p_i - p_j`` of the formation (m).
    t0
        Start of the interval (s).
    t1
        End of the interval (s).
    """
    eps = ctx.tol.time_eps
    tf = ctx.run.trajectories[follower]
    mask = (tf.t >= t0 - eps) & (tf.t <= t1 + eps)
    times = tf.t[mask]
    pf = np.column_stack((tf.x[mask], tf.y[mask])) + _point_offset(ctx, follower, mask)
    tl = ctx.run.trajectories[leader]
    pl = positions_at(tl, times)
    b = _body_offset(ctx, leader)
    if b and tl.theta is not None:
        idx = np.clip(np.searchsorted(tl.t, times + eps, side="right") - 1, 0, len(tl) - 1)
        th = np.nan_to_num(tl.theta[idx])
        pl = pl + b * np.column_stack((np.cos(th), np.sin(th)))
    e = pl - pf - np.asarray(offset, dtype=float)
    return times, np.einsum("ij,ij->i", e, e)


def _body_offset(ctx: RunContext, agent: str) -> float:
    """The control-point offset ``b`` of a unicycle agent (0 for a single integrator)."""
    for a in ctx.run.scenario.get("agents", []):
        if isinstance(a, dict) and str(a.get("id")) == agent:
            rb = a.get("robot")
            if isinstance(rb, dict) and rb.get("model") == "unicycle":
                return float(rb.get("offset", 0.0))
    return 0.0


def _point_offset(ctx: RunContext, agent: str, mask: np.ndarray) -> np.ndarray | float:
    b = _body_offset(ctx, agent)
    th = ctx.run.trajectories[agent].theta
    if not b or th is None:
        return 0.0
    t = np.nan_to_num(th[mask])
    return b * np.column_stack((np.cos(t), np.sin(t)))


def moved_out_of_range(ctx: RunContext, w: FormationWindow) -> tuple[int, float | None, float]:
    """Periods of ``w`` in which the follower moved while its leader's body was beyond
    ``r``: ``(count, first time, farthest distance)``.

    Parameters
    ----------
    ctx
        The run.
    w
        The formation round.
    """
    eps = ctx.tol.time_eps
    tf = ctx.run.trajectories[w.follower]
    mask = (tf.t >= w.t_c - eps) & (tf.t <= w.end + eps)
    idx = np.nonzero(mask)[0]
    idx = idx[idx + 1 < len(tf)]
    if idx.size == 0:
        return 0, None, 0.0
    times = tf.t[idx]
    pf = np.column_stack((tf.x[idx], tf.y[idx]))
    step = np.hypot(tf.x[idx + 1] - tf.x[idx], tf.y[idx + 1] - tf.y[idx])
    pl = positions_at(ctx.run.trajectories[w.leader], times)
    d = np.hypot(*(pl - pf).T)
    # a field run's distance is known within the two robots' slack at each follower
    # sample, and a step within it is no motion to judge (verify.field)
    eps = ctx.tol.distance + np.asarray(ctx.pair_slack(w.leader, w.follower, times))
    bad = (d > ctx.comm_radius + eps) & (step > eps)
    if not bad.any():
        return 0, None, 0.0
    return int(bad.sum()), float(times[np.argmax(bad)]), float(d[bad].max())


class FormationWindow:
    """The parameters and interval of one formation round (shared with the consistency check).

    Attributes
    ----------
    key, name, leader, follower, task
        The round, its request name, ``i``, ``j`` and ``phi_ij^f``.
    offset, rho0, rho_inf, rate
        ``c_ij`` and the parameters of Eq. (5).
    t_c
        The confirmation (``t_0^f``).
    release, abandoned
        Time of the leader's ``release_sent`` / of a ``formation_abandoned``, or ``None``.
    end
        The end of ``[t_c, end]`` on which ``h_ij`` must hold: the release, else the
        abandonment, else the end of the run.
    """

    def __init__(self, ctx: RunContext, q: dict[str, Any]) -> None:
        self.key = str(q.get("round") or q["name"])
        self.name = str(q["name"])
        self.leader = str(q["from"])
        self.follower = str(q["to"])
        spec = ctx.specs.get(self.name, {})
        self.task = str(spec.get("task") or q.get("task") or "")
        off = spec.get("offset") or (0.0, 0.0)
        self.offset = (float(off[0]), float(off[1]))
        self.rho0 = float(spec.get("rho0", math.nan))
        self.rho_inf = float(spec.get("rho_inf", math.nan))
        self.rate = float(spec.get("rate", math.nan))
        self.t_c = float(q["confirmed_at"])
        eps = ctx.tol.time_eps
        rel = [
            e["t"]
            for e in ctx.events_of_round(q, "release_sent", agent=self.leader)
            if e["t"] >= self.t_c - eps
        ]
        self.release: float | None = min(rel) if rel else None
        got = [e["t"] for e in ctx.events_of_round(q, "confirm_received", agent=self.leader)]
        self.received: float | None = min(got) if got else None
        """When the leader received the confirmation (its ``o^f_ji``; ``None`` in records
        written before ``confirm_received`` was logged)."""
        ab = [
            e["t"]
            for e in ctx.events_of_type("formation_abandoned")
            if e["agent"] in (self.leader, self.follower)
            and same_round(q, e)
            and e["t"] >= self.t_c - eps
        ]
        self.abandoned: float | None = min(ab) if ab else None
        if self.release is not None:
            self.end = self.release
        elif self.abandoned is not None:
            self.end = self.abandoned
        else:
            self.end = ctx.t_end

    @property
    def has_parameters(self) -> bool:
        """Whether the scenario gives ``rho0``, ``rho_inf`` and the rate."""
        return all(math.isfinite(x) for x in (self.rho0, self.rho_inf, self.rate))


def formation_windows(ctx: RunContext) -> list[FormationWindow]:
    """The :class:`FormationWindow` of each confirmed formation round, in the order of
    :meth:`RunContext.obligations` (made once per run).

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.
    """
    return list(
        ctx.derived(
            "formation_windows",
            lambda: tuple(FormationWindow(ctx, q) for q in ctx.obligations("formation")),
        )
    )


def check_formations(ctx: RunContext, agent: str) -> list[CheckResult]:
    """One :func:`check_formation` per confirmed formation round ``agent`` led (every round
    events.jsonl or summary.json shows confirmed, :meth:`RunContext.obligations`).

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.
    agent
        The leader's id.
    """
    return [check_formation(ctx, q) for q in ctx.obligations("formation") if q.get("from") == agent]


def _field_lower(
    ctx: RunContext, w: FormationWindow, times: np.ndarray, mu: np.ndarray
) -> np.ndarray:
    """The smallest ``mu`` a field run's recomputed ``mu`` allows at each follower sample:
    ``(sqrt(mu) - d)^2`` for ``sqrt(mu) > d``, else 0. The follower's sample is its own;
    the leader's position there is interpolated between the two samples around it, so
    ``d = v_L (clock_sync + g_L / 2) + v_F clock_sync`` with ``g_L`` that gap."""
    fc = ctx.field
    assert fc is not None
    tl = ctx.run.trajectories[w.leader].t
    if len(tl) < 2:
        d = np.asarray(ctx.pair_slack(w.leader, w.follower, times))
    else:
        i = np.clip(np.searchsorted(tl, times), 1, len(tl) - 1)
        gap = tl[i] - tl[i - 1]
        v_l, v_f = fc.speeds.get(w.leader, 0.0), fc.speeds.get(w.follower, 0.0)
        d = v_l * (fc.clock_sync + gap / 2.0) + v_f * fc.clock_sync
    return np.maximum(np.sqrt(np.abs(mu)) - d, 0.0) ** 2


def _funnel(ctx: RunContext, w: FormationWindow) -> tuple[list[Violation], dict[str, Any]]:
    times, mu = formation_error(ctx, w.leader, w.follower, w.offset, w.t_c, w.end)
    if times.size == 0:
        return [], {"samples": 0, "max_mu_over_rho": None}
    rho = performance(times, w.t_c, w.rho0, w.rho_inf, w.rate)
    ratio = mu / rho
    k_max = int(np.argmax(ratio))
    out = []
    # a field run's mu is known within the slack of its clocks and samples: outside the
    # funnel only where even the smallest mu it allows is (mascot.verify.field)
    sure = ratio if ctx.field is None else _field_lower(ctx, w, times, mu) / rho
    for s, e in runs_of(sure >= 1.0):
        k = s + int(np.argmax(ratio[s:e]))
        out.append(
            Violation(
                w.leader,
                float(times[s]),
                "formation error outside the funnel",
                float(ratio[k]),
                f"{w.key}: follower {w.follower} off its offset {list(w.offset)}: mu/rho >= 1 "
                f"(h_{w.leader}{w.follower} false, Eq. (6)) on {e - s} sample(s) from "
                f"{times[s]:.3f} to {times[e - 1]:.3f} s; worst mu/rho = {ratio[k]:.4g} "
                f"(mu = {mu[k]:.4g}, rho = {rho[k]:.4g}) at {times[k]:.3f} s",
            )
        )
    data = {
        "samples": int(times.size),
        "max_mu_over_rho": float(ratio[k_max]),
        "max_at": float(times[k_max]),
    }
    return out, data


def check_formation(ctx: RunContext, q: dict[str, Any]) -> CheckResult:
    """Judge one confirmed formation round ``q`` (an entry of summary.json's ``requests``).

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.
    q
        The request entry of summary.json (or of :meth:`RunContext.obligations`).

    Returns
    -------
    CheckResult
        ``formation <round>`` of the leader.

    References
    ----------
    Eq. (3)-(6) (error, normalised error, performance function, ``h_ij``), Eq. (9), and
    Section IV-B (d), the formation finish event.
    """
    w = FormationWindow(ctx, q)
    tol = ctx.tol
    v: list[Violation] = []
    opened: list[Violation] = []
    data: dict[str, Any] = {
        "round": w.key,
        "leader": w.leader,
        "follower": w.follower,
        "task": w.task,
        "confirmed_at": w.t_c,
        "release": w.release,
        "interval": [w.t_c, w.end],
    }
    if w.has_parameters:
        funnel, fdata = _funnel(ctx, w)
        v += funnel
        data.update(fdata)
    else:
        v.append(
            Violation(
                w.leader,
                w.t_c,
                "formation parameters missing",
                None,
                f"{w.key}: summary.json's scenario has no rho0 / rho_inf / rate for {w.name}",
            )
        )
        data.update(samples=0, max_mu_over_rho=None)
    n_out, t_out, d_out = moved_out_of_range(ctx, w)
    data["moved_out_of_range"] = n_out
    note: tuple[str, ...] = ()
    if n_out:
        note = (
            f"note: the follower moved in {n_out} period(s) while its leader was beyond "
            f"r = {ctx.comm_radius:g} m (first at {t_out:.3f} s, up to {d_out:.3f} m apart): "
            "it steered from memory (docs/control.md 9.7)",
        )

    lead = ctx.traces[w.leader]
    # the leader's own event-detection delay in a field run (verify.field)
    slack = ctx.finish_slack(w.leader)
    head = f"{w.key} ({w.task}) with follower {w.follower}, confirmed at {w.t_c:.3f} s"
    if w.received is not None:
        # Eq. (9) from the leader's own o^f_ji: the moment it received the confirmation,
        # logged as confirm_received, whatever the delay of the runtime.
        data["received_at"] = w.received
        last = w.release if w.release is not None else ctx.t_end
        if not w.t_c - tol.time_eps <= w.received <= last + tol.time_eps:
            v.append(
                Violation(
                    w.leader,
                    w.received,
                    "confirmation received out of order",
                    None,
                    f"{head}: the leader logs its receipt at {w.received:.3f} s, outside "
                    f"[confirmation, {'release' if w.release is not None else 'end'}] = "
                    f"[{w.t_c:.3f}, {last:.3f}] s",
                )
            )
        progs = [task_progress(lead, w.task, w.received, eps=tol.time_eps)]
    else:
        # older records: the leader heard of it between the confirmation and one latency
        progs = [task_progress(lead, w.task, w.t_c, eps=tol.time_eps)]
        if tol.lat > 0:
            progs.append(task_progress(lead, w.task, w.t_c + tol.lat, eps=tol.time_eps))
    mets = [p.met_at for p in progs if p.met_at is not None]
    met_lo = min(mets) if mets else None
    met_hi = max(mets) if mets else None
    data["met_at"] = met_lo
    if w.release is not None:
        r = w.release
        if met_lo is None:
            v.append(
                Violation(
                    w.leader,
                    r,
                    "release before the formation task was met",
                    None,
                    f"{head}: release at {r:.3f} s, but the leader's trace {progs[0].word()} "
                    f"never meets the task (verdict {progs[0].verdict_at(r)} at the release)",
                )
            )
        elif r < met_lo - slack:
            v.append(
                Violation(
                    w.leader,
                    r,
                    "release before the formation task was met",
                    met_lo - r,
                    f"{head}: release at {r:.3f} s, but the leader's trace first meets the "
                    f"task at {met_lo:.3f} s (verdict {progs[0].verdict_at(r)} at the release)",
                )
            )
        elif met_hi is not None and r > met_hi + slack:
            v.append(
                Violation(
                    w.leader,
                    r,
                    "release late",
                    r - met_hi,
                    f"{head}: release at {r:.3f} s, the task was met at {met_hi:.3f} s",
                )
            )
    elif w.abandoned is not None:
        v.append(
            Violation(
                w.leader,
                w.abandoned,
                "formation abandoned",
                None,
                f"{head}: abandoned at {w.abandoned:.3f} s without a release "
                "(h U z of Eq. (9) not met)",
            )
        )
    elif met_lo is not None and met_lo < ctx.t_end - slack - tol.lat:
        v.append(
            Violation(
                w.leader,
                met_lo,
                "formation task met but no release sent",
                None,
                f"{head}: the task is met at {met_lo:.3f} s; no release_sent is logged",
            )
        )
    else:
        opened.append(
            Violation(
                w.leader,
                ctx.t_end,
                "formation not released by the end",
                None,
                f"{head}: the leader's trace {progs[0].word()} is {progs[0].verdict} at the end",
            )
        )
    ratio = data.get("max_mu_over_rho")
    funnel_txt = f"max mu/rho = {ratio:.3g}" if ratio is not None else "no samples"
    met_txt = f"task met at {met_lo:.2f} s" if met_lo is not None else "task not met"
    rel_txt = f"release at {w.release:.2f} s" if w.release is not None else "no release"
    return CheckResult(
        name=f"formation {w.key}",
        status=status_of(v, True, opened),
        summary=f"follower {w.follower} on [{w.t_c:.2f}, {w.end:.2f}] s: "
        f"{funnel_txt}; {met_txt}; {rel_txt}",
        details=(f"leader's trace since confirmation: {progs[0].word()}", *note),
        violations=tuple(sorted(v, key=lambda x: x.t)),
        data=data,
        open=tuple(opened),
    )
