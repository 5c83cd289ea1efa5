"""The scenario schema: the pydantic models of a scenario file's tables.

A scenario is everything Section III and Section V fix before a run: the workspace disk
``pi_B``, the regions ``Pi``, the agents with their neighbour sets ``N_i`` and local tasks
``phi_i^1``, the communication radius ``r``, the dwell time ``delta_d``, the horizon, the
predefined contingent requests (service and formation, Section III-B), and the
controller and planner parameters. Each model checks its own fields' types and ranges
(strict types, so ``"1.0"`` is not a number and ``"yes"`` not a boolean; integers are
accepted where a float is expected); the limits are :mod:`mascot.scenario.limits`, the
defaults :mod:`mascot.defaults`, and docs/scenario-format.md's field table lists both.

The specs make what they describe: :meth:`RobotSpec.robot_model`,
:meth:`ControllerSpec.k_for`, :meth:`ControllerSpec.follower_speed_limit`,
:meth:`PlannerSpec.options`, :meth:`Scenario.agent`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Annotated, Any, Literal, TypedDict

from pydantic import (
    AllowInfNan,
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    StrictBool,
    field_validator,
)

from .. import defaults
from ..workspace import Region, Workspace
from .limits import (
    MAX_AGENTS,
    MAX_COORD,
    MAX_DT,
    MAX_K,
    MAX_NAME_CHARS,
    MAX_RATE,
    MAX_SPEED,
    MAX_TASK_CHARS,
    MAX_TEXT_CHARS,
    MIN_LENGTH,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..control.robots import SingleIntegrator, Unicycle

__all__ = [
    "Scenario",
    "WorkspaceSpec",
    "AgentSpec",
    "RegionSpec",
    "RequestSpec",
    "TriggerAt",
    "ControllerSpec",
    "RobotSpec",
    "PlannerSpec",
    "PlannerOptions",
    "agent_order_key",
]

# Names Spot reads as operators or constants, which a region (a proposition) cannot take.
_RESERVED = {"G", "F", "X", "U", "R", "W", "M", "V", "true", "false", "xor", "TRUE", "FALSE"}
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_OPERATORS_ONLY = re.compile(r"^[FGXUWRM]+$")
_ID = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")

# Strict finite numbers: an int is accepted where a float is expected, a string never.
Real = Annotated[float, Strict(), AllowInfNan(False)]
Coord = Annotated[float, Strict(), AllowInfNan(False), Field(ge=-MAX_COORD, le=MAX_COORD)]
Point = tuple[Coord, Coord]
Length = Annotated[float, Strict(), AllowInfNan(False), Field(ge=MIN_LENGTH, le=MAX_COORD)]
Positive = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=MAX_COORD)]
Rate = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=MAX_RATE)]
Name = Annotated[str, Strict(), Field(min_length=1, max_length=MAX_NAME_CHARS)]
Text = Annotated[str, Strict(), Field(max_length=MAX_TEXT_CHARS)]
Task = Annotated[str, Strict(), Field(min_length=1, max_length=MAX_TASK_CHARS)]
ExponentK = Annotated[float, Strict(), AllowInfNan(False), Field(gt=1, le=MAX_K)]
Speed = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=MAX_SPEED)]
Period = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=MAX_DT)]
Margin = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=MAX_COORD)]
Weight = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=1e6)]
PointOffset = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=1.0)]
Heading = Annotated[float, Strict(), AllowInfNan(False), Field(ge=-1e3, le=1e3)]


def _int_as_str(v: Any) -> Any:
    """Agent ids may be written as integers; they are read as strings."""
    return str(v) if isinstance(v, int) and not isinstance(v, bool) else v


def _check_id(v: str, what: str) -> str:
    if not _ID.match(v):
        raise ValueError(
            f"{what} {v!r} must be letters, digits, '_', '.' or '-' (not starting with '.' or '-')"
        )
    return v


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class WorkspaceSpec(_Model):
    """The bounding disk ``pi_B = B(center, radius)``."""

    center: Point
    radius: Length


class RegionSpec(_Model):
    """A region ``pi_l = B(c_l, r_l)``; its name is its atomic proposition."""

    name: Name
    center: Point
    radius: Length

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not _IDENT.match(v) or v in _RESERVED:
            raise ValueError(
                f"{v!r} cannot be a proposition: use letters, digits and '_' (not starting "
                "with a digit) and none of Spot's operator names"
            )
        if _OPERATORS_ONLY.match(v):
            raise ValueError(
                f"{v!r} cannot be a proposition: made of operator letters only, so Spot reads "
                "it as operators next to an operand (GF R1 is G F R1)"
            )
        return v


class RobotSpec(_Model):
    """The robot model of one agent (docs/control.md, "Robot models").

    ``single_integrator`` is the paper's Eq. (1). ``unicycle`` is a differential-drive
    robot (state ``x, y, theta``, inputs ``v, omega``) driven through the control point
    ``offset`` ahead of its axle; regions, forbidden regions and ranges refer to its body
    ``(x, y)``, which the controllers account for by inflating the regions by ``offset``.
    """

    model: Literal["single_integrator", "unicycle"] = defaults.ROBOT_MODEL
    offset: PointOffset = defaults.ROBOT_OFFSET
    """Unicycle: distance of the control point ahead of the axle (m)."""
    max_v: Positive | None = None
    """Unicycle: forward speed limit (m/s); none by default."""
    max_omega: Rate | None = None
    """Unicycle: turn rate limit (rad/s); none by default."""
    theta: Heading = defaults.ROBOT_THETA
    """Unicycle: initial heading (rad)."""

    def robot_model(self) -> SingleIntegrator | Unicycle:
        """The robot model this spec describes (:func:`mascot.control.robots.robot_model`).

        Returns
        -------
        SingleIntegrator or Unicycle
            A unicycle's unset limits are ``inf``.

        Examples
        --------
        >>> RobotSpec(model="unicycle", offset=0.1, max_v=0.5).robot_model()
        Unicycle(offset=0.1, max_v=0.5, max_omega=inf)
        """
        from ..control.robots import robot_model  # noqa: PLC0415

        if self.model == "unicycle":
            return robot_model(
                "unicycle",
                offset=self.offset,
                max_v=math.inf if self.max_v is None else self.max_v,
                max_omega=math.inf if self.max_omega is None else self.max_omega,
            )
        return robot_model(self.model)

    def initial_state(self, start: Sequence[float]) -> tuple[float, ...]:
        """The robot's state at the start position of its body: ``(x, y)``, and for a
        unicycle ``(x, y, theta)``.

        Parameters
        ----------
        start
            The body's start ``p_i(0)`` (m).

        Examples
        --------
        >>> RobotSpec(model="unicycle", theta=1.5).initial_state((0, 1))
        (0.0, 1.0, 1.5)
        """
        x, y = float(start[0]), float(start[1])
        return (x, y, float(self.theta)) if self.model == "unicycle" else (x, y)

    def point_speed(self) -> float:
        """The control-point speed the limits allow in every direction,
        ``min(max_v, offset * max_omega)`` (``inf`` without limits or for a single
        integrator)."""
        if self.model != "unicycle":
            return math.inf
        v = math.inf if self.max_v is None else self.max_v
        w = math.inf if self.max_omega is None else self.offset * self.max_omega
        return min(v, w)

    def body_margin(self) -> float:
        """Distance between the control point and the body (0 for a single integrator)."""
        return self.offset if self.model == "unicycle" else 0.0


class AgentSpec(_Model):
    """One agent: id, start ``p_i(0)``, neighbours ``N_i``, local task ``phi_i^1`` and its
    robot model (default: the paper's single integrator)."""

    id: Name
    start: Point
    neighbors: tuple[Name, ...] = Field(max_length=MAX_AGENTS)
    task: Task
    robot: RobotSpec = RobotSpec()

    @field_validator("id", mode="before")
    @classmethod
    def _id_before(cls, v: Any) -> Any:
        return _int_as_str(v)

    @field_validator("id")
    @classmethod
    def _id(cls, v: str) -> str:
        return _check_id(v, "agent id")

    @field_validator("neighbors", mode="before")
    @classmethod
    def _neighbors(cls, v: Any) -> Any:
        if isinstance(v, list | tuple):
            return [_int_as_str(x) for x in v]
        return v


class TriggerAt(_Model):
    """Send the request at a fixed time (the paper's "direct user triggering")."""

    at: Annotated[float, Strict(), AllowInfNan(False), Field(ge=0)]


class RequestSpec(_Model):
    """A predefined contingent request (Section III-B).

    ``service``: agent ``from`` asks ``to`` to satisfy the sc-LTL ``task``.
    ``formation``: ``to`` holds ``p_from - p_to - offset`` inside the funnel ``rho`` of
    Eq. (5) until ``from`` satisfies its formation task ``task``.
    """

    name: Name
    from_: Name = Field(alias="from")
    to: Name
    kind: Literal["service", "formation"]
    task: Task
    offset: Point | None = None
    rho0: Positive | None = None
    rho_inf: Positive | None = None
    rate: Rate | None = None
    gain: Rate | None = None
    trigger: Literal["once", "repeat"] | TriggerAt = defaults.TRIGGER

    @field_validator("from_", "to", mode="before")
    @classmethod
    def _ids(cls, v: Any) -> Any:
        return _int_as_str(v)

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        return _check_id(v, "request name")


class ControllerSpec(_Model):
    """Parameters of the continuous layer (Section IV-A); see docs/deviations.md."""

    k: ExponentK | Literal["auto"] = defaults.K
    """Navigation-function exponent k of Eq. (10), or ``"auto"`` for the documented rule."""
    speed: Speed = defaults.SPEED
    """Speed cap of the navigation law (m/s): u = -v * grad(Phi) / |grad(Phi)| scaled."""
    slow_radius: Positive = defaults.SLOW_RADIUS
    """Distance to the goal centre below which the speed ramps down linearly."""
    formation_gain: Rate = defaults.FORMATION_GAIN
    """Default K_ij of Eq. (13) for formation requests that give none."""
    dt: Period = defaults.DT
    """Control period (s), at most 0.01 s: it is also the log period, which Section V's
    figures and the verifier's sample-level safety check need that fine."""
    follower_safety: StrictBool = defaults.FOLLOWER_SAFETY
    """Keep formation followers out of the regions their own task forbids (beyond the paper)."""
    safety_margin: Margin = defaults.SAFETY_MARGIN
    """Clearance the follower's safety filter keeps from forbidden disks (m)."""
    leader_change: Margin = defaults.LEADER_CHANGE
    """``delta_L`` of assumption (A2) (docs/control.md section 9): while it leads a
    formation, an agent changes its velocity by at most this much per period (m/s)."""
    follower_speed: Positive | None = None
    """``v_F``: the follower's speed limit in formation mode (m/s); none by default, as
    the paper's law (13) is uncapped."""

    def k_for(self, workspace: Workspace) -> float:
        """The navigation exponent k of Eq. (10) on ``workspace``: ``k`` as given, or for
        ``"auto"`` the documented rule (:func:`mascot.control.k_rule.choose_k`).

        Parameters
        ----------
        workspace
            The scenario's workspace geometry.

        Examples
        --------
        >>> import mascot
        >>> sc = mascot.load_case_study()
        >>> sc.controller.k, sc.controller.k_for(sc.workspace_geometry())
        (8.0, 8.0)
        """
        if self.k != "auto":
            return float(self.k)
        from ..control.k_rule import choose_k  # noqa: PLC0415

        return choose_k(workspace)

    def follower_speed_limit(self, robot: RobotSpec) -> float:
        """``v_F`` of a follower with this robot: ``follower_speed`` or its robot's
        control-point speed limit (:meth:`RobotSpec.point_speed`), whichever is smaller
        (``inf`` when neither limits it).

        Parameters
        ----------
        robot
            The follower's robot model.

        Examples
        --------
        >>> uni = RobotSpec(model="unicycle", offset=0.1, max_omega=2.0)
        >>> ControllerSpec(follower_speed=0.5).follower_speed_limit(uni)
        0.2
        """
        cap = math.inf if self.follower_speed is None else self.follower_speed
        return min(cap, robot.point_speed())

    @field_validator("k", mode="before")
    @classmethod
    def _k(cls, v: Any) -> Any:
        if v == "auto" or (isinstance(v, int | float) and not isinstance(v, bool)):
            return v
        raise ValueError(f'must be a number in (1, {MAX_K:g}] or "auto"')


class PlannerSpec(_Model):
    """Parameters of the discrete planner (Section IV-D)."""

    suffix_weight: Weight = defaults.SUFFIX_WEIGHT
    """w in cost(prefix) + w * cost(suffix); the paper uses 1."""
    objective: Literal["optimal", "restricted"] = defaults.OBJECTIVE
    """``restricted``: suffix starts at an accepting state, as P_MAS_TG / ref. [26]."""

    def options(self) -> PlannerOptions:
        """The planner's keyword arguments (:func:`mascot.planning.plan_task`,
        :class:`mascot.planning.Planner`): ``plan_task(ws, start, task, **spec.options())``.

        Examples
        --------
        >>> PlannerSpec(objective="restricted").options()
        {'suffix_weight': 1.0, 'objective': 'restricted'}
        """
        return PlannerOptions(suffix_weight=self.suffix_weight, objective=self.objective)


class PlannerOptions(TypedDict):
    """The keyword arguments :meth:`PlannerSpec.options` gives the planner."""

    suffix_weight: float
    objective: Literal["optimal", "restricted"]


class Scenario(_Model):
    """A validated scenario. Build it with :func:`load_scenario` or :func:`parse_scenario`.

    In code, assemble it from the typed parts (:class:`WorkspaceSpec`, :class:`RegionSpec`,
    :class:`AgentSpec`, :class:`RequestSpec`, ...) with :func:`mascot.build_scenario`, which
    applies the same checks as a file; constructing ``Scenario(...)`` directly checks each
    field alone, and :func:`mascot.check_scenario` adds the cross-field rules
    (docs/library.md).
    """

    name: Text = defaults.SCENARIO_NAME
    description: Text = defaults.DESCRIPTION
    workspace: WorkspaceSpec
    regions: tuple[RegionSpec, ...]
    comm_radius: Positive
    dwell_time: Positive
    horizon: Positive
    agents: tuple[AgentSpec, ...]
    requests: tuple[RequestSpec, ...] = ()
    controller: ControllerSpec = ControllerSpec()
    planner: PlannerSpec = PlannerSpec()
    engagement: Literal["literal", "exclusive"] = defaults.ENGAGEMENT
    """How the receiving rule of Section IV-C is read (:class:`mascot.agent.protocol.Protocol`):
    ``literal`` follows the text, ``exclusive`` takes one contingent engagement at a time."""
    source: str = Field(default="<scenario>", exclude=True)
    _geometry: Workspace | None = PrivateAttr(default=None)

    def workspace_geometry(self) -> Workspace:
        """The geometric workspace (regions in file order), made and checked once."""
        if self._geometry is None:
            self._geometry = Workspace(
                center=self.workspace.center,
                radius=self.workspace.radius,
                regions=tuple(Region(r.name, r.center, r.radius) for r in self.regions),
            )
        return self._geometry

    def agent(self, agent_id: str) -> AgentSpec:
        """The agent with this id (``KeyError`` if none).

        Parameters
        ----------
        agent_id
            The agent id.

        Examples
        --------
        >>> import mascot
        >>> mascot.load_case_study().agent("1").task
        'F(R2 & F R5) & GF R3 & GF R6'
        """
        for a in self.agents:
            if a.id == agent_id:
                return a
        raise KeyError(agent_id)

    def resolved(self) -> dict[str, Any]:
        """The resolved scenario as plain JSON data (schema in docs/outputs.md)."""
        reqs = []
        for r in self.requests:
            d: dict[str, Any] = {
                "name": r.name,
                "from": r.from_,
                "to": r.to,
                "kind": r.kind,
                "task": r.task,
                "trigger": r.trigger if isinstance(r.trigger, str) else {"at": r.trigger.at},
            }
            if r.kind == "formation":
                d.update(
                    offset=list(r.offset or (0.0, 0.0)),
                    rho0=r.rho0,
                    rho_inf=r.rho_inf,
                    rate=r.rate,
                    gain=r.gain if r.gain is not None else self.controller.formation_gain,
                )
            reqs.append(d)
        return {
            "name": self.name,
            "workspace": {"center": list(self.workspace.center), "radius": self.workspace.radius},
            "regions": [
                {"name": r.name, "center": list(r.center), "radius": r.radius} for r in self.regions
            ],
            "comm_radius": self.comm_radius,
            "dwell_time": self.dwell_time,
            "horizon": self.horizon,
            "agents": [_agent_dict(a) for a in self.agents],
            "requests": reqs,
            "controller": self.controller.model_dump(),
            "planner": self.planner.model_dump(),
            "engagement": self.engagement,
        }


def _agent_dict(a: AgentSpec) -> dict[str, Any]:
    d: dict[str, Any] = {
        "id": a.id,
        "start": list(a.start),
        "neighbors": list(a.neighbors),
        "task": a.task,
    }
    # the robot table whenever it says more than the default (the paper's Eq. (1)), so
    # that every field a scenario sets on its robot shows in summary.json
    if a.robot != _DEFAULT_ROBOT:
        d["robot"] = a.robot.model_dump()
    return d


_DEFAULT_ROBOT = RobotSpec()


def agent_order_key(agent_id: str) -> tuple[int, int | str]:
    """Order of agent ids for the priority rule of Section IV-C ("larger id first").

    Decimal ids compare as numbers, others as strings, numbers before strings.

    Parameters
    ----------
    agent_id
        The agent id.
    """
    return (0, int(agent_id)) if agent_id.isdecimal() else (1, agent_id)
