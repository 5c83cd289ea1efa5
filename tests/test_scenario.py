"""Scenario files (mascot.scenario): what valid files mean, and the limits they live within.

The error messages of bad files are tested in tests/test_scenario_errors.py.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from mascot import scenario as sc_mod
from mascot.errors import ScenarioError
from mascot.planning import plan_task
from mascot.scenario import load as sc_load
from mascot.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "scenarios" / "paper_case_study.toml"

OPS = """
comm_radius = 1.0
dwell_time = 0.1
horizon = 10.0
[workspace]
center = [0, 0]
radius = 3
[[regions]]
name = "Ftrue"
center = [-1.5, 0.0]
radius = 0.3
[[regions]]
name = "FR2"
center = [1.5, 0.0]
radius = 0.3
[[regions]]
name = "R2"
center = [0.0, 1.5]
radius = 0.3
[[regions]]
name = "GR3"
center = [0.0, -1.5]
radius = 0.3
[[agents]]
id = 1
start = [0, 0]
neighbors = [2]
task = "GF Ftrue & G !R2"
[[agents]]
id = 2
start = [0.5, 0.5]
neighbors = [1]
task = "GF FR2"
[[requests]]
name = "S12"
from = 1
to = 2
kind = "service"
task = "F GR3"
"""


def test_every_shipped_scenario_loads():
    for path in [*sorted((ROOT / "scenarios").glob("*.toml")), CASE]:
        sc = load_scenario(path)
        assert sc.agents and sc.regions


def test_integers_are_accepted_where_floats_are_expected():
    sc = parse_scenario(tomllib.loads(OPS))
    assert sc.workspace.radius == 3.0 and isinstance(sc.workspace.radius, float)
    assert sc.agents[0].start == (0.0, 0.0)
    assert sc.agents[0].id == "1" and sc.agents[0].neighbors == ("2",)


def test_operator_like_region_names_are_quoted_in_the_tasks():
    sc = parse_scenario(tomllib.loads(OPS))
    assert sc.agents[0].task == 'GF "Ftrue" & G !R2'
    assert sc.agents[1].task == 'GF "FR2"'
    assert sc.requests[0].task == 'F "GR3"'
    # the resolved form (summary.json) reads back to the same scenario
    again = sc.resolved()
    assert again["agents"][0]["task"] == 'GF "Ftrue" & G !R2'


def test_gf_ftrue_visits_the_region_ftrue():
    """The meaning, not only the text: GF Ftrue must loop through the region Ftrue (and
    GF FR2 through FR2), where unquoted Spot would read GF true and GF F R2."""
    sc = parse_scenario(tomllib.loads(OPS))
    ws = sc.workspace_geometry()
    plan = plan_task(ws, sc.agents[0].start, sc.agents[0].task)
    assert "Ftrue" in plan.suffix and "R2" not in plan.prefix + plan.suffix
    plan2 = plan_task(ws, sc.agents[1].start, sc.agents[1].task)
    assert plan2.suffix == ("FR2",)


def test_ordinary_tasks_are_kept_byte_for_byte():
    raw = tomllib.loads(CASE.read_text())
    sc = parse_scenario(raw)
    assert [a.task for a in sc.agents] == [a["task"] for a in raw["agents"]]
    assert [r.task for r in sc.requests] == [r["task"] for r in raw["requests"]]


def test_the_workspace_is_made_once_and_kept():
    sc = load_scenario(CASE)
    assert sc.workspace_geometry() is sc.workspace_geometry()


def test_agent_periods_are_bounded():
    data = tomllib.loads(OPS)
    data["controller"] = {"dt": 0.001}
    data["horizon"] = 999.0  # 999,000 periods: allowed for two agents, not for five
    sc = parse_scenario(data)
    assert sc.horizon == 999.0
    data["agents"] = [
        {"id": str(i), "start": [0.0, 0.0], "neighbors": [], "task": "true"} for i in range(5)
    ]
    data["requests"] = []
    with pytest.raises(ScenarioError, match="agent-periods are allowed"):
        parse_scenario(data)


def test_limits_are_documented():
    doc = (ROOT / "docs" / "scenario-format.md").read_text()
    for name in sc_mod.__all__:
        if name.startswith(("MAX_", "MIN_")):
            assert f"`{name}`" in doc, name


def test_the_dotted_key_scan_is_linear(tmp_path):
    """A megabyte of keys and values without any deep key passes the scan quickly (no
    catastrophic backtracking): the scan is a single regular-expression search."""
    text = ("a.b.c = 1\n" + 'x = "' + "y." * 40 + '"\n') * 2000 + "z" * 200_000
    assert sc_load._DEEP_KEY.search(text) is not None  # "y.y.y..." inside a string: refused
    clean = ("a.b.c = 1.5\n" * 20_000) + "z" * 500_000
    assert sc_load._DEEP_KEY.search(clean) is None
