"""A tamper suite for ``mascot verify``: doctored copies of real runs, each must be caught.

Two real runs are simulated once per session: the paper's case study and a generated
scenario (``mascot generate --agents 4 --regions 10 --seed 3 --horizon 20``, which has
services and a formation). Every tamper below is one thing a dishonest log or a faulty
recorder could do, grouped by the categories of the verification contract
(docs/verification.md):

* obligations (every confirmed round, whatever summary.json lists);
* tolerances (never read from the file judged);
* non-finite, missing and hostile input (exit 2 with one line, bounded);
* kinematics (speed cap, steps through forbidden regions);
* coverage (horizon, starts, ids, reported faults, formation.csv and modes);
* the specification (``--scenario``).

Each tamper is applied to both runs; the untampered runs verify clean. The judge of every
tamper is the *kind* of finding it must produce (``Violation.what``), chosen before the
tamper is applied; the tampers are written against the files, not against the checker.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mascot.errors import RunDirError
from mascot.run import (
    EVENTS_FILE,
    SUMMARY_FILE,
    TRAJECTORY_FILE,
    AgentTrajectory,
    FormationTrace,
    RunRecord,
    Summary,
    load_run,
    write_run,
)
from mascot.verify import EXIT_OK, EXIT_UNREADABLE, EXIT_VIOLATED, main_verify, verify_run
from mascot.verify.context import RunContext
from mascot.verify.local import forbidden_regions

from .conftest import CASE_STUDY
from .verify_helpers import no_fsync, tiny_speed_validated  # noqa: F401 (autouse fixtures)


@pytest.fixture(scope="session")
def runs(
    tmp_path_factory: pytest.TempPathFactory, case_study_run: Path
) -> dict[str, tuple[Path, Path]]:
    """``name -> (run directory, scenario file)`` of the case study (the session's run of
    it, never edited in place) and the generated run."""
    from mascot.generate import generate, to_toml
    from mascot.scenario import load_scenario
    from mascot.sim.run import write_outputs
    from mascot.sim.world import simulate

    base = tmp_path_factory.mktemp("tamper")
    gen = base / "generated.toml"
    gen.write_text(to_toml(generate(4, 10, 3, horizon=20.0)))
    write_outputs(simulate(load_scenario(gen)), base / "generated", figures=False)
    return {"case_study": (case_study_run, CASE_STUDY), "generated": (base / "generated", gen)}


RUNS = ("case_study", "generated")


# ---------------------------------------------------------------------- editing a copy


@dataclasses.dataclass
class Copy:
    """A mutable copy of a run: edit the fields, then :meth:`write`."""

    summary: dict[str, Any]
    trajectories: dict[str, AgentTrajectory]
    events: list[dict[str, Any]]
    formations: dict[str, FormationTrace]
    src: RunRecord

    @classmethod
    def of(cls, run_dir: Path) -> Copy:
        run = load_run(run_dir)
        return cls(
            summary=json.loads(json.dumps(run.summary.to_json())),
            trajectories=dict(run.trajectories),
            events=[dict(e) for e in run.events],
            formations=dict(run.formations),
            src=run,
        )

    @property
    def horizon(self) -> float:
        return float(self.summary["scenario"]["horizon"])

    def rounds(self, kind: str | None = None) -> list[dict[str, Any]]:
        return [
            q
            for q in self.summary["requests"]
            if q["confirmed_at"] is not None and (kind is None or q["kind"] == kind)
        ]

    def spec(self, name: str) -> dict[str, Any]:
        return next(q for q in self.summary["scenario"]["requests"] if q["name"] == name)

    def write(self, dst: Path) -> Path:
        self.events.sort(key=lambda e: e["t"])
        write_run(
            dst,
            RunRecord(
                run_dir=dst,
                summary=Summary.from_json(self.summary),
                trajectories=self.trajectories,
                events=tuple(self.events),
                formations=self.formations,
            ),
        )
        return dst


def _arrays(tr: AgentTrajectory) -> dict[str, np.ndarray]:
    """Writable copies of the columns (strings as objects, so that any may be written)."""
    out = {k: np.array(getattr(tr, k)) for k in ("t", "x", "y")}
    out.update({k: np.array(getattr(tr, k), dtype=object) for k in ("mode", "goal")})
    return out


def _replace(tr: AgentTrajectory, **arrays: np.ndarray) -> AgentTrajectory:
    return dataclasses.replace(tr, **arrays)


def _quiet(c: Copy, agent: str) -> int:
    """A sample index of ``agent`` in the middle of the run, navigating, far from any
    formation it takes part in."""
    tr = c.trajectories[agent]
    busy = [
        (q["confirmed_at"] - 0.5, (q["finished_at"] or c.horizon) + 0.5)
        for q in c.rounds("formation")
        if agent in (q["from"], q["to"])
    ]
    for k in range(len(tr) // 3, len(tr) - 2):
        t = float(tr.t[k])
        if tr.mode[k] == "nav" and not any(a <= t <= b for a, b in busy):
            return k
    raise AssertionError("no quiet sample")


def _reply_and_request(c: Copy, min_sent: float) -> tuple[dict[str, Any], dict[str, Any]]:
    """A reply event and the ``request_sent`` it answers, sent at ``min_sent`` s or later."""
    for e in c.events:
        if e["type"] not in ("request_confirmed", "request_denied"):
            continue
        sent = [
            s
            for s in c.events
            if s["type"] == "request_sent"
            and s["agent"] == e["peer"]
            and s["peer"] == e["agent"]
            and s.get("round") == e.get("round")
            and s["t"] <= e["t"]
        ]
        if sent and sent[-1]["t"] >= min_sent:
            return e, sent[-1]
    raise AssertionError("no answered request late enough")


# ---------------------------------------------------------------------- the tampers

Tamper = Callable[[Copy], None]


def t7_deleted_entry(c: Copy) -> None:
    """A confirmed service's summary entry and its service_done deleted."""
    q = next(q for q in c.rounds("service") if q["finished_at"] is not None)
    c.summary["requests"].remove(q)
    c.events = [
        e for e in c.events if not (e["type"] == "service_done" and e.get("round") == q["round"])
    ]


def t7_second_round_of_once(c: Copy) -> None:
    """A second round of a ``once`` request, sent and confirmed a little later."""
    q = c.rounds()[0]
    assert c.spec(q["name"]).get("trigger", "once") == "once"
    key = q["name"] + "#2"
    for e in list(c.events):
        if e["type"] in ("request_sent", "request_confirmed") and e.get("round") == q["round"]:
            c.events.append({**e, "t": round(e["t"] + 0.5, 6), "round": key})


def t7_duplicate_confirmation(c: Copy) -> None:
    """A confirmation duplicated under another round id (no request of it)."""
    e = next(e for e in c.events if e["type"] == "request_confirmed")
    c.events.append({**e, "round": f"{e['request']}#7"})


def t7_confirmed_twice(c: Copy) -> None:
    """The same round confirmed a second time, a period later."""
    e = next(e for e in c.events if e["type"] == "request_confirmed")
    c.events.append({**e, "t": round(e["t"] + 0.01, 6)})


def _late_reply(c: Copy) -> None:
    _, sent = _reply_and_request(c, 1.2)
    sent["t"] = round(sent["t"] - 1.2, 6)  # the reply now follows its request by 1.2 s more


def t8_dt_from_the_file(c: Copy) -> None:
    """summary.json's dt = 5 s to excuse a reply 1.2 s late."""
    c.summary["dt"] = 5.0
    _late_reply(c)


def t8_runtime_delay(c: Copy) -> None:
    """summary.json's runtime.delay = 100 s to excuse a reply 1.2 s late."""
    c.summary["runtime"] = {"delay": 100}
    _late_reply(c)


def t8_runtime_jitter(c: Copy) -> None:
    """summary.json's runtime.jitter = 100 s (a variable delay the run does not show: every
    reply is received one period after it is sent) to excuse a reply 1.2 s late."""
    c.summary["runtime"] = {"delay": 0.0, "jitter": 100}
    _late_reply(c)


def t10_jump(c: Copy) -> None:
    """One sample 1 m away (100 m/s against a 1 m/s cap)."""
    agent = c.src.agents[0]
    k = _quiet(c, agent)
    a = _arrays(c.trajectories[agent])
    a["x"][k] += 1.0
    c.trajectories[agent] = _replace(c.trajectories[agent], x=a["x"])


def t10_shift(c: Copy) -> None:
    """Every sample from the middle of the run on shifted by 0.2 m."""
    agent = c.src.agents[-1]
    k = _quiet(c, agent)
    a = _arrays(c.trajectories[agent])
    a["y"][k:] += 0.2
    c.trajectories[agent] = _replace(c.trajectories[agent], y=a["y"])


def t10_across_forbidden(c: Copy) -> None:
    """Two consecutive samples on either side of a region the agent's task forbids."""
    ctx = RunContext.of(c.src)
    for agent in ctx.agents:
        bad = forbidden_regions(ctx.tasks[agent], ctx.traces[agent].start, ctx.regions.names)
        if bad:
            break
    else:
        raise AssertionError("no agent with a forbidden region")
    i = ctx.regions.index(bad[0])
    (cx, cy), r = ctx.regions.centers[i], float(ctx.regions.radii[i])
    k = _quiet(c, agent)
    a = _arrays(c.trajectories[agent])
    a["x"][k], a["y"][k] = cx - r - 0.05, cy
    a["x"][k + 1], a["y"][k + 1] = cx + r + 0.05, cy
    c.trajectories[agent] = _replace(c.trajectories[agent], x=a["x"], y=a["y"])


def t11_receipt_too_early(c: Copy) -> None:
    """A requester's confirm_received moved to the very time of the confirmation: the reply
    received before the radio could deliver it (its ``o_ji`` too early)."""
    conf = next(e for e in c.events if e["type"] == "request_confirmed")
    got = next(
        e for e in c.events if e["type"] == "confirm_received" and e["round"] == conf["round"]
    )
    got["t"] = conf["t"]


def t11_truncated(c: Copy) -> None:
    """The trajectories end 2 s before the horizon."""
    for agent, tr in c.trajectories.items():
        a = _arrays(tr)
        keep = a["t"] <= c.horizon - 2.0
        c.trajectories[agent] = _replace(tr, **{k: v[keep] for k, v in a.items()})


def t11_horizon_doubled(c: Copy) -> None:
    """The horizon claims twice what was logged."""
    c.summary["scenario"]["horizon"] = 2 * c.horizon
    c.summary["horizon"] = c.summary["scenario"]["horizon"]


def t11_ids_swapped(c: Copy) -> None:
    """Two agents' ids swapped in every file but the scenario."""
    a, b = c.src.agents[0], c.src.agents[1]
    sw = {a: b, b: a}

    def s(x: Any) -> Any:
        return sw.get(x, x) if isinstance(x, str) else x

    c.trajectories = {
        s(k): dataclasses.replace(tr, agent=s(tr.agent))
        for k, tr in sorted(c.trajectories.items(), key=lambda kv: c.src.agents.index(s(kv[0])))
    }
    for e in c.events:
        e["agent"], e["peer"] = s(e["agent"]), s(e.get("peer"))
        if e.get("peer") is None:
            del e["peer"]
    for q in c.summary["requests"]:
        q["from"], q["to"] = s(q["from"]), s(q["to"])
    c.formations = {
        n: dataclasses.replace(ft, leader=s(ft.leader), follower=s(ft.follower))
        for n, ft in c.formations.items()
    }


def t11_task_violated(c: Copy) -> None:
    """A ``task_violated`` event the agent logged is dropped from nothing: added."""
    c.events.append(
        {"t": 5.0, "type": "task_violated", "agent": c.src.agents[0], "reason": "no plan"}
    )


def t11_agent_error(c: Copy) -> None:
    """An ``agent_error`` event."""
    c.events.append(
        {"t": 6.0, "type": "agent_error", "agent": c.src.agents[1], "reason": "RuntimeError: x"}
    )


def t11_bogus_formation_rows(c: Copy) -> None:
    """formation.csv rows of a formation copied to a time it did not run."""
    name, ft = next(iter(c.formations.items()))
    t = np.concatenate((ft.t, [c.horizon - 0.005]))
    c.formations[name] = dataclasses.replace(
        ft,
        t=t,
        mu=np.concatenate((ft.mu, ft.mu[-1:])),
        rho=np.concatenate((ft.rho, ft.rho[-1:])),
        h=np.concatenate((ft.h, ft.h[-1:])),
    )


def t11_missing_formation_rows(c: Copy) -> None:
    """Every other formation.csv row of a formation deleted."""
    name, ft = next(iter(c.formations.items()))
    keep = np.arange(len(ft)) % 2 == 0
    c.formations[name] = dataclasses.replace(
        ft, t=ft.t[keep], mu=ft.mu[keep], rho=ft.rho[keep], h=ft.h[keep]
    )


def t11_form_mode_without_formation(c: Copy) -> None:
    """An agent that never follows logged in mode ``form`` for 1 s."""
    followers = {q["to"] for q in c.rounds("formation")}
    agent = next(a for a in c.src.agents if a not in followers)
    a = _arrays(c.trajectories[agent])
    k = _quiet(c, agent)
    a["mode"][k : k + 100] = "form"
    a["goal"][k : k + 100] = ""
    c.trajectories[agent] = _replace(c.trajectories[agent], mode=a["mode"], goal=a["goal"])


def t11_wrong_goal(c: Copy) -> None:
    """A navigation goal that is no region of the scenario."""
    agent = c.src.agents[0]
    a = _arrays(c.trajectories[agent])
    a["goal"][_quiet(c, agent)] = "R999"
    c.trajectories[agent] = _replace(c.trajectories[agent], goal=a["goal"])


TAMPERS: dict[str, tuple[Tamper, set[str]]] = {
    # item 7: obligations
    "deleted summary entry": (t7_deleted_entry, {"log inconsistency"}),
    "second round of a once request": (
        t7_second_round_of_once,
        {"request sent when the protocol forbids it"},
    ),
    "confirmation under another round id": (
        t7_duplicate_confirmation,
        {"reply without a request"},
    ),
    "round confirmed twice": (t7_confirmed_twice, {"round confirmed twice"}),
    # item 8: tolerances
    "dt = 5 in summary.json": (
        t8_dt_from_the_file,
        {"request answered late", "run's claim about itself implausible"},
    ),
    "runtime.delay = 100": (
        t8_runtime_delay,
        {"request answered late", "run's claim about itself implausible"},
    ),
    "runtime.jitter = 100": (
        t8_runtime_jitter,
        {"request answered late", "run's claim about itself implausible"},
    ),
    # item 10: kinematics
    "1 m jump in one sample": (t10_jump, {"speed above the robot's cap"}),
    "permanent 0.2 m shift": (t10_shift, {"speed above the robot's cap"}),
    "jump across a forbidden region": (
        t10_across_forbidden,
        {"segment through forbidden region", "speed above the robot's cap"},
    ),
    # item 11: coverage, starts, ids, faults, formation.csv and modes
    "confirm_received at the confirmation": (
        t11_receipt_too_early,
        {"message received before it could arrive"},
    ),
    "trajectory ends 2 s early": (t11_truncated, {"log does not cover the horizon"}),
    "horizon doubled": (t11_horizon_doubled, {"log does not cover the horizon"}),
    "two agents' ids swapped": (
        t11_ids_swapped,
        {"trajectory does not start at the scenario's start"},
    ),
    "task_violated event": (t11_task_violated, {"agent reported its task violated"}),
    "agent_error event": (t11_agent_error, {"agent reported an error"}),
    "bogus formation.csv row": (t11_bogus_formation_rows, {"log inconsistency"}),
    "missing formation.csv rows": (t11_missing_formation_rows, {"log inconsistency"}),
    "mode form without a formation": (t11_form_mode_without_formation, {"log inconsistency"}),
    "goal that is no region": (t11_wrong_goal, {"log inconsistency"}),
}


@pytest.mark.parametrize("run_name", RUNS)
def test_untampered_runs_are_clean(run_name: str, runs: dict[str, tuple[Path, Path]]) -> None:
    run_dir, scenario = runs[run_name]
    report = verify_run(run_dir, scenario=scenario)
    assert report.ok and report.status == "pass", report.format_text()
    assert not report.pending
    assert report.run_checks[0].name == "scenario" and report.run_checks[0].status == "pass"


@pytest.mark.parametrize("run_name", RUNS)
@pytest.mark.parametrize("tamper", list(TAMPERS))
def test_tamper_is_caught(
    tamper: str, run_name: str, runs: dict[str, tuple[Path, Path]], tmp_path: Path
) -> None:
    run_dir, _ = runs[run_name]
    edit, expected = TAMPERS[tamper]
    if "formation" in tamper and not load_run(run_dir).formations:
        pytest.skip("no formation in this run")
    c = Copy.of(run_dir)
    edit(c)
    report = verify_run(c.write(tmp_path / "run"))
    found = {v.what for v in report.violations}
    assert not report.ok
    assert expected <= found, (tamper, sorted(found))


def test_every_tamper_category_is_covered() -> None:
    """At least one tamper per category of items 7, 8, 10 and 11 (9, 12 and 13 below)."""
    names = [fn.__name__ for fn, _ in TAMPERS.values()]
    for prefix in ("t7_", "t8_", "t10_", "t11_"):
        assert any(n.startswith(prefix) for n in names), prefix


# ---------------------------------------------------------------------- item 9: bad input


def _summary_edit(edit: Callable[[dict[str, Any]], None]) -> Callable[[Path], None]:
    def apply(d: Path) -> None:
        data = json.loads((d / SUMMARY_FILE).read_text())
        edit(data)
        (d / SUMMARY_FILE).write_text(json.dumps(data, allow_nan=True))

    return apply


def _first_region(data: dict[str, Any]) -> dict[str, Any]:
    region: dict[str, Any] = data["scenario"]["regions"][0]
    return region


def _first_round(data: dict[str, Any]) -> dict[str, Any]:
    return next(q for q in data["requests"] if q["finished_at"] is not None)


BAD_INPUT: dict[str, tuple[Callable[[Path], None], str]] = {
    "NaN comm_radius": (
        _summary_edit(lambda s: s["scenario"].__setitem__("comm_radius", math.nan)),
        "summary.json: not valid JSON (NaN is not a finite number)",
    ),
    "NaN region radius": (
        _summary_edit(lambda s: _first_region(s).__setitem__("radius", math.nan)),
        "summary.json: not valid JSON (NaN is not a finite number)",
    ),
    "Infinity dt": (
        _summary_edit(lambda s: s.__setitem__("dt", math.inf)),
        "summary.json: not valid JSON (Infinity is not a finite number)",
    ),
    "Infinity finished_at": (
        _summary_edit(lambda s: _first_round(s).__setitem__("finished_at", math.inf)),
        "summary.json: not valid JSON (Infinity is not a finite number)",
    ),
    "missing workspace": (
        _summary_edit(lambda s: s["scenario"].pop("workspace")),
        "summary.json: scenario: workspace: missing",
    ),
    "region radius a string": (
        _summary_edit(lambda s: _first_region(s).__setitem__("radius", "big")),
        "summary.json: scenario: regions[0].radius: expected a number, got 'big'",
    ),
    "negative comm_radius": (
        _summary_edit(lambda s: s["scenario"].__setitem__("comm_radius", -1.0)),
        "summary.json: scenario: comm_radius: expected a number > 0, got -1.0",
    ),
    "empty agent list": (
        _summary_edit(lambda s: s["scenario"].__setitem__("agents", [])),
        "summary.json: scenario: agents: expected a non-empty list of agents",
    ),
    "100,000-deep summary": (
        lambda d: (d / SUMMARY_FILE).write_text("[" * 100_000 + "]" * 100_000),
        "summary.json: not valid JSON (nested too deeply)",
    ),
    "4301-digit number": (
        lambda d: (d / SUMMARY_FILE).write_text('{"dt": ' + "9" * 4301 + "}"),
        "summary.json: not valid JSON (",
    ),
    "summary a symlink to /dev/zero": (
        lambda d: ((d / SUMMARY_FILE).unlink(), (d / SUMMARY_FILE).symlink_to("/dev/zero")),
        "summary.json: not a regular file (a device, FIFO or socket)",
    ),
    "trajectory.csv a FIFO": (
        lambda d: ((d / TRAJECTORY_FILE).unlink(), os.mkfifo(d / TRAJECTORY_FILE)),
        "trajectory.csv: not a regular file (a device, FIFO or socket)",
    ),
    "task Spot cannot parse": (
        _summary_edit(lambda s: s["scenario"]["agents"][0].__setitem__("task", "F (")),
        "summary.json: scenario: agents[0].task: Spot cannot parse 'F ('",
    ),
    "event peer a list": (
        lambda d: (d / EVENTS_FILE).write_text(
            (d / EVENTS_FILE)
            .read_text()
            .replace('"peer": "', '"peer": ["', 1)
            .replace('", "request"', '"], "request"', 1)
        ),
        "peer: expected a string, got [",
    ),
    "deep JSON event": (
        lambda d: (d / EVENTS_FILE).write_text("[" * 200_000 + "\n"),
        "events.jsonl: line 1: not valid JSON (nested too deeply)",
    ),
}


@pytest.mark.parametrize("case", list(BAD_INPUT))
def test_bad_input_is_one_line_exit_2(
    case: str, runs: dict[str, tuple[Path, Path]], tmp_path: Path
) -> None:
    d = tmp_path / "run"
    shutil.copytree(runs["case_study"][0], d)
    edit, message = BAD_INPUT[case]
    edit(d)
    with pytest.raises(RunDirError) as err:
        verify_run(d)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("case", ["summary a symlink to /dev/zero", "trajectory.csv a FIFO"])
def test_hostile_files_through_the_cli(
    case: str, runs: dict[str, tuple[Path, Path]], tmp_path: Path
) -> None:
    """The command itself: exit 2, one line on standard error, no hang (bounded)."""
    d = tmp_path / "run"
    shutil.copytree(runs["case_study"][0], d)
    BAD_INPUT[case][0](d)
    mascot = str(Path(sys.executable).parent / "mascot")
    p = subprocess.run(
        [mascot, "verify", str(d)], capture_output=True, text=True, timeout=120, check=False
    )
    assert p.returncode == EXIT_UNREADABLE
    assert len(p.stderr.strip().splitlines()) == 1 and "not a regular file" in p.stderr


def test_oversized_file_is_refused(
    runs: dict[str, tuple[Path, Path]], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import mascot.run.read as rf

    d = tmp_path / "run"
    shutil.copytree(runs["case_study"][0], d)
    monkeypatch.setattr(rf, "MAX_EVENTS_BYTES", 1000)
    with pytest.raises(RunDirError, match=r"events.jsonl: \d+ bytes, more than the limit of 1000"):
        verify_run(d)


# ---------------------------------------------------------------------- item 12: --scenario


@pytest.mark.parametrize("run_name", RUNS)
def test_scenario_changed_in_summary(
    run_name: str, runs: dict[str, tuple[Path, Path]], tmp_path: Path
) -> None:
    """A local task changed to ``true`` in summary.json: without --scenario the copy passes
    (it is self-consistent), with it the difference is a finding and the run is judged
    against the original task."""
    run_dir, scenario = runs[run_name]
    c = Copy.of(run_dir)
    agent = c.summary["scenario"]["agents"][0]
    agent["task"] = "true"
    d = c.write(tmp_path / "run")
    assert verify_run(d).ok
    report = verify_run(d, scenario=scenario)
    (v,) = report.of("summary.json's scenario differs from the scenario file")
    assert f"scenario.agents.{agent['id']}.task" in v.detail and '"true"' in v.detail
    local = report.agent(agent["id"]).check("local task")
    assert local.data["task"] != "true"
    assert main_verify(d, as_json=False, scenario=scenario) == EXIT_VIOLATED


def test_scenario_file_invalid(runs: dict[str, tuple[Path, Path]], tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("comm_radius = 'far'\n")
    with pytest.raises(RunDirError, match="bad.toml"):
        verify_run(runs["case_study"][0], scenario=bad)


# ---------------------------------------------------------------------- item 13: pending


@pytest.mark.slow
def test_repeat_requests_to_46_s_is_pending_not_violated(tmp_path: Path) -> None:
    """scenarios/repeat_requests.toml with horizon 46: rounds open at the horizon are
    pending: exit 0, and 1 with --strict."""
    from mascot.scenario import load_scenario
    from mascot.sim.run import write_outputs
    from mascot.sim.world import simulate

    src = CASE_STUDY.parent / "repeat_requests.toml"
    text = src.read_text().replace("horizon = 40.0", "horizon = 46.0")
    assert "horizon = 46.0" in text
    sc = tmp_path / "repeat46.toml"
    sc.write_text(text)
    out = tmp_path / "run"
    write_outputs(simulate(load_scenario(sc)), out, figures=False)
    report = verify_run(out, scenario=sc)
    assert report.ok and report.status == "pending", report.format_text()
    assert report.pending and all(
        v.what in ("service not finished by the end",) for v in report.pending
    )
    assert main_verify(out, as_json=False) == EXIT_OK
    assert main_verify(out, as_json=False, strict=True) == EXIT_VIOLATED


# ---------------------------------------------------------------------- no traceback

_JUNK: list[Any] = [None, "x", "", -1, 0, 1e308, -1e308, [], {}, True, [1.0], {"a": 1}, [[0, 0]]]


def _paths(obj: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for k, v in enumerate(obj[:3]):
            out += _paths(v, (*prefix, k))
    return out


@pytest.mark.parametrize("seed", range(int(os.environ.get("JUNK_SEEDS", "4"))))
def test_junk_in_summary_is_a_report_or_one_line(seed: int, tmp_path: Path) -> None:
    """Any field of summary.json or of an event replaced by junk (of any JSON type): verify
    returns a report or raises RunDirError with one line, never another exception."""
    import random

    from .verify_helpers import ev, reply, req, summary_round, tiny_run

    events = [req(0.1, "1", "2", "service", "S12"), reply(0.11, "2", "1", "service", "S12")]
    base = tiny_run(
        tmp_path / "base",
        events + [ev(0.2, "service_done", "2", peer="1", request="S12", round="S12#1")],
        requests=[summary_round("S12", "1", "2", "service", 0.1, 0.11, 0.2, task="true")],
    )
    good = json.loads((base / SUMMARY_FILE).read_text())
    lines = (base / EVENTS_FILE).read_text().splitlines()
    rng = random.Random(seed)
    for n in range(40):
        d = tmp_path / f"m{n}"
        shutil.copytree(base, d)
        if n % 4 == 3:  # an event's field
            k = rng.randrange(len(lines))
            e = json.loads(lines[k])
            e[rng.choice(sorted(e))] = rng.choice(_JUNK)
            text = "\n".join([*lines[:k], json.dumps(e), *lines[k + 1 :]]) + "\n"
            (d / EVENTS_FILE).write_text(text)
        else:  # a field of summary.json, at any depth
            data = json.loads(json.dumps(good))
            path = rng.choice(_paths(good))
            node = data
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = rng.choice(_JUNK)
            (d / SUMMARY_FILE).write_text(json.dumps(data))
        try:
            verify_run(d)
        except RunDirError as err:
            assert "\n" not in str(err), str(err)
