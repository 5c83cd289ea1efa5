"""Mutations of the case study for the scenario fuzzer, and an independent judge of validity.

Used by ``tests/test_scenario_fuzz.py`` (small) and ``benchmarks/scenario_fuzz.py`` (long).
Two families:

* :func:`data_mutants`: the parsed case study with one to three fields replaced by a
  hostile value, deleted, duplicated or joined by an unknown key;
* :func:`text_mutants`: the TOML text with a line deleted, duplicated or swapped, a value
  replaced by a hostile TOML literal, garbage inserted, or the file cut short.

:func:`documented_invalid` judges a document against docs/scenario-format.md from the
document alone (written from the docs, not from mascot's code): when it says "invalid",
mascot must reject the file. It is incomplete on purpose (it does not re-implement LTL
or geometry); "valid" from it proves nothing.
"""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
CASE_TEXT = (ROOT / "scenarios" / "paper_case_study.toml").read_text()
CASE_DATA: dict[str, Any] = tomllib.loads(CASE_TEXT)

HOSTILE_VALUES: list[Any] = [
    math.nan,
    math.inf,
    -math.inf,
    0,
    0.0,
    -1,
    -1e-300,
    1e308,
    1e-308,
    10**30,
    "1.0",
    "yes",
    "",
    True,
    False,
    [],
    {},
    [1.0],
    [math.nan, 0.0],
    [1.0, 2.0, 3.0],
    "x" * 2000,
    "false",
    "F R1 & G !R1",
    "X R1",
    "GF Ftrue",
    "R1 R2",
    [[[[1.0]]]],
    {"at": math.nan},
    "auto",
]

HOSTILE_LITERALS = [
    "nan",
    "inf",
    "-inf",
    "1e999",
    "-0.0",
    "0",
    '"1.0"',
    '"yes"',
    '""',
    "true",
    "[]",
    "{}",
    "[" * 3000,
    "9" * 4301,
    '"' + "a" * 5000 + '"',
    "1979-05-27T07:32:00Z",
    "0x10",
    "[nan, nan]",
]

# Fields with numbers, by the documented rule: (path pattern, must be > 0)
_POSITIVE = {
    ("comm_radius",),
    ("dwell_time",),
    ("horizon",),
    ("workspace", "radius"),
    ("regions", "*", "radius"),
    ("requests", "*", "rho0"),
    ("requests", "*", "rho_inf"),
    ("requests", "*", "rate"),
    ("requests", "*", "gain"),
    ("controller", "speed"),
    ("controller", "slow_radius"),
    ("controller", "formation_gain"),
    ("controller", "dt"),
    ("planner", "suffix_weight"),
}
_POINTS = {
    ("workspace", "center"),
    ("regions", "*", "center"),
    ("agents", "*", "start"),
    ("requests", "*", "offset"),
}
_KEYS = {
    (): {
        "name",
        "description",
        "workspace",
        "regions",
        "comm_radius",
        "dwell_time",
        "horizon",
        "agents",
        "requests",
        "controller",
        "planner",
    },
    ("workspace",): {"center", "radius"},
    ("regions", "*"): {"name", "center", "radius"},
    ("agents", "*"): {"id", "start", "neighbors", "task"},
    ("requests", "*"): {
        "name",
        "from",
        "to",
        "kind",
        "task",
        "offset",
        "rho0",
        "rho_inf",
        "rate",
        "gain",
        "trigger",
    },
    ("controller",): {
        "k",
        "speed",
        "slow_radius",
        "formation_gain",
        "dt",
        "follower_safety",
        "safety_margin",
    },
    ("planner",): {"suffix_weight", "objective"},
}
_REQUIRED = {
    (): {"workspace", "regions", "comm_radius", "dwell_time", "horizon", "agents"},
    ("workspace",): {"center", "radius"},
    ("regions", "*"): {"name", "center", "radius"},
    ("agents", "*"): {"id", "start", "neighbors", "task"},
    ("requests", "*"): {"name", "from", "to", "kind", "task"},
}


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _pattern(path: tuple[Any, ...]) -> tuple[Any, ...]:
    return tuple("*" if isinstance(p, int) else p for p in path)


def _walk(node: Any, path: tuple[Any, ...] = ()):
    yield path, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _walk(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _walk(v, (*path, i))


def documented_invalid(data: Any) -> str | None:
    """A reason the docs give for rejecting ``data``, or ``None`` if this judge sees none."""
    if not isinstance(data, dict):
        return "not a table"
    for path, node in _walk(data):
        pat = _pattern(path)
        if isinstance(node, float) and not math.isfinite(node):
            return f"{path}: non-finite number"
        if pat in _KEYS:
            if not isinstance(node, dict):
                if pat == ("controller",) or pat == ("planner",) or pat == ("workspace",):
                    return f"{path}: not a table"
                continue
            extra = set(node) - _KEYS[pat]
            if extra:
                return f"{path}: unknown field {sorted(extra)}"
        if pat in _REQUIRED and isinstance(node, dict):
            missing = _REQUIRED[pat] - set(node)
            if missing:
                return f"{path}: missing {sorted(missing)}"
        if pat in _POSITIVE and not (_is_number(node) and node > 0):
            return f"{path}: must be a number > 0"
        if pat in _POINTS and not (
            isinstance(node, list) and len(node) == 2 and all(_is_number(x) for x in node)
        ):
            return f"{path}: must be two numbers"
        if pat == ("controller", "k") and node != "auto" and not (_is_number(node) and node > 1):
            return f"{path}: k must be auto or > 1"
        if pat == ("controller", "follower_safety") and not isinstance(node, bool):
            return f"{path}: must be a boolean"
        if pat in {("requests", "*", "name"), ("regions", "*", "name"), ("agents", "*", "id")}:
            if node == "" or not isinstance(node, str | int) or isinstance(node, bool):
                return f"{path}: must be a non-empty name"
        if pat in {("agents", "*", "task"), ("requests", "*", "task")} and not isinstance(
            node, str
        ):
            return f"{path}: a task is a string"
        if pat == ("requests", "*", "task") and node in ("false", "0", "F R1 & G !R1"):
            return f"{path}: unsatisfiable request task"
        if pat == ("requests", "*", "kind") and node not in ("service", "formation"):
            return f"{path}: unknown kind"
    for key in ("regions", "agents"):
        items = data.get(key)
        if not isinstance(items, list) or not items:
            return f"{key}: at least one is required"
    reqs = data.get("requests", [])
    if isinstance(reqs, list):
        for r in reqs:
            if isinstance(r, dict) and _is_number(r.get("rho0")) and _is_number(r.get("rho_inf")):
                if r["rho_inf"] >= r["rho0"]:
                    return "rho_inf must be < rho0"
    names = [r.get("name") for r in data["regions"] if isinstance(r, dict)]
    if len(names) != len(set(map(str, names))):
        return "duplicate region names"
    ids = [str(a.get("id")) for a in data["agents"] if isinstance(a, dict)]
    if len(ids) != len(set(ids)):
        return "duplicate agent ids"
    return None


def _containers(data: Any) -> list[tuple[Any, ...]]:
    return [p for p, node in _walk(data) if p]


@st.composite
def data_mutants(draw: Any) -> dict[str, Any]:
    """The case study with one to three fields changed (see the module docstring)."""
    data = copy.deepcopy(CASE_DATA)
    for _ in range(draw(st.integers(1, 3))):
        paths = _containers(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent: Any = data
        for part in path[:-1]:
            parent = parent[part]
        last = path[-1]
        op = draw(st.sampled_from(["replace", "replace", "replace", "delete", "duplicate", "add"]))
        if op == "replace":
            parent[last] = copy.deepcopy(draw(st.sampled_from(HOSTILE_VALUES)))
        elif op == "delete":
            del parent[last]
        elif op == "duplicate" and isinstance(parent, list):
            parent.insert(last, copy.deepcopy(parent[last]))
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["speeed", "source", "extra", "k"]))] = 1.0
    return data


@st.composite
def text_mutants(draw: Any) -> str:
    """The case-study TOML text with one or two edits (see the module docstring)."""
    lines = CASE_TEXT.splitlines()
    for _ in range(draw(st.integers(1, 2))):
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(
            st.sampled_from(["value", "value", "value", "delete", "dup", "swap", "junk", "cut"])
        )
        if op == "value":
            keyed = [
                k for k, ln in enumerate(lines) if "=" in ln and not ln.lstrip().startswith("#")
            ]
            k = draw(st.sampled_from(keyed))
            key = lines[k].split("=", 1)[0]
            lines[k] = f"{key}= {draw(st.sampled_from(HOSTILE_LITERALS))}"
        elif op == "delete":
            del lines[i]
        elif op == "dup":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "junk":
            lines.insert(i, draw(st.sampled_from(["[[", "a.b.c.d.e.f.g.h.i.j = 1", "]]]", "\x00"])))
        else:
            cut = draw(st.integers(0, len("\n".join(lines))))
            return "\n".join(lines)[:cut]
    return "\n".join(lines) + "\n"
