"""A campaign's cases: the expansion of its axes, and the scenario of one case.

Every case is the base with one value per axis. A scenario field is set by its dotted
path on the scenario's data *before* validation (so the scenario's own validator judges
the varied value, with its own one-line message); a generator axis is an argument of the
generator. The same case gives the same scenario wherever it is built.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import itertools
import json
import re
import tomllib
from dataclasses import dataclass
from typing import Any

from ..errors import ScenarioError
from ..safe_input import InputError, read_text
from .schema import GENERATOR_AXES, Campaign, CampaignError, lengths_of

__all__ = ["Case", "expand", "fingerprint", "base_data", "case_data", "set_path", "check_axes"]

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?")

#: The generator's keyword arguments under their campaign names.
_GENERATOR_KW = {
    "services": "service_probability",
    "formations": "formation_probability",
    "forbidden_followers": "forbidden_followers",
    "unicycles": "unicycles",
    "comm_radius": "comm_radius",
}

SCENARIO_BYTES = 4 << 20
"""The largest base scenario file read (that of :func:`mascot.load_scenario`)."""


@dataclass(frozen=True)
class Case:
    """One case of a campaign.

    Attributes
    ----------
    id
        Its id, zero-padded so that ids sort as the cases were expanded.
    params
        One value per axis (and ``seed`` under ``repetitions``), in axis order.
    """

    id: str
    params: dict[str, Any]


def expand(campaign: Campaign) -> list[Case]:
    """Every case of the campaign: the grid's combinations (the last axis fastest), each
    with every row of the zipped axes, each repeated over ``repetitions`` seeds.

    Parameters
    ----------
    campaign
        The campaign.

    Returns
    -------
    list of Case
        Sorted by id.
    """
    grid = campaign.grid
    zipped = campaign.zip
    rows = list(zip(*zipped.values(), strict=True)) if zipped else [()]
    points: list[dict[str, Any]] = []
    for combo in itertools.product(*grid.values()):
        for row in rows:
            points.append(
                {**dict(zip(grid, combo, strict=True)), **dict(zip(zipped, row, strict=True))}
            )
    gen = campaign.base.generate
    if campaign.repetitions > 1 and gen is not None:
        points = [{**p, "seed": gen.seed + r} for p in points for r in range(campaign.repetitions)]
    width = max(4, len(str(len(points) - 1)))
    return [Case(f"{i:0{width}d}", p) for i, p in enumerate(points)]


def fingerprint(campaign: Campaign) -> str:
    """A hash of what decides the rows: the campaign's data and the base scenario's bytes
    (``--resume`` refuses a folder written by another campaign).

    Parameters
    ----------
    campaign
        The campaign.
    """
    h = hashlib.sha256()
    data = campaign.model_dump(mode="json", exclude={"case_timeout", "description"})
    h.update(json.dumps(data, sort_keys=True).encode())
    path = campaign.scenario_path()
    if path is not None:
        h.update(base_text(campaign).encode())
    return h.hexdigest()[:16]


def base_text(campaign: Campaign) -> str:
    """The base scenario file's text.

    Parameters
    ----------
    campaign
        A campaign whose base is a scenario file.

    Raises
    ------
    CampaignError
        The file cannot be read.
    """
    path = campaign.scenario_path()
    assert path is not None
    try:
        return read_text(path, SCENARIO_BYTES)
    except InputError as err:
        raise CampaignError(campaign.source, "base.scenario", f"{path}: {err.reason}") from None


def base_data(
    campaign: Campaign, params: dict[str, Any] | None = None, *, text: str | None = None
) -> dict[str, Any]:
    """The base scenario as TOML data: the file's, or the generator's draw for ``params``
    (its generator axes; the base's arguments otherwise).

    Parameters
    ----------
    campaign
        The campaign.
    params
        A case's parameters (only its generator axes are used here).
    text
        The base scenario file's text, when the caller read it already (a worker on
        another machine need not see the file).

    Raises
    ------
    CampaignError
        The base file cannot be read or is not TOML.
    ScenarioError
        The generator's screening found no clean candidate.
    """
    params = params or {}
    gen = campaign.base.generate
    if gen is None:
        path = campaign.scenario_path()
        try:
            return tomllib.loads(base_text(campaign) if text is None else text)
        except tomllib.TOMLDecodeError as err:
            raise CampaignError(
                campaign.source, "base.scenario", f"{path}: TOML syntax error: {err}"
            ) from None
    args = gen.model_dump()
    args.update({k: v for k, v in params.items() if k in GENERATOR_AXES})
    return copy.deepcopy(_draw(json.dumps(args, sort_keys=True)))


@functools.lru_cache(maxsize=64)
def _draw(key: str) -> dict[str, Any]:
    """The generator's scenario for these arguments (JSON), kept per process: the draw is
    deterministic, and the cases of a grid over scenario fields share it."""
    from ..generate import generate, to_toml

    args = json.loads(key)
    kw = {new: args[old] for old, new in _GENERATOR_KW.items()}
    n, m, seed = args["agents"], args["regions"], args["seed"]
    if args["check"]:
        from ..sim.generate_checked import ScreeningError, generate_checked

        try:
            data = generate_checked(n, m, seed, horizon=args["horizon"], **kw)
        except ScreeningError as err:
            raise ScenarioError(f"generate {n}x{m} seed {seed}", "", str(err)) from None
    else:
        data = generate(n, m, seed, horizon=args["horizon"], **kw)
    return tomllib.loads(to_toml(data))  # the file mascot generate would write, read back


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set the field at dotted ``path`` (``controller.speed``, ``agents[0].start``) of
    scenario data; tables on the way that the data lacks are created.

    Parameters
    ----------
    data
        Scenario data (changed in place).
    path
        The field's dotted path.
    value
        Its new value.

    Raises
    ------
    KeyError
        A part of the path that is not a table, or an index past the end of an array
        (the message says which).
    """
    node: Any = data
    parts = path.split(".")
    for i, part in enumerate(parts):
        m = _SEGMENT.fullmatch(part)
        assert m is not None
        key, index = m.group(1), m.group(2)
        last = i == len(parts) - 1
        where = ".".join(parts[: i + 1])
        if not isinstance(node, dict):
            raise KeyError(f"{'.'.join(parts[:i])} is not a table")
        if index is None:
            if last:
                node[key] = value
                return
            node = node.setdefault(key, {})
            continue
        items = node.get(key)
        if not isinstance(items, list) or int(index) >= len(items):
            raise KeyError(f"{where}: no such element in the base scenario")
        if last:
            items[int(index)] = value
            return
        node = items[int(index)]


def case_data(campaign: Campaign, params: dict[str, Any], base: dict[str, Any]) -> dict[str, Any]:
    """The scenario data of a case: ``base`` with its scenario axes set.

    Parameters
    ----------
    campaign
        The campaign.
    params
        The case's parameters.
    base
        :func:`base_data` for those parameters (not changed).
    """
    data = copy.deepcopy(base)
    for name, value in params.items():
        if name in GENERATOR_AXES and campaign.base.generate is not None:
            continue
        set_path(data, name, value)
    return data


def check_axes(campaign: Campaign) -> None:
    """Judge each value of each scenario axis alone on the base, with the scenario's
    validator, so that a typo or an out-of-range value is reported before anything runs.

    A generator base is drawn once, without screening, with the base's own arguments.

    Parameters
    ----------
    campaign
        The campaign.

    Raises
    ------
    CampaignError
        ``grid.NAME[i]`` (or ``zip.NAME[i]``) and the scenario's reason.
    """
    from ..scenario import parse_scenario

    tables = [("grid", campaign.grid), ("zip", campaign.zip)]
    scenario_axes = [
        (t, k, list(v))
        for t, axes in tables
        for k, v in axes.items()
        if not (k in GENERATOR_AXES and campaign.base.generate is not None)
    ]
    if campaign.base.generate is None:
        path = campaign.scenario_path()
        base = base_data(campaign)
        try:
            parse_scenario(base, source=str(path))
        except ScenarioError as err:
            raise CampaignError(campaign.source, "base.scenario", str(err)) from None
    elif scenario_axes:
        gen = campaign.base.generate.model_copy(update={"check": False})
        if gen.horizon == "auto":
            gen = gen.model_copy(update={"horizon": 60.0})
        base = base_data(
            campaign.model_copy(update={"base": campaign.base.model_copy(update={"generate": gen})})
        )
    else:
        return
    for table, name, values in scenario_axes:
        for i, value in enumerate(values):
            field = f"{table}.{name}[{i}]" if len(values) > 1 else f"{table}.{name}"
            data = copy.deepcopy(base)
            try:
                set_path(data, name, value)
            except KeyError as err:
                raise CampaignError(campaign.source, field, str(err.args[0])) from None
            try:
                parse_scenario(data, source="case")
            except ScenarioError as err:
                raise CampaignError(
                    campaign.source, field, f"{value!r}: {err.field or 'scenario'}: {err.reason}"
                ) from None


def case_count(campaign: Campaign) -> int:
    """The number of cases, without expanding them.

    Parameters
    ----------
    campaign
        The campaign.
    """
    n = 1
    for k in lengths_of(campaign.grid):
        n *= k
    if campaign.zip:
        n *= lengths_of(campaign.zip)[0]
    return n * campaign.repetitions
