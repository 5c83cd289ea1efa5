"""Field runs: robots sampled on their own clocks, and the slack that follows from it.

A field run (summary.json ``runtime.clock == "field"``, docs/outputs.md) logs each robot's
pose at the robot's own sample times, stamped by the robot's own clock: samples of
different robots are not at the same instants, and their times are only as comparable as
the hosts' clocks. The verifier judges such a run under a stated **clock assumption**:

* the hosts' clocks agree within ``runtime.clock_sync`` seconds (any two of them; NTP on a
  LAN gives about 1 ms, PTP well under it), at most :data:`MAX_CLOCK_SYNC`;
* between two of its samples a robot moves along the chord (positions are interpolated
  linearly), its samples at most ``runtime.age_bound`` apart (the pose age its neighbours
  accept, default three periods).

From these, per agent ``i`` with speed bound ``v_i`` (the navigation cap
``controller.speed (1 + speed)``, or in formation ``controller.follower_speed``, else the
99th percentile of its logged formation steps: law (13) has no cap, and a few displaced
samples must not widen the slack that would catch them), its position at a time ``t`` of
another robot's clock is known within its **local slack**

    ``s_i(t) = v_i (clock_sync + o_i + g_i(t) / 2)``   (:meth:`FieldClock.slack_at`)

with ``g_i(t)`` the gap between the two samples of ``i`` that bracket ``t``
(:func:`local_gaps`) and ``o_i`` the robot's stamp offset (``runtime.robots.<id>.
max_stamp_offset_s``: how far a pose's stamp may be from the period time ``k dt`` its
agent stepped at and stamped its events with). Why: ``t`` is a time of ``i``'s own clock
within ``clock_sync`` of it, over which ``i`` moves at most ``v_i clock_sync``; an event
at ``i``'s period time acted on a sample up to ``o_i`` away; and at ``i``'s own time ``t``, a
fraction ``a / g`` into a gap of length ``g``, the robot is within ``v_i a`` of the
sample before and ``v_i (g - a)`` of the one after, so within
``2 v_i a (g - a) / g <= v_i g / 2`` of the chord. So a robot's missed periods widen its
own slack where they are, nobody else's. From it: a distance between robots ``a`` and
``b`` at ``t`` within ``s_a(t) + s_b(t)`` (``RunContext.pair_slack``); ``mu`` (Eq. (3))
within ``2 sqrt(mu) d + d^2`` with ``d`` the leader's and follower's pair slack; a
message's receipt may be stamped up to ``clock_sync`` before its send; a reply or
delivery may follow its message by the larger of one period and the age bound, plus
``clock_sync`` (a message travels with its period's pose broadcast, and a robot senses a
neighbour only through broadcasts younger than the age bound); an event of robot ``i``
may be its own largest sample gap ``g_i`` plus ``o_i`` plus ``clock_sync`` off the sample
that caused it (:meth:`FieldClock.time_slack_of`). The run-wide maxima
(:attr:`FieldClock.position_slack`, ``v_i (clock_sync + o_i + g_i / 2)`` over the agents, and
:attr:`FieldClock.time_slack`) are reported, not used by the checks.
:func:`field_clock` reads the assumption; a field run that does not state its clock
bound, or states one too loose to judge by, is unreadable (exit 2): it is never judged
with the lockstep tolerances, which do not hold for it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import RunDirError
from ..run.record import RunRecord

__all__ = [
    "FieldClock",
    "field_clock",
    "field_formation_steps",
    "formation_steps",
    "local_gaps",
    "MAX_CLOCK_SYNC",
    "FIELD_CLOCK",
    "STALE_BROADCAST",
]

STALE_BROADCAST = "no broadcast younger than the age bound"
"""How a field robot's denial as out of range says the requester went unsensed for want
of a fresh broadcast (a lost or late pose), not for its distance (``mascot.field.loop``)."""
FIELD_CLOCK = "field"
"""summary.json ``runtime.clock`` of a field run."""
MAX_CLOCK_SYNC = 0.05
"""The largest clock-sync bound a field run may state (s): beyond it times of different
robots are too far apart for the protocol checks to mean anything."""


def field_formation_steps(mode: np.ndarray) -> np.ndarray:
    """Which steps of a field robot's trajectory law (13) may drive (one flag per step
    ``k -> k+1``): those with either end logged ``form``, and those whose sample before is.
    A field robot reads its pose, steps its agent and only then writes the new command
    (:mod:`mascot.field.node`): from sample ``k`` until that write its port holds the
    command of period ``k - 1``, so in the period a follower is released (logged ``nav``)
    it moves on the formation's command for a while.

    Parameters
    ----------
    mode
        The mode logged at each sample.
    """
    form = formation_steps(mode)
    form[1:] |= mode[:-2] == "form"
    return form


def formation_steps(mode: np.ndarray) -> np.ndarray:
    """Which steps ``k -> k+1`` of a trajectory law (13) may drive in a lockstep run: those
    with either end logged ``form``.

    Parameters
    ----------
    mode
        The mode logged at each sample.
    """
    return np.asarray((mode[:-1] == "form") | (mode[1:] == "form"))


def local_gaps(times: np.ndarray, t: float | np.ndarray, eps: float = 1e-6) -> float | np.ndarray:
    """``g_i(t)``: the gap between the two samples of one robot that bracket each ``t``.

    At a sample time (within ``eps``, the time rounding) the larger of its two neighbouring
    gaps: there the interpolated position is the sample itself, so either gap bounds it,
    and the larger one keeps ``g_i`` from dropping at a sample whose time was rounded.
    Before the first sample or after the last, the position is held at that sample
    (:func:`~mascot.verify.trace.positions_at`), so the robot may have moved on for the
    time beyond it as well: ``g_i(t)`` is the end gap plus twice that time (``g_i / 2``
    grows by exactly the time beyond).

    Parameters
    ----------
    times
        The robot's sample times, ascending (s).
    t
        The time(s) to evaluate (s).
    eps
        Two times closer than this are equal (s).

    Returns
    -------
    float or numpy.ndarray
        ``g_i(t)`` (s), of ``t``'s shape; 0 for a robot with fewer than two samples.
    """
    tt = np.asarray(t, dtype=float)
    ts = np.asarray(times, dtype=float)
    if ts.size < 2:
        out = np.zeros(tt.shape)
    else:
        steps = np.diff(ts)
        last = steps.size - 1
        # gap k = [ts[k], ts[k + 1]] brackets t when ts[k] <= t + eps and ts[k + 1] >= t - eps
        lo = np.clip(np.searchsorted(ts, tt - eps, side="left") - 1, 0, last)
        hi = np.clip(np.searchsorted(ts, tt + eps, side="right") - 1, 0, last)
        beyond = np.maximum(ts[0] - tt, 0.0) + np.maximum(tt - ts[-1], 0.0)
        out = np.maximum(steps[lo], steps[hi]) + 2.0 * beyond
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class FieldClock:
    """The clock assumption of a field run and the slack it gives.

    Attributes
    ----------
    clock_sync
        Any two hosts' clocks agree within this (s).
    age_bound
        The largest gap between two samples of one robot the run may show (s).
    gaps
        Per agent, its largest sample gap (s).
    speeds
        Per agent, its speed bound (m/s).
    times
        Per agent, its sample times (s, ascending): the local slacks (:meth:`slack_at`)
        are read from them.
    offsets
        Per agent, ``o_i``: the largest distance between a pose sample's time stamp and the
        period time ``k dt`` its agent stepped at and stamped its events with (s,
        ``runtime.robots.<id>.max_stamp_offset_s``; 0 where the run does not say).
    corrections
        Per agent, ``c_i``: the largest jump a new pose sample made in the poses its port
        read, beyond their carried motion (m, ``runtime.robots.<id>.max_pose_correction_m``,
        written by the ros2 port; 0 where the run does not say; at most ``4 v_i
        age_bound``). The trajectory check allows a step ``c_i`` beyond the speed cap.
    """

    clock_sync: float
    age_bound: float
    gaps: Mapping[str, float]
    speeds: Mapping[str, float]
    times: Mapping[str, np.ndarray] = field(default_factory=dict)
    offsets: Mapping[str, float] = field(default_factory=dict)
    corrections: Mapping[str, float] = field(default_factory=dict)

    def slack_of(self, agent: str) -> float:
        """``s_i = v_i (clock_sync + o_i + g_i / 2)``: how far agent ``i``'s interpolated
        position at a time of another clock may be from where it was (m).

        Parameters
        ----------
        agent
            The agent id.
        """
        return float(self._slack(agent, self.gaps.get(agent, 0.0)))

    def slack_at(self, agent: str, t: float | np.ndarray) -> float | np.ndarray:
        """``s_i(t) = v_i (clock_sync + o_i + g_i(t) / 2)``: :meth:`slack_of` with the gap that
        brackets ``t`` (:func:`local_gaps`) instead of the largest, the slack the checks use
        (m). A robot's missed periods widen its own slack where they are, nobody else's.

        Parameters
        ----------
        agent
            The agent id.
        t
            The time(s) on another robot's clock (s): a float gives a float, an array an
            array of its shape.
        """
        ts = self.times.get(agent)
        return self._slack(agent, local_gaps(np.zeros(0) if ts is None else ts, t))

    def _slack(self, agent: str, g: float | np.ndarray) -> float | np.ndarray:
        # v_i (clock_sync + o_i + g / 2), with the gap g of the caller's choosing
        return self.speeds.get(agent, 0.0) * (
            self.clock_sync + self.offsets.get(agent, 0.0) + g / 2
        )

    def time_slack_of(self, agent: str) -> float:
        """How far an event of ``agent`` may be from the sample that caused it:
        ``g_i + o_i + clock_sync``, its own largest sample gap, its largest stamp offset
        and the clock bound (s), the time slack the checks use.

        Parameters
        ----------
        agent
            The agent id.
        """
        return self.gaps.get(agent, 0.0) + self.offsets.get(agent, 0.0) + self.clock_sync

    @property
    def position_slack(self) -> float:
        """The largest :meth:`slack_of` over the agents (m): reported (the run's worst
        case); the checks use the local :meth:`slack_at`."""
        return max((self.slack_of(a) for a in self.speeds), default=0.0)

    @property
    def time_slack(self) -> float:
        """The largest :meth:`time_slack_of` over the agents (s): reported; the checks use
        each agent's own."""
        return max((self.time_slack_of(a) for a in self.gaps), default=self.clock_sync)

    def as_dict(self) -> dict[str, float]:
        """JSON-ready form (the report's ``tolerances``, ``field_*``)."""
        return {
            "clock_sync": self.clock_sync,
            "age_bound": self.age_bound,
            "position_slack": self.position_slack,
            "time_slack": self.time_slack,
        }


def _number(rt: Mapping[str, Any], key: str, where: str, unit: str = "s") -> float | None:
    v = rt.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
        raise RunDirError(f"{where}.{key}: expected a finite number >= 0 ({unit}), got {v!r}")
    return float(v)


def field_clock(
    run: RunRecord, dt: float, nav_cap: float, follower_cap: float | None
) -> FieldClock | None:
    """The clock assumption of ``run`` if it is a field run, else ``None``.

    Parameters
    ----------
    run
        The loaded run.
    dt
        The scenario's period ``controller.dt`` (s).
    nav_cap
        The speed bound of a navigation step (m/s), as the trajectory check applies it.
    follower_cap
        The scenario's bound of a formation step (m/s), or ``None`` when it sets none:
        then the 99th percentile of the agent's logged formation steps.

    Raises
    ------
    RunDirError
        A field run without ``runtime.clock_sync``, or with one above
        :data:`MAX_CLOCK_SYNC`, or a malformed ``runtime.age_bound``.
    """
    rt = run.summary.runtime
    if not isinstance(rt, dict) or rt.get("clock") != FIELD_CLOCK:
        return None
    where = f"{run.run_dir / 'summary.json'}: runtime"
    sync = _number(rt, "clock_sync", where)
    if sync is None:
        raise RunDirError(
            f"{where}.clock_sync: a field run must state how closely its hosts' clocks agree "
            "(s, e.g. 0.001 under NTP); without it no lockstep tolerance holds"
        )
    if sync > MAX_CLOCK_SYNC:
        raise RunDirError(
            f"{where}.clock_sync: {sync:g} s is more than {MAX_CLOCK_SYNC:g} s: the robots' "
            "times are too far apart to judge the protocol"
        )
    age = _number(rt, "age_bound", where)
    age_bound = 3.0 * dt if age is None else age
    offsets = _stamp_offsets(rt, where, age_bound)
    gaps: dict[str, float] = {}
    speeds: dict[str, float] = {}
    times: dict[str, np.ndarray] = {}
    for agent, tr in run.trajectories.items():
        times[agent] = np.asarray(tr.t, dtype=float)
        if len(tr) < 2:
            gaps[agent], speeds[agent] = 0.0, 0.0
            continue
        steps = np.diff(tr.t)
        gaps[agent] = float(steps.max())
        # the bound the trajectory check holds each step to, not the fastest step: a jump
        # is a violation of its own and must not loosen the other checks
        ok = (steps > 0) & field_formation_steps(tr.mode)
        v = np.hypot(np.diff(tr.x), np.diff(tr.y))[ok] / steps[ok]
        # law (13) has no cap: a follower's typical fast step (the 99th percentile), so
        # that a few displaced samples do not widen the slack that would catch them
        fast = float(np.percentile(v, 99)) if v.size else 0.0
        speeds[agent] = max(nav_cap, fast if follower_cap is None else min(fast, follower_cap))
    return FieldClock(
        clock_sync=sync,
        age_bound=age_bound,
        gaps=gaps,
        speeds=speeds,
        times=times,
        offsets=offsets,
        corrections=_pose_corrections(rt, where, age_bound, speeds),
    )


def _robot_numbers(
    rt: Mapping[str, Any], where: str, key: str, unit: str = "s"
) -> Iterator[tuple[str, float, str]]:
    """``(agent, value, where)`` of each robot's ``runtime.robots.<id>.<key>`` the run
    states (a finite number >= 0, else :class:`RunDirError`)."""
    robots = rt.get("robots")
    if not isinstance(robots, Mapping):
        return
    for agent, stats in robots.items():
        if not isinstance(stats, Mapping):
            continue
        at = f"{where}.robots.{agent}"
        v = _number(stats, key, at, unit)
        if v is not None:
            yield str(agent), v, at


def _pose_corrections(
    rt: Mapping[str, Any], where: str, age_bound: float, speeds: Mapping[str, float]
) -> dict[str, float]:
    """Each robot's ``runtime.robots.<id>.max_pose_correction_m`` (0 where the run does not
    state it), taken as at most ``4 v_i age_bound``: two poses carried from samples younger
    than the age bound are each within ``2 v_i age_bound`` of where the robot is, so a
    larger jump (a robot that stopped by its command watchdog through a stall of its
    process, say) is not allowed for as a correction, and the step that shows it is
    judged."""
    return {
        agent: min(c, 4.0 * speeds.get(agent, 0.0) * age_bound)
        for agent, c, _ in _robot_numbers(rt, where, "max_pose_correction_m", unit="m")
    }


def _stamp_offsets(rt: Mapping[str, Any], where: str, age_bound: float) -> dict[str, float]:
    """Each robot's ``runtime.robots.<id>.max_stamp_offset_s`` (0 where the run does not
    state it), at most ``age_bound``: a robot whose samples lie further
    from its periods than its neighbours accept a pose's age is not judged by these
    slacks."""
    out: dict[str, float] = {}
    for agent, o, at in _robot_numbers(rt, where, "max_stamp_offset_s"):
        if o > age_bound + 1e-9:
            raise RunDirError(
                f"{at}.max_stamp_offset_s: {o:g} s is more than the age bound {age_bound:g} s: "
                "the robot's pose samples are too far from its periods to judge its events by"
            )
        out[agent] = o
    return out
