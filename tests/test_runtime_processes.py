"""The distributed runtime end to end, on loopback: a world process and one process per
agent over Zenoh (``mascot launch``), and ``mascot agent`` alone.

Every test starts and stops its own processes, bounds its time, and checks that none is
left behind.
"""

from __future__ import annotations

import json
import os
import queue
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import pytest

from mascot.agent.messages import Message, ServiceRequest
from mascot.run import load_run
from mascot.runtime.auth import SECRET_ENV, seal
from mascot.runtime.bus import Bus, BusConfig
from mascot.runtime.keys import Keys
from mascot.runtime.launch import die_with_parent, free_endpoint
from mascot.runtime.payloads import message_payload
from mascot.runtime.wire import ResultWire, StateWire, StatusWire, decode, encode
from mascot.sim.world import simulate
from mascot.verify import verify_run

from .conftest import CASE_STUDY, ROOT
from .runtime_helpers import (
    PY,
    RUN_TIMEOUT,
    SECRET,
    Launch,
    _alive,
    _secret_file,
    _wait_for,
    _wait_for_tokens,
    _watch,
)

pytestmark = pytest.mark.slow


# --------------------------------------------------------------------------- helpers


def _confirmation_order(timeline) -> list[str]:
    done = [r for r in timeline if r["confirmed_at"] is not None]
    return [r["name"] for r in sorted(done, key=lambda r: (r["confirmed_at"], r["name"]))]


# ---------------------------------------------------------------------------- parity


def test_lockstep_parity_with_the_simulator(case_study_launch_run, case_study):
    # the session's lockstep launch (tests/conftest.py), whose bytes test_golden checks
    procs = json.loads((case_study_launch_run / "logs" / "processes.json").read_text())
    pids = {procs["world"], *procs["agents"].values(), *(e["pid"] for e in procs["exits"])}
    assert len(procs["agents"]) == len(case_study.agents) and not [p for p in pids if _alive(p)]

    ref = simulate(case_study)
    ref_timeline = ref.requests
    run = load_run(case_study_launch_run)
    timeline = run.requests
    assert [r["name"] for r in timeline] == [r["name"] for r in ref_timeline]
    assert _confirmation_order(timeline) == _confirmation_order(ref_timeline)
    dt = case_study.controller.dt
    for mine, theirs in zip(timeline, ref_timeline, strict=True):
        for key in ("sent_at", "confirmed_at", "finished_at"):
            assert theirs[key] is not None and abs(mine[key] - theirs[key]) <= dt + 1e-9, (
                mine,
                theirs,
            )
    # in fact the same run: same trajectories, same events
    assert len(run.events) == len(ref.events)
    assert [e["type"] for e in run.events] == [e["type"] for e in ref.events]
    for a, tr in run.trajectories.items():
        ours = ref.trajectories[a]
        assert len(tr) == len(ours)
        assert max(abs(tr.x - ours.x) + abs(tr.y - ours.y)) < 1e-6
        assert list(tr.mode) == list(ours.mode)
    rt = run.summary["runtime"]
    assert rt["completed"] and rt["clock"] == "lockstep" and rt["agents_lost"] == []
    report = verify_run(case_study_launch_run)
    assert report.ok, [str(v) for v in report.violations]


# ---------------------------------------------------------------------------- faults


def _hostile_payloads(team: str) -> list[tuple[str, bytes]]:
    keys = Keys(team)
    spoofed = Message("3:1", "3", "1", "request", "S31#1", 0.5, "", ServiceRequest("F(R1 & F R2)"))
    result_of_3 = {
        "k": 1,
        "agent": "3",
        "t": 0.01,
        "control": {"kind": "velocity", "u": [0, 0]},
        "mode": "nav",
        "goal": None,
    }
    return [
        (keys.inbox("1", "2"), b"{this is not json}"),
        (keys.inbox("1", "2"), encode(message_payload(spoofed))),  # sender 3 on 2's key
        (keys.inbox("1", "3"), b'{"msg_id": "3:1", "t": NaN}'),
        (keys.inbox("1", "9"), encode(message_payload(spoofed))),  # an id outside the team
        (keys.out("2"), encode(result_of_3)),  # a result of 3 on 2's key
        (keys.out("4"), b"\xff\xfe garbage}"),
        (keys.tick("2"), b'{"run": 1}'),
        ("mascot/other-team/agent/1/inbox/2", encode(message_payload(spoofed))),
    ]


def test_twenty_percent_loss_and_hostile_input(tmp_path, launches, case_study):
    secret = _secret_file(tmp_path)
    launch = Launch(
        tmp_path / "run",
        "--drop-rate",
        "0.2",
        "--seed",
        "3",
        "--secret-file",
        str(secret),
        team="lossy",
    )
    launches.append(launch)
    bus, q = _watch(launch.endpoint, Keys("lossy").status)
    try:
        _wait_for(q, StatusWire, lambda s: s.state == "running" and s.t > 0.5)
        _wait_for_tokens(bus, Keys("lossy"), ["1", "2", "3", "4"])  # connected to each
        for key, payload in _hostile_payloads("lossy"):  # from an insider: sealed
            bus.put(key, seal(SECRET.encode(), key, payload))
    finally:
        bus.close()
    assert launch.wait() == 0, launch.output
    launch.assert_nothing_left()

    run = load_run(tmp_path / "run")
    faults = [
        e for e in run.events if e["type"] == "message_dropped" and e["reason"] == "fault: dropped"
    ]
    assert len(faults) >= 5
    for r in run.requests:  # every request of the case study is completed
        assert r["confirmed_at"] is not None and r["finished_at"] is not None, r
    confirmed = Counter(e["round"] for e in run.events if e["type"] == "request_confirmed")
    assert set(confirmed) == {r["round"] for r in run.requests} and max(confirmed.values()) == 1
    finished = Counter(
        e["round"] for e in run.events if e["type"] in ("service_done", "formation_done")
    )
    assert finished == confirmed
    # hostile input was rejected, logged, and crashed nothing
    world_log, agent1 = launch.log("world"), launch.log("agent-1")
    assert "result of '3' arrived on the key of '2'" in world_log
    assert "rejected out on mascot/lossy/agent/4/out: not valid JSON" in world_log
    assert "does not match the key's '2'" in agent1 and "not valid JSON" in agent1
    assert "sender" in agent1 and "'9'" in agent1
    assert "rejected tick" in launch.log("agent-2")
    assert run.summary["runtime"]["rejected_payloads"] == {"out": 2}
    assert run.summary["runtime"]["agents_lost"] == []
    report = verify_run(tmp_path / "run")
    assert report.ok, [str(v) for v in report.violations]


def test_agent_killed_mid_formation(tmp_path, launches, case_study):
    """F43: leader 4, follower 3 on [0.75, 4.8] s. Kill 4 in the middle; 3 notices the
    silence after the formation timeout, leaves formation mode and resumes its own plan;
    4 is restarted, replays its journal and rejoins."""
    # real time, so that the restarted process is back well before the end even on a
    # loaded machine (at 2x it had about 6 s of wall time to start, and sometimes missed);
    # restarted after 2 s, longer than 3's formation timeout (1 s), which therefore runs
    # out first (forked from the launcher's fork server, 4 is back within a second)
    launch = Launch(
        tmp_path / "run", "--respawn", "2", "--pace", "1", "--horizon", "14", team="kill"
    )
    launches.append(launch)
    bus, q = _watch(launch.endpoint, Keys("kill").state("3"))
    try:
        _wait_for(q, StateWire, lambda s: s.mode == "form" and s.t >= 1.0)
        victim = json.loads((launch.out / "logs" / "processes.json").read_text())["agents"]["4"]
        os.kill(victim, signal.SIGKILL)
    finally:
        bus.close()
    assert launch.wait() == launch.completed(), launch.output
    launch.assert_nothing_left()

    run = load_run(tmp_path / "run")
    ev = run.events
    lost = [e for e in ev if e["type"] == "agent_lost"]
    assert [e["agent"] for e in lost] == ["4"] and "liveliness" in lost[0]["reason"]
    t_lost = lost[0]["t"]
    assert 1.0 <= t_lost < 4.8
    abandoned = [e for e in ev if e["type"] == "formation_abandoned" and e["agent"] == "3"]
    assert (
        len(abandoned) == 1
        and abandoned[0]["peer"] == "4"
        and abandoned[0]["reason"] == "leader silent"
    )
    t_ab = abandoned[0]["t"]
    timeout = 1.0  # AgentConfig.formation_timeout (docs/runtime.md)
    assert timeout - 1e-6 <= t_ab - t_lost <= timeout + 0.05
    after = [e for e in ev if e["agent"] == "3" and e["t"] >= t_ab]
    assert any(e["type"] == "mode_changed" and e["mode"] == "nav" for e in after)
    assert any(e["type"] == "plan_changed" for e in after)
    assert any(e["type"] == "region_enter" for e in after)  # it goes on with its plan
    tr3 = run.trajectories["3"]
    assert set(tr3.mode[tr3.t > t_ab + 0.01]) <= {"nav", "form"}
    assert tr3.mode[tr3.index_at(t_ab + 0.05)] == "nav"
    # 4 comes back with its memory and gives the formation up itself
    rejoined = [e for e in ev if e["type"] == "agent_rejoined"]
    assert [e["agent"] for e in rejoined] == ["4"] and rejoined[0]["t"] > t_lost
    t_back = rejoined[0]["t"]
    # (its step on the silence is timed before it is ticked again: when 3 last saw it + 1 s)
    assert any(
        e["type"] == "formation_abandoned" and e["agent"] == "4" and e["t"] >= t_ab - 1e-6
        for e in ev
    )
    assert "rejoins run" in launch.log("agent-4") and "replayed" in launch.log("agent-4")
    tr4 = run.trajectories["4"]
    frozen = tr4.positions[(tr4.t > t_lost + 0.05) & (tr4.t < t_back - 0.05)]
    assert len(frozen) and (frozen == frozen[0]).all()  # down: it did not move
    moved = tr4.positions[tr4.t > t_back + 0.5]
    assert len(moved) and abs(moved[-1] - moved[0]).sum() > 0.1  # up again: it moves
    f43 = next(r for r in run.requests if r["name"] == "F43")
    assert f43["confirmed_at"] is not None and f43["finished_at"] is None
    assert run.summary["runtime"]["agents_lost"][0]["agent"] == "4"


def test_ctrl_c_leaves_complete_files(tmp_path, launches):
    launch = Launch(tmp_path / "run", team="intr")
    launches.append(launch)
    bus, q = _watch(launch.endpoint, Keys("intr").status)
    try:
        _wait_for(q, StatusWire, lambda s: s.state == "running" and s.t >= 3.0)
    finally:
        bus.close()
    launch.proc.send_signal(signal.SIGINT)
    assert launch.wait(timeout=60) == 130, launch.output
    launch.assert_nothing_left()
    run = load_run(tmp_path / "run")
    rt = run.summary["runtime"]
    assert not rt["completed"] and 3.0 <= rt["t_end"] < 20.0
    assert run.summary["horizon"] == pytest.approx(run.t_end) and run.t_end == pytest.approx(
        rt["t_end"]
    )
    assert all(len(tr) == len(run.trajectories["1"]) for tr in run.trajectories.values())
    assert not list((tmp_path / "run").glob("*.tmp"))
    assert "stopped at" in launch.output
    assert verify_run(tmp_path / "run").t_end == pytest.approx(run.t_end)


def test_forked_child_runs_the_runtime_command_with_its_status_and_log(tmp_path):
    """The launcher's fork-server children (mascot.runtime.launch.ForkServer): what
    ``python -m mascot.runtime ARGV`` does, its output in its log, its exit status, a
    signal's death as a negative status, and :meth:`wait`'s timeout."""
    import mascot
    from mascot.cli import main
    from mascot.runtime.launch import _forkserver

    forks = _forkserver(main)
    if forks is None:  # pragma: no cover - a platform without a fork server
        pytest.skip("no fork server on this platform")
    log = tmp_path / "child.log"
    log.write_text("")
    ok = forks.start(["--version"], log, {})
    assert ok.wait(timeout=60) == 0 and ok.poll() == 0
    assert mascot.__version__ in log.read_text()
    bad = forks.start(["world", str(tmp_path / "missing.toml"), "--out", "x"], log, {})
    assert bad.wait(timeout=60) == 2
    assert "missing.toml" in log.read_text().splitlines()[-1]
    assert "Traceback" not in log.read_text()
    # a long-running child: an agent waiting for a world that never comes
    args = ["agent", str(CASE_STUDY), "--id", "1", "--endpoint", free_endpoint()]
    slow = forks.start(args, log, {SECRET_ENV: SECRET})
    with pytest.raises(subprocess.TimeoutExpired):
        slow.wait(timeout=0.2)
    assert slow.poll() is None and _alive(slow.pid)
    slow.kill()
    assert slow.wait(timeout=30) == -signal.SIGKILL
    slow.send_signal(signal.SIGTERM)  # already gone: nothing happens


_FREEZE_PROBE = """
import gc, sys
from pathlib import Path
from mascot.runtime.forks import fork_server
import mascot.runtime._freeze
def report(argv):
    print("frozen", gc.get_freeze_count())
    return 0
if __name__ == "__main__":
    assert gc.get_freeze_count() == 0  # imported outside a fork server: nothing frozen
    forks = fork_server(report)
    log = Path(sys.argv[1])
    log.write_text("")
    assert forks.start([], log, {}).wait(timeout=60) == 0
    print(log.read_text().strip())
"""


def test_the_fork_server_freezes_its_imports_for_its_children(tmp_path):
    """The fork server imports mascot.runtime._freeze last and freezes what its imports
    made, so its children start with those objects frozen; the same import anywhere else
    freezes nothing."""
    from mascot.runtime._freeze import in_fork_server

    server = "from multiprocessing.forkserver import main; main(5, 6, ['mascot'], **{})"
    assert in_fork_server([sys.executable, "-B", "-c", server])
    assert not in_fork_server([sys.executable, "-c", "import sys;exec(eval(sys.stdin.readline()))"])
    script = tmp_path / "probe.py"
    script.write_text(_FREEZE_PROBE)
    out = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "child.log")],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout.split()
    assert out[0] == "frozen" and int(out[1]) > 10_000, out


def test_a_killed_launcher_leaves_no_process_behind(tmp_path, launches):
    """SIGKILL the launcher mid-run: its world and agents (forked from its fork server,
    which outlives it) stop by themselves, through the lifeline only it held."""
    launch = Launch(tmp_path / "run", "--pace", "1", "--horizon", "60", team="orphans")
    launches.append(launch)
    bus, q = _watch(launch.endpoint, Keys("orphans").status)
    try:
        _wait_for(q, StatusWire, lambda s: s.state == "running" and s.t >= 0.5)
    finally:
        bus.close()
    pids = launch.pids()
    assert len(pids) == 5 and all(_alive(p) for p in pids)
    launch.proc.kill()
    launch.proc.wait()
    deadline = time.monotonic() + 30
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [p for p in pids if _alive(p)], "processes outlived their launcher"
    assert "Traceback" not in launch.log("world") + launch.log("agent-1")


def test_launch_without_a_fork_server_starts_the_commands(tmp_path, monkeypatch, case_study):
    """Where the platform has no fork server the launcher starts each process with its
    command line; the run is the same."""
    import threading

    from mascot.cli import main
    from mascot.runtime import launch as launch_mod
    from mascot.runtime.launch import Launcher, LaunchOptions

    monkeypatch.setattr(launch_mod, "_forkserver", lambda *args: None)
    opts = LaunchOptions(
        scenario_path=CASE_STUDY,
        out=tmp_path / "run",
        team="nofork",
        endpoint=free_endpoint(),
        horizon=0.5,
        figures=False,
    )
    launcher = Launcher(case_study, opts, child_main=main)
    assert launcher.run(threading.Event()) == 0
    assert all(isinstance(p, subprocess.Popen) for p in [launcher.world, *launcher.agents.values()])
    run = load_run(tmp_path / "run")
    assert run.t_end == pytest.approx(0.5) and set(run.trajectories) == {"1", "2", "3", "4"}


def test_realtime_clock(tmp_path, launches):
    launch = Launch(tmp_path / "run", "--clock", "realtime", "--horizon", "2", team="rt")
    launches.append(launch)
    t0 = time.monotonic()
    assert launch.wait() == launch.completed(), launch.output
    assert time.monotonic() - t0 >= 2.0
    launch.assert_nothing_left()
    run = load_run(tmp_path / "run")
    assert run.summary["runtime"]["clock"] == "realtime"
    assert run.t_end == pytest.approx(2.0)
    timing = run.summary["runtime"]["timing"]
    assert timing["periods"] == 201 and timing["loop_s"] >= 2.0
    f43 = next(r for r in run.requests if r["name"] == "F43")
    assert f43["confirmed_at"] is not None and abs(f43["confirmed_at"] - 0.75) < 0.2


def _mascot_verify(run_dir: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "mascot", "verify", str(run_dir)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT)


def _receipt_gaps(events) -> dict[str, float]:
    """``round -> confirm_received - request_confirmed``: the confirmation's transit (s)."""
    confirmed = {e["round"]: e["t"] for e in events if e["type"] == "request_confirmed"}
    return {
        e["round"]: e["t"] - confirmed[e["round"]]
        for e in events
        if e["type"] == "confirm_received" and e["round"] in confirmed
    }


def test_variable_delay_verifies_clean_and_a_tampered_receipt_is_caught(
    tmp_path, launches, case_study
):
    """Verify checks (9) exactly from the files of a distributed run. Lockstep with a
    fixed delay of 2 periods and a jitter of up to 30 periods: every request is finished,
    the confirmations travel for different times (several periods), verify is clean; the
    same run with one receipt moved earlier than the radio can deliver is caught."""
    args = ("--delay", "0.02", "--jitter", "0.3", "--seed", "3")
    launch = Launch(tmp_path / "run", *args, team="jitter")
    launches.append(launch)
    assert launch.wait() == 0, launch.output
    launch.assert_nothing_left()
    run = load_run(tmp_path / "run")
    rt = run.summary["runtime"]
    assert (rt["delay"], rt["jitter"], rt["seed"], rt["completed"]) == (0.02, 0.3, 3, True)
    for r in run.requests:
        assert r["confirmed_at"] is not None and r["finished_at"] is not None, r
    assert {r["round"] for r in run.requests} == set(
        e["round"] for e in run.events if e["type"] == "request_confirmed"
    )
    dt = case_study.controller.dt
    gaps = _receipt_gaps(run.events)
    assert set(gaps) == {r["round"] for r in run.requests}
    periods = {round(g / dt) for g in gaps.values()}
    assert len(periods) >= 2 and max(periods) > 1, gaps  # variable, and longer than 1 period
    assert min(periods) >= 3 and max(periods) <= 33, gaps  # 1 + ceil((0.02 + U[0, 0.3]) / dt)
    report = verify_run(tmp_path / "run")
    assert report.ok, report.format_text()
    r = _mascot_verify(tmp_path / "run")
    assert r.returncode == 0, r.stdout + r.stderr

    # the leader's receipt of F43's confirmation (its o^f_ji) one period after the
    # confirmation: sooner than the radio delivers (one period plus the 0.02 s delay)
    tampered = tmp_path / "tampered"
    shutil.copytree(tmp_path / "run", tampered)
    events = [json.loads(line) for line in (tampered / "events.jsonl").read_text().splitlines()]
    got = next(e for e in events if e["type"] == "confirm_received" and e["round"] == "F43#1")
    t_c = next(e["t"] for e in events if e["type"] == "request_confirmed" and e["round"] == "F43#1")
    got["t"] = round(t_c + dt, 6)
    events.sort(key=lambda e: e["t"])
    (tampered / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))
    report = verify_run(tampered)
    assert not report.ok
    assert "message received before it could arrive" in {v.what for v in report.violations}
    assert _mascot_verify(tampered).returncode == 1


# --------------------------------------------------------------------- mascot agent


def test_agent_process_rejects_bad_input_and_keeps_serving(tmp_path):
    """``mascot agent`` alone against a hand-made world: hostile samples are rejected, a
    valid tick is answered, a second process with the same id is refused."""
    endpoint = free_endpoint()
    keys = Keys("solo")
    world = Bus(BusConfig(listen=(endpoint,)))
    procs: list[subprocess.Popen] = []
    stop_status = threading.Event()
    on_network: list[str] = []
    try:
        world.declare_token(keys.world_alive)
        alive: queue.Queue = queue.Queue()
        world.watch_liveliness(keys.alive("1"), lambda k, up: alive.put(up))
        out: queue.Queue = queue.Queue()
        world.subscribe(keys.out("1"), lambda k, p: out.put(p))

        def status_loop() -> None:  # what a world does: say who is on the network
            while not stop_status.wait(0.2):
                status = {"run": "r0", "state": "waiting", "alive": list(on_network)}
                world.put(keys.status, encode(status))

        status_thread = threading.Thread(target=status_loop, daemon=True)
        status_thread.start()
        cmd = [
            *PY,
            "-v",
            "agent",
            str(CASE_STUDY),
            "--id",
            "1",
            "--endpoint",
            endpoint,
            "--team",
            "solo",
        ]
        agent = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, preexec_fn=die_with_parent
        )
        procs.append(agent)
        assert alive.get(timeout=60) is True
        on_network.append("1")
        for key, payload in _hostile_payloads("solo"):
            world.put(key, payload)
        tick = {"run": "r1", "k": 0, "t": 0.0, "position": [0.3, 0.5], "neighbors": {}, "inbox": []}
        world.put(keys.tick("1"), encode(tick))
        res = decode(ResultWire, out.get(timeout=30))
        assert res.agent == "1" and res.k == 0 and res.mode == "nav" and res.goal is not None
        assert res.events[0].type == "plan_initial" and res.plan is not None
        twin = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        assert twin.returncode == 2 and "already running" in twin.stderr
        assert agent.poll() is None  # still serving
        stop_status.set()
        status_thread.join(timeout=5)  # its last "waiting" is on the bus before "finished"
        assert not status_thread.is_alive()
        world.put(keys.status, encode({"run": "r1", "state": "finished"}))
        log, _ = agent.communicate(timeout=30)
    finally:
        stop_status.set()
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
        world.close()
    assert agent.returncode == 0
    text = log.decode()
    assert "not valid JSON" in text and "does not match the key's '2'" in text
    assert "rejected tick" not in text  # the malformed tick was for agent 2


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["launch", str(CASE_STUDY), "--out", "X", "--drop-rate", "1.5"], "--drop-rate"),
        (["launch", str(CASE_STUDY), "--out", "X", "--team", "a/b"], "key segment"),
        (["launch", str(CASE_STUDY), "--out", "X", "--endpoint", "nowhere"], "Zenoh endpoint"),
        (["agent", str(CASE_STUDY), "--id", "9"], "no agent '9'"),
        (["world", str(CASE_STUDY), "--out", "X", "--horizon", "-1"], "--horizon"),
        (["world", str(CASE_STUDY), "--out", "X", "--checkpoint", "-1"], "--checkpoint"),
        (["launch", str(CASE_STUDY), "--out", "X", "--jitter", "-0.1"], "--jitter"),
        (["world", str(CASE_STUDY), "--out", "X", "--jitter", "nan"], "--jitter"),
        (["world", str(CASE_STUDY), "--out", "X", "--delay", "inf"], "--delay"),
        (["agent", str(CASE_STUDY), "--id", "1", "--secret-file", "nope"], "--secret-file nope"),
    ],
)
def test_bad_arguments_are_one_line(args, fragment, tmp_path):
    r = subprocess.run([*PY, *args], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert r.returncode == 2
    assert fragment in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_the_runtime_benchmark_runs_its_floor_and_builds_its_payloads():
    """benchmarks/runtime_bench.py still runs against today's runtime (its message payload
    once fell behind the typed bodies unnoticed): its floor, with bytes and with the
    runtime's codec, over a few periods of one echo agent, and its formation request."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import runtime_bench
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    from mascot.runtime.wire import MessageWire, decode

    assert decode(MessageWire, runtime_bench._request_payload()).type == "request"
    for wire in ("none", "pydantic"):
        floor = runtime_bench.bench_floor(1, 30, 1, wire=wire)
        assert floor["periods"] == 30 and floor["wire"] == wire
        assert 0 < floor["ms_per_period_min"] <= floor["ms_per_period"]
