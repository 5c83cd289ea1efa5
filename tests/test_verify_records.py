"""mascot.verify.records and the reader's event checks: every file of a run against every
other it can be compared with (docs/verification.md, "Records").

Each test doctors a copy of a real run (the paper's case study, simulated once per
session) in one way, and the copy must be a finding (exit 1) or a named input error (exit
2, one line naming the file, the line and what is inconsistent): never a pass, never
another error's message.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from mascot.errors import RunDirError
from mascot.run import EVENTS_FILE, SUMMARY_FILE
from mascot.verify import EXIT_UNREADABLE, EXIT_VIOLATED, main_verify, verify_run
from mascot.verify.records import (
    INVALID_SCENARIO,
    PLAN_RECORDS,
    SCENARIO_DISAGREES,
    TABLE_DISAGREES,
)

from .verify_helpers import no_fsync  # noqa: F401 (autouse fixture)

Events = list[dict[str, Any]]
Summary = dict[str, Any]


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("figures"))
    return dst


def _edit_events(d: Path, edit: Callable[[Events], None]) -> None:
    p = d / EVENTS_FILE
    events = [json.loads(line) for line in p.read_text().splitlines() if line.strip()]
    edit(events)
    p.write_text("".join(json.dumps(e) + "\n" for e in events))


def _edit_summary(d: Path, edit: Callable[[Summary], None]) -> None:
    p = d / SUMMARY_FILE
    data = json.loads(p.read_text())
    edit(data)
    p.write_text(json.dumps(data, indent=2) + "\n")


def _line_of(d: Path, pred: Callable[[dict[str, Any]], bool]) -> int:
    lines = (d / EVENTS_FILE).read_text().splitlines()
    return next(k for k, line in enumerate(lines, start=1) if pred(json.loads(line)))


@pytest.fixture
def run(case_study_run: Path, tmp_path: Path) -> Path:
    """A fresh copy of the case study's run, to doctor."""
    return _copy(case_study_run, tmp_path / "run")


def test_the_real_run_agrees_with_itself(case_study_run: Path) -> None:
    report = verify_run(case_study_run)
    (records,) = [c for c in report.run_checks if c.name == "records"]
    assert records.status == "pass", records.violations


# ---------------------------------------------------------------------- events the format refuses


def _first(events: Events, type_: str) -> dict[str, Any]:
    return next(e for e in events if e["type"] == type_)


def test_event_naming_a_request_the_scenario_lacks(run: Path) -> None:
    """A confirmation renamed to a request no one defined: one line naming the file, the
    line and the request (not Spot failing on an empty task)."""

    def edit(es: Events) -> None:
        e = _first(es, "request_confirmed")
        e["request"], e["round"] = "S99", "S99#1"

    _edit_events(run, edit)
    line = _line_of(run, lambda e: e.get("request") == "S99")
    with pytest.raises(RunDirError) as err:
        verify_run(run)
    msg = str(err.value)
    assert f"{EVENTS_FILE}: line {line}: request: 'S99' is not a request" in msg, msg
    assert "\n" not in msg and "Spot" not in msg


def test_event_of_an_undefined_type(run: Path) -> None:
    def edit(es: Events) -> None:
        _first(es, "service_done")["type"] = "service_teleported"

    _edit_events(run, edit)
    line = _line_of(run, lambda e: e["type"] == "service_teleported")
    with pytest.raises(RunDirError, match=rf"line {line}: type: 'service_teleported' is not"):
        verify_run(run)


def test_event_of_the_wrong_kind_or_round(run: Path, tmp_path: Path) -> None:
    """A request's event under the other kind, or under a round of another request."""
    other = _copy(run, tmp_path / "other")

    def kind(es: Events) -> None:
        e = _first(es, "request_sent")
        e["kind"] = "formation" if e["kind"] == "service" else "service"

    def round_(es: Events) -> None:
        e = _first(es, "request_sent")
        e["round"] = "X" + e["round"]

    _edit_events(run, kind)
    _edit_events(other, round_)
    with pytest.raises(RunDirError, match=r"line \d+: kind: "):
        verify_run(run)
    with pytest.raises(RunDirError, match=r"line \d+: round: "):
        verify_run(other)


def test_an_undefined_event_exits_2_through_the_cli(run: Path) -> None:
    _edit_events(run, lambda es: _first(es, "service_done").__setitem__("type", "nope"))
    mascot = str(Path(sys.executable).parent / "mascot")
    p = subprocess.run(
        [mascot, "verify", str(run)], capture_output=True, text=True, timeout=120, check=False
    )
    assert p.returncode == EXIT_UNREADABLE
    assert len(p.stderr.strip().splitlines()) == 1 and "'nope' is not an event type" in p.stderr


# ---------------------------------------------------------------------- summary.json's tables

_OTHER = {"kind": {"service": "formation", "formation": "service"}}


def _changed(field: str, v: Any, data: Summary) -> Any:
    if field in ("sent_at", "confirmed_at", "finished_at"):
        return round(v + 0.5, 6)
    if field == "kind":
        return _OTHER["kind"][v]
    if field in ("from", "to"):
        ids = [a["id"] for a in data["scenario"]["agents"]]
        return next(a for a in ids if a != v)
    if field == "round":
        return v.split("#")[0] + "#7"
    if field == "name":
        return next(q["name"] for q in data["scenario"]["requests"] if q["name"] != v)
    return "F R1" if v != "F R1" else "F R2"  # task


@pytest.mark.parametrize(
    "field",
    ["name", "round", "from", "to", "kind", "task", "sent_at", "confirmed_at", "finished_at"],
)
def test_a_request_entry_disagreeing_in_any_field(run: Path, field: str) -> None:
    def edit(data: Summary) -> None:
        q = next(q for q in data["requests"] if q["finished_at"] is not None)
        q[field] = _changed(field, q[field], data)

    _edit_summary(run, edit)
    report = verify_run(run)
    found = {v.what for v in report.violations}
    assert not report.ok
    assert found & {TABLE_DISAGREES, "log inconsistency"}, sorted(found)
    if field in ("name", "from", "to", "kind", "task"):
        assert TABLE_DISAGREES in found, sorted(found)


def test_a_request_entry_invented(run: Path) -> None:
    """An entry for a round the events never show, with null times."""

    def edit(data: Summary) -> None:
        q = dict(data["requests"][0])
        q.update(round=q["name"] + "#9", sent_at=None, confirmed_at=None, finished_at=None)
        data["requests"].append(q)

    _edit_summary(run, edit)
    report = verify_run(run)
    assert any(v.what == TABLE_DISAGREES and "no such round" in v.detail for v in report.violations)


@pytest.mark.parametrize("field", ["initial_plan", "replans", "id"])
def test_an_agents_entry_disagreeing(run: Path, field: str) -> None:
    def edit(data: Summary) -> None:
        a = data["agents"][0]
        a[field] = {
            "initial_plan": {"prefix": ["R1"], "suffix": ["R1"]},
            "replans": -1,
            "id": data["agents"][1]["id"],
        }[field]

    _edit_summary(run, edit)
    report = verify_run(run)
    assert TABLE_DISAGREES in {v.what for v in report.violations}


def test_the_verdict_of_a_doctored_table_exits_1(run: Path) -> None:
    _edit_summary(run, lambda d: d["requests"][0].__setitem__("task", "F R1 & F R2"))
    assert main_verify(run, as_json=True) == EXIT_VIOLATED


# ---------------------------------------------------------------------- the embedded scenario


def test_an_embedded_scenario_invalid_by_the_plan_rules(run: Path) -> None:
    """A task naming a region the workspace lacks: `mascot plan` refuses such a file."""
    _edit_summary(run, lambda d: d["scenario"]["agents"][0].__setitem__("task", "F R99"))
    report = verify_run(run)
    (v,) = report.of(INVALID_SCENARIO)
    assert "agents[0].task" in v.detail and "R99" in v.detail


def test_an_embedded_scenario_disagreeing_with_the_drops(run: Path) -> None:
    """comm_radius raised above the distances of the drops the events record as out of
    range."""
    events = [json.loads(s) for s in (run / EVENTS_FILE).read_text().splitlines()]
    far = [e["distance"] for e in events if e.get("reason") == "out of range"]
    assert far
    _edit_summary(run, lambda d: d["scenario"].__setitem__("comm_radius", max(far) + 0.5))
    report = verify_run(run)
    drops = report.of(SCENARIO_DISAGREES)
    assert len(drops) == len(far) and all("out of range" in v.detail for v in drops)


# ---------------------------------------------------------------------- the plan records


def test_a_missing_plan_initial(run: Path) -> None:
    def edit(es: Events) -> None:
        es.remove(_first(es, "plan_initial"))

    _edit_events(run, edit)
    report = verify_run(run)
    assert any(v.what == PLAN_RECORDS and "no plan_initial" in v.detail for v in report.violations)


def test_every_plan_record_missing(run: Path) -> None:
    _edit_events(run, lambda es: es.__setitem__(slice(None), [e for e in es if "plan" not in e]))
    report = verify_run(run)
    assert len(report.of(PLAN_RECORDS)) == len(report.agents)


def test_a_plan_inconsistent_with_the_regions_visited(run: Path) -> None:
    """A plan_changed whose plan is none of the regions the agent then steers to."""

    def edit(es: Events) -> None:
        e = _first(es, "plan_changed")
        e["plan"] = {"prefix": [], "suffix": ["R1"]}

    _edit_events(run, edit)
    report = verify_run(run)
    assert any(
        v.what == PLAN_RECORDS and "not a region of the plan in force" in v.detail
        for v in report.violations
    )


def test_a_plan_naming_no_region(run: Path) -> None:
    def edit(es: Events) -> None:
        e = _first(es, "plan_initial")
        e["plan"] = {"prefix": e["plan"]["prefix"] + ["R99"], "suffix": e["plan"]["suffix"]}

    _edit_events(run, edit)
    report = verify_run(run)
    assert any(v.what == PLAN_RECORDS and "R99" in v.detail for v in report.violations)
