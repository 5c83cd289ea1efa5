"""A field team run in memory (no processes, no sockets: each robot's loop, its sim port
on a shared fake clock, broadcasts and messages handed over between periods), its
journals, and their merge: journals -> RunRecord -> files -> load_run equal. Also the
sim port against the robot models of control/robots."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mascot.agent import Velocity, agent_from_scenario
from mascot.control.robots import SingleIntegrator, Unicycle
from mascot.errors import RunDirError
from mascot.field.journal import FieldJournal, JournalData, read_journal
from mascot.field.loop import RobotLoop
from mascot.field.merge import FIELD_CLOCK, merge_journals
from mascot.field.ports import RobotPort, SimPort, port_factory
from mascot.run.read import load_run
from mascot.run.write import write_run
from mascot.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "scenarios" / "paper_case_study.toml"
UNICYCLE = ROOT / "scenarios" / "paper_case_study_unicycle.toml"


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def run_in_memory(
    sc, journal_dir: Path, horizon: float, silent: tuple[str, str, int] | None = None
) -> list[Path]:
    """Every robot of ``sc`` stepped period by period on one fake clock; what one robot
    broadcasts or sends in period k reaches the others before period k + 1. ``silent``
    ``(speaker, listener, k0)``: from period k0 on nothing of the speaker reaches the
    listener (a link that went down one way)."""
    clock = Clock()
    dt = sc.controller.dt
    ids = [a.id for a in sc.agents]
    ports = {a.id: SimPort(a, clock, dt) for a in sc.agents}
    loops = {i: RobotLoop(sc, i, agent_from_scenario(sc, i)) for i in ids}
    paths = {i: journal_dir / f"{i}.jsonl" for i in ids}
    journals = {i: FieldJournal(paths[i], i) for i in ids}
    for i in ids:
        head = {"run": "mem", "agent": i, "field": 1, "dt": dt, "max_age": 3 * dt}
        journals[i].open(head, keep=False)
    for k in range(int(round(horizon / dt)) + 1):
        clock.now = k * dt
        outs = {}
        for i in ids:
            pose = ports[i].read()
            out = loops[i].period(k, k * dt, pose)
            ports[i].command(out.result.control)
            journals[i].append(out.entry)
            outs[i] = (out, pose)
        for i, (out, pose) in outs.items():
            cut = silent is not None and silent[0] == i and k >= silent[2]
            for j in ids:
                if j != i and not (cut and silent is not None and j == silent[1]):
                    loops[j].hear_pose(out.pose)
            for m in out.result.outbox:
                if not (cut and silent is not None and m.receiver == silent[1]):
                    loops[m.receiver].hear_message(m, pose.body)
    for i in ids:
        journals[i].append({"end": {"late": 0, "missed": 0}})
        journals[i].close()
    return [paths[i] for i in ids]


@pytest.fixture(scope="module")
def case():
    return load_scenario(CASE)


@pytest.fixture(scope="module")
def field_run(case, tmp_path_factory):
    d = tmp_path_factory.mktemp("field")
    paths = run_in_memory(case, d, case.horizon)
    return paths, merge_journals(case, [read_journal(p) for p in paths])


def test_the_in_memory_team_does_every_request(field_run):
    _, record = field_run
    for r in record.requests:
        assert r["sent_at"] is not None, r["name"]
        assert r["confirmed_at"] is not None, r["name"]
        assert r["finished_at"] is not None, r["name"]


def test_merged_record_round_trips_through_the_files(field_run, tmp_path):
    _, record = field_run
    write_run(tmp_path, record)
    again = load_run(tmp_path)
    assert again.trajectory_rows() == record.trajectory_rows()
    assert again.formation_rows() == record.formation_rows()
    assert again.events == record.events
    assert again.summary == record.summary


def test_the_summary_states_the_field_clock(field_run, case):
    _, record = field_run
    rt = record.summary.runtime
    assert rt is not None and rt["clock"] == FIELD_CLOCK
    assert rt["age_bound"] == pytest.approx(3 * case.controller.dt)
    assert rt["clock_sync"] == 0.0
    assert set(rt["robots"]) == {"1", "2", "3", "4"}
    assert rt["late_periods"] == 0


def test_the_summary_states_each_robots_stamp_offset(field_run, case):
    """``max_stamp_offset_s``: the largest distance between a pose's stamp and its period
    time (0 on the fake clock); a robot whose port stamped one pose 2.5 ms into its period
    (and one 1.2 ms before the next) states 2.5 ms, rounded up to the microsecond, and
    verify widens its time slack by it (test_verify_field)."""
    paths, record = field_run
    assert {a: r["max_stamp_offset_s"] for a, r in record.summary.runtime["robots"].items()} == {
        a: 0.0 for a in ("1", "2", "3", "4")
    }
    data = [read_journal(p) for p in paths]
    late = data[1].entries
    late[40] = {**late[40], "pose": {**late[40]["pose"], "t": late[40]["obs"]["t"] + 0.0025}}
    late[41] = {**late[41], "pose": {**late[41]["pose"], "t": late[41]["obs"]["t"] - 0.0012}}
    robots = merge_journals(case, data).summary.runtime["robots"]
    assert robots["2"]["max_stamp_offset_s"] == 0.0025
    assert robots["1"]["max_stamp_offset_s"] == 0.0


def test_the_merge_is_the_union_of_the_journals(field_run):
    paths, record = field_run
    total_rows = 0
    total_events = 0
    for p in paths:
        data = read_journal(p)
        total_rows += len(data.entries)
        total_events += sum(len(e["events"]) for e in data.entries)
    assert sum(len(t) for t in record.trajectories.values()) == total_rows
    assert len(record.events) == total_events
    assert all(len(f) for f in record.formations.values())  # every formation has rows


def test_a_torn_last_line_is_left_out(field_run, tmp_path, case):
    paths, _ = field_run
    torn = tmp_path / "1.jsonl"
    text = paths[0].read_text()
    torn.write_text(text + '{"k": 99999, "po')
    assert len(read_journal(torn).entries) == len(read_journal(paths[0]).entries)


def test_bad_journals_are_one_line_errors(field_run, tmp_path, case):
    paths, _ = field_run
    (tmp_path / "x.jsonl").write_text('{"run": "x"}\n')
    with pytest.raises(RunDirError, match="not the head of a field journal"):
        read_journal(tmp_path / "x.jsonl")
    one = read_journal(paths[0])
    bent = dict(one.entries[5], mode="formation" if one.entries[5]["mode"] != "formation" else "x")
    other = JournalData(one.head, [bent], {})
    with pytest.raises(RunDirError, match="two journals of robot 1 disagree at period 5"):
        merge_journals(case, [one, other])
    foreign = JournalData(dict(one.head, run="another"), one.entries[:3], {})
    with pytest.raises(RunDirError, match="cannot be one journal"):
        merge_journals(case, [one, foreign])


def test_copies_of_a_journal_with_gaps_merge_to_the_whole(field_run, case):
    """What a recorder heard (with a gap where it was cut off) and what the robot kept
    (with its own gap, e.g. a lost tail) are one journal: their union."""
    paths, record = field_run
    datas = [read_journal(p) for p in paths]
    one = datas[0]
    n = len(one.entries)
    heard = JournalData(one.head, one.entries[: n // 3] + one.entries[n // 2 :], one.end)
    kept = JournalData(one.head, one.entries[: 2 * n // 3], {})
    again = merge_journals(case, [heard, kept, *datas[1:]])
    assert again.trajectory_rows() == record.trajectory_rows()
    assert again.events == record.events
    assert again.summary == record.summary
    alone = merge_journals(case, [heard, *datas[1:]])
    assert len(alone.trajectories["1"]) < len(record.trajectories["1"])


def test_a_restart_replays_the_journal_to_the_same_state(field_run, case):
    paths, _ = field_run
    j = FieldJournal(paths[2], "3")
    replayed = list(j.replay("mem"))
    assert replayed and replayed[0][0] == 0
    fresh = RobotLoop(case, "3", agent_from_scenario(case, "3"))
    for _, obs, entry in replayed[:1200]:
        res = fresh.step(obs)
        assert res.mode == entry["mode"] and res.goal == entry["goal"]
        assert [m.msg_id for m in res.outbox] == [m["msg_id"] for m in entry["sent"]]
    assert list(j.replay("another run")) == []


# ----------------------------------------------------------------- the sim port


def test_the_sim_port_integrates_the_robot_model():
    sc = load_scenario(UNICYCLE)
    spec = sc.agents[0]
    clock = Clock()
    port = SimPort(spec, clock, 0.01)
    model = spec.robot.robot_model()
    assert isinstance(model, Unicycle)
    state = spec.robot.initial_state(spec.start)
    u = (0.3, -0.2)
    port.command(Velocity(u))
    for k in range(1, 51):
        state = model.step(state, u, 0.01).state
        clock.now = k * 0.01
    p = port.read()
    assert p.t == pytest.approx(0.5)
    assert p.body == pytest.approx(state[:2], abs=1e-9)
    assert p.theta == pytest.approx(state[2], abs=1e-9)
    assert p.point == pytest.approx(model.control_point(state), abs=1e-9)
    port.stop()
    clock.now = 1.0
    assert port.read().body == pytest.approx(state[:2], abs=1e-9)  # stopped: holds still


def test_the_sim_port_of_a_single_integrator_holds_the_command(case):
    spec = case.agents[0]
    clock = Clock()
    port = SimPort(spec, clock, 0.01)
    assert isinstance(spec.robot.robot_model(), SingleIntegrator)
    port.command(Velocity((0.5, 0.0)))
    clock.now = 0.1
    p = port.read()
    assert p.body == pytest.approx((spec.start[0] + 0.05, spec.start[1]))
    assert p.theta is None and p.point == p.body
    assert isinstance(port, RobotPort)


def test_a_port_is_named_on_the_command_line():
    assert port_factory("sim") is not None
    assert port_factory("mascot.field.ports:SimPort") is SimPort
    from mascot.errors import MascotError

    for bad in ("ros", "mascot.nope:X", "mascot.field.ports:Nope"):
        with pytest.raises(MascotError, match="--port"):
            port_factory(bad)
    assert math.isfinite(0.0)


def test_a_damaged_period_is_a_one_line_error(field_run, tmp_path, case):
    paths, _ = field_run
    lines = paths[1].read_text().splitlines()
    lines[5] = lines[5].replace('"mode"', '"mood"')
    bad = tmp_path / "robot-2.jsonl"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(RunDirError, match=r"journal of robot 2: period 4: unreadable \(KeyError"):
        merge_journals(case, [read_journal(bad)])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_case_study_unicycle", "paper_case_study_exclusive"])
def test_the_other_case_studies_run_as_field_teams_and_verify(name, tmp_path):
    """The unicycle and exclusive case studies as field teams (loops, sim ports and
    journals; a fake clock): every request finishes, the merged run verifies clean under
    its field clock, and every funnel holds (max mu / rho < 1)."""
    from mascot.verify import verify_run

    sc = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    paths = run_in_memory(sc, tmp_path / "j", sc.horizon)
    record = merge_journals(sc, [read_journal(p) for p in paths])
    write_run(tmp_path / "run", record)
    report = verify_run(tmp_path / "run")
    assert report.ok, report.format_text()
    for r in record.requests:
        assert r["finished_at"] is not None, r["name"]
    worst = record.summary.max_normalised_error
    assert worst and max(worst.values()) < 1.0, worst


def test_a_follower_whose_leader_falls_silent_gives_it_up_by_its_timeout(case, tmp_path):
    """Robot 3 follows 4 in F43 (confirmed at about 0.76 s). From 2 s on nothing of 4
    reaches 3: 3 keeps 4 while its last broadcast is younger than the age bound, then 4
    leaves its neighbour set, and after the formation timeout (1 s) 3 gives the formation
    up as Section IV-C's fault rule says: formation_abandoned, "leader silent". Nothing
    else tells 3 of 4: the loop has no other way in."""
    dt = case.controller.dt
    paths = run_in_memory(case, tmp_path, 4.0, silent=("4", "3", 200))
    data = read_journal(paths[2])
    assert data.head["agent"] == "3"
    near = {e["k"]: set(e["obs"]["neighbors"]) for e in data.entries}
    last_with_4 = max(k for k, n in near.items() if "4" in n)
    assert 200 <= last_with_4 <= 200 + round(3 * dt / dt)  # the age bound: 3 periods
    assert all("4" not in near[k] for k in near if k > last_with_4)
    gave_up = [
        ev
        for e in data.entries
        for ev in e["events"]
        if ev["type"] == "formation_abandoned" and ev.get("peer") == "4"
    ]
    assert len(gave_up) == 1 and gave_up[0]["reason"] == "leader silent"
    t_seen = last_with_4 * dt
    assert t_seen + 1.0 < gave_up[0]["t"] <= t_seen + 1.0 + 2 * dt
    k_up = round(gave_up[0]["t"] / dt)
    assert all(e.get("formation") is None for e in data.entries if e["k"] > k_up)


def test_the_sim_port_of_a_robot_held_still_takes_no_steps(case):
    """A robot standing still for an hour stays where it is at once (no 360000 steps)."""
    clock = Clock()
    port = SimPort(case.agents[0], clock, 0.01)
    model, steps = port.model, []

    class Counting:
        def __getattr__(self, name):
            return getattr(model, name)

        def step(self, *args):
            steps.append(args)
            return model.step(*args)

    port.model = Counting()
    clock.now = 3600.0
    pose = port.read()
    assert steps == []
    assert pose.t == 3600.0 and pose.body == tuple(case.agents[0].start)
    port.command(Velocity((0.1, 0.0)))
    clock.now = 3600.05
    assert port.read().body[0] == pytest.approx(case.agents[0].start[0] + 0.005)
    assert len(steps) == 5
