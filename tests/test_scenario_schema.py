"""The scenario schema (mascot.scenario.schema): what the specs make, where the defaults
come from, and that docs/scenario-format.md's field tables show every field and default."""

from __future__ import annotations

import ast
import doctest
import math
import re
from pathlib import Path

import pytest

from mascot import defaults, scenario
from mascot.control.k_rule import choose_k
from mascot.control.robots import SingleIntegrator, Unicycle
from mascot.planning import plan_task
from mascot.scenario import ControllerSpec, PlannerSpec, RobotSpec, Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "mascot"
CASE = ROOT / "scenarios" / "paper_case_study.toml"
DOC = ROOT / "docs" / "scenario-format.md"

#: The scenario's tables with a key/default/range/meaning table in the docs.
TABLES = {
    "agents.robot": (RobotSpec, "### `agents.robot`"),
    "controller": (ControllerSpec, "## `[controller]`"),
    "planner": (PlannerSpec, "## `[planner]`"),
}


def test_the_package_keeps_its_names():
    names = {
        "Scenario",
        "WorkspaceSpec",
        "AgentSpec",
        "RegionSpec",
        "RequestSpec",
        "TriggerAt",
        "ControllerSpec",
        "RobotSpec",
        "PlannerSpec",
        "formation_unholdable",
        "load_scenario",
        "parse_scenario",
        "agent_order_key",
        "MAX_FILE_BYTES",
        "MAX_SAMPLES",
    }
    assert names <= set(scenario.__all__)
    assert all(hasattr(scenario, n) for n in scenario.__all__)
    assert scenario.defaults is defaults


def _imports(path: Path) -> set[str]:
    """The absolute names of the modules ``path`` imports (relative imports resolved)."""
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    package = list(parts[:-1])
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - (node.level - 1)] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            out.update([mod, *(f"{mod}.{a.name}" for a in node.names)])
    return out


@pytest.mark.parametrize("layer", ["control", "planning"])
def test_the_layers_below_never_import_the_scenario(layer):
    """The scenario's checks call the controller and the planner, so they stand below it."""
    for path in sorted((SRC / layer).rglob("*.py")):
        bad = {m for m in _imports(path) if m == "mascot.scenario" or m.startswith("mascot.sce")}
        assert not bad, f"{path.relative_to(SRC)} imports {sorted(bad)}"


def test_defaults_imports_nothing_of_mascot():
    assert not {m for m in _imports(SRC / "defaults.py") if m.startswith("mascot")}


def _field_default(model: type, key: str) -> object:
    return model.model_fields[key].default


def test_every_schema_default_is_in_the_table():
    """Each optional field of the schema with a default value takes it from
    mascot.defaults, and the table lists no field the schema lacks (a field unset by
    default, such as ``max_v``, needs no entry)."""
    models = {name: model for name, (model, _) in TABLES.items()}
    seen = set()
    for model, prefix in [(Scenario, ""), *((m, f"{n}.") for n, m in models.items())]:
        for key, info in model.model_fields.items():
            if info.is_required() or key == "source" or info.default is None:
                continue
            if isinstance(info.default, ControllerSpec | PlannerSpec | RobotSpec | tuple):
                continue  # a table, whose own fields are listed, or an empty list
            name = prefix + key
            assert name in defaults.DEFAULTS, name
            assert defaults.DEFAULTS[name] == info.default, name
            seen.add(name)
    from mascot.scenario import RequestSpec

    assert defaults.DEFAULTS["requests.trigger"] == _field_default(RequestSpec, "trigger")
    seen.add("requests.trigger")
    assert set(defaults.DEFAULTS) == seen


def _shown(value: object) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'`"{value}"`'
    return repr(value)


@pytest.mark.parametrize("table", sorted(TABLES))
def test_the_docs_table_shows_every_field_and_its_default(table):
    model, heading = TABLES[table]
    text = DOC.read_text()
    section = text[text.index(heading) :]
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+) \|", section.split("\n## ", 1)[0], re.M)
    documented = {key: default.strip() for key, default in rows}
    assert set(documented) == set(model.model_fields), table
    for key, default in documented.items():
        assert default == _shown(_field_default(model, key)), f"{table}.{key}"


def test_a_robot_spec_makes_its_robot_model():
    assert isinstance(RobotSpec().robot_model(), SingleIntegrator)
    assert RobotSpec().initial_state((1, 2)) == (1.0, 2.0)
    uni = RobotSpec(model="unicycle", offset=0.1, max_v=0.5, theta=0.3)
    robot = uni.robot_model()
    assert isinstance(robot, Unicycle)
    assert (robot.offset, robot.max_v, robot.max_omega) == (0.1, 0.5, math.inf)
    assert uni.initial_state((1, 2)) == (1.0, 2.0, 0.3)


def test_the_controller_spec_gives_k_and_the_follower_speed():
    sc = load_scenario(CASE)
    ws = sc.workspace_geometry()
    assert ControllerSpec(k=5).k_for(ws) == 5.0
    assert ControllerSpec().k_for(ws) == choose_k(ws)
    uni = RobotSpec(model="unicycle", offset=0.1, max_omega=2.0)
    assert ControllerSpec().follower_speed_limit(RobotSpec()) == math.inf
    assert ControllerSpec(follower_speed=0.5).follower_speed_limit(uni) == pytest.approx(0.2)
    assert ControllerSpec(follower_speed=0.1).follower_speed_limit(uni) == 0.1


def test_the_planner_spec_gives_the_planners_arguments():
    sc = load_scenario(CASE)
    opts = sc.planner.options()
    assert opts == {"suffix_weight": 1.0, "objective": "restricted"}
    a = sc.agent("1")
    plan = plan_task(sc.workspace_geometry(), a.start, a.task, **opts)
    assert plan.notation("tau_1") == "tau_1 = R2 R5 R6 (R3 R6)^w"
    with pytest.raises(KeyError):
        sc.agent("no such agent")


@pytest.mark.parametrize("module", [scenario.schema, defaults], ids=lambda m: m.__name__)
def test_examples_run(module):
    failed, attempted = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert failed == 0 and attempted > 0
