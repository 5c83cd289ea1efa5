"""The load check of a field run: every formation's funnel with aged leader poses.

In field mode (``mascot robot``, ``mascot field``) a follower senses its leader through
broadcasts up to an age bound ``a`` old (``--max-age``; docs/runtime.md, "Field mode").
:func:`field_age_bound` evaluates Theorem S4 of docs/control.md (section 9.12,
:func:`mascot.control.pose_age.formation_holdable_aged`) for every formation request of
the scenario at the age bound the run will use: a bound given on the command line that
some formation cannot take is one :class:`~mascot.errors.ScenarioError` line naming the
request and the numbers. Without one the bound is the default (``3 dt``), and a formation
whose funnel is guaranteed only with younger poses is named in a warning with the largest
age it takes (docs/control.md 9.12 says why the default is not refused).

The in-process simulator and the lockstep launch sense exact positions and do not call it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

from ..errors import ScenarioError
from .schema import RequestSpec, Scenario

__all__ = ["formation_unholdable_aged", "largest_field_age", "field_age_bound"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Funnel:
    """A formation request's numbers, as Theorem S4 takes them."""

    rho0: float
    rho_inf: float
    rate: float
    gain: float
    offset: tuple[float, float]
    dt: float
    leader_speed: float
    follower_speed: float
    leader_change: float | None
    comm_radius: float

    @classmethod
    def of(cls, sc: Scenario, r: RequestSpec) -> _Funnel:
        ctl = sc.controller
        assert r.rho0 is not None and r.rho_inf is not None and r.rate is not None
        off = r.offset or (0.0, 0.0)
        return cls(
            r.rho0,
            r.rho_inf,
            r.rate,
            r.gain if r.gain is not None else ctl.formation_gain,
            (float(off[0]), float(off[1])),
            ctl.dt,
            ctl.speed,
            ctl.follower_speed_limit(sc.agent(r.to).robot),
            ctl.leader_change,
            sc.comm_radius,
        )

    def args(self) -> tuple[tuple[Any, ...], dict[str, Any]]:
        """The positional and keyword arguments :mod:`mascot.control.pose_age` takes."""
        pos = (self.rho0, self.rho_inf, self.rate, self.gain, self.offset, self.dt,
               self.leader_speed, self.follower_speed)  # fmt: skip
        return pos, {"leader_change": self.leader_change, "comm_radius": self.comm_radius}


def formation_unholdable_aged(sc: Scenario, r: RequestSpec, max_age: float) -> str | None:
    """Why the follower of formation request ``r`` cannot hold its funnel when it senses
    its leader through poses up to ``max_age`` old, or ``None`` (Theorem S4).

    The quantities are the scenario's, as for
    :func:`~mascot.scenario.checks.formation_unholdable`: ``controller.dt``,
    ``controller.speed`` (``v_L``), ``controller.leader_change`` (``delta_L``), the
    follower's speed limit, the request's Eq. (5) funnel and gain, ``comm_radius``.

    Parameters
    ----------
    sc
        The scenario.
    r
        A formation request.
    max_age
        The age bound ``a`` (s).
    """
    from ..control.pose_age import formation_holdable_aged  # noqa: PLC0415

    pos, kws = _Funnel.of(sc, r).args()
    return formation_holdable_aged(*pos, **kws, max_age=max_age)


def largest_field_age(sc: Scenario, r: RequestSpec, up_to: float) -> float:
    """The largest age bound in ``[0, up_to]`` at which formation request ``r`` passes
    :func:`formation_unholdable_aged` (``-1.0`` if none).

    Parameters
    ----------
    sc
        The scenario.
    r
        A formation request.
    up_to
        The largest age considered (s).
    """
    from ..control.pose_age import largest_pose_age  # noqa: PLC0415

    pos, kws = _Funnel.of(sc, r).args()
    return largest_pose_age(*pos, **kws, up_to=up_to)


def field_age_bound(sc: Scenario, max_age: float | None, default: float) -> float:
    """The age bound a field run of ``sc`` uses, checked against every formation request.

    Parameters
    ----------
    sc
        The scenario, loaded (its own load checks passed).
    max_age
        The bound asked for (``--max-age``, s), or ``None``.
    default
        The default bound (s), used when it is not larger than what every formation
        allows.

    Returns
    -------
    float
        ``max_age`` when given, else ``default`` (a formation that takes less is logged as
        a warning naming it and the largest age it takes).

    Raises
    ------
    ScenarioError
        ``max_age`` is given and some formation cannot be held with poses that old (or
        a formation cannot be held even with exact poses):
        ``<file>: requests[i] (request NAME): cannot be held at dt = ... with --max-age A:
        <reason>; the largest age bound it allows is B s``.
    """
    forms = [(i, r) for i, r in enumerate(sc.requests) if r.kind == "formation"]
    if max_age is not None:
        for i, r in forms:
            why = formation_unholdable_aged(sc, r, max_age)
            if why is not None:
                best = largest_field_age(sc, r, max_age)
                allows = (
                    f"the largest age bound it allows is {best:.4g} s"
                    if best >= 0.0
                    else "it cannot be held at any age"
                )
                raise ScenarioError(
                    sc.source,
                    f"requests[{i}] (request {r.name})",
                    f"cannot be held at dt = {sc.controller.dt} with --max-age {max_age:g}: "
                    f"{why}; {allows}",
                )
        return float(max_age)
    age = float(default)
    for i, r in forms:
        if formation_unholdable_aged(sc, r, age) is None:
            continue
        best = largest_field_age(sc, r, age)
        if best < 0.0:
            why = formation_unholdable_aged(sc, r, 0.0)
            raise ScenarioError(
                sc.source,
                f"requests[{i}] (request {r.name})",
                f"cannot be held at dt = {sc.controller.dt} even with exact poses: {why}",
            )
        log.warning(
            "%s: requests[%d] (request %s): its funnel is guaranteed with neighbour poses up "
            "to %.4g s old (docs/control.md 9.12); this run uses the default %.4g s "
            "(--max-age to choose)",
            sc.source,
            i,
            r.name,
            best,
            age,
        )
    return age
