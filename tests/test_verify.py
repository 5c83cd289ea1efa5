"""mascot.verify on the real case study (Section V): the clean run and tampered copies.

The case study is simulated once per session, in process, and written to disk; every test
works from the written files alone. Each tampering changes one thing a real fault or a
dishonest log could produce, and must be caught by the right check with the right amount.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mascot.errors import RunDirError
from mascot.run import AgentTrajectory, RunRecord, Summary, load_run, write_run
from mascot.verify import EXIT_OK, EXIT_VIOLATED, Report, main_verify, verify_run
from mascot.verify.context import RunContext
from mascot.verify.formations import performance
from mascot.verify.replies import STALE_GOALS


@pytest.fixture(scope="session")
def case_run(case_study_run: Path) -> Path:
    """The case study of Section V, simulated once per session and written (no figures);
    the tests only read it (tampered copies go elsewhere)."""
    return case_study_run


@pytest.fixture(scope="session")
def clean_report(case_run: Path) -> Report:
    return verify_run(case_run)


@pytest.fixture(scope="session")
def ctx(case_run: Path) -> RunContext:
    return RunContext.of(load_run(case_run))


def _round(run: RunRecord, name: str) -> dict[str, Any]:
    return next(q for q in run.requests if q["name"] == name)


def _with(traj: AgentTrajectory, k: int, x: float, y: float) -> AgentTrajectory:
    """``traj`` with sample ``k`` moved to ``(x, y)``."""
    xs, ys = np.array(traj.x), np.array(traj.y)
    xs[k], ys[k] = x, y
    return dataclasses.replace(traj, x=xs, y=ys)


def _tamper(
    src: Path,
    dst: Path,
    *,
    trajectories: Callable[[dict[str, AgentTrajectory]], None] | None = None,
    events: Callable[[list[dict[str, Any]]], None] | None = None,
    summary: Callable[[dict[str, Any]], None] | None = None,
) -> Path:
    """A copy of the run in ``dst`` with the edits applied (events are re-sorted by t)."""
    run = load_run(src)
    trajs = dict(run.trajectories)
    evs = [dict(e) for e in run.events]
    summ = json.loads(json.dumps(run.summary.to_json()))
    if trajectories:
        trajectories(trajs)
    if events:
        events(evs)
        evs.sort(key=lambda e: e["t"])
    if summary:
        summary(summ)
    write_run(
        dst,
        dataclasses.replace(
            run, trajectories=trajs, events=tuple(evs), summary=Summary.from_json(summ)
        ),
    )
    return dst


def _quiet_sample(
    ctx: RunContext, agent: str, t_lo: float, t_hi: float, busy: list[tuple[float, float]]
) -> int:
    """A sample of ``agent`` in ``[t_lo, t_hi]``, in free space with 0.3 s of free space around
    it, away from its events and from the given busy intervals."""
    tr = ctx.run.trajectories[agent]
    lab = ctx.traces[agent].labels
    ev_t = np.array([e["t"] for e in ctx.run.events if agent in (e["agent"], e.get("peer"))])
    for k in np.flatnonzero((tr.t >= t_lo) & (tr.t <= t_hi)):
        t = tr.t[k]
        if any(a - 0.05 <= t <= b + 0.05 for a, b in busy):
            continue
        if (lab[max(k - 30, 0) : k + 30] != -1).any():
            continue
        if ev_t.size and np.min(np.abs(ev_t - t)) < 0.05:
            continue
        return int(k)
    raise AssertionError(f"no quiet sample of agent {agent} in [{t_lo}, {t_hi}]")


def _kinds(report: Report) -> set[str]:
    return {v.what for v in report.violations}


@pytest.fixture(autouse=True)
def _no_fsync(monkeypatch: pytest.MonkeyPatch) -> None:
    """The test runs are scratch copies: skip the writers' fsync (durability is tested in
    test_run.py), which dominates the time of a tampered copy on a busy disk."""
    monkeypatch.setattr(os, "fsync", lambda fd: None)


# ---------------------------------------------------------------------------- clean run


def test_case_study_verifies_clean(
    case_run: Path, clean_report: Report, capsys: pytest.CaptureFixture[str]
) -> None:
    assert clean_report.ok, clean_report.format_text()
    assert clean_report.violations == []
    assert [a.agent for a in clean_report.agents] == ["1", "2", "3", "4"]
    names = {c.name for a in clean_report.agents for c in a.checks}
    # the six contingent tasks of Section V, each judged
    for key in ("S12#1", "S13#1", "S31#1"):
        assert f"service {key}" in names
    for key in ("F43#1", "F24#1", "F31#1"):
        assert f"formation {key}" in names
    assert main_verify(case_run, as_json=False) == EXIT_OK
    text = capsys.readouterr().out
    assert "OK" in text.splitlines()[0] and "agent 4" in text


def test_clean_json_is_one_object(case_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main_verify(case_run, as_json=True) == EXIT_OK
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    data = json.loads(out)
    assert data["ok"] is True and data["violations"] == []
    assert {a["agent"] for a in data["agents"]} == {"1", "2", "3", "4"}


def test_clean_facts(clean_report: Report) -> None:
    """What the clean run's report says agrees with the paper's case study."""
    a2 = clean_report.agent("2").check("local task")
    a3 = clean_report.agent("3").check("local task")
    assert a2.data["forbidden_regions"] == ["R0"] and a3.data["forbidden_regions"] == ["R0"]
    assert clean_report.agent("1").check("local task").data["forbidden_regions"] == []
    # GF conjuncts are pending on a finite run, with a completion count
    a4 = clean_report.agent("4").check("local task")
    assert a4.status == "pending"
    assert set(a4.data["recurrence_counts"]) == {"GFR3", "GFR4"}
    assert all(n >= 1 for n in a4.data["recurrence_counts"].values())
    for a in clean_report.agents:
        for c in a.checks:
            if c.name.startswith("formation "):
                assert 0.0 < c.data["max_mu_over_rho"] < 1.0
                assert c.data["met_at"] == pytest.approx(c.data["release"], abs=0.011)


# ---------------------------------------------------------------------------- bad input


def test_unreadable_run_dir(tmp_path: Path, case_run: Path) -> None:
    with pytest.raises(RunDirError, match="no such directory"):
        verify_run(tmp_path / "missing")
    broken = tmp_path / "broken"
    shutil.copytree(case_run, broken)
    (broken / "events.jsonl").write_text('{"t": 0.0, "type": "x"\n', encoding="utf-8")
    with pytest.raises(RunDirError, match="events.jsonl: line 1"):
        verify_run(broken)
    with pytest.raises(RunDirError):
        main_verify(broken, as_json=True)
    gone = tmp_path / "gone"
    shutil.copytree(case_run, gone)
    (gone / "summary.json").unlink()
    with pytest.raises(RunDirError, match="summary.json: file not found"):
        verify_run(gone)


def test_summary_without_needed_parameters(tmp_path: Path, case_run: Path) -> None:
    def drop(s: dict[str, Any]) -> None:
        del s["scenario"]["comm_radius"]

    run = _tamper(case_run, tmp_path / "run", summary=drop)
    with pytest.raises(RunDirError, match="comm_radius"):
        verify_run(run)


# ---------------------------------------------------------------------------- tampering


def test_sample_in_forbidden_region(tmp_path: Path, case_run: Path, ctx: RunContext) -> None:
    """One sample of agent 3 (task ... & G !R0) moved 0.1 m from R0's centre (radius 0.35)."""
    run = ctx.run
    busy = [(q["confirmed_at"], q["finished_at"]) for q in run.requests if q["kind"] == "formation"]
    k = _quiet_sample(ctx, "3", 5.0, 20.0, busy)
    t = float(run.trajectories["3"].t[k])

    def move(trajs: dict[str, AgentTrajectory]) -> None:
        trajs["3"] = _with(trajs["3"], k, 2.1, 2.0)

    report = verify_run(_tamper(case_run, tmp_path / "run", trajectories=move))
    assert not report.ok
    # the moved sample is also a jump of about 0.8 m in one period, there and back
    assert _kinds(report) == {"sample in forbidden region", "speed above the robot's cap"}
    (v,) = report.of("sample in forbidden region")
    assert (v.agent, v.t) == ("3", pytest.approx(t))
    assert v.amount == pytest.approx(0.35 - 0.1)
    assert "R0" in v.detail and "1 sample" in v.detail
    assert report.agent("3").check("local task").status == "fail"
    # one sample is below the dwell time: the trace, hence the task's verdict, is unchanged
    assert "pending" in report.agent("3").check("local task").summary
    assert v.format_line().startswith(
        f"agent 3  t = {t:.3f} s  sample in forbidden region  by 0.25"
    )


def test_formation_error_spike(tmp_path: Path, case_run: Path, ctx: RunContext) -> None:
    """A follower sample of F31 (follower 1, leader 3) pushed off its offset: mu = 4 rho(t)."""
    run = ctx.run
    q = _round(run, "F31")
    k = _quiet_sample(ctx, "1", q["confirmed_at"] + 2.5, q["finished_at"] - 0.3, [])
    tr = run.trajectories["1"]
    t = float(tr.t[k])
    spec = ctx.specs["F31"]
    rho = float(
        performance(np.array([t]), q["confirmed_at"], spec["rho0"], spec["rho_inf"], spec["rate"])[
            0
        ]
    )
    lx, ly = ctx.position("3", t)
    # follower placed so that e = p_3 - p_1 - c is (2 sqrt(rho), 0): mu / rho = 4
    ex = 2.0 * np.sqrt(rho)
    fx, fy = lx - spec["offset"][0] - ex, ly - spec["offset"][1]

    def move(trajs: dict[str, AgentTrajectory]) -> None:
        trajs["1"] = _with(trajs["1"], k, fx, fy)

    report = verify_run(_tamper(case_run, tmp_path / "run", trajectories=move))
    spikes = report.of("formation error outside the funnel")
    assert len(spikes) == 1
    (v,) = spikes
    assert (v.agent, v.t) == ("3", pytest.approx(t))
    assert v.amount == pytest.approx(4.0, rel=1e-6)
    assert "F31#1" in v.detail and "follower 1" in v.detail
    # formation.csv still holds the simulator's mu: the disagreement is reported apart
    assert _kinds(report) == {"formation error outside the funnel", "log inconsistency"}
    (inc,) = report.of("log inconsistency")
    assert "formation.csv" in inc.detail and inc.t == pytest.approx(t)
    check = report.agent("3").check("formation F31#1")
    assert check.status == "fail" and check.data["max_mu_over_rho"] == pytest.approx(v.amount)


def test_service_finish_reported_too_early(tmp_path: Path, case_run: Path) -> None:
    """S31 (served by agent 1) reported finished 3 s before its trace meets F(R1 & F R2)."""
    run = load_run(case_run)
    q = _round(run, "S31")
    real = q["finished_at"]
    fake = round(real - 3.0, 2)

    def summ(s: dict[str, Any]) -> None:
        _round_of(s, "S31")["finished_at"] = fake

    def evs(es: list[dict[str, Any]]) -> None:
        for e in es:
            if e["type"] in ("service_done", "message_dropped") and e.get("request") == "S31":
                e["t"] = fake

    report = verify_run(_tamper(case_run, tmp_path / "run", summary=summ, events=evs))
    early = report.of("service finish reported before the trace allows")
    assert len(early) == 1
    (v,) = early
    assert (v.agent, v.t) == ("1", pytest.approx(fake))
    assert v.amount == pytest.approx(3.0, abs=1e-6)
    assert "S31#1" in v.detail and "summary finished_at and service_done event" in v.detail
    assert report.agent("1").check("service S31#1").status == "fail"


def _round_of(summary: dict[str, Any], name: str) -> dict[str, Any]:
    return next(q for q in summary["requests"] if q["name"] == name)


def test_service_finish_reported_early_in_summary_only(tmp_path: Path, case_run: Path) -> None:
    """Only summary.json lies: the check catches it and the consistency check names the file."""

    def summ(s: dict[str, Any]) -> None:
        _round_of(s, "S12")["finished_at"] -= 1.0

    report = verify_run(_tamper(case_run, tmp_path / "run", summary=summ))
    (v,) = report.of("service finish reported before the trace allows")
    assert v.agent == "2" and v.amount == pytest.approx(1.0, abs=1e-6)
    assert "summary finished_at" in v.detail
    (inc,) = report.of("log inconsistency")
    assert "S12#1.finished_at" in inc.detail


def test_request_sent_beyond_radius(tmp_path: Path, case_run: Path, ctx: RunContext) -> None:
    """A request_sent from agent 1 to agent 2 logged while they are 1.5 m apart."""
    tr1 = ctx.run.trajectories["1"]
    d = np.array([ctx.distance("1", "2", t) for t in tr1.t[::5]])
    k = int(np.argmin(np.abs(d - 1.5)))
    t = float(tr1.t[::5][k])
    dist = float(d[k])
    assert abs(dist - 1.5) < 0.02

    def add(es: list[dict[str, Any]]) -> None:
        es.append(
            {
                "t": t,
                "type": "request_sent",
                "agent": "1",
                "peer": "2",
                "request": "S12",
                "round": "S12#9",
                "kind": "service",
                "distance": dist,
            }
        )

    report = verify_run(_tamper(case_run, tmp_path / "run", events=add))
    beyond = report.of("message beyond the communication radius")
    assert len(beyond) == 1
    (v,) = beyond
    assert (v.agent, v.t) == ("1", pytest.approx(t))
    assert v.amount == pytest.approx(dist - 1.0)
    assert "request of S12#9 (request_sent) from 1 to 2" in v.detail
    assert report.agent("1").check("messages").status == "fail"
    # the receiver never answered it either (it was never delivered); and the round is a
    # second one of a `once` request that summary.json does not list
    assert _kinds(report) <= {
        "message beyond the communication radius",
        "request not answered",
        "request sent when the protocol forbids it",
        "log inconsistency",
    }
    assert any(
        "allows one" in v.detail for v in report.of("request sent when the protocol forbids it")
    )


def test_release_before_leader_task_met(tmp_path: Path, case_run: Path) -> None:
    """F43's release (leader 4, task F R3) logged 1.5 s before agent 4 enters R3."""
    run = load_run(case_run)
    q = _round(run, "F43")
    fake = round(q["finished_at"] - 1.5, 2)

    def summ(s: dict[str, Any]) -> None:
        _round_of(s, "F43")["finished_at"] = fake

    def evs(es: list[dict[str, Any]]) -> None:
        for e in es:
            if e["type"] in ("formation_done", "release_sent") and e.get("request") == "F43":
                e["t"] = fake
            if e["type"] == "release_received" and e.get("request") == "F43":
                e["t"] = round(fake + 0.01, 2)

    report = verify_run(_tamper(case_run, tmp_path / "run", summary=summ, events=evs))
    (v,) = report.of("release before the formation task was met")
    assert (v.agent, v.t) == ("4", pytest.approx(fake))
    assert v.amount == pytest.approx(1.5, abs=0.011)
    assert "F43#1" in v.detail and "verdict pending at the release" in v.detail
    assert report.agent("4").check("formation F43#1").status == "fail"
    assert main_verify(tmp_path / "run", as_json=False) == EXIT_VIOLATED


def test_confirm_while_following(tmp_path: Path, case_run: Path) -> None:
    """Agent 3 (following F43 until 4.81 s) confirming S13 at 1.56 s instead of denying."""

    def evs(es: list[dict[str, Any]]) -> None:
        e = next(e for e in es if e["type"] == "request_denied" and e["agent"] == "3")
        e["type"] = "request_confirmed"
        e.pop("reason")

    report = verify_run(_tamper(case_run, tmp_path / "run", events=evs))
    (v,) = report.of("request confirmed while in a formation")
    assert v.agent == "3" and "follows formation F43#1 of 4" in v.detail


def test_a_formation_denied_as_older_than_the_leaders_confirmation(
    tmp_path: Path, case_run: Path
) -> None:
    """Agent 1 denies F31 (sent by 3 at 8.49 s) at 8.50 s. Stated as the follower's rule
    for stale goals (its S13 confirmed by 3 after F31 was sent; 3 confirmed it at 8.50 s),
    the denial holds; with 3's confirmation moved before the send, it does not."""

    def stale(es: list[dict[str, Any]]) -> None:
        e = next(e for e in es if e["type"] == "request_denied" and e.get("request") == "F31")
        e["reason"] = f"its own service request S13#1 was {STALE_GOALS}"

    report = verify_run(_tamper(case_run, tmp_path / "ok", events=stale))
    assert not report.of("request denied while free"), report.format_text()

    def before(es: list[dict[str, Any]]) -> None:
        stale(es)
        sent = next(e for e in es if e["type"] == "request_sent" and e.get("request") == "F31")
        e = next(
            e
            for e in es
            if e["type"] == "request_confirmed" and e["agent"] == "3" and e.get("request") == "S13"
        )
        e["t"] = round(sent["t"] - 0.01, 2)

    report = verify_run(_tamper(case_run, tmp_path / "bad", events=before))
    (v,) = report.of("request denied while free")
    assert v.agent == "1" and "3 confirmed none between the request and the denial" in v.detail


def test_text_report_lists_each_violation_on_one_line(tmp_path: Path, case_run: Path) -> None:
    def summ(s: dict[str, Any]) -> None:
        _round_of(s, "S13")["finished_at"] -= 2.0

    report = verify_run(_tamper(case_run, tmp_path / "run", summary=summ))
    text = report.format_text()
    lines = text.splitlines()
    assert "violation(s)" in lines[0]
    idx = lines.index("violations:")
    assert len(lines) - idx - 1 == len(report.violations)
    for v, line in zip(report.violations, lines[idx + 1 :], strict=True):
        assert line.strip() == v.format_line()
        assert f"agent {v.agent}" in line and f"t = {v.t:.3f} s" in line and v.what in line
    data = report.to_dict()
    assert json.loads(json.dumps(data)) == data
    assert data["ok"] is False and len(data["violations"]) == len(report.violations)


def test_request_of_an_unknown_agent(tmp_path: Path, case_run: Path) -> None:
    def summ(s: dict[str, Any]) -> None:
        _round_of(s, "S12")["to"] = "9"

    with pytest.raises(RunDirError, match=r"requests\[\d\]\.to: '9' is not an agent"):
        verify_run(_tamper(case_run, tmp_path / "run", summary=summ))
