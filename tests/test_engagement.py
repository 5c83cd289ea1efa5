"""The exclusive reading of Section IV-C on the case study, and the leader's receipt of a
confirmation (confirm_received) as the t_0 of Eq. (9), judged from the files."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from mascot.scenario import parse_scenario
from mascot.verify import verify_run

from .conftest import two_agents

ROOT = Path(__file__).resolve().parents[1]
#: Section V-B's order of confirmations; S12 and S31 are confirmed together (0.6 s).
PAPER_ORDER = [{"F43"}, {"S12", "S31"}, {"S13"}, {"F24"}, {"F31"}]


@pytest.fixture(scope="module")
def exclusive_run(case_study_exclusive_run):
    return case_study_exclusive_run


def _requests(run: Path) -> dict[str, dict]:
    return {r["name"]: r for r in json.loads((run / "summary.json").read_text())["requests"]}


def _events(run: Path) -> list[dict]:
    return [json.loads(x) for x in (run / "events.jsonl").read_text().splitlines()]


@pytest.mark.slow
def test_exclusive_reading_reproduces_the_papers_order_of_confirmations(exclusive_run):
    reqs = _requests(exclusive_run)
    assert all(r["confirmed_at"] is not None for r in reqs.values()), reqs
    order = sorted(reqs, key=lambda n: reqs[n]["confirmed_at"])
    groups, k = [], 0
    for g in PAPER_ORDER:
        groups.append(set(order[k : k + len(g)]))
        k += len(g)
    assert groups == PAPER_ORDER, order
    assert verify_run(exclusive_run).ok


@pytest.mark.slow
def test_exclusive_f31_finishes_at_once_because_r3_is_already_in_pi5(exclusive_run):
    """Definitions 4-5: a formation task met by the region the leader is in finishes when
    it is confirmed; the paper's F31 interval 14.8 -> 17.1 s contradicts that."""
    f31 = _requests(exclusive_run)["F31"]
    assert f31["finished_at"] - f31["confirmed_at"] <= 0.02 + 1e-9
    enters = [
        e for e in _events(exclusive_run) if e["agent"] == "3" and e["type"] == "region_enter"
    ]
    last = [e["region"] for e in enters if e["t"] <= f31["confirmed_at"]][-1]
    assert last == "R5"


@pytest.mark.slow
def test_exclusive_agent_never_takes_two_engagements(exclusive_run):
    """From the files: no agent confirms a request while it serves, follows or leads."""
    busy: dict[str, set[str]] = {}
    for e in _events(exclusive_run):
        a = e["agent"]
        if e["type"] == "request_confirmed":
            assert not busy.get(a), (e, busy.get(a))
            busy.setdefault(a, set()).add(e["round"])
        elif e["type"] == "confirm_received" and e["kind"] == "formation":
            busy.setdefault(a, set()).add(e["round"])
        elif e["type"] in ("service_done", "release_received", "formation_done"):
            busy.get(a, set()).discard(e["round"])


def test_literal_case_study_confirms_s13_then_f31_which_crossed_it(case_study_run):
    """R1's S13 and R3's F31 cross: R3 confirms S13, R1 denies F31 while its S13 is in
    flight (docs/control.md 9.11) and confirms it at a later retry."""
    reqs = _requests(case_study_run)
    s13 = reqs["S13"]["confirmed_at"]
    assert s13 < reqs["F31"]["confirmed_at"]
    crossed = [
        e
        for e in _events(case_study_run)
        if e["type"] == "request_denied" and e["request"] == "F31" and e["t"] == s13
    ]
    assert [e["reason"] for e in crossed] == ["awaiting the reply to its own service request S13#1"]


def test_every_confirmation_is_received_by_its_requester(case_study_run):
    ev = _events(case_study_run)
    confirmed = {e["round"]: e for e in ev if e["type"] == "request_confirmed"}
    received = {e["round"]: e for e in ev if e["type"] == "confirm_received"}
    assert set(received) == set(confirmed)
    for key, c in confirmed.items():
        r = received[key]
        assert r["agent"] == c["peer"] and r["peer"] == c["agent"]
        assert r["t"] > c["t"]  # one period later in the simulator


def test_a_tampered_receipt_time_is_caught(case_study_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(case_study_run, run)
    lines = (run / "events.jsonl").read_text().splitlines()
    out = []
    for line in lines:
        e = json.loads(line)
        if e["type"] == "confirm_received" and e["round"] == "F43#1":
            e["t"] = 0.5  # before the follower confirmed (0.75 s)
        out.append(json.dumps(e))
    out.sort(key=lambda x: json.loads(x)["t"])
    (run / "events.jsonl").write_text("\n".join(out) + "\n")
    report = verify_run(run)
    assert any(v.what == "confirmation received out of order" for v in report.violations)


def test_engagement_must_be_a_known_reading():
    from mascot.errors import ScenarioError

    with pytest.raises(ScenarioError) as e:
        parse_scenario(two_agents(engagement="sometimes"))
    assert "engagement" in str(e.value)
