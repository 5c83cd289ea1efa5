"""Judge a run against the specification the user meant: the original scenario file.

summary.json carries the resolved scenario the run was made from, and every check reads it;
a doctored copy (a task changed to ``true``) would move the goalposts. ``mascot verify RUN
--scenario FILE`` reads the original, lists every difference between it and summary.json's
scenario (:func:`scenario_differences`), reports each as a finding, and judges the run
against the original.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import RunDirError, ScenarioError
from .report import CheckResult, Violation, status_of

__all__ = ["load_original", "scenario_differences", "check_specification"]

log = logging.getLogger(__name__)

_SHOWN = 60  # characters of a differing value shown in a finding


def load_original(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The resolved scenario of the file at ``path`` (as summary.json records it).

    Parameters
    ----------
    path
        A scenario TOML file.

    Returns
    -------
    dict
        :meth:`mascot.scenario.Scenario.resolved` as plain JSON data.

    Raises
    ------
    ScenarioError
        The file is unreadable or invalid (one line naming file, field and reason).
    """
    from ..scenario import load_scenario

    data: dict[str, Any] = json.loads(json.dumps(load_scenario(Path(path)).resolved()))
    return data


def _show(v: Any) -> str:
    text = json.dumps(v, sort_keys=True)
    return text if len(text) <= _SHOWN else text[: _SHOWN - 3] + "..."


def scenario_differences(recorded: Any, original: Any, where: str = "scenario") -> list[str]:
    """Every difference between two resolved scenarios, one line each, in a stable order.

    Parameters
    ----------
    recorded
        summary.json's ``scenario`` (any JSON value, walked recursively).
    original
        The resolved original (:func:`load_original`).
    where
        The path of the values compared, for the lines (``scenario.agents[2].task``).

    Returns
    -------
    list of str
        ``"<path>: summary.json has X, the scenario file Y"``; empty when they agree.
        Lists of objects with a ``name`` or ``id`` are matched by it.
    """
    if isinstance(recorded, Mapping) and isinstance(original, Mapping):
        out = []
        for k in sorted(set(recorded) | set(original), key=str):
            if k not in original:
                out.append(f"{where}.{k}: summary.json has {_show(recorded[k])}, the file none")
            elif k not in recorded:
                out.append(f"{where}.{k}: the file has {_show(original[k])}, summary.json none")
            else:
                out += scenario_differences(recorded[k], original[k], f"{where}.{k}")
        return out
    if isinstance(recorded, list) and isinstance(original, list):
        key = _list_key(recorded, original)
        if key is not None:
            a = {str(x[key]): x for x in recorded}
            b = {str(x[key]): x for x in original}
            return scenario_differences(a, b, where)
        if len(recorded) == len(original):
            out = []
            for k, (x, y) in enumerate(zip(recorded, original, strict=True)):
                out += scenario_differences(x, y, f"{where}[{k}]")
            return out
    if recorded == original and type(recorded) is type(original):
        return []
    if isinstance(recorded, int | float) and isinstance(original, int | float):
        if not isinstance(recorded, bool) and not isinstance(original, bool):
            if float(recorded) == float(original):
                return []
    return [f"{where}: summary.json has {_show(recorded)}, the file {_show(original)}"]


def _list_key(a: list[Any], b: list[Any]) -> str | None:
    for key in ("id", "name"):
        if all(isinstance(x, Mapping) and key in x for x in a + b):
            ids_a = [str(x[key]) for x in a]
            ids_b = [str(x[key]) for x in b]
            if len(set(ids_a)) == len(ids_a) and len(set(ids_b)) == len(ids_b):
                return key
    return None


def check_specification(recorded: Any, path: str | os.PathLike[str]) -> CheckResult:
    """The run check ``scenario``: summary.json's scenario against the original file.

    Parameters
    ----------
    recorded
        summary.json's ``scenario``.
    path
        The original scenario file.

    Returns
    -------
    CheckResult
        ``pass`` when they agree, else ``fail`` with one finding per difference.

    Raises
    ------
    RunDirError
        The scenario file is unreadable or invalid.
    """
    try:
        original = load_original(path)
    except ScenarioError as err:
        raise RunDirError(str(err)) from None
    diffs = scenario_differences(recorded, original)
    v = tuple(
        Violation("", 0.0, "summary.json's scenario differs from the scenario file", None, d)
        for d in diffs
    )
    return CheckResult(
        "scenario",
        status_of(v, True),
        f"summary.json's scenario against {os.fspath(path)}: "
        + (f"{len(diffs)} difference(s)" if diffs else "identical"),
        details=tuple(diffs[:20]),
        violations=v,
        data={"file": os.fspath(path), "differences": len(diffs)},
    )
