"""Scenario files: TOML read with :mod:`tomllib`, validated with pydantic.

A scenario is everything Section III and Section V fix before a run: the workspace disk
``pi_B``, the regions ``Pi``, the agents with their neighbour sets ``N_i`` and local tasks
``phi_i^1``, the communication radius ``r``, the dwell time ``delta_d``, the horizon, the
predefined contingent requests (service and formation, Section III-B), and the
controller and planner parameters. See ``docs/scenario-format.md``.

Every problem is reported as one :class:`~mascot.errors.ScenarioError` line naming the
file, the field (and the agent or request) and the reason.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from .errors import FormulaError, ScenarioError
from .workspace import Region, Workspace

__all__ = [
    "Scenario",
    "AgentSpec",
    "RegionSpec",
    "RequestSpec",
    "ControllerSpec",
    "RobotSpec",
    "formation_unholdable",
    "PlannerSpec",
    "load_scenario",
    "parse_scenario",
    "agent_order_key",
]

Point = tuple[float, float]

# Names Spot reads as operators or constants, which a region (a proposition) cannot take.
_RESERVED = {"G", "F", "X", "U", "R", "W", "M", "V", "true", "false", "xor", "TRUE", "FALSE"}
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class WorkspaceSpec(_Model):
    """The bounding disk ``pi_B = B(center, radius)``."""

    center: Point
    radius: float = Field(gt=0)


class RegionSpec(_Model):
    """A region ``pi_l = B(c_l, r_l)``; its name is its atomic proposition."""

    name: str
    center: Point
    radius: float = Field(gt=0)

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not _IDENT.match(v) or v in _RESERVED:
            raise ValueError(
                f"'{v}' cannot be a proposition: use letters, digits and '_' (not starting "
                "with a digit) and none of Spot's operator names"
            )
        return v


class RobotSpec(_Model):
    """The robot model of one agent (docs/control.md, "Robot models").

    ``single_integrator`` is the paper's Eq. (1). ``unicycle`` is a differential-drive
    robot (state ``x, y, theta``, inputs ``v, omega``) driven through the control point
    ``offset`` ahead of its axle; regions, forbidden regions and ranges refer to its body
    ``(x, y)``, which the controllers account for by inflating the regions by ``offset``.
    """

    model: Literal["single_integrator", "unicycle"] = "single_integrator"
    offset: float = Field(default=0.05, gt=0)
    """Unicycle: distance of the control point ahead of the axle (m)."""
    max_v: float | None = Field(default=None, gt=0)
    """Unicycle: forward speed limit (m/s); none by default."""
    max_omega: float | None = Field(default=None, gt=0)
    """Unicycle: turn rate limit (rad/s); none by default."""
    theta: float = 0.0
    """Unicycle: initial heading (rad)."""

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

    id: str
    start: Point
    neighbors: tuple[str, ...]
    task: str
    robot: RobotSpec = RobotSpec()

    @field_validator("id", mode="before")
    @classmethod
    def _id(cls, v: Any) -> Any:
        return str(v) if isinstance(v, int) and not isinstance(v, bool) else v

    @field_validator("neighbors", mode="before")
    @classmethod
    def _neighbors(cls, v: Any) -> Any:
        if isinstance(v, list | tuple):
            return [str(x) if isinstance(x, int) and not isinstance(x, bool) else x for x in v]
        return v


class TriggerAt(_Model):
    """Send the request at a fixed time (the paper's "direct user triggering")."""

    at: float = Field(ge=0)


class RequestSpec(_Model):
    """A predefined contingent request (Section III-B).

    ``service``: agent ``from`` asks ``to`` to satisfy the sc-LTL ``task``.
    ``formation``: ``to`` holds ``p_from - p_to - offset`` inside the funnel ``rho`` of
    Eq. (5) until ``from`` satisfies its formation task ``task``.
    """

    name: str
    from_: str = Field(alias="from")
    to: str
    kind: Literal["service", "formation"]
    task: str
    offset: Point | None = None
    rho0: float | None = None
    rho_inf: float | None = None
    rate: float | None = None
    gain: float | None = None
    trigger: Literal["once", "repeat"] | TriggerAt = "once"

    @field_validator("from_", "to", mode="before")
    @classmethod
    def _ids(cls, v: Any) -> Any:
        return str(v) if isinstance(v, int) and not isinstance(v, bool) else v


class ControllerSpec(_Model):
    """Parameters of the continuous layer (Section IV-A); see docs/deviations.md."""

    k: float | Literal["auto"] = "auto"
    """Navigation-function exponent k of Eq. (10), or ``"auto"`` for the documented rule."""
    speed: float = Field(default=0.8, gt=0)
    """Speed cap of the navigation law (m/s): u = -v * grad(Phi) / |grad(Phi)| scaled."""
    slow_radius: float = Field(default=0.3, gt=0)
    """Distance to the goal centre below which the speed ramps down linearly."""
    formation_gain: float = Field(default=2.0, gt=0)
    """Default K_ij of Eq. (13) for formation requests that give none."""
    dt: float = Field(default=0.01, gt=0, le=0.01)
    """Control period (s), at most 0.01 s: it is also the log period, which Section V's
    figures and the verifier's sample-level safety check need that fine."""
    follower_safety: bool = True
    """Keep formation followers out of the regions their own task forbids (beyond the paper)."""
    safety_margin: float = Field(default=0.02, ge=0)
    """Clearance the follower's safety filter keeps from forbidden disks (m)."""
    leader_change: float = Field(default=0.5, ge=0)
    """``delta_L`` of assumption (A2) (docs/control.md section 9): while it leads a
    formation, an agent changes its velocity by at most this much per period (m/s)."""
    follower_speed: float | None = Field(default=None, gt=0)
    """``v_F``: the follower's speed limit in formation mode (m/s); none by default, as
    the paper's law (13) is uncapped."""


class PlannerSpec(_Model):
    """Parameters of the discrete planner (Section IV-D)."""

    suffix_weight: float = Field(default=1.0, gt=0)
    """w in cost(prefix) + w * cost(suffix); the paper uses 1."""
    objective: Literal["optimal", "restricted"] = "optimal"
    """``restricted``: suffix starts at an accepting state, as P_MAS_TG / ref. [26]."""


class Scenario(_Model):
    """A validated scenario. Build it with :func:`load_scenario` or :func:`parse_scenario`."""

    name: str = "scenario"
    description: str = ""
    workspace: WorkspaceSpec
    regions: tuple[RegionSpec, ...]
    comm_radius: float = Field(gt=0)
    dwell_time: float = Field(gt=0)
    horizon: float = Field(gt=0)
    agents: tuple[AgentSpec, ...]
    requests: tuple[RequestSpec, ...] = ()
    controller: ControllerSpec = ControllerSpec()
    planner: PlannerSpec = PlannerSpec()
    source: str = Field(default="<scenario>", exclude=True)

    def workspace_geometry(self) -> Workspace:
        """The geometric workspace (regions in file order)."""
        return Workspace(
            center=self.workspace.center,
            radius=self.workspace.radius,
            regions=tuple(Region(r.name, r.center, r.radius) for r in self.regions),
        )

    def agent(self, agent_id: str) -> AgentSpec:
        """The agent with this id (``KeyError`` if none)."""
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
        }


def _agent_dict(a: AgentSpec) -> dict[str, Any]:
    d: dict[str, Any] = {
        "id": a.id,
        "start": list(a.start),
        "neighbors": list(a.neighbors),
        "task": a.task,
    }
    if a.robot.model != "single_integrator":
        d["robot"] = a.robot.model_dump()
    return d


def agent_order_key(agent_id: str) -> tuple[int, int | str]:
    """Order of agent ids for the priority rule of Section IV-C ("larger id first").

    Decimal ids compare as numbers, others as strings, numbers before strings.
    """
    return (0, int(agent_id)) if agent_id.isdecimal() else (1, agent_id)


# ----------------------------------------------------------------------------- loading


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Raises
    ------
    ScenarioError
        One line naming the file, the field and the reason.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(str(p), "", "no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(str(p), "", f"cannot read: {err}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(str(p), "", f"TOML syntax error: {err}") from None
    return parse_scenario(data, source=str(p))


def parse_scenario(data: Mapping[str, Any], *, source: str = "<scenario>") -> Scenario:
    """Validate scenario data (the TOML document as a dict)."""
    try:
        sc = Scenario.model_validate({**data, "source": source})
    except ValidationError as err:
        e = err.errors()[0]
        raise ScenarioError(source, _loc(e["loc"], data), _pydantic_reason(e)) from None
    _check_semantics(sc)
    return sc


def _pydantic_reason(e: Mapping[str, Any]) -> str:
    kind = e.get("type", "")
    if kind == "extra_forbidden":
        return "unknown field"
    if kind == "missing":
        return "missing field"
    msg = str(e.get("msg", "invalid value"))
    return msg[len("Value error, ") :] if msg.startswith("Value error, ") else msg


def _loc(loc: tuple[Any, ...], data: Mapping[str, Any]) -> str:
    """``('agents', 2, 'neighbors')`` -> ``agents[2].neighbors (agent 3)``."""
    out = ""
    who = ""
    node: Any = data
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
            try:
                node = node[part]
            except (IndexError, KeyError, TypeError):
                node = None
            if isinstance(node, Mapping):
                if "id" in node and out.startswith("agents"):
                    who = f" (agent {node['id']})"
                elif "name" in node and out.startswith("requests"):
                    who = f" (request {node['name']})"
                elif "name" in node and out.startswith("regions"):
                    who = f" ({node['name']})"
        else:
            part = "from" if part == "from_" else part
            if part in ("TriggerAt", "literal['once','repeat']"):
                continue
            out += ("." if out else "") + str(part)
            node = node.get(part) if isinstance(node, Mapping) else None
    return out + who


def _check_semantics(sc: Scenario) -> None:
    """Cross-field rules of Sections III-A to III-C."""
    src = sc.source

    def fail(field: str, reason: str) -> None:
        raise ScenarioError(src, field, reason)

    # Regions: unique names, strictly inside pi_B, pairwise disjoint (valid workspace, [24]).
    wc, wr = sc.workspace.center, sc.workspace.radius
    names: dict[str, int] = {}
    for i, r in enumerate(sc.regions):
        if r.name in names:
            fail(
                f"regions[{i}] ({r.name})", f"duplicate region name (also regions[{names[r.name]}])"
            )
        names[r.name] = i
        if math.dist(r.center, wc) + r.radius >= wr:
            fail(f"regions[{i}] ({r.name})", "not strictly inside the workspace")
    for i, a in enumerate(sc.regions):
        for j in range(i + 1, len(sc.regions)):
            b = sc.regions[j]
            if math.dist(a.center, b.center) <= a.radius + b.radius:
                fail("regions", f"regions {a.name} and {b.name} overlap")

    # Agents: unique ids, starts inside pi_B, neighbours exist and N_i is symmetric.
    if not sc.agents:
        fail("agents", "at least one agent is required")
    ids: dict[str, int] = {}
    for i, a in enumerate(sc.agents):
        if a.id in ids:
            fail(f"agents[{i}].id", f"duplicate agent id '{a.id}'")
        ids[a.id] = i
    for i, a in enumerate(sc.agents):
        where = f"agents[{i}]"
        who = f" (agent {a.id})"
        if math.dist(a.start, wc) >= wr:
            fail(f"{where}.start{who}", f"{list(a.start)} lies outside the workspace")
        if a.robot.model == "unicycle":
            q = (
                a.start[0] + a.robot.offset * math.cos(a.robot.theta),
                a.start[1] + a.robot.offset * math.sin(a.robot.theta),
            )
            if math.dist(q, wc) >= wr:
                fail(
                    f"{where}.robot.theta{who}",
                    f"the control point {[round(q[0], 4), round(q[1], 4)]} ({a.robot.offset} m "
                    "ahead of the start) lies outside the workspace: turn the robot inwards",
                )
        for n in a.neighbors:
            if n not in ids:
                fail(f"{where}.neighbors{who}", f"neighbour '{n}' does not exist")
            if n == a.id:
                fail(f"{where}.neighbors{who}", "an agent cannot be its own neighbour")
            if a.id not in sc.agents[ids[n]].neighbors:
                fail(
                    f"{where}.neighbors{who}",
                    f"'{n}' is a neighbour of '{a.id}' but '{a.id}' is not a neighbour of "
                    f"'{n}' (the paper requires j in N_i iff i in N_j)",
                )
        _check_task(src, f"{where}.task{who}", a.task, names, cosafe=False)

    # Requests: unique names, between neighbours, parameters of Eq. (5) and (13).
    seen: dict[str, int] = {}
    for i, r in enumerate(sc.requests):
        where = f"requests[{i}]"
        who = f" (request {r.name})"
        if r.name in seen:
            fail(f"{where}.name{who}", f"duplicate request name (also requests[{seen[r.name]}])")
        seen[r.name] = i
        for role, aid in (("from", r.from_), ("to", r.to)):
            if aid not in ids:
                fail(f"{where}.{role}{who}", f"agent '{aid}' does not exist")
        if r.from_ == r.to:
            fail(f"{where}.to{who}", "an agent cannot send a request to itself")
        if r.to not in sc.agents[ids[r.from_]].neighbors:
            fail(f"{where}{who}", f"agents '{r.from_}' and '{r.to}' are not neighbours")
        _check_task(src, f"{where}.task{who}", r.task, names, cosafe=True)
        if r.kind == "formation":
            for key in ("offset", "rho0", "rho_inf", "rate"):
                if getattr(r, key) is None:
                    fail(f"{where}.{key}{who}", "missing field (required for a formation)")
            assert r.rho0 is not None and r.rho_inf is not None and r.rate is not None
            if r.rho0 <= 0:
                fail(f"{where}.rho0{who}", f"must be > 0, got {r.rho0}")
            if r.rho_inf <= 0:
                fail(f"{where}.rho_inf{who}", f"must be > 0, got {r.rho_inf}")
            if r.rho_inf >= r.rho0:
                fail(f"{where}.rho_inf{who}", f"must be < rho0 = {r.rho0}, got {r.rho_inf}")
            if r.rate <= 0:
                fail(f"{where}.rate{who}", f"must be > 0, got {r.rate}")
            if r.gain is not None and r.gain <= 0:
                fail(f"{where}.gain{who}", f"must be > 0, got {r.gain}")
            why = formation_unholdable(sc, r)
            if why is not None:
                fail(f"{where}{who}", f"cannot be held at dt = {sc.controller.dt}: {why}")
        else:
            for key in ("offset", "rho0", "rho_inf", "rate", "gain"):
                if getattr(r, key) is not None:
                    fail(f"{where}.{key}{who}", "only a formation request takes this field")
        if isinstance(r.trigger, TriggerAt) and r.trigger.at > sc.horizon:
            fail(
                f"{where}.trigger{who}", f"time {r.trigger.at} lies after the horizon {sc.horizon}"
            )
    if sc.controller.dt > sc.dwell_time:
        fail("controller.dt", f"must not exceed dwell_time = {sc.dwell_time}")


def formation_unholdable(sc: Scenario, r: RequestSpec) -> str | None:
    """Why the follower of formation request ``r`` cannot hold its funnel at every sample
    of ``sc``'s period (``control.sampled.formation_holdable``), or ``None``.

    The leader's speed bound is ``controller.speed``, its change bound
    ``controller.leader_change``; the follower's speed limit is ``controller.follower_speed``
    and its robot's control-point speed limit, whichever is smaller.

    Parameters
    ----------
    sc
        The scenario (its controller and agents).
    r
        A formation request with its funnel fields set.
    """
    from .control.sampled import formation_holdable

    ctl = sc.controller
    follower = next(a for a in sc.agents if a.id == r.to)
    v_f = min(
        math.inf if ctl.follower_speed is None else ctl.follower_speed,
        follower.robot.point_speed(),
    )
    off = r.offset or (0.0, 0.0)
    assert r.rho0 is not None and r.rho_inf is not None and r.rate is not None
    return formation_holdable(
        r.rho0,
        r.rho_inf,
        r.rate,
        r.gain if r.gain is not None else ctl.formation_gain,
        off,
        ctl.dt,
        ctl.speed,
        v_f,
        leader_change=ctl.leader_change,
        comm_radius=sc.comm_radius,
    )


def _check_task(
    src: str, field: str, task: str, regions: Mapping[str, int], *, cosafe: bool
) -> None:
    # Deferred import: Spot is only needed once the file is structurally valid.
    from . import spot_adapter

    try:
        spot_adapter.check_formula(task)
    except FormulaError as err:
        raise ScenarioError(src, field, str(err)) from None
    for p in spot_adapter.formula_props(task):
        if p not in regions:
            raise ScenarioError(src, field, f"proposition '{p}' names no region")
    if spot_adapter.uses_next(task):
        raise ScenarioError(
            src,
            field,
            f"'{task}' uses the next operator X, which the paper excludes (Section II-A)",
        )
    if cosafe and not spot_adapter.is_cosafe(task):
        raise ScenarioError(
            src,
            field,
            f"'{task}' is not co-safe (sc-LTL): a request must be satisfiable in finite time",
        )
