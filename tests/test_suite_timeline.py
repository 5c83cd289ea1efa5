"""benchmarks/suite_timeline.py: the summary of the suite's timeline adds up what it was
given (per worker, per rank of the process worker, per module), and the plugin records a
real test's span and CPU."""

from __future__ import annotations

import json
import subprocess
import sys

from .conftest import ROOT, load_script

timeline = load_script(ROOT / "benchmarks" / "suite_timeline.py")


def row(worker: str, test: str, start: float, end: float, cpu: float, rank: int | None) -> dict:
    return {
        "worker": worker,
        "test": test,
        "start": start,
        "end": end,
        "self_cpu": cpu / 4,
        "children_cpu": 3 * cpu / 4,
        "rank": rank,
    }


def test_the_summary_adds_up_workers_ranks_and_modules() -> None:
    rows = [
        row("gw0", "tests/a.py::x", 100.0, 110.0, 2.0, 0),
        row("gw0", "tests/a.py::y", 110.0, 130.0, 4.0, 0),
        row("gw0", "tests/b.py::z", 130.0, 190.0, 8.0, 2),
        row("gw1", "tests/c.py::w", 101.0, 150.0, 40.0, None),
    ]
    s = timeline.summarise(rows, top=2)
    assert s["workers"]["gw0"] == {"tests": 3, "last_end_s": 90.0, "cpu_s": 14.0}
    assert s["workers"]["gw1"] == {"tests": 1, "last_end_s": 50.0, "cpu_s": 40.0}
    # rank 2 (index 1) had no test and is left out; the wall of a rank is its span
    assert [(r["rank"], r["tests"], r["wall_s"], r["cpu_s"]) for r in s["process_ranks"]] == [
        (1, 2, 30.0, 6.0),
        (3, 1, 60.0, 8.0),
    ]
    assert [(m["module"], m["tests"], m["cpu_s"]) for m in s["modules"]] == [
        ("tests/c.py", 1, 40.0),
        ("tests/b.py", 1, 8.0),
    ]


def test_the_plugin_records_a_test_and_its_children(tmp_path) -> None:
    """One test that spends CPU in a child process it waits for: the row names it, and the
    children's CPU is at least what the child spent."""
    (tmp_path / "test_one.py").write_text(
        "import subprocess, sys\n"
        "def test_busy_child():\n"
        "    subprocess.run([sys.executable, '-c', 'x = sum(range(3_000_000))'], check=True)\n"
    )
    out = tmp_path / "out"
    out.mkdir()
    env = {
        "PATH": "/usr/bin:/bin",
        timeline.OUT_ENV: str(out),
        "PYTHONPATH": str(ROOT / "benchmarks"),
    }
    p = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "suite_timeline", "-p", "no:cacheprovider",
         str(tmp_path / "test_one.py")],
        cwd=tmp_path, env=env, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert p.returncode == 0, p.stdout + p.stderr
    (rec,) = [json.loads(line) for line in (out / "main.jsonl").read_text().splitlines()]
    assert rec["test"].endswith("test_one.py::test_busy_child")
    assert rec["worker"] == "main" and rec["rank"] is None
    assert rec["end"] > rec["start"] and rec["children_cpu"] > 0.01


def test_the_machine_busy_time_grows() -> None:
    a = timeline._busy_s()
    sum(range(10_000_000))  # some 0.1-0.3 s of CPU, ten or more of /proc/stat's ticks
    assert timeline._busy_s() > a > 0
