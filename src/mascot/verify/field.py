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
samples must not widen the slack that would catch them) and largest sample gap ``g_i``,
a position at a time of another robot's clock is known within
``s_i = v_i (clock_sync + g_i / 2)`` (:attr:`FieldClock.position_slack`, the largest over
the agents): a distance between two robots within ``2 s``; ``mu`` (Eq. (3)) within
``2 sqrt(mu) 2s + (2s)^2``; a message's receipt may be stamped up to ``clock_sync`` before
its send; a reply or delivery may follow its message by the larger of one period and the
age bound, plus ``clock_sync`` (a message travels with its period's pose broadcast, and
a robot senses a neighbour only through broadcasts younger than the age bound); an event
of a robot may be a sample gap plus ``clock_sync`` off the sample that caused it.
:func:`field_clock` reads the assumption; a field run that does not state its clock
bound, or states one too loose to judge by, is unreadable (exit 2): it is never judged
with the lockstep tolerances, which do not hold for it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import RunDirError
from ..run.record import RunRecord

__all__ = [
    "FieldClock",
    "field_clock",
    "field_formation_steps",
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
    form = (mode[:-1] == "form") | (mode[1:] == "form")
    form[1:] |= mode[:-2] == "form"
    return np.asarray(form)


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
    """

    clock_sync: float
    age_bound: float
    gaps: Mapping[str, float]
    speeds: Mapping[str, float]

    def slack_of(self, agent: str) -> float:
        """``s_i = v_i (clock_sync + g_i / 2)``: how far agent ``i``'s interpolated position
        at a time of another clock may be from where it was (m).

        Parameters
        ----------
        agent
            The agent id.
        """
        return self.speeds.get(agent, 0.0) * (self.clock_sync + self.gaps.get(agent, 0.0) / 2)

    @property
    def position_slack(self) -> float:
        """The largest :meth:`slack_of` over the agents (m)."""
        return max((self.slack_of(a) for a in self.speeds), default=0.0)

    @property
    def time_slack(self) -> float:
        """How far an event may be from the sample that caused it: the largest sample gap
        plus ``clock_sync`` (s)."""
        return max(self.gaps.values(), default=0.0) + self.clock_sync

    def as_dict(self) -> dict[str, float]:
        """JSON-ready form (the report's ``tolerances``, ``field_*``)."""
        return {
            "clock_sync": self.clock_sync,
            "age_bound": self.age_bound,
            "position_slack": self.position_slack,
            "time_slack": self.time_slack,
        }


def _number(rt: Mapping[str, Any], key: str, where: str) -> float | None:
    v = rt.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
        raise RunDirError(f"{where}.{key}: expected a finite number >= 0 (s), got {v!r}")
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
    gaps: dict[str, float] = {}
    speeds: dict[str, float] = {}
    for agent, tr in run.trajectories.items():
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
        age_bound=3.0 * dt if age is None else age,
        gaps=gaps,
        speeds=speeds,
    )
