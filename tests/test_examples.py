"""Every example in examples/ runs, and says what its docstring says (short horizons).

The scripts run in this process (their ``main(argv)``), the distributed one starts
``mascot launch``, and the notebook is executed headless with nbclient and ipykernel.
"""

from __future__ import annotations

from types import ModuleType

import pytest

from .conftest import ROOT, load_script

EXAMPLES = ROOT / "examples"
TESTED = {
    "scenario_sweep.py",
    "custom_layout.py",
    "draw_from_memory.py",
    "pandas_run_files.py",
    "distributed_launch.py",
    "case_study.ipynb",
}


def _example(name: str) -> ModuleType:
    return load_script(EXAMPLES / f"{name}.py", f"example_{name}")


def test_every_example_has_a_test():
    found = {p.name for p in EXAMPLES.iterdir() if p.suffix in (".py", ".ipynb")}
    assert found == TESTED


def test_scenario_sweep_the_radius_decides_the_formation(capsys):
    rows = _example("scenario_sweep").main(["--radii", "0.6", "2.4", "--horizon", "8"])
    by = {(r["r"], r["name"]): r for r in rows}
    assert set(by) == {(0.6, "F12"), (0.6, "S21"), (2.4, "F12"), (2.4, "S21")}
    # a wider radius: the robots meet earlier, and both tasks finish
    assert by[2.4, "S21"]["sent_at"] < by[0.6, "S21"]["sent_at"]
    assert by[2.4, "F12"]["finished_at"] is not None and by[2.4, "F12"]["verdict"] == "ok"
    # a narrow one: they meet later, and the formation finishes later, still held
    assert by[0.6, "F12"]["confirmed_at"] is not None
    assert by[0.6, "F12"]["finished_at"] > by[2.4, "F12"]["finished_at"]
    assert by[0.6, "F12"]["verdict"] == "ok"
    assert "0.60" in capsys.readouterr().out


def test_custom_layout_builds_plans_and_draws(tmp_path, capsys):
    mod = _example("custom_layout")
    sc = mod.ring(8)
    assert len(sc.regions) == 9 and len(sc.agents) == 4
    assert sc.agent("1").task == "GF S0 & GF S4 & G !depot"
    with pytest.raises(ValueError, match="even number of stations"):
        mod.ring(5)
    png = mod.main(["--stations", "6", "--horizon", "4", "--out", str(tmp_path)])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = capsys.readouterr().out
    for aid, (a, b) in {"1": ("S0", "S3"), "2": ("S1", "S4"), "3": ("S2", "S5")}.items():
        line = next(s for s in out.splitlines() if s.startswith(f"tau_{aid} ="))
        assert a in line and b in line and "depot" not in line
    assert "verdict: ok" in out


def test_draw_from_memory_writes_figures_only(tmp_path):
    written = _example("draw_from_memory").main(["--horizon", "5", "--out", str(tmp_path)])
    names = {p.name for p in written}
    assert names == {"snapshots.png", "engagement.png", "formation_F43.png"}
    assert all(p.read_bytes()[:4] == b"\x89PNG" for p in written)
    assert {p.name for p in tmp_path.iterdir()} == names  # no run file was written


def test_pandas_on_a_fresh_run(tmp_path):
    pytest.importorskip("pandas")
    tables = _example("pandas_run_files").main(["--horizon", "5", "--out", str(tmp_path)])
    assert (tmp_path / "trajectory.csv").exists()
    agents, forms, kinds = tables["agents"], tables["formations"], tables["events"]
    assert list(agents.index) == ["1", "2", "3", "4"]
    assert agents.loc["3", "form_share"] > 0 and agents.loc["1", "form_share"] == 0
    assert (agents["distance_m"] > 0).all()
    assert list(forms.index) == ["F43"] and forms.loc["F43", "follower"] == "3"
    assert 0 < forms.loc["F43", "max_mu_over_rho"] < 1
    assert kinds.loc["request_sent", "count"] >= 3


def test_pandas_on_the_case_study_run(case_study_run):
    pytest.importorskip("pandas")
    tables = _example("pandas_run_files").main(["--run", str(case_study_run)])
    forms = tables["formations"]
    assert set(forms.index) == {"F43", "F31", "F24"}
    assert forms["h_always"].all() and (forms["max_mu_over_rho"] < 1).all()


@pytest.mark.slow
def test_distributed_launch_equals_the_simulator(tmp_path, capsys):
    """A shortened launch (issue 25: ``--horizon 5``) equals the simulator and verifies as a
    run of that horizon: no violation printed, and the example's status follows it."""
    same = _example("distributed_launch").main(["--horizon", "5", "--out", str(tmp_path)])
    assert same
    verdict = capsys.readouterr().out.strip().splitlines()[-1]
    assert "(up to 5.00 s): OK" in verdict and "violation" not in verdict
    assert (tmp_path / "logs" / "world.log").exists()
    assert (tmp_path / "summary.json").exists()


@pytest.mark.slow
def test_case_study_notebook_runs_headless(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.read(EXAMPLES / "case_study.ipynb", as_version=4)
    assert not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"), (
        "commit the notebook without outputs"
    )
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()  # raises CellExecutionError on the first failing cell
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 5  # Figure 3, Figure 4 left, three formation errors
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "20.00 s" in text and "VIOLATED" not in text  # the cell also asserts report.ok
    assert not list(tmp_path.iterdir())  # drawn and verified from memory: nothing written


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_every_example_option_is_described(script):
    import re
    import subprocess
    import sys

    res = subprocess.run(
        [sys.executable, str(EXAMPLES / script), "--help"],
        capture_output=True,
        text=True,
        check=True,
        env={"COLUMNS": "200", "PATH": ""},
    )
    options = res.stdout.split("options:", 1)[1]
    entries = re.findall(r"^  (-\S.*?)(?=^  -|\Z)", options, flags=re.M | re.S)
    assert entries, res.stdout
    for entry in entries:
        signature, _, described = entry.strip().partition("  ")
        assert described.strip(), f"{script}: {signature} has no help text"
