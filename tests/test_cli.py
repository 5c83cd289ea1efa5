"""The command line's conventions: version, ``python -m mascot``, completion, ``--json``,
quiet and verbose levels, progress lines when not a terminal, ``--out`` checks, exit
statuses, one lazy registry, the packaged data files."""

from __future__ import annotations

import importlib.metadata
import json
import logging
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from mascot.cli import build_parser, main
from mascot.cli.main import BLAS_THREADS, configure_logging, one_blas_thread
from mascot.cli.registry import COMMANDS
from mascot.errors import RunDirError
from mascot.run import directory as run_directory

from .conftest import CASE_STUDY, ROOT

MASCOT = str(Path(sys.executable).parent / "mascot")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    """A 2-agent, 4-region, 2 s generated scenario (a run takes about half a second)."""
    path = tmp_path_factory.mktemp("tiny") / "tiny.toml"
    argv = ["generate", "--agents", "2", "--regions", "4", "--seed", "1", "--horizon", "2"]
    assert main([*argv, "--out", str(path)]) == 0
    return path


@pytest.fixture
def restore_logging():
    """Undo what :func:`configure_logging` does to the process's loggers."""
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    mascot_level = logging.getLogger("mascot").level
    yield
    root.handlers[:] = handlers
    root.setLevel(level)
    logging.getLogger("mascot").setLevel(mascot_level)


# ------------------------------------------------------------------ version, -m, help


def test_version_flag_prints_the_installed_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"mascot {importlib.metadata.version('mascot')}"


def test_dunder_version_comes_from_the_package_metadata():
    import mascot

    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert mascot.__version__ == pyproject["project"]["version"]


def test_python_dash_m_mascot_is_the_mascot_command():
    out = subprocess.run(
        [sys.executable, "-m", "mascot", "--version"], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("mascot ")
    helped = subprocess.run(
        [sys.executable, "-m", "mascot", "--help"], capture_output=True, text=True, timeout=120
    )
    assert helped.returncode == 0
    for cmd in COMMANDS:
        assert cmd.name in helped.stdout


def test_no_command_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
    assert "COMMAND" in capsys.readouterr().err


def test_one_registry_with_unique_names_and_importable_modules():
    names = [c.name for c in COMMANDS]
    assert len(names) == len(set(names))
    assert {"plan", "run", "verify", "figures", "generate", "bench", "demo"} <= set(names)
    assert {"agent", "world", "launch", "completion"} <= set(names)
    parser = build_parser(full=True)  # every module imports, every configure works
    sub = next(a for a in parser._actions if a.dest == "command")
    assert list(sub.choices) == names


def _modules_after(code: str) -> set[str]:
    prog = (
        "import sys\n"
        "from mascot.cli import main\n"
        "try:\n"
        f"    {code}\n"
        "except SystemExit:\n"
        "    pass\n"
        "sys.stdout = sys.__stdout__\n"
        "print('MODULES', ' '.join(sorted(sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", prog], capture_output=True, text=True, timeout=120, cwd=ROOT
    )
    line = [x for x in out.stdout.splitlines() if x.startswith("MODULES ")][-1]
    return set(line.split()[1:])


def test_help_and_plan_import_only_what_they_use():
    helped = _modules_after("main(['--help'])")
    for heavy in ("mascot.runtime", "mascot.sim", "mascot.planning", "mascot.viz", "rich"):
        assert heavy not in helped, heavy
    assert "matplotlib" not in helped and "zenoh" not in helped
    # the parser alone: no logging (configured only when a command runs), no dataclasses
    for stdlib in ("logging", "dataclasses", "inspect", "typing"):
        assert stdlib not in helped, stdlib
    planned = _modules_after(f"main(['plan', {str(CASE_STUDY)!r}])")
    assert "mascot.planning" in planned  # the judge sees the command did run
    for heavy in ("mascot.runtime", "mascot.sim", "mascot.viz", "mascot.verify", "rich"):
        assert heavy not in planned, heavy  # off a terminal the table is written without rich
    # the validator's holdability check loads its own controller, not the rule for k or
    # the navigation functions (mascot.control's names are imported on first use)
    for heavy in ("mascot.control.k_rule", "mascot.control.hybrid"):
        assert heavy not in planned, heavy
    assert "matplotlib" not in planned and "zenoh" not in planned


def test_the_console_script_freezes_what_its_command_left(tmp_path):
    """``mascot``, ``python -m mascot`` and ``python -m mascot.cli`` run
    :func:`mascot.cli.entry`: the command, then ``gc.freeze`` (the shutdown's collections
    would walk every object left, 0.1 s after a plan); :func:`main` alone freezes nothing,
    and the Spot cache is still written at exit (a second plan imports no Spot)."""
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"mascot": "mascot.cli:entry"}
    for module in ("__main__.py", "cli/__main__.py"):  # python -m mascot, python -m mascot.cli
        assert "raise SystemExit(entry())" in (ROOT / "src" / "mascot" / module).read_text()
    code = (
        "import gc, sys; from mascot.cli import entry, main\n"
        "how = sys.argv.pop()\n"
        "sys.argv = ['mascot', 'plan', sys.argv[1], '--json']\n"
        "rc = entry() if how == 'entry' else main(sys.argv[1:])\n"
        "print(gc.get_freeze_count(), 'spot' in sys.modules, file=sys.stderr); sys.exit(rc)"
    )
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}

    def run(how):
        res = subprocess.run(
            [sys.executable, "-c", code, str(CASE_STUDY), how],
            env=env, capture_output=True, text=True,
        )  # fmt: skip
        assert res.returncode == 0, res.stderr
        assert json.loads(res.stdout)["agents"], res.stdout
        frozen, spot = res.stderr.split()[-2:]
        return int(frozen), spot

    frozen, spot = run("entry")
    assert frozen > 10_000 and spot == "True"  # the first plan of these formulas asks Spot
    frozen, spot = run("entry")
    assert frozen > 10_000 and spot == "False"  # its answers were written at exit
    assert run("main") == (0, "False")


# ------------------------------------------------------------------------ completion


@pytest.mark.parametrize("shell", ["bash", "zsh"])
def test_completion_script_names_every_command(shell, capsys):
    assert main(["completion", shell]) == 0
    script = capsys.readouterr().out
    assert "mascot" in script
    for cmd in COMMANDS:
        assert cmd.name in script
    assert "--no-figures" in script and "--json" in script
    checker = shutil.which(shell)
    if checker:  # the script is valid syntax for its shell
        res = subprocess.run([checker, "-n"], input=script, text=True, capture_output=True)
        assert res.returncode == 0, res.stderr


def test_completion_needs_a_known_shell(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["completion", "fish-and-chips"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


# ----------------------------------------------------------------- quiet and verbose


@pytest.mark.parametrize(
    ("verbose", "quiet", "base", "level"),
    [
        (0, 0, 0, logging.WARNING),
        (1, 0, 0, logging.INFO),
        (2, 0, 0, logging.DEBUG),
        (5, 0, 0, logging.DEBUG),
        (0, 1, 0, logging.ERROR),
        (2, 1, 0, logging.ERROR),
        (0, 0, 1, logging.INFO),
    ],
)
def test_verbosity_sets_mascots_loggers_only(restore_logging, verbose, quiet, base, level):
    assert configure_logging(verbose, quiet, base=base) == level
    assert logging.getLogger("mascot.sim.world").getEffectiveLevel() == level
    # other libraries (matplotlib's font manager, zenoh, PIL) stay at warnings or errors
    other = logging.getLogger("matplotlib.font_manager").getEffectiveLevel()
    assert other == (logging.ERROR if quiet else logging.WARNING)


def test_vv_shows_mascot_debug_but_no_matplotlib_debug(restore_logging, caplog):
    configure_logging(2, 0)
    logging.getLogger("matplotlib.font_manager").debug("findfont: score 10.05")
    logging.getLogger("mascot.viz").debug("drawing")
    messages = [r.getMessage() for r in caplog.records]
    assert "drawing" in messages
    assert not any("findfont" in m for m in messages)


def test_quiet_before_and_after_the_command(capsys, restore_logging):
    assert main(["-q", "plan", str(CASE_STUDY)]) == 0
    assert main(["plan", str(CASE_STUDY), "-q"]) == 0
    assert capsys.readouterr().out == ""
    assert main(["plan", str(CASE_STUDY)]) == 0
    assert "tau_1" in capsys.readouterr().out


def test_plan_explains_the_objective_and_p0(tiny, capsys, restore_logging):
    assert main(["plan", str(CASE_STUDY)]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "objective restricted: the suffix loops through an accepting state" in out
    assert "p0" not in out  # every agent of the case study starts in a region
    assert main(["plan", str(tiny)]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "objective optimal:" in out
    assert "p0 = the start position" in out


# ------------------------------------------------------------------- run: --json etc.


def _files_below(d: Path) -> set[str]:
    return {str(p.relative_to(d)) for p in d.rglob("*") if p.is_file()}


def test_run_json_lists_the_files_and_the_verdict(tiny, tmp_path, capsys, restore_logging):
    out = tmp_path / "run"
    code = main(["run", str(tiny), "--out", str(out), "--no-figures", "--json"])
    obj = json.loads(capsys.readouterr().out)
    assert obj["scenario"] == "generated_n2_m4_s1"
    assert {Path(f).name for f in obj["files"]} == set(run_directory.RUN_DIR_ENTRIES) & {
        "trajectory.csv",
        "events.jsonl",
        "formation.csv",
        "summary.json",
    }
    assert _files_below(out) == {Path(f).name for f in obj["files"]}
    summary = json.loads((out / "summary.json").read_text())
    assert obj["verdict"]["ok"] == summary["verdict"]["ok"]
    assert obj["verdict"]["violations"] == summary["verdict"]["violations"]
    assert len(obj["verdict"]["violation_lines"]) == obj["verdict"]["violations"]
    assert code == (0 if obj["verdict"]["ok"] else 1)


def test_run_prints_one_status_line_per_stage_when_piped(tiny, tmp_path):
    res = subprocess.run(
        [MASCOT, "run", str(tiny), "--out", str(tmp_path / "r"), "--no-figures"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode in (0, 1), res.stderr
    lines = res.stderr.splitlines()
    assert all(line.startswith("mascot: ") for line in lines), lines
    stages = [line for line in lines if line.endswith(" ...")]
    assert [s.split()[1] for s in stages] == ["simulating", "writing", "verifying"]
    assert sum("done in" in line for line in lines) == 3
    assert "\x1b[" not in res.stderr  # no terminal control sequences in a pipe
    quiet = subprocess.run(
        [MASCOT, "-q", "run", str(tiny), "--out", str(tmp_path / "q"), "--no-figures"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert quiet.stderr == "" and quiet.stdout == ""


def _fake_verify(monkeypatch, ok: bool) -> None:
    from mascot import verify
    from mascot.verify.report import Report, Violation

    violations = [] if ok else [Violation("1", 1.5, "sample in forbidden region", 0.1, "R0")]

    def fake(run, **_):
        return Report(ok=ok, agents=(), violations=violations, run_dir=str(run.run_dir))

    monkeypatch.setattr(verify, "verify_record", fake)


@pytest.mark.parametrize("ok", [True, False])
def test_run_exits_1_when_its_verdict_has_violations(
    ok, tiny, tmp_path, monkeypatch, capsys, restore_logging
):
    _fake_verify(monkeypatch, ok)
    code = main(["run", str(tiny), "--out", str(tmp_path / "r"), "--no-figures"])
    out = capsys.readouterr().out
    assert code == (0 if ok else 1)
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    verdict = {"ok": ok, "violations": 0 if ok else 1}
    assert {k: summary["verdict"][k] for k in verdict} == verdict  # pending, status: added
    assert ("1 violation(s)" in out) != ok


def test_verdict_says_pending_where_verify_says_pending():
    from rich.console import Console

    from mascot.cli.console import print_verdict
    from mascot.verify.report import AgentResult, CheckResult, Report

    checks = (
        CheckResult("local task", "pending", "GF R3 pending"),
        CheckResult("messages", "pass", "ok"),
    )
    report = Report(ok=True, agents=(AgentResult("2", checks),), violations=[])
    con = Console(record=True, width=100)
    print_verdict(report, con)
    text = con.export_text()
    assert "1 check(s) undecided" in text and "agent 2 local task" in text
    assert "no obligation pending" in text  # GF is undecided, not an open obligation
    assert "holds" not in text


# --------------------------------------------------------------------- --out checks


def _one_error_line(capsys, *needles: str) -> str:
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("mascot: error: ")
    assert "simulating" not in err  # refused before any work
    for n in needles:
        assert n in err, err
    return err


def test_out_that_is_a_file_is_refused_before_simulating(tiny, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("keep me")
    assert main(["run", str(tiny), "--out", str(f)]) == 2
    _one_error_line(capsys, str(f), "exists and is not a directory")
    assert f.read_text() == "keep me"


def test_out_under_a_file_is_refused(tiny, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("")
    assert main(["run", str(tiny), "--out", str(f / "sub")]) == 2
    _one_error_line(capsys, "cannot write here")


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs /proc")
def test_out_under_proc_is_refused(tiny, capsys):
    assert main(["run", str(tiny), "--out", "/proc/mascot-run"]) == 2
    _one_error_line(capsys, "/proc/mascot-run", "cannot write here")


@pytest.mark.parametrize("force", [[], ["--force"]], ids=["plain", "force"])
def test_a_foreign_directory_is_never_replaced(tiny, tmp_path, capsys, restore_logging, force):
    d = tmp_path / "mine"
    (d / "figures").mkdir(parents=True)
    (d / "thesis.tex").write_text("precious")
    (d / "figures" / "plot.pdf").write_text("mine too")
    (d / "summary.json").write_text("{}")
    assert main(["run", str(tiny), "--out", str(d), "--no-figures", *force]) == 2
    _one_error_line(
        capsys,
        "is not a mascot run directory (it holds figures/plot.pdf, thesis.tex, which mascot"
        " did not write and never deletes); choose another --out",
    )
    assert (d / "thesis.tex").read_text() == "precious"
    assert (d / "figures" / "plot.pdf").read_text() == "mine too"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]


def test_a_file_put_in_the_destination_during_the_run_is_kept(tmp_path):
    d = tmp_path / "r"
    d.mkdir()
    (d / "summary.json").write_text("old")
    with pytest.raises(RunDirError, match="gained files mascot did not write during the run"):
        with run_directory.staged_run_dir(d) as stage:
            (stage / "summary.json").write_text("new")
            (d / "notes.txt").write_text("written meanwhile")
    assert (d / "notes.txt").read_text() == "written meanwhile"
    assert (d / "summary.json").read_text() == "old"
    (kept,) = (p for p in tmp_path.iterdir() if p.name.endswith(".part"))
    assert (kept / "summary.json").read_text() == "new"  # the new run is not lost either


def test_previous_run_is_replaced_whole(tiny, tmp_path, capsys, restore_logging):
    d = tmp_path / "r"
    (d / "figures").mkdir(parents=True)
    (d / "figures" / "animation.mp4").write_bytes(b"old video")
    (d / "summary.json").write_text("{}")
    assert run_directory.is_run_dir(d)
    assert main(["-q", "run", str(tiny), "--out", str(d), "--no-figures"]) in (0, 1)
    assert not (d / "figures").exists()  # nothing of the old run stays beside the new
    assert _files_below(d) == {"trajectory.csv", "events.jsonl", "formation.csv", "summary.json"}
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert leftovers == []


def test_staged_run_dir_leaves_the_destination_alone_on_failure(tmp_path):
    d = tmp_path / "r"
    d.mkdir()
    (d / "summary.json").write_text("old")
    with pytest.raises(RuntimeError), run_directory.staged_run_dir(d) as stage:
        (stage / "summary.json").write_text("new, half written")
        raise RuntimeError("killed")
    assert (d / "summary.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]
    with run_directory.staged_run_dir(d) as stage:
        assert stage.parent == d.parent and stage != d
        (stage / "summary.json").write_text("new")
    assert (d / "summary.json").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


@pytest.mark.parametrize(
    ("names", "foreign"),
    [
        ([], []),
        (["summary.json", "trajectory.csv.tmp", "figures/", "logs/", "journal/"], []),
        (["figures/snapshots.png", "figures/formation_F43.png", "figures/animation.mp4.tmp"], []),
        (["logs/world.log", "logs/processes.json", "journal/agent-1.jsonl"], []),
        (["summary.json", "notes.txt"], ["notes.txt"]),
        (["figures/snapshots.png", "figures/fig1.pdf"], ["figures/fig1.pdf"]),
        (["figures/sub/"], ["figures/sub"]),
        (["figures", "summary.json/"], ["figures", "summary.json"]),  # wrong kinds
        (["journal/notes.md", "logs/a.log"], ["journal/notes.md"]),
    ],
)
def test_foreign_entries_and_is_run_dir(tmp_path, names, foreign):
    for n in names:
        path = tmp_path / n.rstrip("/")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.mkdir() if n.endswith("/") else path.write_text("")
    assert run_directory.foreign_entries(tmp_path) == foreign
    assert run_directory.is_run_dir(tmp_path) is (not foreign)


def test_out_that_is_the_current_directory_is_refused(tiny, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(tiny), "--out", "."]) == 2
    _one_error_line(capsys, "is the current directory")
    assert main(["demo", "--out", str(tmp_path.parent)]) == 2
    _one_error_line(capsys, "contains it")


def test_check_destination_messages(tmp_path):
    f = tmp_path / "f"
    f.write_text("")
    with pytest.raises(RunDirError, match="exists and is not a directory"):
        run_directory.check_destination(f)
    assert run_directory.check_destination(tmp_path / "new" / "run") == tmp_path / "new" / "run"


# ------------------------------------------------------------------------ benchmarks


def test_bench_tables_keep_instance_names_and_numbers_whole_at_80_columns():
    from rich.console import Console

    from mascot import data
    from mascot.cli.benchmark import bench_table

    names = [i["name"] for i in json.loads(data.BENCH_INSTANCES.read_text())["instances"]]
    rows = [
        {"name": n, "M": 100, "buchi_states": 12, "product_states": 12345, "median_ms": 123.4}
        | {"baseline_ms": 4567.8, "speedup": 37.01, "cost": 123.456, "optimum": 123.456}
        for n in names
    ]
    con = Console(width=80, record=True)
    cols = [("name", "instance"), ("M", "M"), ("buchi_states", "|Q|")]
    cols += [("product_states", "product states"), ("median_ms", "ms")]
    cols += [("baseline_ms", "P_MAS_TG ms"), ("speedup", "speed up"), ("cost", "cost")]
    cols += [("optimum", "optimum")]
    bench_table("planning", rows, cols, con)
    text = con.export_text()
    body = [line.split() for line in text.splitlines() if line.strip()]
    for n in names:
        # whole, on one line, every number whole beside it (a pipe is 80 columns wide:
        # the lines run longer rather than cut "optimum" to "optim" or 8.67 to "8.")
        row = next(cells for cells in body if cells[0] == n)
        assert row[1:] == ["100", "12", "12345", "123.4", "4568", "37.01", "123.5", "123.5"]
    short = Console(width=80, record=True)
    bench_table("planning", rows[:1], cols[:3], short)
    assert max(len(line) for line in short.export_text().splitlines()) <= 80


def test_bench_sim_reports_each_scenario_before_it_starts(tiny):
    from mascot import bench
    from mascot.scenario import load_scenario

    seen = []
    rows = bench.bench_sim([load_scenario(tiny)], runs=1, on_scenario=lambda k, s: seen.append(k))
    assert seen == [0] and len(rows) == 1


# --------------------------------------------------------------------- packaged data


def test_packaged_data_is_inside_the_package():
    import mascot
    from mascot import data

    pkg = Path(mascot.__file__).parent
    for p in (data.CASE_STUDY, data.PAPER_TIMELINE_FILE, data.BENCH_INSTANCES, data.BENCH_BASELINE):
        assert p.is_file() and pkg in p.parents
    case = tomllib.loads(data.CASE_STUDY.read_text())
    names = {r["name"] for r in case["requests"]}
    timeline = data.paper_timeline()
    assert set(timeline) == names
    assert all(0 < c < f <= 20 for c, f in timeline.values())
    assert (ROOT / "scenarios" / "paper_case_study.toml").resolve() == data.CASE_STUDY.resolve()
    assert len(json.loads(data.BENCH_INSTANCES.read_text())["instances"]) == 30


# ---------------------------------------------------------------------------- demo


@pytest.mark.slow
def test_demo_json_and_text(tmp_path, capsys, restore_logging):
    from mascot.verify import verify_run

    out = tmp_path / "demo"
    code = main(["demo", "--out", str(out), "--no-figures", "--json"])
    obj = json.loads(capsys.readouterr().out)
    assert code == 0 and obj["verdict"]["ok"]
    assert len(obj["plans"]) == 4 and set(obj["paper_timeline"]) == {
        "F43",
        "S12",
        "S31",
        "S13",
        "F24",
        "F31",
    }
    assert {Path(f).name for f in obj["files"]} == {
        "trajectory.csv",
        "events.jsonl",
        "formation.csv",
        "summary.json",
    }
    # the demo's pending and undecided lists are verify's (an independent reading of the
    # same files): pending = obligations open at the horizon, as in summary.json
    report = verify_run(out)
    undecided = [
        f"agent {a.agent} {c.name}"
        for a in report.agents
        for c in a.checks
        if c.status == "pending"
    ]
    assert obj["verdict"]["undecided"] == undecided
    assert obj["verdict"]["pending"] == [v.format_line() for v in report.pending]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["verdict"]["pending"] == len(obj["verdict"]["pending"])
    assert main(["demo", "--out", str(out), "--no-figures"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "docs/case-study.md" in text
    assert ("undecided" in text) == bool(undecided)
    assert ("every local task, service, formation and protocol rule holds" in text) != bool(
        undecided or report.pending
    )


# --------------------------------------------------------------------------- launch


@pytest.mark.slow
def test_launch_json_and_out_checks(tiny, tmp_path):
    f = tmp_path / "afile"
    f.write_text("")
    res = subprocess.run(
        [MASCOT, "launch", str(tiny), "--out", str(f)], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 2 and len(res.stderr.splitlines()) == 1
    assert "exists and is not a directory" in res.stderr
    out = tmp_path / "dist"
    res = subprocess.run(
        [MASCOT, "launch", str(tiny), "--out", str(out), "--no-figures", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    obj = json.loads(res.stdout)
    assert obj["status"] == 0 and obj["runtime"]["completed"] is True
    names = {Path(p).name for p in obj["files"]}
    assert {"trajectory.csv", "events.jsonl", "formation.csv", "summary.json"} <= names
    assert set(obj["verdict"]) >= {"ok", "violations", "pending"}
    assert (out / "logs" / "world.log").is_file()
    # the world logs its start-up at INFO by default (launch passes no -v)
    assert "INFO mascot.cli.runtime: world of" in (out / "logs" / "world.log").read_text()


def test_no_animation_draws_every_figure_but_the_animation(tiny, tmp_path, restore_logging):
    out = tmp_path / "r"
    assert main(["-q", "run", str(tiny), "--out", str(out), "--no-animation"]) in (0, 1)
    figures = {p.name for p in (out / "figures").iterdir()}
    assert {"snapshots.png", "engagement.png"} <= figures
    assert not {"animation.gif", "animation.mp4"} & figures


# ----------------------------------------------------------------------- BLAS threads

_THREADS = (
    "from mascot.cli import main; import os, sys; "
    "main(['plan', sys.argv[1]]); print('threads', len(os.listdir('/proc/self/task')))"
)


@pytest.mark.parametrize(("given", "threads"), [(None, 1), ("2", 2)])
def test_mascot_starts_one_blas_thread_unless_told(given, threads):
    """numpy's BLAS starts a thread per core at import (2 here) and they spin: ``mascot``
    asks for one before anything imports numpy; a number the user set is kept."""
    if given is not None and (os.cpu_count() or 1) < int(given):
        pytest.skip("fewer cores than the threads asked for: BLAS starts fewer")  # not in CI
    env = {k: v for k, v in os.environ.items() if k not in BLAS_THREADS}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    out = subprocess.run(
        [sys.executable, "-c", _THREADS, str(ROOT / "scenarios" / "paper_case_study.toml")],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    ).stdout
    assert out.splitlines()[-1] == f"threads {threads}"


def test_one_blas_thread_keeps_what_the_user_set():
    environ = {"OMP_NUM_THREADS": "4"}
    one_blas_thread(environ)
    assert environ == {"OMP_NUM_THREADS": "4", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
