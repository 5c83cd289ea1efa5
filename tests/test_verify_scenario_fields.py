"""mascot.verify.scenario_fields: every field the checks read, one line naming it otherwise."""

from __future__ import annotations

import copy
from typing import Any

import pytest

from mascot.errors import RunDirError
from mascot.verify.context import LOG_PERIOD_BOUND
from mascot.verify.scenario_fields import check_scenario_fields

GOOD: dict[str, Any] = {
    "comm_radius": 1.0,
    "dwell_time": 0.5,
    "horizon": 10.0,
    "workspace": {"center": [0.0, 0.0], "radius": 5.0},
    "regions": [{"name": "R0", "center": [1.0, 1.0], "radius": 0.3}],
    "agents": [
        {"id": "1", "task": "F R0", "start": [0.0, 0.0], "neighbors": ["2"]},
        {"id": "2", "task": "true", "start": [1.0, 0.0], "neighbors": ["1"]},
    ],
    "controller": {"dt": 0.01, "speed": 0.8},
    "requests": [
        {"name": "F1", "from": "1", "to": "2", "kind": "formation", "task": "F R0"}
        | {"offset": [0.3, 0.0], "rho0": 6.0, "rho_inf": 1e-4, "rate": 2.0}
    ],
}


def check(sc: dict[str, Any]) -> None:
    check_scenario_fields(sc, "run/summary.json: scenario", dt_bound=LOG_PERIOD_BOUND)


def test_a_complete_scenario_passes():
    check(GOOD)
    check({k: v for k, v in GOOD.items() if k not in ("controller", "requests")})


def _set(sc: dict[str, Any], path: str, value: Any) -> None:
    *head, last = path.split(".")
    node: Any = sc
    for k in head:
        node = node[int(k)] if isinstance(node, list) else node[k]
    if value is KeyError:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("comm_radius", KeyError, "comm_radius: missing"),
        ("dwell_time", float("nan"), "dwell_time: nan is not a finite number"),
        ("horizon", 0.0, "horizon: expected a number > 0"),
        ("horizon", True, "horizon: expected a number"),
        ("workspace", KeyError, "workspace: missing"),
        ("workspace.center", [0.0], "workspace.center: expected [x, y]"),
        ("regions.0.name", "", "regions[0].name: expected a new non-empty name"),
        ("regions.0.radius", -1.0, "regions[0].radius: expected a number > 0"),
        ("agents", [], "agents: expected a non-empty list"),
        ("agents.0.neighbors", ["9"], "agents[0].neighbors: expected a list of agent ids"),
        ("agents.1.task", "F (", "agents[1].task: "),
        ("controller.dt", 0.02, "controller.dt: 0.02 exceeds the bound 0.01 s"),
        ("controller.speed", float("inf"), "controller.speed: inf is not a finite number"),
        ("requests.0.to", 2, "requests[0].to: expected a string"),
        ("requests.0.rho0", KeyError, "requests[0].rho0: expected a number"),
    ],
)
def test_a_bad_field_is_one_line_naming_it(path, value, message):
    sc = copy.deepcopy(GOOD)
    _set(sc, path, value)
    with pytest.raises(RunDirError) as err:
        check(sc)
    text = str(err.value)
    assert text.startswith("run/summary.json: scenario: ")
    assert message in text
    assert "\n" not in text
