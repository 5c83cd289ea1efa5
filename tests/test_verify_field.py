"""Field runs (issue 21 item 5): robots sampled on their own clocks, judged under a stated
clock assumption (mascot.verify.field). Built synthetically from the case study's run:
each robot's samples shifted by its own sub-period offset and thinned (every third period
missed), positions interpolated on the original path, as a field recorder would merge
them; summary.json's runtime says ``clock: field`` with its clock and age bounds."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from mascot.errors import RunDirError
from mascot.run import SUMMARY_FILE, TRAJECTORY_FILE
from mascot.verify import verify_run

from .verify_helpers import no_fsync  # noqa: F401 (autouse fixture)

DT = 0.01
OFFSETS = {"1": 0.002, "2": 0.004, "3": 0.006, "4": 0.008}  # each robot's clock phase (s)
RUNTIME = {"clock": "field", "clock_sync": 0.001, "age_bound": 3 * DT}


def make_field_run(src: Path, dst: Path, runtime: dict | None = None) -> Path:
    """A field run from a lockstep one (see the module docstring)."""
    run = shutil.copytree(src, dst)
    with (run / TRAJECTORY_FILE).open(newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    col = {c: k for k, c in enumerate(head)}
    per: dict[str, list[list[str]]] = {}
    for r in body:
        per.setdefault(r[col["agent"]], []).append(r)
    out: list[tuple[float, int, list[str]]] = []
    order = {a: k for k, a in enumerate(per)}
    for agent, rs in per.items():
        t = np.array([float(r[col["t"]]) for r in rs])
        x = np.array([float(r[col["x"]]) for r in rs])
        y = np.array([float(r[col["y"]]) for r in rs])
        o = OFFSETS[agent]
        for k, r in enumerate(rs):
            if k % 3 == 2 and 0 < k < len(rs) - 1:
                continue  # a missed period (thinned)
            tk = t[k] + (o if k > 0 else 0.0)
            new = list(r)
            new[col["t"]] = f"{tk:.6f}"
            new[col["x"]] = repr(float(np.interp(tk, t, x)))
            new[col["y"]] = repr(float(np.interp(tk, t, y)))
            out.append((tk, order[agent], new))
    out.sort(key=lambda e: (e[0], e[1]))
    with (run / TRAJECTORY_FILE).open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(head)
        w.writerows(r for _, _, r in out)
    summary = json.loads((run / SUMMARY_FILE).read_text())
    summary["runtime"] = dict(RUNTIME if runtime is None else runtime)
    (run / SUMMARY_FILE).write_text(json.dumps(summary))
    return run


@pytest.fixture
def field_run(case_study_run: Path, tmp_path: Path) -> Path:
    return make_field_run(case_study_run, tmp_path / "field")


def test_a_field_run_verifies_clean_under_its_clock_assumption(field_run: Path) -> None:
    report = verify_run(field_run)
    assert report.ok, [v.format_line() for v in report.violations]
    assert report.tolerances["field_clock_sync"] == 0.001
    claims = next(c for c in report.run_checks if c.name == "claims")
    assert any("clocks within 0.001 s" in d for d in claims.details)


def test_the_same_files_fail_under_the_lockstep_tolerances(
    case_study_run: Path, tmp_path: Path
) -> None:
    """Without ``clock: field`` the shifted, thinned samples are judged on the grid."""
    run = make_field_run(case_study_run, tmp_path / "f", runtime={"clock": "lockstep"})
    assert not verify_run(run).ok


def test_a_field_run_must_state_its_clock_bound(case_study_run: Path, tmp_path: Path) -> None:
    run = make_field_run(case_study_run, tmp_path / "f", runtime={"clock": "field"})
    with pytest.raises(RunDirError, match=r"runtime\.clock_sync"):
        verify_run(run)
    loose = {"clock": "field", "clock_sync": 1.0}
    run = make_field_run(case_study_run, tmp_path / "g", runtime=loose)
    with pytest.raises(RunDirError, match="too far apart"):
        verify_run(run)


def test_a_send_beyond_r_is_still_found_in_a_field_run(field_run: Path) -> None:
    """A robot that jumps 1 m away of its peer just before it sends: out of range."""
    events = [json.loads(line) for line in (field_run / "events.jsonl").read_text().splitlines()]
    sent = next(e for e in events if e["type"] == "request_sent")
    with (field_run / TRAJECTORY_FILE).open(newline="") as f:
        rows = list(csv.reader(f))
    k_t, k_a, k_x = rows[0].index("t"), rows[0].index("agent"), rows[0].index("x")
    for r in rows[1:]:
        if r[k_a] == sent["agent"] and abs(float(r[k_t]) - sent["t"]) < 0.05:
            r[k_x] = repr(float(r[k_x]) + 3.0)
    with (field_run / TRAJECTORY_FILE).open("w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows)
    report = verify_run(field_run)
    assert report.of("message beyond the communication radius") or any(
        "beyond" in v.what or "r =" in v.detail for v in report.violations
    )


def test_a_formation_leaving_its_funnel_is_still_found(field_run: Path) -> None:
    """The follower of F43 displaced 1 m for 0.2 s: outside the funnel even with the slack."""
    summary = json.loads((field_run / SUMMARY_FILE).read_text())
    f43 = next(q for q in summary["requests"] if q["name"] == "F43")
    t0 = f43["confirmed_at"] + 1.0
    with (field_run / TRAJECTORY_FILE).open(newline="") as f:
        rows = list(csv.reader(f))
    k_t, k_a, k_y = rows[0].index("t"), rows[0].index("agent"), rows[0].index("y")
    for r in rows[1:]:
        if r[k_a] == f43["to"] and t0 <= float(r[k_t]) <= t0 + 0.2:
            r[k_y] = repr(float(r[k_y]) + 1.0)
    with (field_run / TRAJECTORY_FILE).open("w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows)
    report = verify_run(field_run)
    assert report.of("formation error outside the funnel")
