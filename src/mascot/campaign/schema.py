"""The campaign file (docs/campaigns.md): a base scenario, the axes to vary, repetitions.

A campaign is TOML, validated like a scenario: any fault is one
:class:`CampaignError` line naming the file, the field and the reason. The scenario
fields an axis varies are judged by the scenario's own validator when the cases are
expanded (:mod:`mascot.campaign.cases`), not here.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AllowInfNan,
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationError,
    model_validator,
)

from ..errors import MascotError
from ..safe_input import InputError, read_text

__all__ = [
    "CampaignError",
    "Campaign",
    "Base",
    "GeneratorBase",
    "Range",
    "GENERATOR_AXES",
    "MAX_CASES",
    "MAX_FILE_BYTES",
    "load_campaign",
    "parse_campaign",
]

MAX_FILE_BYTES = 1 << 20
"""The largest campaign file read (1 MiB)."""

MAX_CASES = 100_000
"""The most cases one campaign may expand to."""

GENERATOR_AXES = (
    "agents",
    "regions",
    "seed",
    "services",
    "formations",
    "forbidden_followers",
    "unicycles",
)
"""Axes that are arguments of the generator (``mascot generate``); every other axis is a
scenario field by its dotted path."""

_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?)*")

Number = Annotated[float, AllowInfNan(False)]
Probability = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0.0, le=1.0)]
Scalar = StrictBool | StrictInt | Annotated[float, Strict(), AllowInfNan(False)] | StrictStr


class CampaignError(MascotError, ValueError):
    """A campaign file is unreadable or invalid.

    Parameters
    ----------
    path
        The campaign file.
    field
        Where in it (``grid.comm_radius``, ``base.generate.agents``); empty for the whole.
    reason
        What is wrong, in one line.
    """

    def __init__(self, path: str, field: str, reason: str) -> None:
        self.path = " ".join(str(path).splitlines())
        self.field = " ".join(field.splitlines())
        self.reason = " ".join(reason.splitlines())
        where = f"{self.path}: {self.field}: " if field else f"{self.path}: "
        super().__init__(where + self.reason)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class GeneratorBase(_Model):
    """The generator as the base: the arguments of ``mascot generate``."""

    agents: Annotated[StrictInt, Field(ge=1, le=64)]
    regions: Annotated[StrictInt, Field(ge=4, le=400)]
    seed: StrictInt = 1
    horizon: Annotated[float, AllowInfNan(False), Field(gt=0, lt=1e6)] | Literal["auto"] = 60.0
    """Horizon (s); ``"auto"`` (only with ``check``) is the screening's choice."""
    check: StrictBool = False
    """Screen by simulation as ``mascot generate`` does (every request happens); off by
    default: a campaign usually wants the drawn scenario as it is, failures included."""
    comm_radius: Annotated[float, AllowInfNan(False), Field(gt=0)] | None = None
    services: Probability = 0.6
    formations: Probability = 0.3
    forbidden_followers: Probability = 0.0
    unicycles: Probability = 0.0

    @model_validator(mode="after")
    def _auto_needs_check(self) -> GeneratorBase:
        if self.horizon == "auto" and not self.check:
            raise ValueError('horizon "auto" needs check = true (the screening chooses it)')
        return self


class Base(_Model):
    """What every case starts from: a scenario file or the generator."""

    scenario: StrictStr | None = None
    """A scenario file, relative to the campaign file."""
    generate: GeneratorBase | None = None

    @model_validator(mode="after")
    def _one(self) -> Base:
        if (self.scenario is None) == (self.generate is None):
            raise ValueError("give exactly one of scenario (a file) and [base.generate]")
        return self


class Range(_Model):
    """``{ start = 1, count = 10, step = 1 }``: ``count`` values ``start + i * step``."""

    start: StrictInt | Annotated[float, Strict(), AllowInfNan(False)]
    count: Annotated[StrictInt, Field(ge=1, le=MAX_CASES)]
    step: StrictInt | Annotated[float, Strict(), AllowInfNan(False)] = 1

    def values(self) -> list[Scalar]:
        """The values, ints when start and step are (floats rounded to 12 digits)."""
        if isinstance(self.start, int) and isinstance(self.step, int):
            return [self.start + i * self.step for i in range(self.count)]
        return [round(self.start + i * self.step, 12) for i in range(self.count)]


Value = Scalar | list[Scalar]
"""An axis value: a TOML scalar, or an array of them (a point such as ``[1.0, 2.0]``)."""


class Campaign(_Model):
    """A validated campaign. Load it with :func:`load_campaign`."""

    name: Annotated[StrictStr, Field(min_length=1, max_length=200)]
    description: StrictStr = ""
    base: Base
    grid: dict[str, list[Value]] = {}
    """Axes of which every combination is a case (the last varies fastest)."""
    zip: dict[str, list[Value]] = {}
    """Axes varied together (lists of one length); each of their rows meets every grid point."""
    repetitions: Annotated[StrictInt, Field(ge=1, le=MAX_CASES)] = 1
    """Per grid point, this many generator seeds: ``seed``, ``seed + 1``, ..."""
    keep_runs: StrictBool = False
    """Also write each case's run files (docs/outputs.md, no figures) under ``runs/CASE``."""
    case_timeout: Annotated[float, AllowInfNan(False), Field(gt=0)] | None = None
    """Seconds a case may take before it is recorded as failed (``--case-timeout``)."""
    source: str = Field(default="<campaign>", exclude=True)
    """The campaign file (for messages and to find a relative base scenario)."""

    def axes(self) -> dict[str, list[Value]]:
        """Every axis (grid, then zip) with its values."""
        return {**self.grid, **self.zip}

    def scenario_path(self) -> Path | None:
        """The base scenario file, resolved against the campaign file's folder."""
        if self.base.scenario is None:
            return None
        p = Path(self.base.scenario)
        return p if p.is_absolute() else Path(self.source).parent / p


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file.

    Parameters
    ----------
    path
        The campaign file (TOML).

    Returns
    -------
    Campaign
        The campaign, its axes checked (names, lengths, the number of cases).

    Raises
    ------
    CampaignError
        One line naming the file, the field and the reason.
    """
    src = str(path)
    try:
        text = read_text(path, MAX_FILE_BYTES)
    except InputError as err:
        raise CampaignError(src, "", err.reason) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CampaignError(src, "", f"TOML syntax error: {err}") from None
    except (RecursionError, MemoryError, ValueError, OverflowError) as err:
        raise CampaignError(src, "", f"TOML cannot be read: {type(err).__name__}") from None
    return parse_campaign(data, source=src)


def parse_campaign(data: dict[str, Any], *, source: str = "<campaign>") -> Campaign:
    """Validate campaign data (the TOML document as a dict).

    Parameters
    ----------
    data
        The document.
    source
        The file it came from (messages; a relative base scenario is found beside it).

    Returns
    -------
    Campaign

    Raises
    ------
    CampaignError
        One line naming the file, the field and the reason.
    """
    if "source" in data:
        raise CampaignError(source, "source", "unknown field")
    data = dict(data)
    for table in ("grid", "zip"):
        if table in data:
            data[table] = _axes(data[table], table, source)
    try:
        c = Campaign.model_validate({**data, "source": source})
    except ValidationError as err:
        e = err.errors()[0]
        raise CampaignError(source, _loc(e["loc"]), _reason(e)) from None
    _check_axes(c)
    return c


def _axes(table: Any, name: str, source: str) -> dict[str, list[Any]]:
    """A ``grid`` or ``zip`` table with every axis as its list of values (ranges expanded),
    each value checked: a finite TOML scalar or an array of them."""
    if not isinstance(table, dict):
        raise CampaignError(source, name, "must be a table of axes")
    out = {}
    for axis, values in table.items():
        field = f"{name}.{axis}"
        if isinstance(values, dict):
            try:
                values = Range.model_validate(values).values()
            except ValidationError as err:
                e = err.errors()[0]
                raise CampaignError(source, _loc((field, *e["loc"])), _reason(e)) from None
        elif not isinstance(values, list):
            raise CampaignError(
                source, field, "must be an array of values or { start, count, step }"
            )
        if not values:
            raise CampaignError(source, field, "no values")
        if len(values) > MAX_CASES:
            raise CampaignError(source, field, f"more than {MAX_CASES} values")
        for i, v in enumerate(values):
            why = _bad_value(v)
            if why:
                raise CampaignError(source, f"{field}[{i}]", why)
        out[axis] = values
    return out


def _bad_value(v: Any, *, nested: bool = False) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return f"must be a finite number, got {v!r}"
    if isinstance(v, bool | int | float | str):
        return ""
    if isinstance(v, list) and not nested:
        return next((w for w in (_bad_value(x, nested=True) for x in v) if w), "")
    return f"must be a number, a string, true/false or an array of them, got {_show(v)}"


def _show(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _loc(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in ("list[union[bool,int,float,str]]", "Range", "function-after[_one(), Base]"):
            continue
        elif isinstance(part, str) and ("[" in part or "-" in part):
            continue  # a union member's tag, not a field
        else:
            out += ("." if out else "") + str(part)
    return out


_BOUNDS = {"greater_than": ("gt", ">"), "greater_than_equal": ("ge", ">=")}
_BOUNDS |= {"less_than": ("lt", "<"), "less_than_equal": ("le", "<=")}


def _reason(e: Any) -> str:
    kind = e.get("type", "")
    ctx = e.get("ctx") or {}
    if kind == "extra_forbidden":
        return "unknown field"
    if kind == "missing":
        return "missing field"
    if kind in _BOUNDS and _BOUNDS[kind][0] in ctx:
        bound = ctx[_BOUNDS[kind][0]]
        shown = f"{bound:g}" if isinstance(bound, float) else str(bound)
        return f"must be {_BOUNDS[kind][1]} {shown}, got {_show(e.get('input'))}"
    if kind == "finite_number":
        return f"must be a finite number, got {_show(e.get('input'))}"
    msg = str(e.get("msg", "invalid value"))
    msg = msg[len("Value error, ") :] if msg.startswith("Value error, ") else msg
    got = e.get("input")
    if kind not in ("value_error",) and not isinstance(got, dict | list):
        msg += f", got {got!r}"[:60]
    return msg


def _check_axes(c: Campaign) -> None:
    src = c.source
    gen = c.base.generate is not None
    both = set(c.grid) & set(c.zip)
    if both:
        name = sorted(both)[0]
        raise CampaignError(src, f"zip.{name}", "the axis is also in [grid]")
    for table, axes in (("grid", c.grid), ("zip", c.zip)):
        for name in axes:
            field = f"{table}.{name}"
            if not _PATH.fullmatch(name):
                raise CampaignError(src, field, "not a dotted path such as controller.speed")
            if name in GENERATOR_AXES and not gen:
                raise CampaignError(
                    src,
                    field,
                    "a generator argument: the base is a scenario file, not [base.generate]",
                )
            if name in ("name", "source"):
                raise CampaignError(src, field, "the case names the scenario; it is no axis")
    lengths = {k: len(v) for k, v in c.zip.items()}
    if len(set(lengths.values())) > 1:
        first = next(iter(lengths))
        odd = next(k for k, n in lengths.items() if n != lengths[first])
        raise CampaignError(
            src,
            f"zip.{odd}",
            f"{lengths[odd]} values, but zip.{first} has {lengths[first]}: zipped axes "
            "have one length",
        )
    if c.repetitions > 1:
        if not gen:
            raise CampaignError(
                src,
                "repetitions",
                "a scenario file runs the same every time: repetitions draw generator seeds",
            )
        if "seed" in c.grid or "seed" in c.zip:
            raise CampaignError(src, "repetitions", "seed is already an axis")
    n = math.prod(lengths_of(c.grid)) * (next(iter(lengths.values())) if lengths else 1)
    n *= c.repetitions
    if n > MAX_CASES:
        raise CampaignError(src, "", f"{n} cases: at most {MAX_CASES} are allowed")


def lengths_of(axes: dict[str, Any]) -> list[int]:
    """The number of values of each axis of a table.

    Parameters
    ----------
    axes
        A ``grid`` or ``zip`` table.
    """
    return [len(v) for v in axes.values()]
