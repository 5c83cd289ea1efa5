"""The ``trajectory`` check: the logged motion is one the robots of the scenario can make.

Per agent, against the scenario (never against what the run says of itself):

* **start**: the first sample is the scenario's start ``p_i(0)`` (Section III-A), within
  ``numeric`` metres plus the rounding of the logged position
  (:mod:`~mascot.verify.precision`); a consistent swap of two agents' ids in every run
  file shows here.
* **coverage**: the samples cover ``[0, horizon]`` of the run without a gap: the first
  at ``t = 0``, the last within half a period of the horizon, consecutive samples at most one
  period ``controller.dt`` apart. The run's horizon is summary.json's when it is at most
  the scenario's (a shortened run, ``--horizon``), else the scenario's.
* **speed**: between consecutive samples the speed ``||p(t_k+1) - p(t_k)|| / (t_k+1 - t_k)``
  is at most the navigation law's cap ``controller.speed`` times ``1 + speed`` (Section
  IV-A); on a step where the agent follows a formation (either end logged ``form``) the
  bound is the scenario's ``controller.follower_speed`` if it sets one; otherwise law (13)
  has no cap of its own and the funnel bounds the step (``v dt + 2 sqrt(rho0)``, see
  ``_formation_cap``), never less than ``follower_speed`` times the cap. In a field run a
  step whose sample before is logged ``form`` is a formation step too: the robot's port
  holds the period before's command until the new one is written
  (:func:`~mascot.verify.field.field_formation_steps`); and a step may be longer by the
  largest correction the robot's port made of its carried poses when a sample arrived
  (``runtime.robots.<id>.max_pose_correction_m``, the ros2 port's; 0 where the run does
  not state it).
"""

from __future__ import annotations

import logging

import numpy as np

from .context import RunContext
from .field import field_formation_steps, formation_steps
from .report import CheckResult, Violation, status_of
from .trace import runs_of

__all__ = ["check_trajectory"]

log = logging.getLogger(__name__)


def _start(ctx: RunContext, agent: str) -> list[Violation]:
    tr = ctx.run.trajectories[agent]
    sx, sy = ctx.starts[agent]
    d = float(np.hypot(tr.x[0] - sx, tr.y[0] - sy))
    if d <= ctx.tol.numeric + ctx.precision.position * np.sqrt(2.0):
        return []
    return [
        Violation(
            agent,
            float(tr.t[0]),
            "trajectory does not start at the scenario's start",
            d,
            f"first sample ({tr.x[0]:.4f}, {tr.y[0]:.4f}) at {tr.t[0]:.3f} s, the scenario "
            f"starts agent {agent} at ({sx:g}, {sy:g}): {d:.4f} m away",
        )
    ]


def _coverage(ctx: RunContext, agent: str) -> list[Violation]:
    tr = ctx.run.trajectories[agent]
    eps, dt, horizon = ctx.tol.time_eps, ctx.dt, ctx.horizon
    out = []
    if ctx.field is not None:
        # a field robot samples on its own clock: within its age bound of 0 and of the
        # horizon, consecutive samples at most the age bound apart (mascot.verify.field)
        return _field_coverage(ctx, agent)
    if abs(float(tr.t[0])) > eps:
        out.append(
            Violation(
                agent,
                float(tr.t[0]),
                "log does not cover the horizon",
                float(tr.t[0]),
                f"the first sample is at {tr.t[0]:.3f} s, not at 0",
            )
        )
    end = float(tr.t[-1])
    if abs(end - horizon) > dt / 2 + eps:
        out.append(
            Violation(
                agent,
                end,
                "log does not cover the horizon",
                abs(end - horizon),
                f"the last sample is at {end:.3f} s, the run's horizon is {horizon:g} s"
                + (
                    ""
                    if abs(horizon - ctx.scenario_horizon) <= eps
                    else f" (the scenario's {ctx.scenario_horizon:g} s)"
                ),
            )
        )
    gaps = np.diff(tr.t) > dt + eps
    for s, e in runs_of(gaps)[:1]:
        worst = s + int(np.argmax(np.diff(tr.t)[s:e]))
        out.append(
            Violation(
                agent,
                float(tr.t[s]),
                "gap in the log",
                float(tr.t[worst + 1] - tr.t[worst]),
                f"{int(gaps.sum())} step(s) longer than the period {dt:g} s, the first from "
                f"{tr.t[s]:.3f} s; the longest {tr.t[worst + 1] - tr.t[worst]:.3f} s from "
                f"{tr.t[worst]:.3f} s",
            )
        )
    return out


def _field_coverage(ctx: RunContext, agent: str) -> list[Violation]:
    assert ctx.field is not None
    tr = ctx.run.trajectories[agent]
    eps, bound = ctx.tol.time_eps, ctx.field.age_bound + ctx.field.clock_sync
    out = []
    first, last = float(tr.t[0]), float(tr.t[-1])
    if abs(first) > bound + eps or abs(last - ctx.horizon) > bound + eps:
        t_bad = first if abs(first) > bound + eps else last
        out.append(
            Violation(
                agent,
                t_bad,
                "log does not cover the horizon",
                abs(first) if t_bad == first else abs(last - ctx.horizon),
                f"samples on [{first:.3f}, {last:.3f}] s; a field robot's must start and end "
                f"within its age bound plus the clock bound ({bound:g} s) of 0 and of the "
                f"run's horizon {ctx.horizon:g} s",
            )
        )
    steps = np.diff(tr.t)
    gaps = steps > bound + eps
    for s, e in runs_of(gaps)[:1]:
        worst = s + int(np.argmax(steps[s:e]))
        out.append(
            Violation(
                agent,
                float(tr.t[s]),
                "gap in the log",
                float(steps[worst]),
                f"{int(gaps.sum())} step(s) longer than the age bound plus the clock bound "
                f"{bound:g} s, the first from {tr.t[s]:.3f} s; the longest "
                f"{steps[worst]:.3f} s from {tr.t[worst]:.3f} s",
            )
        )
    return out


def _formation_cap(ctx: RunContext, agent: str) -> float:
    """The speed bound of a step in formation mode (m/s).

    ``controller.follower_speed`` when the scenario sets one. Otherwise the law (13) has no
    cap, but the funnel bounds the step: with ``e = p_l - p_f - c`` inside the funnel at
    both samples, ``|dp_f| <= |dp_l| + |e_k| + |e_k+1| <= v dt + 2 sqrt(rho0)`` for the
    largest ``rho0`` of the formations the agent follows; the bound is that over ``dt``, and
    never less than ``follower_speed`` (a tolerance) times the cap."""
    ctl = ctx.scenario.get("controller") or {}
    set_cap = ctl.get("follower_speed")
    if isinstance(set_cap, int | float) and set_cap > 0:
        return float(set_cap) * (1.0 + ctx.tol.speed)
    rho0 = [
        float(r["rho0"])
        for r in ctx.specs.values()
        if r.get("kind") == "formation"
        and str(r.get("to")) == agent
        and isinstance(r.get("rho0"), int | float)
    ]
    dt = float(ctl.get("dt", 0.01))
    funnel = ctx.speed + 2.0 * np.sqrt(max(rho0, default=0.0)) / dt
    return max(ctx.speed * ctx.tol.follower_speed, funnel * (1.0 + ctx.tol.speed))


def _formation_source(ctx: RunContext) -> str:
    """Where the formation bound of :func:`_formation_cap` comes from, in a few words."""
    fs = (ctx.scenario.get("controller") or {}).get("follower_speed")
    if isinstance(fs, int | float) and fs > 0:
        return f"controller.follower_speed = {fs:g} m/s"
    return "law (13) has no cap; the funnel's step bound, controller.follower_speed unset"


def _speed(ctx: RunContext, agent: str) -> tuple[list[Violation], float, str]:
    """Speed findings, the fastest step, and the words for the summary: the fastest step
    of each mode with the bound in force there (the navigation cap, and in formation mode
    the formation bound of :func:`_formation_cap`)."""
    tr = ctx.run.trajectories[agent]
    nav_cap = ctx.speed * (1.0 + ctx.tol.speed)
    if len(tr) < 2:
        return [], 0.0, f"no step (navigation bound {nav_cap:.4g} m/s)"
    v = np.hypot(np.diff(tr.x), np.diff(tr.y)) / np.diff(tr.t)
    if ctx.field is not None:  # the port holds the command of the period before a while
        form = field_formation_steps(tr.mode)
    else:
        form = formation_steps(tr.mode)
    form_cap = _formation_cap(ctx, agent)
    cap = np.where(form, form_cap, nav_cap)
    # a field robot's port may correct its carried poses by up to c_i when a sample
    # arrives (runtime.robots.<id>.max_pose_correction_m): a step may be c_i longer
    corr = ctx.field.corrections.get(agent, 0.0) if ctx.field is not None else 0.0
    if corr > 0.0:
        cap = cap + corr / np.diff(tr.t)
    out = []
    for s, e in runs_of(v > cap):
        k = s + int(np.argmax(v[s:e] / cap[s:e]))
        allowed = f" with the port's pose correction {corr:.4g} m over the step" if corr else ""
        out.append(
            Violation(
                agent,
                float(tr.t[k]),
                "speed above the robot's cap",
                float(v[k]),
                f"{e - s} step(s) from {tr.t[s]:.3f} s; fastest {v[k]:.4g} m/s from "
                f"{tr.t[k]:.3f} to {tr.t[k + 1]:.3f} s ({'formation' if form[k] else 'navigation'}"
                f" bound {cap[k]:.4g} m/s{allowed}: controller.speed = {ctx.speed:g} m/s)",
            )
        )
    words = [
        f"fastest {float(v[~form].max()):.3f} m/s in navigation (bound {nav_cap:.4g} m/s: "
        f"controller.speed = {ctx.speed:g} m/s)"
        if (~form).any()
        else f"no navigation step (bound {nav_cap:.4g} m/s)"
    ]
    if form.any():
        words.append(
            f"{float(v[form].max()):.3f} m/s in formation (bound {form_cap:.4g} m/s: "
            + _formation_source(ctx)
            + ")"
        )
    if corr > 0.0:
        words.append(f"a step may be the port's largest pose correction, {corr:.4g} m, longer")
    return out, float(v.max()), ", ".join(words)


def check_trajectory(ctx: RunContext, agent: str) -> CheckResult:
    """The ``trajectory`` check of ``agent`` (see the module docstring).

    Parameters
    ----------
    ctx
        The run.
    agent
        The agent id.

    Returns
    -------
    CheckResult
        ``pass``, or ``fail`` with each finding (start, coverage, speed).

    References
    ----------
    Section III-A (starts, the horizon) and Section IV-A (the speed cap of the navigation
    law, Eq. (10)-(12)); Eq. (13) for formations.
    """
    v = _start(ctx, agent) + _coverage(ctx, agent)
    fast, vmax, speeds = _speed(ctx, agent)
    v += fast
    tr = ctx.run.trajectories[agent]
    return CheckResult(
        "trajectory",
        status_of(v, True),
        f"{len(tr)} samples on [{tr.t[0]:.2f}, {tr.t[-1]:.2f}] s (horizon {ctx.horizon:g} s); "
        + speeds,
        violations=tuple(sorted(v, key=lambda x: x.t)),
        data={"samples": len(tr), "max_speed": vmax, "t_first": float(tr.t[0])},
    )
