"""A shortened run is a run of a shorter horizon (issue 25): ``mascot run --horizon N`` and
``mascot launch --horizon N`` record ``horizon: N`` in summary.json while the embedded
scenario keeps its own; verify judges the run on ``N`` (coverage, pending obligations), and
a horizon longer than the scenario's, or events after the run's horizon, stay findings."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mascot.run import SUMMARY_FILE
from mascot.verify import verify_run

from .conftest import CASE_STUDY

MASCOT = [sys.executable, "-m", "mascot.cli"]


def _mascot(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*MASCOT, *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("short") / "run"
    done = _mascot("run", str(CASE_STUDY), "--out", str(out), "--no-figures", "--horizon", "3")
    assert done.returncode == 0, done.stderr
    return out


def test_run_horizon_3_verifies_clean(short_run: Path) -> None:
    summary = json.loads((short_run / SUMMARY_FILE).read_text())
    assert summary["horizon"] == 3.0 and summary["scenario"]["horizon"] == 20.0
    report = verify_run(short_run)
    assert report.ok, [v.format_line() for v in report.violations]
    assert report.t_end == pytest.approx(3.0)
    # what was confirmed and not finished by 3 s is open, not violated
    assert report.pending and all(v.t <= 3.0 for v in report.pending)
    done = _mascot("verify", str(short_run))
    assert done.returncode == 0, done.stdout
    assert "(up to 3.00 s): OK" in done.stdout


def test_a_horizon_longer_than_the_scenarios_is_implausible(
    short_run: Path, tmp_path: Path
) -> None:
    run = shutil.copytree(short_run, tmp_path / "run")
    summary = json.loads((run / SUMMARY_FILE).read_text())
    summary["horizon"] = 30.0
    (run / SUMMARY_FILE).write_text(json.dumps(summary))
    report = verify_run(run)
    claims = [v for v in report.violations if v.what.startswith("run's claim")]
    assert claims and "longer than the scenario's 20 s" in claims[0].detail
    # judged on the scenario's horizon: the log stops 17 s short of it
    assert report.of("log does not cover the horizon")


def test_events_after_the_runs_horizon_are_a_finding(short_run: Path, tmp_path: Path) -> None:
    run = shutil.copytree(short_run, tmp_path / "run")
    summary = json.loads((run / SUMMARY_FILE).read_text())
    summary["horizon"] = 2.0  # claims a shorter run than its files show
    (run / SUMMARY_FILE).write_text(json.dumps(summary))
    report = verify_run(run)
    details = [v.detail for v in report.violations if v.what.startswith("run's claim")]
    assert any("event(s) after it" in d for d in details) or report.of(
        "log does not cover the horizon"
    )


@pytest.mark.slow
def test_launch_horizon_3_verifies_clean(tmp_path: Path) -> None:
    out = tmp_path / "run"
    done = _mascot("launch", str(CASE_STUDY), "--out", str(out), "--no-figures", "--horizon", "3")
    assert done.returncode == 0, done.stderr
    report = verify_run(out)
    assert report.ok, [v.format_line() for v in report.violations]
    assert _mascot("verify", str(out)).returncode == 0
