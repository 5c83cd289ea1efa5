"""The scenario fields every check reads, checked before any check runs.

A run directory's summary.json carries the resolved scenario it was run with (or
``mascot verify --scenario`` names the original): the checks read its communication
radius ``r`` (Section III-A), dwell time ``delta_d`` (Section IV-B), horizon, workspace,
regions, agents with their tasks ``phi_i^1`` (Eq. (7)) and neighbours ``N_i``, controller
and requests. :func:`check_scenario_fields` turns a missing or non-finite one into one line
naming the file, the field and the reason (:class:`~mascot.errors.RunDirError`), instead
of a traceback inside a check.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ..errors import RunDirError

__all__ = ["check_scenario_fields"]


def _fail(where: str, field: str, reason: str) -> RunDirError:
    return RunDirError(f"{where}: {field}: {reason}")


def _number(v: Any, where: str, field: str, *, positive: bool = True) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise _fail(where, field, f"expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise _fail(where, field, f"{v!r} is not a finite number")
    if positive and f <= 0:
        raise _fail(where, field, f"expected a number > 0, got {v!r}")
    return f


def _point(v: Any, where: str, field: str) -> tuple[float, float]:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise _fail(where, field, f"expected [x, y], got {v!r}")
    return (
        _number(v[0], where, f"{field}[0]", positive=False),
        _number(v[1], where, f"{field}[1]", positive=False),
    )


def _obj(v: Any, where: str, field: str) -> Mapping[str, Any]:
    if not isinstance(v, dict):
        raise _fail(where, field, "missing" if v is None else "expected an object")
    return v


def check_scenario_fields(sc: Mapping[str, Any], where: str, *, dt_bound: float) -> None:
    """Check that the resolved scenario has every field the checks need, each finite.

    Parameters
    ----------
    sc
        summary.json's ``scenario`` (or the resolved original of ``--scenario``).
    where
        The file and key, for the message (e.g. ``run/summary.json: scenario``).
    dt_bound
        The largest ``controller.dt`` the scenario format allows (s,
        :data:`~mascot.verify.context.LOG_PERIOD_BOUND`); also its default.

    Raises
    ------
    RunDirError
        One line naming the field and the reason: a missing ``workspace``, a non-finite or
        non-positive radius, an empty agent list, a formation without ``rho0``...
    """
    for key in ("comm_radius", "dwell_time", "horizon"):
        if key not in sc:
            raise _fail(where, key, "missing")
        _number(sc[key], where, key)
    ws = _obj(sc.get("workspace"), where, "workspace")
    _point(ws.get("center"), where, "workspace.center")
    _number(ws.get("radius"), where, "workspace.radius")
    _check_regions(sc.get("regions"), where)
    _check_agents(sc.get("agents"), where)
    _check_controller(sc.get("controller"), where, dt_bound)
    _check_requests(sc.get("requests", []), where)
    for k, a in enumerate(sc["agents"]):
        _formula(a["task"], where, f"agents[{k}].task")
    for k, q in enumerate(sc.get("requests", [])):
        _formula(q["task"], where, f"requests[{k}].task")


def _formula(task: str, where: str, field: str) -> None:
    """A task Spot can parse (one line naming the field otherwise)."""
    from .. import spot_adapter as sa
    from ..errors import FormulaError

    try:
        sa.top_conjuncts(task)
    except FormulaError as err:
        raise _fail(where, field, str(err)) from None


def _check_regions(regions: Any, where: str) -> None:
    if not isinstance(regions, list):
        raise _fail(where, "regions", "expected a list")
    names: set[str] = set()
    for k, r in enumerate(regions):
        f = f"regions[{k}]"
        r = _obj(r, where, f)
        if not isinstance(r.get("name"), str) or not r["name"] or r["name"] in names:
            raise _fail(where, f"{f}.name", f"expected a new non-empty name, got {r.get('name')!r}")
        names.add(r["name"])
        _point(r.get("center"), where, f"{f}.center")
        _number(r.get("radius"), where, f"{f}.radius")


def _check_agents(agents: Any, where: str) -> None:
    if not isinstance(agents, list) or not agents:
        raise _fail(where, "agents", "expected a non-empty list of agents")
    ids = {str(a.get("id")) for a in agents if isinstance(a, dict)}
    for k, a in enumerate(agents):
        f = f"agents[{k}]"
        a = _obj(a, where, f)
        if not isinstance(a.get("task"), str):
            raise _fail(where, f"{f}.task", f"expected a formula, got {a.get('task')!r}")
        _point(a.get("start"), where, f"{f}.start")
        nb = a.get("neighbors")
        if not isinstance(nb, list) or not all(isinstance(n, str) and n in ids for n in nb):
            raise _fail(where, f"{f}.neighbors", f"expected a list of agent ids, got {nb!r}")


def _check_controller(ctl: Any, where: str, dt_bound: float) -> None:
    if ctl is None:
        return
    ctl = _obj(ctl, where, "controller")
    for key in ("dt", "speed"):
        if key in ctl:
            _number(ctl[key], where, f"controller.{key}")
    if float(ctl.get("dt", dt_bound)) > dt_bound:
        raise _fail(where, "controller.dt", f"{ctl['dt']!r} exceeds the bound {dt_bound} s")


def _check_requests(reqs: Any, where: str) -> None:
    if not isinstance(reqs, list):
        raise _fail(where, "requests", "expected a list")
    for k, q in enumerate(reqs):
        f = f"requests[{k}]"
        q = _obj(q, where, f)
        for key in ("name", "from", "to", "task"):
            if not isinstance(q.get(key), str):
                raise _fail(where, f"{f}.{key}", f"expected a string, got {q.get(key)!r}")
        if q.get("kind") == "formation":
            _point(q.get("offset", [0.0, 0.0]), where, f"{f}.offset")
            for key in ("rho0", "rho_inf", "rate"):
                _number(q.get(key), where, f"{f}.{key}")
