"""Logs at a robot's precision (issue 25): the slack of the log-consistency checks follows
the decimals the files carry (mascot.verify.precision), and a real inconsistency is still
found, printed with digits enough to show it."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mascot.run import FORMATION_FILE, TRAJECTORY_FILE
from mascot.verify import Tolerances, verify_run
from mascot.verify.precision import COARSEST, Precision, decimals, quantum

from .verify_helpers import no_fsync  # noqa: F401 (autouse fixture)


def _rewrite(path: Path, columns: dict[str, object]) -> None:
    """Rewrite ``columns`` of a CSV file, each with its function of the cell's text."""
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    head = rows[0]
    for row in rows[1:]:
        for name, fn in columns.items():
            k = head.index(name)
            row[k] = fn(row[k])  # type: ignore[operator]
    with path.open("w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows)


@pytest.fixture
def rounded_run(case_study_run: Path, tmp_path: Path) -> Path:
    """The case study's run files with x and y rounded to 4 decimals (0.1 mm)."""
    run = shutil.copytree(case_study_run, tmp_path / "run")
    _rewrite(run / TRAJECTORY_FILE, {c: (lambda v: f"{float(v):.4f}") for c in ("x", "y")})
    return run


def test_decimals_and_quantum() -> None:
    assert decimals(np.array([0.1234, 1.5, 2.0])) == 4
    assert decimals(np.array([3.0, 4.0])) == 0
    assert decimals(np.random.default_rng(1).random(100)) is None
    assert quantum(np.array([0.1234, 1.5])) == pytest.approx(0.5e-4)
    assert quantum(np.random.default_rng(1).random(100)) == 0.0
    assert quantum(np.array([1.0, 2.0])) == COARSEST  # no coarser than 1 mm


def test_mascots_own_run_is_at_full_precision(case_study_run: Path) -> None:
    from mascot.run.read import load_run

    pre = Precision.of(load_run(case_study_run))
    assert pre.position == 0.0 and pre.mu == 0.0 and pre.rho == 0.0
    assert pre.time <= 0.5e-6


def test_positions_rounded_to_a_tenth_of_a_millimetre_verify_clean(rounded_run: Path) -> None:
    report = verify_run(rounded_run)
    assert report.ok, [v.format_line() for v in report.violations]
    assert report.tolerances["rounding_position"] == pytest.approx(0.5e-4)


def test_a_changed_mu_is_still_found_in_a_rounded_log(rounded_run: Path) -> None:
    state = {"done": False}

    def bump(v: str) -> str:
        if state["done"]:
            return v
        state["done"] = True
        return repr(float(v) + 1e-3)

    # the first row of formation.csv: F43's at its confirmation
    with (rounded_run / FORMATION_FILE).open() as f:
        assert len(f.readlines()) > 1
    _rewrite(rounded_run / FORMATION_FILE, {"mu": bump})
    report = verify_run(rounded_run)
    bad = report.of("log inconsistency")
    assert len(bad) == 1 and "formation.csv disagrees" in bad[0].detail
    # the two numbers printed differ (digits enough to show the difference reported)
    detail = bad[0].detail
    logged = detail.split("logged mu = ")[1].split(",")[0]
    recomputed = detail.split("recomputed mu = ")[1].split(",")[0]
    assert logged != recomputed


def test_the_tolerance_can_be_given_on_the_command_line(rounded_run: Path) -> None:
    # a run rounded coarser than the precision rule covers (1 cm) fails by default ...
    _rewrite(rounded_run / TRAJECTORY_FILE, {c: (lambda v: f"{float(v):.2f}") for c in "xy"})
    assert not verify_run(rounded_run).ok
    # ... and the user may widen the slack explicitly, stated in the report
    cmd = [sys.executable, "-m", "mascot.cli", "verify", str(rounded_run), "--json"]
    loose = ["--tolerance", "numeric=0.05", "--tolerance", "distance=0.05"]
    done = subprocess.run(cmd + loose, capture_output=True, text=True, timeout=120)
    report = json.loads(done.stdout)
    assert report["tolerances"]["numeric"] == 0.05
    bad = subprocess.run(cmd + ["--tolerance", "nosuch=1"], capture_output=True, text=True)
    assert bad.returncode == 2 and "nosuch=1" in bad.stderr


def test_tolerances_reject_negative_values() -> None:
    with pytest.raises(ValueError, match="numeric"):
        Tolerances(numeric=-1.0)
