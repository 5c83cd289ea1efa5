"""Defaults: the one table of every default value mascot's scenarios and agents use.

Each default is a named constant with its unit; the scenario schema
(:mod:`mascot.scenario`), the agent's protocol timing (:class:`mascot.agent.Timing`,
:class:`mascot.agent.AgentConfig`), the controllers' keyword defaults
(:mod:`mascot.control`), the planner's (:mod:`mascot.planning`) and the verifier
(:mod:`mascot.verify`) read them from here, so a default is changed in one place.
:data:`DEFAULTS` lists them under the scenario field they fill (``"controller.speed"``),
as python-control's ``config.defaults`` does; docs/scenario-format.md shows the same
values.

This module imports nothing from mascot: it sits at the bottom of the import graph, so
``control`` and ``planning`` (below ``scenario``, whose checks call the controller) read
it without an import circle. :mod:`mascot.scenario` re-exports it as
``mascot.scenario.defaults``.

Examples
--------
>>> from mascot import defaults
>>> defaults.SPEED, defaults.DEFAULTS["controller.speed"]
(0.8, 0.8)
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Final, Literal

__all__ = [
    "SCENARIO_NAME",
    "DESCRIPTION",
    "ENGAGEMENT",
    "TRIGGER",
    "ROBOT_MODEL",
    "ROBOT_OFFSET",
    "ROBOT_THETA",
    "K",
    "SPEED",
    "SLOW_RADIUS",
    "FORMATION_GAIN",
    "DT",
    "FOLLOWER_SAFETY",
    "SAFETY_MARGIN",
    "LEADER_CHANGE",
    "SUFFIX_WEIGHT",
    "OBJECTIVE",
    "FORMATION_TIMEOUT",
    "RETRY_AFTER_DENIAL",
    "REMEET_AFTER",
    "DEFAULTS",
]

# ----------------------------------------------------------------------------- scenario

SCENARIO_NAME: Final = "scenario"
"""``name``: the scenario's name when the file gives none."""
DESCRIPTION: Final = ""
"""``description``: none."""
ENGAGEMENT: Final[Literal["literal", "exclusive"]] = "literal"
"""``engagement``: the receiving rule of Section IV-C read as the text says."""
TRIGGER: Final[Literal["once", "repeat"]] = "once"
"""``requests[].trigger``: a predefined request is sent at the first meeting only."""

# ----------------------------------------------------------------------------- robot

ROBOT_MODEL: Final[Literal["single_integrator", "unicycle"]] = "single_integrator"
"""``agents[].robot.model``: the paper's single integrator, Eq. (1)."""
ROBOT_OFFSET: Final = 0.05
"""``agents[].robot.offset``: distance of a unicycle's control point ahead of its axle (m)."""
ROBOT_THETA: Final = 0.0
"""``agents[].robot.theta``: a unicycle's initial heading (rad)."""

# ----------------------------------------------------------------------------- controller

K: Final[Literal["auto"]] = "auto"
"""``controller.k``: the navigation exponent k of Eq. (10) chosen by the documented rule."""
SPEED: Final = 0.8
"""``controller.speed``: speed cap of the navigation law (m/s)."""
SLOW_RADIUS: Final = 0.3
"""``controller.slow_radius``: distance to the goal centre below which the speed ramps
down (m)."""
FORMATION_GAIN: Final = 2.0
"""``controller.formation_gain``: ``K_ij`` of Eq. (13) for a formation request that gives
no ``gain`` (1/s)."""
DT: Final = 0.01
"""``controller.dt``: control and log period (s)."""
FOLLOWER_SAFETY: Final = True
"""``controller.follower_safety``: followers keep out of the regions their task forbids."""
SAFETY_MARGIN: Final = 0.02
"""``controller.safety_margin``: clearance the follower's safety filter keeps from
forbidden disks (m); also the controllers' keyword default."""
LEADER_CHANGE: Final = 0.5
"""``controller.leader_change``: ``delta_L`` of assumption (A2), the most a leader's
velocity changes per period (m/s)."""

# ----------------------------------------------------------------------------- planner

SUFFIX_WEIGHT: Final = 1.0
"""``planner.suffix_weight``: ``w`` in ``cost(prefix) + w * cost(suffix)`` (the paper: 1)."""
OBJECTIVE: Final[Literal["optimal", "restricted"]] = "optimal"
"""``planner.objective``: the cheapest lasso over all suffix starts (docs/planning.md)."""

# ----------------------------------------------------------------------------- protocol

FORMATION_TIMEOUT: Final = 1.0
"""Seconds without a partner's state before a formation is abandoned (s)."""
RETRY_AFTER_DENIAL: Final = 0.5
"""Seconds before a denied request is sent again while the two stay in range (s)."""
REMEET_AFTER: Final = 1.0
"""Seconds out of range after which coming back in range is "a later meeting" (s)."""

DEFAULTS: Final[Mapping[str, object]] = MappingProxyType(
    {
        "name": SCENARIO_NAME,
        "description": DESCRIPTION,
        "engagement": ENGAGEMENT,
        "requests.trigger": TRIGGER,
        "agents.robot.model": ROBOT_MODEL,
        "agents.robot.offset": ROBOT_OFFSET,
        "agents.robot.theta": ROBOT_THETA,
        "controller.k": K,
        "controller.speed": SPEED,
        "controller.slow_radius": SLOW_RADIUS,
        "controller.formation_gain": FORMATION_GAIN,
        "controller.dt": DT,
        "controller.follower_safety": FOLLOWER_SAFETY,
        "controller.safety_margin": SAFETY_MARGIN,
        "controller.leader_change": LEADER_CHANGE,
        "planner.suffix_weight": SUFFIX_WEIGHT,
        "planner.objective": OBJECTIVE,
    }
)
"""Every optional scenario field that has a default value (dotted, list items without an
index) and that value. A field unset unless given (``max_v``, ``follower_speed``: no
limit) has none and is not listed."""
