"""Scenario files: TOML read with :mod:`tomllib`, validated with pydantic.

A scenario is everything Section III and Section V fix before a run: the workspace disk
``pi_B``, the regions ``Pi``, the agents with their neighbour sets ``N_i`` and local tasks
``phi_i^1``, the communication radius ``r``, the dwell time ``delta_d``, the horizon, the
predefined contingent requests (service and formation, Section III-B), and the
controller and planner parameters. See ``docs/scenario-format.md``, which lists the range
of every field and the limits below.

Every problem is reported as one :class:`~mascot.errors.ScenarioError` line naming the
file, the field (and the agent or request) and the reason. Validation runs in stages:

1. the file itself (:func:`load_scenario`): a regular file of at most
   :data:`MAX_FILE_BYTES`, UTF-8, no dotted key deeper than :data:`MAX_KEY_PARTS`, TOML
   that :mod:`tomllib` parses (every parser failure, including recursion and integers too
   long to convert, is a :class:`ScenarioError`);
2. the sizes of what it asks for (:func:`_check_sizes`): at most :data:`MAX_REGIONS`
   regions, :data:`MAX_AGENTS` agents, :data:`MAX_REQUESTS` requests;
3. types and ranges of each field (the pydantic models: strict types, so ``"1.0"`` is not
   a number and ``"yes"`` not a boolean; integers are accepted where a float is expected);
4. the cross-field rules of Sections III-A to III-C, one function per part of the file:
   :func:`_check_regions` (the valid workspace, checked once, where the
   :class:`~mascot.workspace.Workspace` is made), :func:`_check_agents`,
   :func:`_check_requests` and :func:`_check_timing`.
"""

from __future__ import annotations

import math
import os
import re
import stat
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AllowInfNan,
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    StrictBool,
    ValidationError,
    field_validator,
)

from .automaton import NO_REGION, Automaton
from .errors import FormulaError, ScenarioError, WorkspaceError
from .workspace import Region, Workspace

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
    "load_scenario",
    "parse_scenario",
    "agent_order_key",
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
]

# ----------------------------------------------------------------------------- limits
# What a scenario may ask for. They keep every accepted file's cost bounded (the parse, the
# Spot translations, choose_k, the simulation's memory); docs/scenario-format.md lists them.

#: Largest scenario file read, in bytes (1 MiB). The largest scenario the other limits
#: allow is about 100 KB; tomllib reads roughly 0.1-1 MB/s, so the parse stays in seconds.
MAX_FILE_BYTES = 1 << 20
#: Most parts of a dotted key (``a.b.c`` has 3). tomllib's cost grows with the square of
#: a key's depth; the format itself never needs more than 2.
MAX_KEY_PARTS = 8
#: Most regions ``M``.
MAX_REGIONS = 200
#: Most agents ``N``.
MAX_AGENTS = 64
#: Most predefined requests.
MAX_REQUESTS = 256
#: Most control periods in a run, ``horizon / controller.dt``.
MAX_SAMPLES = 1_000_000
#: Most agent-periods in a run, ``N * horizon / controller.dt`` (each is a logged row).
MAX_AGENT_SAMPLES = 4_000_000
#: Longest LTL formula (a task), in characters.
MAX_TASK_CHARS = 1000
#: Longest region name, agent id or request name.
MAX_NAME_CHARS = 64
#: Longest ``name`` or ``description`` of the scenario.
MAX_TEXT_CHARS = 10_000
#: Largest absolute coordinate and length (m).
MAX_COORD = 1e4
#: Smallest radius of the workspace or a region (m).
MIN_LENGTH = 1e-3
#: Largest rate or gain (1/s): ``rate`` of Eq. (5), ``K_ij`` of Eq. (13).
MAX_RATE = 1e3
#: Largest navigation exponent k of Eq. (10).
MAX_K = 1e3
#: Largest speed cap (m/s).
MAX_SPEED = 1000.0

# Names Spot reads as operators or constants, which a region (a proposition) cannot take.
_RESERVED = {"G", "F", "X", "U", "R", "W", "M", "V", "true", "false", "xor", "TRUE", "FALSE"}
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_OPERATORS_ONLY = re.compile(r"^[FGXUWRM]+$")
_ID = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")

# A chain of more than MAX_KEY_PARTS dot-separated key parts (bare or quoted), anywhere.
# Possessive quantifiers and the look-behind keep the scan linear in the file size.
_KEY_PART = r"""(?:[A-Za-z0-9_-]++|"(?:[^"\\\n]|\\.)*+"|'[^'\n]*+')"""
_DEEP_KEY = re.compile(
    rf"(?<![A-Za-z0-9_-]){_KEY_PART}(?:[ \t]*+\.[ \t]*+{_KEY_PART}){{{MAX_KEY_PARTS},}}"
)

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

    model: Literal["single_integrator", "unicycle"] = "single_integrator"
    offset: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=1.0)] = 0.05
    """Unicycle: distance of the control point ahead of the axle (m)."""
    max_v: Positive | None = None
    """Unicycle: forward speed limit (m/s); none by default."""
    max_omega: Rate | None = None
    """Unicycle: turn rate limit (rad/s); none by default."""
    theta: Annotated[float, Strict(), AllowInfNan(False), Field(ge=-1e3, le=1e3)] = 0.0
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
    trigger: Literal["once", "repeat"] | TriggerAt = "once"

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

    k: ExponentK | Literal["auto"] = "auto"
    """Navigation-function exponent k of Eq. (10), or ``"auto"`` for the documented rule."""
    speed: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=MAX_SPEED)] = 0.8
    """Speed cap of the navigation law (m/s): u = -v * grad(Phi) / |grad(Phi)| scaled."""
    slow_radius: Positive = 0.3
    """Distance to the goal centre below which the speed ramps down linearly."""
    formation_gain: Rate = 2.0
    """Default K_ij of Eq. (13) for formation requests that give none."""
    dt: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=0.01)] = 0.01
    """Control period (s), at most 0.01 s: it is also the log period, which Section V's
    figures and the verifier's sample-level safety check need that fine."""
    follower_safety: StrictBool = True
    """Keep formation followers out of the regions their own task forbids (beyond the paper)."""
    safety_margin: Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=MAX_COORD)] = 0.02
    """Clearance the follower's safety filter keeps from forbidden disks (m)."""
    leader_change: Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=MAX_COORD)] = 0.5
    """``delta_L`` of assumption (A2) (docs/control.md section 9): while it leads a
    formation, an agent changes its velocity by at most this much per period (m/s)."""
    follower_speed: Positive | None = None
    """``v_F``: the follower's speed limit in formation mode (m/s); none by default, as
    the paper's law (13) is uncapped."""

    @field_validator("k", mode="before")
    @classmethod
    def _k(cls, v: Any) -> Any:
        if v == "auto" or (isinstance(v, int | float) and not isinstance(v, bool)):
            return v
        raise ValueError(f'must be a number in (1, {MAX_K:g}] or "auto"')


class PlannerSpec(_Model):
    """Parameters of the discrete planner (Section IV-D)."""

    suffix_weight: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=1e6)] = 1.0
    """w in cost(prefix) + w * cost(suffix); the paper uses 1."""
    objective: Literal["optimal", "restricted"] = "optimal"
    """``restricted``: suffix starts at an accepting state, as P_MAS_TG / ref. [26]."""


class Scenario(_Model):
    """A validated scenario. Build it with :func:`load_scenario` or :func:`parse_scenario`.

    In code, assemble it from the typed parts (:class:`WorkspaceSpec`, :class:`RegionSpec`,
    :class:`AgentSpec`, :class:`RequestSpec`, ...) with :func:`mascot.build_scenario`, which
    applies the same checks as a file; constructing ``Scenario(...)`` directly checks each
    field alone, and :func:`mascot.check_scenario` adds the cross-field rules
    (docs/library.md).
    """

    name: Text = "scenario"
    description: Text = ""
    workspace: WorkspaceSpec
    regions: tuple[RegionSpec, ...]
    comm_radius: Positive
    dwell_time: Positive
    horizon: Positive
    agents: tuple[AgentSpec, ...]
    requests: tuple[RequestSpec, ...] = ()
    controller: ControllerSpec = ControllerSpec()
    planner: PlannerSpec = PlannerSpec()
    engagement: Literal["literal", "exclusive"] = "literal"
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
    if a.robot.model != "single_integrator":
        d["robot"] = a.robot.model_dump()
    return d


def agent_order_key(agent_id: str) -> tuple[int, int | str]:
    """Order of agent ids for the priority rule of Section IV-C ("larger id first").

    Decimal ids compare as numbers, others as strings, numbers before strings.

    Parameters
    ----------
    agent_id
        The agent id.
    """
    return (0, int(agent_id)) if agent_id.isdecimal() else (1, agent_id)


# ----------------------------------------------------------------------------- loading


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Only a regular file of at most :data:`MAX_FILE_BYTES` bytes is read (a FIFO, a device
    or a directory is refused before it is opened for reading, so none can hang or exhaust
    memory); any failure of the TOML parser is reported, never raised as is.

    Parameters
    ----------
    path
        The scenario file.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        One line naming the file, the field and the reason.
    """
    p = Path(path)
    text = _read_text(p)
    deep = _DEEP_KEY.search(text)
    if deep is not None:
        line = text.count("\n", 0, deep.start()) + 1
        raise ScenarioError(
            str(p), "", f"line {line}: a dotted key of more than {MAX_KEY_PARTS} parts"
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(str(p), "", f"TOML syntax error: {err}") from None
    except RecursionError:
        raise ScenarioError(str(p), "", "TOML nested too deeply") from None
    except MemoryError:
        raise ScenarioError(str(p), "", "TOML too large to parse") from None
    except (ValueError, OverflowError) as err:  # e.g. an integer of more than 4300 digits
        raise ScenarioError(str(p), "", f"TOML value cannot be read: {err}") from None
    return parse_scenario(data, source=str(p))


def _read_text(p: Path) -> str:
    """The file's text: a regular file, at most MAX_FILE_BYTES, UTF-8."""
    src = str(p)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise ScenarioError(src, "", "no such file") from None
    except (OSError, ValueError) as err:
        raise ScenarioError(src, "", f"cannot read: {err}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(src, "", "not a regular file (a directory, FIFO or device)")
    try:
        # O_NONBLOCK: should the path have been swapped for a FIFO since the stat, opening
        # it does not wait for a writer; fstat below then refuses it.
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as err:
        raise ScenarioError(src, "", f"cannot read: {err.strerror or err}") from None
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fh.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise ScenarioError(src, "", "not a regular file (a directory, FIFO or device)")
        if st.st_size > MAX_FILE_BYTES:
            raise ScenarioError(src, "", _too_big(st.st_size))
        try:
            raw = fh.read(MAX_FILE_BYTES + 1)
        except OSError as err:
            raise ScenarioError(src, "", f"cannot read: {err.strerror or err}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(src, "", _too_big(len(raw)))
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(src, "", f"not UTF-8 text (byte {err.start})") from None


def _too_big(size: int) -> str:
    return f"file of {size} bytes exceeds the limit of {MAX_FILE_BYTES} bytes"


def parse_scenario(data: Mapping[str, Any], *, source: str = "<scenario>") -> Scenario:
    """Validate scenario data (the TOML document as a dict).

    Parameters
    ----------
    data
        The document.
    source
        The file it came from, for messages.

    Returns
    -------
    Scenario
        The validated scenario; tasks whose region names Spot would misread are returned
        with those names quoted (see :func:`mascot.spot_adapter.quote_props`).

    Raises
    ------
    ScenarioError
        One line naming the file, the field and the reason.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError(source, "", "a scenario is a table of fields")
    if "source" in data:
        raise ScenarioError(source, "source", "unknown field")
    _check_sizes(data, source)
    try:
        sc = Scenario.model_validate({**data, "source": source})
    except ValidationError as err:
        e = _first_error(err.errors())
        raise ScenarioError(source, _loc(e["loc"], data), _pydantic_reason(e)) from None
    except RecursionError:
        raise ScenarioError(source, "", "nested too deeply") from None
    ws = _check_regions(sc)
    sc = _quote_tasks(sc, ws.names)
    _check_agents(sc, ws)
    _check_requests(sc, ws)
    _check_timing(sc)
    sc._geometry = ws
    return sc


def _check_sizes(data: Mapping[str, Any], source: str) -> None:
    """Counts first, before any per-item work (MAX_REGIONS, MAX_AGENTS, MAX_REQUESTS)."""
    for key, limit in (("regions", MAX_REGIONS), ("agents", MAX_AGENTS)):
        items = data.get(key)
        if isinstance(items, list) and not 1 <= len(items) <= limit:
            raise ScenarioError(
                source, key, f"{len(items)} given: between 1 and {limit} are allowed"
            )
    items = data.get("requests")
    if isinstance(items, list) and len(items) > MAX_REQUESTS:
        raise ScenarioError(
            source, "requests", f"{len(items)} given: at most {MAX_REQUESTS} are allowed"
        )


_BOUNDS = {
    "greater_than": ">",
    "greater_than_equal": ">=",
    "less_than": "<",
    "less_than_equal": "<=",
}
_KEYS = {
    "greater_than": "gt",
    "greater_than_equal": "ge",
    "less_than": "lt",
    "less_than_equal": "le",
}
_TYPES = {
    "float_type": "a number",
    "bool_type": "true or false",
    "string_type": "a string",
    "int_type": "an integer",
    "tuple_type": "an array",
    "list_type": "an array",
    "model_type": "a table",
    "dict_type": "a table",
}


def _show(value: Any) -> str:
    """A short, one-line rendering of a value from the file."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _is_union_tag(part: Any) -> bool:
    return isinstance(part, str) and ("[" in part or "-" in part or part == "TriggerAt")


def _first_error(errors: Sequence[Any]) -> Any:
    """The error to report: the first, or, when it is one member of a union (``trigger``,
    ``k``), the member that got furthest into the value (``{ at = nan }`` is about ``at``)."""
    first = errors[0]
    loc = tuple(first["loc"])
    if not loc or not _is_union_tag(loc[-1]):
        return first
    same = [e for e in errors if tuple(e["loc"])[: len(loc) - 1] == loc[:-1]]
    return max(same, key=lambda e: len(e["loc"]))  # max keeps the first of equals


def _pydantic_reason(e: Mapping[str, Any]) -> str:
    kind = e.get("type", "")
    ctx = e.get("ctx") or {}
    if kind == "extra_forbidden":
        return "unknown field"
    if kind == "missing":
        return "missing field"
    if kind in _BOUNDS and _KEYS[kind] in ctx:
        bound = ctx[_KEYS[kind]]
        shown = f"{bound:g}" if isinstance(bound, float) else str(bound)
        return f"must be {_BOUNDS[kind]} {shown}, got {_show(e.get('input'))}"
    if kind == "string_too_short":
        return "must not be empty"
    if kind == "string_too_long":
        return f"longer than {ctx.get('max_length')} characters"
    if kind == "too_long":
        return f"more than {ctx.get('max_length')} items"
    if kind == "finite_number":
        return f"must be a finite number, got {_show(e.get('input'))}"
    if kind in _TYPES:
        got = e.get("input")
        return f"must be {_TYPES[kind]}, got {type(got).__name__} {_show(got)}"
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
            if not isinstance(node, Mapping | list | tuple) and out:
                continue  # a tag of a union member (e.g. 'constrained-float'), not a field
            if part in ("TriggerAt", "literal['once','repeat']"):
                continue
            out += ("." if out else "") + str(part)
            node = node.get(part) if isinstance(node, Mapping) else None
    return out + who


# ----------------------------------------------------------------------------- semantics


def _check_regions(sc: Scenario) -> Workspace:
    """Regions: the valid workspace of Section III-A and [24], checked once, here.

    Unique names, every region strictly inside ``pi_B``, pairwise disjoint
    (:func:`mascot.workspace.validate_geometry`). Returns the
    :class:`~mascot.workspace.Workspace`, which the scenario keeps.
    """
    try:
        return sc.workspace_geometry()
    except WorkspaceError as err:
        raise ScenarioError(sc.source, err.field, err.reason) from None


def _quote_tasks(sc: Scenario, names: Sequence[str]) -> Scenario:
    """Quote region names that Spot would read as operators (``Ftrue``, ``FR2``) in tasks."""
    from . import spot_adapter  # noqa: PLC0415

    agents = tuple(
        a.model_copy(update={"task": spot_adapter.quote_props(a.task, names)}) for a in sc.agents
    )
    requests = tuple(
        r.model_copy(update={"task": spot_adapter.quote_props(r.task, names)}) for r in sc.requests
    )
    if agents == sc.agents and requests == sc.requests:
        return sc
    out = sc.model_copy(update={"agents": agents, "requests": requests})
    out._geometry = sc._geometry
    return out


def _check_agents(sc: Scenario, ws: Workspace) -> None:
    """Agents: unique ids, starts inside ``pi_B``, neighbours exist, ``N_i`` symmetric
    (Section III-A), local tasks ``phi_i^1`` in LTL without X over region names (II-A)."""
    src = sc.source
    ids: dict[str, int] = {}
    for i, agent in enumerate(sc.agents):
        if agent.id in ids:
            raise ScenarioError(src, f"agents[{i}].id", f"duplicate agent id '{agent.id}'")
        ids[agent.id] = i
    for i, agent in enumerate(sc.agents):
        where, who = f"agents[{i}]", f" (agent {agent.id})"
        if not ws.inside(agent.start):
            raise ScenarioError(
                src, f"{where}.start{who}", f"{list(agent.start)} lies outside the workspace"
            )
        if agent.robot.model == "unicycle":
            rb = agent.robot
            q = (
                agent.start[0] + rb.offset * math.cos(rb.theta),
                agent.start[1] + rb.offset * math.sin(rb.theta),
            )
            if not ws.inside(q):
                raise ScenarioError(
                    src,
                    f"{where}.robot.theta{who}",
                    f"the control point {[round(q[0], 4), round(q[1], 4)]} ({rb.offset} m "
                    "ahead of the start) lies outside the workspace: turn the robot inwards",
                )
        for n in agent.neighbors:
            if n not in ids:
                raise ScenarioError(
                    src, f"{where}.neighbors{who}", f"neighbour '{n}' does not exist"
                )
            if n == agent.id:
                raise ScenarioError(
                    src, f"{where}.neighbors{who}", "an agent cannot be its own neighbour"
                )
            if agent.id not in sc.agents[ids[n]].neighbors:
                raise ScenarioError(
                    src,
                    f"{where}.neighbors{who}",
                    f"'{n}' is a neighbour of '{agent.id}' but '{agent.id}' is not a "
                    f"neighbour of '{n}' (the paper requires j in N_i iff i in N_j)",
                )
        _check_task(src, f"{where}.task{who}", agent.task, ws.names, request=False)


def _check_requests(sc: Scenario, ws: Workspace) -> None:
    """Requests (Section III-B), each by :func:`_check_request`, then rules across requests.

    A rule that needs more than one request's own fields, or a simulation of the leader's
    route (e.g. whether a formation can be held along it), belongs after the loop.
    """
    seen: dict[str, int] = {}
    for i, req in enumerate(sc.requests):
        _check_request(sc, ws, i, req, seen)


def _check_request(
    sc: Scenario, ws: Workspace, i: int, req: RequestSpec, seen: dict[str, int]
) -> None:
    """One request: a unique name, between neighbours, a satisfiable sc-LTL task, the
    fields of its kind (:func:`_check_formation`) and a trigger time within the horizon.
    ``seen`` maps the names of earlier requests to their index; this one is added."""
    src = sc.source
    where, who = f"requests[{i}]", f" (request {req.name})"
    if req.name in seen:
        raise ScenarioError(
            src, f"{where}.name{who}", f"duplicate request name (also requests[{seen[req.name]}])"
        )
    seen[req.name] = i
    ids = {a.id: a for a in sc.agents}
    for role, aid in (("from", req.from_), ("to", req.to)):
        if aid not in ids:
            raise ScenarioError(src, f"{where}.{role}{who}", f"agent '{aid}' does not exist")
    if req.from_ == req.to:
        raise ScenarioError(src, f"{where}.to{who}", "an agent cannot send a request to itself")
    if req.to not in ids[req.from_].neighbors:
        raise ScenarioError(
            src, f"{where}{who}", f"agents '{req.from_}' and '{req.to}' are not neighbours"
        )
    aut = _check_task(src, f"{where}.task{who}", req.task, ws.names, request=True)
    if req.kind == "formation":
        assert aut is not None
        _check_formation(sc, ws, req, aut, where, who)
    else:
        for key in ("offset", "rho0", "rho_inf", "rate", "gain"):
            if getattr(req, key) is not None:
                raise ScenarioError(
                    src, f"{where}.{key}{who}", "only a formation request takes this field"
                )
    if isinstance(req.trigger, TriggerAt) and req.trigger.at > sc.horizon:
        raise ScenarioError(
            src,
            f"{where}.trigger{who}",
            f"time {req.trigger.at} lies after the horizon {sc.horizon}",
        )


def _check_formation(
    sc: Scenario, ws: Workspace, req: RequestSpec, aut: Automaton, where: str, who: str
) -> None:
    """One formation request: the funnel of Eq. (5) and the offset of Eq. (3).

    Eq. (5) needs ``rho0 > rho_inf > 0`` and ``rate > 0``. The offset ``c_ij`` must be one a
    pair of positions can realise, where that is decidable from the file alone
    (docs/deviations.md, item 23): ``|c_ij| < r`` (the pair stays in range), and for every
    region the leader's formation task must enter on every trace, some leader position in
    it puts the follower's place ``p_from - c_ij`` inside ``pi_B``.
    """
    src = sc.source
    for key in ("offset", "rho0", "rho_inf", "rate"):
        if getattr(req, key) is None:
            raise ScenarioError(
                src, f"{where}.{key}{who}", "missing field (required for a formation)"
            )
    assert req.rho0 is not None and req.rho_inf is not None and req.offset is not None
    if req.rho_inf >= req.rho0:
        raise ScenarioError(
            src, f"{where}.rho_inf{who}", f"must be < rho0 = {req.rho0}, got {req.rho_inf}"
        )
    norm = math.hypot(*req.offset)
    if norm >= sc.comm_radius:
        raise ScenarioError(
            src,
            f"{where}.offset{who}",
            f"|offset| = {norm:.6g} >= comm_radius = {sc.comm_radius:g}: in formation the two "
            "agents would be out of communication range",
        )
    ox, oy = req.offset
    later = {aut.column(n) for n in ws.names}
    first = later | {NO_REGION}
    for prop in aut.props:
        # A region the leader must enter on every trace of its formation task (the task
        # and G !prop have no common trace) ...
        c = aut.column(prop)
        if aut.has_accepting_run(first - {c}, later - {c}):
            continue
        # ... where the follower's place p - offset must be inside pi_B for some p in it.
        reg = ws.regions[ws.index(prop)]
        gap = math.dist((reg.center[0] - ox, reg.center[1] - oy), ws.center)
        if gap >= ws.radius + reg.radius:
            raise ScenarioError(
                src,
                f"{where}.offset{who}",
                f"no position in region {prop}, which the formation task must reach, puts "
                f"the follower at p - offset inside the workspace",
            )
    # Sampled data (docs/control.md section 9): the follower's command must keep
    # mu/rho < 1 at every sample at this scenario's control period.
    why = formation_unholdable(sc, req)
    if why is not None:
        raise ScenarioError(
            src, f"{where}{who}", f"cannot be held at dt = {sc.controller.dt}: {why}"
        )


def _check_timing(sc: Scenario) -> None:
    """The control period, the horizon in periods (MAX_SAMPLES, MAX_AGENT_SAMPLES) and the
    follower's safety margin, which must leave room in ``pi_B``."""
    src, ctl = sc.source, sc.controller
    if ctl.dt > sc.dwell_time:
        raise ScenarioError(src, "controller.dt", f"must not exceed dwell_time = {sc.dwell_time}")
    samples = sc.horizon / ctl.dt
    if samples > MAX_SAMPLES:
        raise ScenarioError(
            src,
            "horizon",
            f"{sc.horizon:g} s is {samples:.6g} control periods of {ctl.dt:g} s: at most "
            f"{MAX_SAMPLES} are allowed",
        )
    if samples * len(sc.agents) > MAX_AGENT_SAMPLES:
        raise ScenarioError(
            src,
            "horizon",
            f"{len(sc.agents)} agents for {samples:.6g} control periods: at most "
            f"{MAX_AGENT_SAMPLES} agent-periods are allowed",
        )
    if ctl.safety_margin >= sc.workspace.radius:
        raise ScenarioError(
            src,
            "controller.safety_margin",
            f"must be < the workspace radius {sc.workspace.radius:g}, got {ctl.safety_margin:g}",
        )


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
    src: str, field: str, task: str, regions: Sequence[str], *, request: bool
) -> Automaton | None:
    """An LTL task over region names without X (Section II-A); a request's is also co-safe
    (sc-LTL) and satisfiable on the workspace from some start (judged on its automaton,
    which is returned)."""
    from . import spot_adapter  # noqa: PLC0415  (Spot only once the file is valid)

    try:
        spot_adapter.check_formula(task)
    except FormulaError as err:
        raise ScenarioError(src, field, str(err)) from None
    names = set(regions)
    for p in spot_adapter.formula_props(task):
        if p not in names:
            raise ScenarioError(src, field, f"proposition '{p}' names no region")
    if spot_adapter.uses_next(task):
        raise ScenarioError(
            src,
            field,
            f"'{task}' uses the next operator X, which the paper excludes (Section II-A)",
        )
    if not request:
        return None
    if not spot_adapter.is_cosafe(task):
        raise ScenarioError(
            src,
            field,
            f"'{task}' is not co-safe (sc-LTL): a request must be satisfiable in finite time",
        )
    aut = spot_adapter.translate(task)
    later = {aut.column(n) for n in regions}
    if not aut.has_accepting_run(later | {NO_REGION}, later):
        raise ScenarioError(
            src, field, f"'{task}' is unsatisfiable: no sequence of regions satisfies it"
        )
    return aut
