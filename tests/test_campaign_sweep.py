"""``mascot sweep`` (docs/campaigns.md): the same rows in one process, on the pool and on
Dask; a failing, hanging or killed case is a row and the sweep goes on; ``--resume``
after SIGKILL finishes without repeating a case."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mascot.campaign import Engine, expand, load_campaign, run_campaign, run_case
from mascot.campaign.execute import Task
from mascot.campaign.table import CSV, JOURNAL, PARQUET, VOLATILE, read_journal

from .conftest import ROOT

pytestmark = pytest.mark.xdist_group("campaign")  # processes of their own: one xdist worker

PATROL = (ROOT / "scenarios" / "patrol.toml").as_posix()
MASCOT = [sys.executable, "-m", "mascot"]


def patrol_campaign(tmp_path: Path, *, radii=(0.6, 1.2, 2.4), gains=(1.0, 2.0), extra="") -> Path:
    """The patrol over radio range x formation gain, 8 s each (~0.5 s per case)."""
    path = tmp_path / "patrol.toml"
    path.write_text(
        f'name = "patrol"\n{extra}[base]\nscenario = "{PATROL}"\n[grid]\nhorizon = [8.0]\n'
        f"comm_radius = {list(radii)}\n"
        f'"controller.formation_gain" = {list(gains)}\n'
    )
    return path


def stable(folder: Path) -> list[dict[str, str]]:
    """results.csv without the columns that depend on where a case ran."""
    with open(folder / CSV, newline="") as f:
        return [{k: v for k, v in r.items() if k not in VOLATILE} for r in csv.DictReader(f)]


def test_one_process_and_the_pool_give_the_same_table(tmp_path):
    c = load_campaign(patrol_campaign(tmp_path))
    one = run_campaign(c, tmp_path / "one", engine=Engine(workers=1))
    pool = run_campaign(c, tmp_path / "pool", engine=Engine(workers=2))
    assert [r["case"] for r in one.rows] == [f"{i:04d}" for i in range(6)]
    assert stable(tmp_path / "one") == stable(tmp_path / "pool")
    assert all(r["status"] == "ok" and r["attempts"] == 1 for r in one.rows + pool.rows)
    # the varied field reached the scenario: a wider radio sends the requests earlier
    by_r = {r["comm_radius"]: r for r in one.rows if r["controller.formation_gain"] == 1.0}
    assert by_r[0.6]["finish_s"] != by_r[2.4]["finish_s"]
    head = (tmp_path / "one" / CSV).read_text().splitlines()[0].split(",")
    assert head[:4] == ["case", "horizon", "comm_radius", "controller.formation_gain"]
    assert head[-2:] == list(VOLATILE)


def test_the_parquet_table_holds_the_csv_rows(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    c = load_campaign(patrol_campaign(tmp_path, radii=(1.2,), gains=(2.0,)))
    run_campaign(c, tmp_path / "o", engine=Engine(workers=1))
    table = pq.read_table(tmp_path / "o" / PARQUET).to_pylist()
    assert [r["case"] for r in table] == ["0000"]
    row, text = table[0], stable(tmp_path / "o")[0]
    assert row["comm_radius"] == 1.2 and row["requests"] == 2 == int(text["requests"])
    assert row["clean"] is (text["clean"] == "true") and row["mu_rho"] == text["mu_rho"]
    assert isinstance(row["finish_max_s"], float) and row["attempts"] == 1


def test_a_case_that_raises_or_hangs_is_a_failed_row_and_the_sweep_goes_on(tmp_path):
    # each value alone is valid on the base; dt = 0.01 with dwell_time = 0.008 is not
    base = tmp_path / "base.toml"
    base.write_text(
        Path(PATROL).read_text().replace("horizon = 12.0", "horizon = 3.0")
        + "\n[controller]\ndt = 0.005\n"
    )
    path = tmp_path / "c.toml"
    path.write_text(
        f'name = "faults"\n[base]\nscenario = "{base.as_posix()}"\n'
        '[grid]\n"controller.dt" = [0.005, 0.01]\ndwell_time = [0.1, 0.008]\n'
    )
    res = run_campaign(load_campaign(path), tmp_path / "o", engine=Engine(workers=2))
    bad = [r for r in res.rows if r["status"] != "ok"]
    assert [r["case"] for r in bad] == ["0003"]
    assert bad[0]["status"] == "error" and bad[0]["clean"] is False
    assert "case 0003: controller.dt: must not exceed dwell_time = 0.008" in bad[0]["error"]
    assert bad[0]["requests"] is None and bad[0]["wall_s"] is not None
    again = run_campaign(
        load_campaign(path),
        tmp_path / "o",
        engine=Engine(workers=1),
        resume=True,
        retry_failed=True,
    )
    assert again.ran == 1 and again.rows == res.rows[:3] + [again.rows[3]]
    assert again.rows[3]["status"] == "error"  # the same reason: the case is invalid
    case = expand(load_campaign(path))[0]
    hung = run_case(Task(load_campaign(path), case, None, 0.05))["row"]
    assert hung["status"] == "timeout" and "case timeout of 0.05 s" in hung["error"]


def test_a_timeout_off_the_main_thread_kills_a_child_interpreter(tmp_path):
    c = load_campaign(patrol_campaign(tmp_path, radii=(1.2,), gains=(2.0,)))
    case = expand(c)[0]
    out: dict = {}

    def worker(limit):
        out[limit] = run_case(Task(c, case, None, limit))["row"]

    for limit in (0.2, 60.0):
        t = threading.Thread(target=worker, args=(limit,))
        t.start()
        t.join()
    assert out[0.2]["status"] == "timeout"
    assert out[60.0]["status"] == "ok"
    assert out[60.0]["finish_s"] == run_case(Task(c, case))["row"]["finish_s"]


def test_a_folder_with_rows_needs_resume_and_the_same_campaign(tmp_path, capsys):
    from mascot.cli import main

    path = patrol_campaign(tmp_path, radii=(1.2,), gains=(2.0,))
    out = tmp_path / "o"
    assert main(["-q", "sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    assert "rows.jsonl: holds 1 rows already: pass --resume" in capsys.readouterr().err
    assert main(["-q", "sweep", str(path), "--out", str(out), "--resume"]) == 0
    other = patrol_campaign(tmp_path, radii=(2.4,), gains=(2.0,))
    assert main(["sweep", str(other), "--out", str(out), "--resume"]) == 2
    assert "campaign.json: its rows come from another campaign" in capsys.readouterr().err


def _wait_rows(folder: Path, n: int, proc: subprocess.Popen, limit: float = 120.0) -> None:
    t0 = time.monotonic()
    while len(read_journal(folder / JOURNAL)) < n:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        assert time.monotonic() - t0 < limit, "the sweep wrote no rows"
        time.sleep(0.05)


@pytest.mark.slow
def test_resume_after_sigkill_finishes_without_repeating_a_case(tmp_path):
    path = patrol_campaign(tmp_path, radii=(0.6, 1.2, 2.4, 3.0), gains=(1.0, 2.0))
    out = tmp_path / "o"
    cmd = [*MASCOT, "sweep", str(path), "--out", str(out), "--workers", "1"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, start_new_session=True)
    _wait_rows(out, 2, proc)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = read_journal(out / JOURNAL)
    assert 2 <= len(before) < 8 and not (out / CSV).exists()
    done = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"8 cases ({8 - len(before)} run now)" in done.stderr
    lines = (out / JOURNAL).read_text().splitlines()
    ids = [json.loads(line)["row"]["case"] for line in lines if line.endswith("}")]
    assert sorted(ids) == [f"{i:04d}" for i in range(8)]  # each case once
    fresh = run_campaign(load_campaign(path), tmp_path / "fresh", engine=Engine(workers=1))
    assert stable(out) == stable(tmp_path / "fresh") and len(fresh.rows) == 8


@pytest.mark.slow
def test_a_killed_pool_worker_costs_only_its_case_which_runs_again(tmp_path):
    psutil = pytest.importorskip("psutil")
    path = patrol_campaign(tmp_path, radii=(0.6, 1.2, 2.4, 3.0), gains=(1.0, 2.0, 3.0))
    out = tmp_path / "o"
    cmd = [*MASCOT, "sweep", str(path), "--out", str(out), "--workers", "2"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    _wait_rows(out, 1, proc)
    workers = [
        p
        for p in psutil.Process(proc.pid).children(recursive=True)
        if "forkserver" in " ".join(p.cmdline()) and p.parent().pid != proc.pid
    ]
    assert workers, "no pool worker found"
    workers[0].kill()
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    rows = list(read_journal(out / JOURNAL).values())
    assert len(rows) == 12 and all(r["row"]["status"] == "ok" for r in rows)
    assert any(r["row"]["attempts"] == 2 for r in rows), "no case ran again"
    assert "a worker died" in err


def test_dask_is_optional_with_a_clear_message(tmp_path, monkeypatch, capsys):
    from mascot.cli import main

    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    path = patrol_campaign(tmp_path, radii=(1.2,), gains=(2.0,))
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--dask"]) == 2
    err = capsys.readouterr().err
    assert err == "mascot: error: --dask: Dask is not installed: pip install 'mascot[cluster]'\n"


@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_same_table_and_survives_a_killed_worker(tmp_path):
    pytest.importorskip("distributed")
    psutil = pytest.importorskip("psutil")
    c = load_campaign(patrol_campaign(tmp_path, radii=(0.6, 1.2, 2.4, 3.0), gains=(1.0, 2.0)))
    run_campaign(c, tmp_path / "one", engine=Engine(workers=1))
    killed: list[int] = []

    def kill_one(record, done, total):
        if killed:
            return
        for p in psutil.Process().children(recursive=True):
            if "spawn_main" in " ".join(p.cmdline()):
                p.kill()
                killed.append(p.pid)
                return

    res = run_campaign(
        c, tmp_path / "dask", engine=Engine(workers=2, dask=True), on_record=kill_one
    )
    assert killed, "no Dask worker process found"
    assert all(r["status"] == "ok" for r in res.rows)
    assert stable(tmp_path / "dask") == stable(tmp_path / "one")


@pytest.mark.slow
def test_the_issue_campaign_is_the_same_three_ways(tmp_path):
    """The check of the issue: 40 generated 4 x 15 cases, radio range x seed, run in one
    process, on the default pool and on a Dask LocalCluster of 2 workers."""
    pytest.importorskip("distributed")
    path = tmp_path / "radio.toml"
    path.write_text(
        'name = "radio"\n[base.generate]\nagents = 4\nregions = 15\nhorizon = 3.0\n'
        "[grid]\ncomm_radius = [1.0, 2.0]\nseed = { start = 1, count = 20 }\n"
    )
    c = load_campaign(path)
    one = run_campaign(c, tmp_path / "one", engine=Engine(workers=1))
    assert len(one.rows) == 40 and all(r["status"] == "ok" for r in one.rows)
    from mascot.campaign.pool import default_workers

    run_campaign(c, tmp_path / "pool", engine=Engine(workers=max(2, default_workers())))
    run_campaign(c, tmp_path / "dask", engine=Engine(workers=2, dask=True))
    assert stable(tmp_path / "one") == stable(tmp_path / "pool") == stable(tmp_path / "dask")


def test_report_draws_each_axis(tmp_path):
    from mascot.campaign.report import draw_report

    c = load_campaign(patrol_campaign(tmp_path, radii=(0.6, 2.4), gains=(1.0,)))
    run_campaign(c, tmp_path / "o", engine=Engine(workers=1))
    files = draw_report(tmp_path / "o")
    names = sorted(f.name for f in files)
    assert names == sorted(
        [
            f"{a}.{x}"
            for a in ("horizon", "comm_radius", "controller.formation_gain")
            for x in ("csv", "png")
        ]
        + ["summary.md"]
    )
    md = (tmp_path / "o" / "report" / "summary.md").read_text()
    assert "| 0.6 | 1 | 1 | 1 | 1.00 [0.21, 1.00] |" in md
    with open(tmp_path / "o" / "report" / "comm_radius.csv", newline="") as f:
        stats = list(csv.DictReader(f))
    assert [s["value"] for s in stats] == ["0.6", "2.4"]
    assert [s["cases"] for s in stats] == ["1", "1"] and stats[0]["rate"] == "1.0"
    assert (tmp_path / "o" / "report" / "comm_radius.png").read_bytes()[:4] == b"\x89PNG"


def test_the_command_line_prints_a_line_per_case_and_keeps_runs(tmp_path, capsys):
    from mascot.cli import main

    path = patrol_campaign(tmp_path, radii=(1.2,), gains=(1.0, 2.0), extra="keep_runs = true\n")
    out = tmp_path / "o"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    cap = capsys.readouterr()
    lines = cap.err.splitlines()
    assert lines[0].startswith("mascot: sweep: case 0000 ok ") and lines[0].endswith("[1/2]")
    assert lines[-1] == "mascot: sweep: 2 cases (2 run now): 2 ran, 2 clean, 0 failed"
    assert cap.out.split() == [str(out / CSV), str(out / PARQUET)]
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["0000", "0001"]
    assert (out / "runs" / "0001" / "summary.json").exists()
    summary = read_journal(out / JOURNAL)["0001"]["summary"]
    assert summary == json.loads((out / "runs" / "0001" / "summary.json").read_text())
    argv = ["sweep", str(path), "--out", str(out), "--resume", "--json", "--report", str(out)]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc == {
        "cases": 2,
        "ran_now": 0,
        "clean": 2,
        "failed": 0,
        "files": [str(out / CSV), str(out / PARQUET)],
    }


def test_out_must_be_new_empty_or_a_sweeps(tmp_path, capsys):
    from mascot.cli import main

    path = patrol_campaign(tmp_path, radii=(1.2,), gains=(2.0,))
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "thesis.tex").write_text("")
    assert main(["sweep", str(path), "--out", str(tmp_path / "full")]) == 2
    assert "--out: a folder that is neither empty nor a sweep's" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(path)]) == 2
    assert "--out: exists and is not a folder" in capsys.readouterr().err


def test_the_library_snippet_of_the_docs_runs(tmp_path, monkeypatch, capsys):
    text = (ROOT / "docs" / "campaigns.md").read_text()
    blocks = [b.split("```", 1)[0] for b in text.split("```python\n")[1:]]
    assert len(blocks) == 1
    (tmp_path / "campaigns").symlink_to(ROOT / "campaigns")
    monkeypatch.chdir(tmp_path)
    exec(blocks[0].replace("workers=4", "workers=2"), {"__name__": "__main__"})
    assert capsys.readouterr().out == "3 clean of 3\n"


def test_a_timeout_turned_into_another_error_on_the_way_is_still_a_timeout(tmp_path, monkeypatch):
    import time

    from mascot.campaign import execute

    def wraps_everything(task):  # as an extension module's import wraps what it meets
        try:
            time.sleep(2.0)
        except BaseException as err:
            raise RuntimeError("initialisation raised an unreported exception") from err
        raise AssertionError("the alarm did not go off")

    monkeypatch.setattr(execute, "_run", wraps_everything)
    c = load_campaign(patrol_campaign(tmp_path, radii=(1.2,), gains=(2.0,)))
    row = run_case(Task(c, expand(c)[0], None, 0.05))["row"]
    assert row["status"] == "timeout" and "case timeout of 0.05 s" in row["error"]
