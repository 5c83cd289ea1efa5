"""The flat API of ``mascot`` (docs/library.md): lazy imports, typed scenario constructors,
plans as ``mascot plan`` prints them, runs verified and drawn from memory, pandas frames."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import mascot
from mascot.errors import RunDirError, ScenarioError
from mascot.run import FORMATION_COLUMNS, load_run
from mascot.scenario import load_scenario, parse_scenario

from .conftest import CASE_STUDY, two_agents

SHORT = 7.0
"""Horizon of the short case-study run: F43 (0.75-4.80 s) and S12 (1.80-6.32 s) happen."""

HEAVY = ("numpy", "pydantic", "spot", "matplotlib", "pandas", "zenoh", "rich")


@pytest.fixture(scope="module")
def short_result(case_study):
    return mascot.simulate(case_study, horizon=SHORT)


@pytest.fixture(scope="module")
def short_dir(tmp_path_factory, short_result):
    out = tmp_path_factory.mktemp("short")
    mascot.write_outputs(short_result, out, figures=False)
    return out


# ------------------------------------------------------------------------ the package


def _fresh(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)


def test_import_mascot_loads_nothing_heavy():
    code = (
        f"import sys, json, mascot; print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    )
    res = _fresh(code)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout) == []


def test_first_use_imports_only_what_it_needs():
    code = (
        "import sys, json, mascot; mascot.load_scenario; "
        f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    )
    res = _fresh(code)
    assert res.returncode == 0, res.stderr
    loaded = json.loads(res.stdout)
    assert "pydantic" in loaded
    assert "matplotlib" not in loaded and "spot" not in loaded


def test_every_public_name_resolves_and_is_listed():
    for name in mascot.__all__:
        assert getattr(mascot, name) is not None, name
    assert set(mascot.__all__) <= set(dir(mascot))
    assert len(set(mascot.__all__)) == len(mascot.__all__)
    assert set(mascot._LAZY) | {"__version__"} <= set(mascot.__all__)


def test_public_names_are_the_library_objects():
    from mascot.api import to_pandas
    from mascot.planning import plan_task
    from mascot.run.record import RunFrames, RunRecord
    from mascot.run.summary import Summary
    from mascot.sim.run import write_outputs
    from mascot.sim.world import RunResult, simulate

    assert mascot.plan_task is plan_task
    assert mascot.simulate is simulate
    assert mascot.write_outputs is write_outputs
    assert mascot.RunResult is RunResult
    assert mascot.load_run is load_run
    assert mascot.RunRecord is RunRecord
    assert mascot.RunResult is RunRecord  # simulate returns the run's record
    assert mascot.Summary is Summary
    assert mascot.RunFrames is RunFrames and mascot.to_pandas is to_pandas
    assert mascot.load_scenario is load_scenario


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="module 'mascot' has no attribute 'nope'"):
        mascot.nope  # noqa: B018
    import mascot.sim as sim

    with pytest.raises(AttributeError, match="'mascot.sim' has no attribute 'nope'"):
        sim.nope  # noqa: B018


def test_star_import_gives_every_name():
    ns: dict[str, object] = {}
    exec("from mascot import *", ns)
    assert set(mascot.__all__) <= set(ns)


def test_sim_all_resolves(short_result):
    import mascot.sim as sim

    assert sim.__all__
    aliases = {"RunResult": "RunRecord"}  # the run's record, under the simulator's name
    for name in sim.__all__:  # each name loads the object of that name, from the package
        obj = getattr(sim, name)
        assert obj.__name__ == aliases.get(name, name), name
        assert obj.__module__.startswith("mascot."), name
    assert sim.RunResult is mascot.RunRecord
    assert isinstance(short_result, sim.RunResult) and sim.simulate is mascot.simulate


def test_import_without_spot_still_says_how_to_get_it():
    res = _fresh("import sys; sys.modules['spot'] = None; import mascot")
    assert res.returncode != 0
    last = res.stderr.strip().splitlines()[-1]
    assert "SpotUnavailableError" in last and "conda-forge" in last


# ----------------------------------------------------------------------------- scenarios


def _parts(**over):
    parts = dict(
        name="two",
        workspace=mascot.WorkspaceSpec(center=(0.0, 0.0), radius=3.0),
        regions=[
            mascot.RegionSpec(name="A", center=(1.5, 0.0), radius=0.3),
            mascot.RegionSpec(name="B", center=(-1.5, 0.0), radius=0.3),
        ],
        agents=[
            mascot.AgentSpec(id="1", start=(0.0, 1.0), neighbors=("2",), task="GF A & GF B"),
            mascot.AgentSpec(id="2", start=(0.0, -1.0), neighbors=("1",), task="GF B"),
        ],
        requests=[
            mascot.RequestSpec(name="S21", from_="2", to="1", kind="service", task="F A"),
            mascot.RequestSpec(
                **{"from": "1"},
                name="F12",
                to="2",
                kind="formation",
                task="F B",
                offset=(0.3, 0.0),
                rho0=1.0,
                rho_inf=0.05,
                rate=1.0,
                trigger=mascot.TriggerAt(at=2.0),
            ),
        ],
        comm_radius=2.5,
        dwell_time=0.1,
        horizon=5.0,
        planner=mascot.PlannerSpec(objective="restricted"),
    )
    parts.update(over)
    return parts


def _as_file_data(parts):
    """The same scenario as a TOML file would give it (an independent route)."""
    data = two_agents(
        starts=((0.0, 1.0), (0.0, -1.0)),
        tasks=("GF A & GF B", "GF B"),
        workspace={"center": [0.0, 0.0], "radius": 3.0},
        regions=[
            {"name": "A", "center": [1.5, 0.0], "radius": 0.3},
            {"name": "B", "center": [-1.5, 0.0], "radius": 0.3},
        ],
        requests=[
            {"name": "S21", "from": "2", "to": "1", "kind": "service", "task": "F A"},
            {
                "name": "F12",
                "from": "1",
                "to": "2",
                "kind": "formation",
                "task": "F B",
                "offset": [0.3, 0.0],
                "rho0": 1.0,
                "rho_inf": 0.05,
                "rate": 1.0,
                "trigger": {"at": 2.0},
            },
        ],
        comm_radius=2.5,
        horizon=5.0,
        planner={"objective": "restricted"},
    )
    del data["controller"]  # _parts names no controller: the defaults
    return data


def test_build_scenario_equals_the_file_route():
    sc = mascot.build_scenario(**_parts())
    assert sc.source == "<code>"
    assert sc.resolved() == parse_scenario(_as_file_data(_parts())).resolved()


def test_build_scenario_takes_plain_mappings_too():
    plain = _as_file_data(_parts())
    sc = mascot.build_scenario(**plain, source="family[3]")
    assert sc.source == "family[3]"
    assert sc.resolved() == parse_scenario(plain).resolved()


@pytest.mark.parametrize(
    ("over", "message"),
    [
        (
            {
                "regions": [
                    mascot.RegionSpec(name="A", center=(1.5, 0.0), radius=0.3),
                    mascot.RegionSpec(name="B", center=(1.7, 0.0), radius=0.3),
                ]
            },
            "<code>: regions: regions A and B overlap",
        ),
        (
            {
                "agents": [
                    mascot.AgentSpec(id="1", start=(0.0, 1.0), neighbors=(), task="GF A"),
                    mascot.AgentSpec(id="2", start=(0.0, -1.0), neighbors=("1",), task="GF B"),
                ],
                "requests": [],
            },
            "<code>: agents[1].neighbors (agent 2): '1' is a neighbour of '2' but '2' is not",
        ),
        ({"comm_radius": -1.0}, "<code>: comm_radius: must be > 0, got -1.0"),
        (
            {"agents": [mascot.AgentSpec(id="1", start=(0, 0), neighbors=(), task="GF Q")]},
            "<code>: agents[0].task (agent 1): proposition 'Q' names no region",
        ),
    ],
)
def test_build_scenario_reports_one_line_naming_the_field(over, message):
    with pytest.raises(ScenarioError) as info:
        mascot.build_scenario(**_parts(**over))
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith(message), text


def test_check_scenario_catches_what_model_copy_skips(case_study):
    ok = mascot.check_scenario(case_study.model_copy(update={"comm_radius": 3.0}))
    assert ok.comm_radius == 3.0 and ok.source == case_study.source
    bad = case_study.model_copy(update={"dwell_time": 0.001})  # pydantic does not check this
    with pytest.raises(ScenarioError) as info:
        mascot.check_scenario(bad)
    want = f"{case_study.source}: controller.dt: must not exceed dwell_time = 0.001"
    assert str(info.value) == want


def test_load_case_study_is_the_repository_file():
    assert mascot.load_case_study().resolved() == load_scenario(CASE_STUDY).resolved()


# ------------------------------------------------------------------------------ planning


def test_plan_agent_is_what_mascot_plan_prints(case_study, capsys):
    from mascot.cli import main

    assert main(["plan", str(CASE_STUDY), "--json"]) == 0
    printed = {a["id"]: a for a in json.loads(capsys.readouterr().out)["agents"]}
    plans = mascot.plan_scenario(case_study)
    assert list(plans) == [a.id for a in case_study.agents]
    for aid, plan in plans.items():
        assert list(plan.prefix) == printed[aid]["prefix"]
        assert list(plan.suffix) == printed[aid]["suffix"]
        assert plan.cost == pytest.approx(printed[aid]["cost"])
    # the README's numbers: restricted (the scenario's) against optimal (the default)
    assert plans["1"].notation("tau_1") == "tau_1 = R2 R5 R6 (R3 R6)^w"
    assert round(plans["1"].cost, 3) == 17.640
    a1 = case_study.agent("1")
    best = mascot.plan_task(case_study.workspace_geometry(), a1.start, a1.task)
    assert best.notation() == "tau = R2 (R5 R6 R3)^w" and round(best.cost, 2) == 12.61


def test_plan_agent_unknown_id(case_study):
    with pytest.raises(KeyError):
        mascot.plan_agent(case_study, "9")


# ---------------------------------------------------------------------------------- runs


def _same_record(a, b):
    assert a.summary == b.summary
    assert a.events == b.events
    assert list(a.trajectories) == list(b.trajectories)
    for aid, ta in a.trajectories.items():
        tb = b.trajectories[aid]
        for field in ("t", "x", "y", "mode", "goal"):
            assert np.array_equal(getattr(ta, field), getattr(tb, field)), (aid, field)
    assert list(a.formations) == list(b.formations)
    for name, fa in a.formations.items():
        fb = b.formations[name]
        assert (fa.leader, fa.follower) == (fb.leader, fb.follower)
        for field in ("t", "mu", "rho", "h"):
            assert np.array_equal(getattr(fa, field), getattr(fb, field)), (name, field)


def test_the_simulated_record_equals_what_the_files_give_back(short_result, short_dir):
    mem = mascot.to_record(short_result)
    assert mem is short_result  # the world built it: nothing to convert
    assert str(mem.run_dir) == "<paper_case_study>"
    assert mem.formations, "the short run should hold a formation (F43)"
    _same_record(mem, load_run(short_dir))
    assert not mem.trajectories["1"].t.flags.writeable


def test_verify_from_memory_equals_verify_from_files(short_result, short_dir):
    from mascot.verify import verify_run as verify_dir

    mem = mascot.verify_run(short_result)
    disk = verify_dir(short_dir)
    assert mem.ok == disk.ok  # a 7 s run leaves obligations open: not ok, either way
    strip = lambda d: {k: v for k, v in d.items() if k != "run_dir"}  # noqa: E731
    assert strip(mem.to_dict()) == strip(disk.to_dict())
    assert mascot.verify_run(short_dir).to_dict() == disk.to_dict()
    assert mascot.verify_run(load_run(short_dir)).to_dict() == disk.to_dict()


def test_as_record_rejects_other_things():
    with pytest.raises(TypeError, match="expected a RunRecord or a run directory"):
        mascot.as_record(42)  # type: ignore[arg-type]


def test_verify_run_of_a_missing_directory_names_it(tmp_path):
    with pytest.raises(RunDirError, match="no such directory"):
        mascot.verify_run(tmp_path / "nope")


def test_figures_from_memory_write_no_run_file(short_result, tmp_path):
    rec = mascot.to_record(short_result)
    fig = mascot.snapshot_panels(rec, (1.0, 5.0))
    assert len(fig.axes) >= 2
    files = mascot.render_all(short_result, tmp_path, animation=False, dpi=40)
    names = sorted(p.name for p in files)
    assert "snapshots.png" in names and "engagement.png" in names
    assert all(p.stat().st_size > 0 for p in files)
    assert not (tmp_path / "trajectory.csv").exists()


# -------------------------------------------------------------------------------- pandas


def test_to_pandas_matches_pandas_reading_the_files(short_result, short_dir):
    pd = pytest.importorskip("pandas")
    frames = mascot.to_pandas(short_result)
    text = {"agent": str, "mode": str, "goal": str, "leader": str, "follower": str}
    traj = pd.read_csv(
        short_dir / "trajectory.csv", keep_default_na=False, na_values={"theta": [""]}, dtype=text
    )
    pd.testing.assert_frame_equal(frames.trajectory, traj, check_dtype=False)
    form = pd.read_csv(
        short_dir / "formation.csv",
        true_values=["true"],
        false_values=["false"],
        dtype={k: v for k, v in text.items() if k in ("leader", "follower")},
    )
    pd.testing.assert_frame_equal(frames.formation, form, check_dtype=False)
    events = pd.read_json(short_dir / "events.jsonl", lines=True, dtype=False)
    assert list(frames.events["type"]) == list(events["type"])
    assert frames.events["t"].tolist() == pytest.approx(events["t"].tolist())
    assert list(frames.events.columns[:3]) == ["t", "type", "agent"]
    assert set(frames.events.columns) == set(events.columns)
    # the same from the directory and from the record
    pd.testing.assert_frame_equal(mascot.to_pandas(short_dir).trajectory, frames.trajectory)


def test_to_pandas_without_formations_has_the_columns(tmp_path):
    pytest.importorskip("pandas")
    sc = mascot.build_scenario(**_parts(requests=[], horizon=0.5))
    frames = mascot.to_pandas(mascot.simulate(sc))
    assert tuple(frames.formation.columns) == FORMATION_COLUMNS
    assert frames.formation.empty
    assert set(frames.trajectory["agent"]) == {"1", "2"}


def test_to_pandas_without_pandas_says_how_to_install_it(short_dir):
    code = (
        "import sys; sys.modules['pandas'] = None; import mascot\n"
        "try:\n"
        f"    mascot.to_pandas({str(short_dir)!r})\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    res = _fresh(code)
    assert res.returncode == 0, res.stderr
    assert "pip install 'mascot[pandas]'" in res.stdout


# ------------------------------------------------------------------- the documentation


def _python_blocks(path):
    """The ```python blocks of a Markdown file (not the ``>>>`` transcripts)."""
    text = path.read_text(encoding="utf-8")
    blocks = [b.split("```", 1)[0] for b in text.split("```python\n")[1:]]
    return [b for b in blocks if not b.lstrip().startswith(">>>")]


@pytest.mark.slow
def test_readme_and_library_doc_snippets_run(tmp_path, monkeypatch, case_study, capsys):
    from .conftest import ROOT

    full = mascot.simulate(case_study)  # one simulation for every snippet
    real_write = mascot.write_outputs
    monkeypatch.setattr(mascot, "simulate", lambda sc, **kw: full)
    monkeypatch.setattr(  # figures have their own tests (test_viz)
        mascot, "write_outputs", lambda r, d, **kw: real_write(r, d, **{**kw, "figures": False})
    )
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    monkeypatch.chdir(tmp_path)
    readme = _python_blocks(ROOT / "README.md")
    library = _python_blocks(ROOT / "docs" / "library.md")
    assert len(readme) == 1 and len(library) >= 3
    exec(readme[0], {})
    out = capsys.readouterr().out.splitlines()
    assert out[:2] == ["tau_1 = R2 R5 R6 (R3 R6)^w 17.640", "True"]
    ns: dict[str, object] = {}
    for block in library:
        exec(block, ns)
    assert (tmp_path / "out" / "run" / "summary.json").exists()
    assert (tmp_path / "out" / "snapshots.png").exists() and (tmp_path / "F43.png").exists()
    assert len(ns["family"]) == 3  # type: ignore[arg-type]
