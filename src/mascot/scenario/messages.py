"""Validation messages: pydantic's errors as the one-line "file, field, reason" of a
:class:`~mascot.errors.ScenarioError`.

:func:`scenario_error` picks the error to report (the first, or the union member that got
furthest into the value), names its field as the file writes it (``agents[2].neighbors
(agent 3)``) and words the reason (``must be > 0, got -1``); docs/scenario-format.md shows
examples.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import ValidationError

from ..errors import ScenarioError

__all__ = ["scenario_error"]


def scenario_error(err: ValidationError, data: Mapping[str, Any], source: str) -> ScenarioError:
    """The one-line error of a failed validation of scenario ``data``.

    Parameters
    ----------
    err
        What pydantic raised.
    data
        The document validated (the TOML file as a dict), to name agents and requests.
    source
        The file it came from.

    Returns
    -------
    ScenarioError
        Naming ``source``, the field and the reason.
    """
    e = _first_error(err.errors())
    return ScenarioError(source, _loc(e["loc"], data), _pydantic_reason(e))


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
