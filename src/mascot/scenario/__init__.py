"""Scenario files: TOML read with :mod:`tomllib`, validated with pydantic.

A scenario is everything Section III and Section V fix before a run (the workspace, the
regions, the agents and their tasks, the requests, the controller and planner
parameters); docs/scenario-format.md lists every field with its range and default.

The package's modules, each one job:

``schema``
    The pydantic models (:class:`Scenario`, :class:`AgentSpec`, :class:`RobotSpec`, ...):
    the types and ranges of each field, and what a spec makes (a robot model, ``k`` for a
    workspace, the planner's options).
``limits``
    What a file may ask for (``MAX_*``, ``MIN_LENGTH``).
``load``
    :func:`load_scenario` (the file, read by :mod:`mascot.safe_input`) and
    :func:`parse_scenario` (the document), in stages.
``messages``
    pydantic's errors as one-line "file, field, reason" messages.
``checks``
    The cross-field rules of Sections III-A to III-C, which call Spot and the controller;
    the package stands above :mod:`mascot.control`, which never imports it.
``field_checks``
    A field run's age bound of neighbour poses against every formation request
    (:func:`~mascot.scenario.field_checks.field_age_bound`, docs/control.md 9.12).

Every default is in :mod:`mascot.defaults`, re-exported here as ``defaults``. Every
problem is reported as one :class:`~mascot.errors.ScenarioError` line naming the file,
the field (and the agent or request) and the reason.
"""

from __future__ import annotations

from .. import defaults
from .checks import formation_unholdable
from .limits import (
    MAX_AGENT_SAMPLES,
    MAX_AGENTS,
    MAX_COORD,
    MAX_DT,
    MAX_FILE_BYTES,
    MAX_K,
    MAX_KEY_PARTS,
    MAX_NAME_CHARS,
    MAX_RATE,
    MAX_REGIONS,
    MAX_REQUESTS,
    MAX_SAMPLES,
    MAX_SPEED,
    MAX_TASK_CHARS,
    MAX_TEXT_CHARS,
    MIN_LENGTH,
)
from .load import load_scenario, parse_scenario
from .schema import (
    AgentSpec,
    ControllerSpec,
    PlannerOptions,
    PlannerSpec,
    RegionSpec,
    RequestSpec,
    RobotSpec,
    Scenario,
    TriggerAt,
    WorkspaceSpec,
    agent_order_key,
)

__all__ = [
    "Scenario",
    "WorkspaceSpec",
    "AgentSpec",
    "RegionSpec",
    "RequestSpec",
    "TriggerAt",
    "ControllerSpec",
    "RobotSpec",
    "formation_unholdable",
    "PlannerSpec",
    "PlannerOptions",
    "load_scenario",
    "parse_scenario",
    "agent_order_key",
    "defaults",
    "MAX_FILE_BYTES",
    "MAX_KEY_PARTS",
    "MAX_REGIONS",
    "MAX_AGENTS",
    "MAX_REQUESTS",
    "MAX_SAMPLES",
    "MAX_AGENT_SAMPLES",
    "MAX_TASK_CHARS",
    "MAX_NAME_CHARS",
    "MAX_TEXT_CHARS",
    "MAX_COORD",
    "MIN_LENGTH",
    "MAX_RATE",
    "MAX_K",
    "MAX_SPEED",
    "MAX_DT",
]
