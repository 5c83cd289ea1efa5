"""The distributed runtime under hostile input and faults: it never dies on a message,
judges each agent's liveness by its own answers, takes control only from its world,
admits one process per agent id, and leaves run files when the world is killed.

The unit tests are fast; the process tests (loopback only, bounded in time, marked slow)
start and stop their own processes.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import subprocess
import time
from dataclasses import fields

import pytest

from mascot.errors import MascotError
from mascot.run import load_run
from mascot.runtime.auth import (
    SECRET_ENV,
    check_instance,
    instance_name,
    load_secret,
    seal,
    unseal,
)
from mascot.runtime.bus import Bus, BusConfig
from mascot.runtime.journal import Journal
from mascot.runtime.keys import Keys
from mascot.runtime.launch import LaunchOptions, die_with_parent, free_endpoint
from mascot.runtime.options import RunOptions
from mascot.runtime.wire import (
    MAX_PAYLOAD,
    ResultWire,
    StatusWire,
    TickWire,
    WireError,
    decode,
    encode,
)
from mascot.runtime.world_node import WorldOptions

from .conftest import CASE_STUDY
from .runtime_helpers import (
    PY,
    RUN_TIMEOUT,
    SECRET,
    Launch,
    _secret_file,
    _wait_for,
    _wait_for_tokens,
    _wait_until,
    _watch,
)

# ----------------------------------------------------------------------- decoding

DEEP = b"[" * 200_000
"""A 200 KB payload of ``[``: under the size limit, but nested beyond any parser."""


@pytest.mark.parametrize(
    "payload, reason",
    [
        (DEEP, "nested too deeply"),
        (b'{"k":' + b"[" * 150_000 + b"}", "nested too deeply"),
        (b'{"k": ' + b"9" * 5000 + b"}", "an integer of 5000 digits"),
        (b'{"k": 1' + b"0" * 30 + b"}", "an integer of 31 digits"),
        (b'{"run": "r", "k": 0, "t": 1e400}', "1e400 is not a finite number"),
        (b'{"run": "\\ud800", "k": 0}', "lone surrogate"),
        (b'{"\\udfff": 1}', "lone surrogate"),
        (b'{"run": NaN}', "NaN is not a finite number"),
        (b"\xff\xfe", "not valid JSON"),
        (b"[]", "expected a JSON object"),
        (b" " * (MAX_PAYLOAD + 1), "exceeds"),
    ],
)
def test_every_decode_failure_is_a_wire_error(payload, reason):
    for model in (TickWire, ResultWire, StatusWire):
        with pytest.raises(WireError) as err:
            decode(model, payload)
        assert reason in str(err.value) and "\n" not in str(err.value)


def test_a_number_out_of_range_in_a_free_form_field_is_refused():
    # `data` of an event is free-form: 1e400 would become inf and break the run files
    res = {
        "k": 0,
        "agent": "1",
        "t": 0.0,
        "control": {"kind": "velocity", "u": [0, 0]},
        "mode": "nav",
        "events": [{"t": 0.0, "type": "x", "agent": "1", "data": {"v": 1e400}}],
    }
    payload = json.dumps(res).replace("Infinity", "1e400").encode()
    with pytest.raises(WireError, match="1e400 is not a finite number"):
        decode(ResultWire, payload)


# --------------------------------------------------------------------- sealing


def test_seal_and_unseal():
    key, other = "mascot/t/agent/1/tick", "mascot/t/agent/2/tick"
    body = encode({"run": "r", "k": 3})
    sealed = seal(SECRET.encode(), key, body)
    assert json.loads(sealed)["mac"] and unseal(SECRET.encode(), key, sealed) == body
    assert unseal(SECRET.encode(), key, seal(SECRET.encode(), key, b"{}")) == b"{}"
    with pytest.raises(WireError, match="no mac"):
        unseal(SECRET.encode(), key, body)
    with pytest.raises(WireError, match="does not match"):
        unseal(SECRET.encode(), other, sealed)  # moved to another key
    with pytest.raises(WireError, match="does not match"):
        unseal(b"another secret of the same size!", key, sealed)
    forged = sealed.replace(b'"k":3', b'"k":9')
    with pytest.raises(WireError, match="does not match"):
        unseal(SECRET.encode(), key, forged)
    with pytest.raises(WireError, match="no mac"):
        unseal(SECRET.encode(), key, DEEP)
    assert unseal(None, key, body) == body  # no secret: nothing checked
    name = instance_name(SECRET.encode(), "1")
    assert check_instance(SECRET.encode(), "1", name)
    assert not check_instance(SECRET.encode(), "2", name)  # another id's
    assert not check_instance(SECRET.encode(), "1", name.split("-")[0] + "-" + "0" * 32)
    assert check_instance(None, "1", "anything")


def test_secret_sources(tmp_path):
    f = tmp_path / "secret"
    f.write_text(SECRET + "\n")
    f.chmod(0o644)
    with pytest.raises(MascotError, match="readable by others"):
        load_secret(f, {})
    f.chmod(0o600)
    assert load_secret(f, {}) == SECRET.encode()
    assert load_secret(None, {SECRET_ENV: SECRET}) == SECRET.encode()
    assert load_secret(None, {}) is None
    with pytest.raises(MascotError, match="at least 16"):
        load_secret(None, {SECRET_ENV: "short"})
    with pytest.raises(MascotError, match="no-such-file"):
        load_secret(tmp_path / "no-such-file", {})
    with pytest.raises(MascotError, match="not a regular file"):
        load_secret(tmp_path, {})


# --------------------------------------------------------------- journal, options


def test_a_journal_of_another_run_is_set_aside_not_truncated(tmp_path):
    path = tmp_path / "agent-1.jsonl"
    old = '{"run":"aaaa","agent":"1"}\n{"k":0,"obs":{}}\n'
    path.write_text(old)
    j = Journal(path, "1")
    assert list(j.replay("bbbb")) == []
    j.open("bbbb", keep=False)
    j.close()
    assert (tmp_path / "agent-1.jsonl.aaaa").read_text() == old
    assert json.loads(path.read_text().splitlines()[0]) == {"run": "bbbb", "agent": "1"}


def test_a_damaged_journal_ends_the_replay(tmp_path):
    path = tmp_path / "agent-1.jsonl"
    path.write_text('{"run":"r","agent":"1"}\n{"k":0,"obs":{"t":"x"}}\n' + "[" * 5000 + "\n")
    assert list(Journal(path, "1").replay("r")) == []


def test_world_and_launch_share_one_definition_of_the_run_options():
    shared = {f.name for f in fields(RunOptions)}
    assert issubclass(WorldOptions, RunOptions) and issubclass(LaunchOptions, RunOptions)
    assert shared <= {f.name for f in fields(WorldOptions)}
    assert shared <= {f.name for f in fields(LaunchOptions)}
    # launch passes the shared fields on to the world as arguments the world parses back
    from mascot.cli.runtime import configure_world

    opts = RunOptions(clock="realtime", drop_rate=0.2, horizon=3.0, pace=2.0, figures=False)
    p = argparse.ArgumentParser()
    configure_world(p)
    args = p.parse_args([str(CASE_STUDY), "--out", "x", *opts.to_argv()])
    assert RunOptions(**RunOptions.from_args(args)) == opts


@pytest.mark.parametrize(
    "kw, fragment",
    [
        ({"drop_rate": 1.0}, "--drop-rate must be in [0, 1)"),
        ({"pace": 0.0}, "--pace must be > 0"),
        ({"answer_timeout": -1.0}, "--answer-timeout must be > 0"),
        ({"checkpoint": -1.0}, "--checkpoint must be >= 0"),
        ({"clock": "sundial"}, "--clock must be one of"),
    ],
)
def test_bad_run_options_are_one_line(kw, fragment):
    with pytest.raises(MascotError) as err:
        RunOptions(**kw)
    assert fragment in str(err.value)


# ------------------------------------------------------- admission (world, no network)


def test_one_process_per_id_first_come_first_served(case_study, tmp_path):
    from mascot.runtime.world_node import WorldNode

    node = WorldNode(
        case_study, WorldOptions(team="t", bus=BusConfig(), out=tmp_path, start_timeout=1.0)
    )
    p = node.peers["1"]
    # any order in which the tokens of two processes A, B of id 1 come and go
    node._on_liveliness("1", "A", True)
    node._on_liveliness("1", "B", True)
    assert p.instance == "A" and node.refused["1"] == 1
    node._on_liveliness("1", "B", False)  # the refused one goes: nothing changes
    assert p.instance == "A" and p.token
    node._on_liveliness("1", "A", False)
    assert not p.token
    node._on_liveliness("1", "C", True)  # the id is free again: the next one holds it
    node._on_liveliness("1", "A", True)
    assert p.instance == "C" and node.refused["1"] == 2


def test_a_token_without_the_secret_is_not_admitted(case_study, tmp_path):
    from mascot.runtime.world_node import WorldNode

    opts = WorldOptions(team="t", bus=BusConfig(), out=tmp_path, secret=SECRET.encode())
    node = WorldNode(case_study, opts)
    keys = Keys("t")
    node._handle("alive", keys.alive("1", "squatter"), True)
    node._handle("alive", keys.alive("1", instance_name(b"not the team's secret!", "1")), True)
    assert not node.peers["1"].token and node.rejected["alive"] == 2
    node._handle("alive", keys.alive("1", instance_name(SECRET.encode(), "1")), True)
    assert node.peers["1"].token


# ------------------------------------------------------------------ process tests


@pytest.mark.slow
def test_deeply_nested_payloads_kill_nothing(tmp_path, launches):  # noqa: F811
    """A 200 KB ``[`` payload on an out key and on an inbox key stops neither the world
    nor the agent: each is rejected with one log line and the run completes. Sent in clear
    (rejected unauthenticated) and sealed with the team's secret (so that it reaches the
    parser)."""
    # 8 s at most twice real time: time enough to send them while it runs, a third of the
    # case study's periods
    secret = str(_secret_file(tmp_path))
    launch = Launch(
        tmp_path / "run", "--secret-file", secret, "--horizon", "8", "--pace", "2", team="deep"
    )
    launches.append(launch)
    keys = Keys("deep")
    bus, q = _watch(launch.endpoint, keys.status)
    try:
        _wait_for(q, StatusWire, lambda s: s.state == "running")
    finally:
        bus.close()
    spoofer = Bus(BusConfig(connect=(launch.endpoint,)))
    try:
        _wait_for_tokens(spoofer, keys, ["1", "2", "3", "4"])
        s = SECRET.encode()
        deep_object = b'{"k":' + b"[" * 200_000 + b"}"
        for key in (keys.out("2"), keys.inbox("1", "2")):
            spoofer.put(key, DEEP)
            spoofer.put(key, seal(s, key, deep_object))
            spoofer.put(key, seal(s, key, b'{"k": 1' + b"0" * 40 + b"}"))
            spoofer.put(key, seal(s, key, b'{"msg_id": "\\ud800"}'))
    finally:
        spoofer.close()
    assert launch.wait() == launch.completed(), launch.output
    launch.assert_nothing_left()
    run = load_run(tmp_path / "run")
    rt = run.summary["runtime"]
    assert rt["completed"] and rt["agents_lost"] == [] and rt["authenticated"]
    assert rt["rejected_payloads"] == {"out": 4}
    world, agent1 = launch.log("world"), launch.log("agent-1")
    for text in (world, agent1):
        assert "not authenticated: no mac" in text
        assert "nested too deeply" in text and "an integer of 41 digits" in text
        assert "lone surrogate" in text
        assert "Traceback" not in text


@pytest.mark.slow
def test_a_hung_agent_is_the_only_one_lost(tmp_path, launches):  # noqa: F811
    """An agent hung past the answer timeout is the only one lost: it rejoins when it
    resumes, and only messages to or from it are dropped as "agent down"."""
    launch = Launch(
        tmp_path / "run", "--pace", "1", "--answer-timeout", "2", "--horizon", "9", team="hung"
    )
    launches.append(launch)
    bus, q = _watch(launch.endpoint, Keys("hung").status)
    try:
        _wait_for(q, StatusWire, lambda s: s.state == "running" and s.t >= 1.0)
    finally:
        bus.close()
    victim = json.loads((launch.out / "logs" / "processes.json").read_text())["agents"]["2"]
    os.kill(victim, signal.SIGSTOP)
    try:
        # the fault: hung until the world gives up on it (2 s without an answer)
        _wait_until(lambda: "agent 2 lost" in launch.log("world"), "agent 2 declared lost")
    finally:
        os.kill(victim, signal.SIGCONT)
    assert launch.wait() == launch.completed(), launch.output
    launch.assert_nothing_left()
    run = load_run(tmp_path / "run")
    lost = run.summary["runtime"]["agents_lost"]
    assert lost and {e["agent"] for e in lost} == {"2"}, lost
    assert "no answer for 2 s" in lost[0]["reason"]
    down = [e for e in run.events if e["type"] == "message_dropped" and e["reason"] == "agent down"]
    assert all("2" in (e["agent"], e["peer"]) for e in down), down
    assert [e["agent"] for e in run.events if e["type"] == "agent_rejoined"] == ["2"]


@pytest.mark.slow
def test_spoofed_control_traffic_is_refused(tmp_path, launches):  # noqa: F811
    """Spoofed control traffic is refused: a `world/status` "finished" from outside the
    world ends no agent, a tick of a foreign run neither restarts an agent nor truncates
    its journal, and a tick with k = 10**9 freezes none."""
    launch = Launch(tmp_path / "run", "--pace", "3", "--horizon", "6", team="spoof")
    launches.append(launch)
    keys = Keys("spoof")
    bus, q = _watch(launch.endpoint, keys.status)
    try:
        st = _wait_for(q, StatusWire, lambda s: s.state == "running" and s.t >= 0.5)
        _wait_for_tokens(bus, keys, ["1", "2", "3", "4"])
        run_id, dt = st.run, 0.01
        k = 10**9
        bus.put(keys.status, encode({"run": run_id, "state": "finished", "t": 1.0}))
        for aid in ("1", "2", "3", "4"):
            bus.put(
                keys.tick(aid),
                encode({"run": "f00", "k": 0, "t": 0.0, "position": [0, 0], "neighbors": {}}),
            )
            bus.put(
                keys.tick(aid),
                encode({"run": run_id, "k": k, "t": k * dt, "position": [0, 0], "neighbors": {}}),
            )
            forged = encode({"run": run_id, "state": "stopped"})
            bus.put(keys.status, forged[:-1] + b',"mac":"' + b"0" * 64 + b'"}')
    finally:
        bus.close()
    assert launch.wait() == launch.completed(), launch.output
    launch.assert_nothing_left()
    run = load_run(tmp_path / "run")
    rt = run.summary["runtime"]
    assert rt["completed"] and rt["agents_lost"] == [] and rt["authenticated"]
    steps = round(6 / dt)
    assert len(run.trajectories["1"]) == steps + 1
    for aid in ("1", "2", "3", "4"):
        log = launch.log(f"agent-{aid}")
        assert log.count("not authenticated") >= 3, log[-2000:]
        assert "starting afresh" not in log and "Traceback" not in log
        assert f"run {run_id} finished" in log  # it ended on the world's own status
        lines = (launch.out / "journal" / f"agent-{aid}.jsonl").read_text().splitlines()
        assert json.loads(lines[0])["run"] == run_id and len(lines) == steps + 2
    assert "completed" in launch.output


@pytest.mark.slow
def test_unauthenticated_agent_keeps_its_run_clock_and_journal(tmp_path):
    """Without a secret the agent cannot tell the world from a spoofer, but it still
    stays in the run it joined, never lets a tick skip periods the world says it
    ticked, and never truncates its journal."""
    endpoint = free_endpoint()
    keys = Keys("bare")
    journal = tmp_path / "agent-1.jsonl"
    world = Bus(BusConfig(listen=(endpoint,)))
    agent = None
    try:
        world.declare_token(keys.world_alive)
        alive: queue.Queue = queue.Queue()
        world.watch_liveliness(keys.alive("1"), lambda k, up: alive.put(up))
        out: queue.Queue = queue.Queue()
        world.subscribe(keys.out("1"), lambda k, p: out.put(p))
        cmd = [*PY, "-v", "agent", str(CASE_STUDY), "--id", "1", "--endpoint", endpoint]
        cmd += ["--team", "bare", "--journal", str(journal)]
        env = {k: v for k, v in os.environ.items() if k != SECRET_ENV}
        agent = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            preexec_fn=die_with_parent,
            env=env,
        )
        assert alive.get(timeout=60) is True

        def tick(run: str, k: int, ticked: int = -1) -> None:
            t = k * 0.01
            body = {"run": run, "k": k, "t": t, "position": [0.3, 0.5], "neighbors": {}}
            world.put(keys.tick("1"), encode({**body, "inbox": [], "ticked": ticked}))

        tick("r1", 0)
        assert decode(ResultWire, out.get(timeout=30)).k == 0
        tick("r2", 0)  # a foreign run: once restarted the agent and truncated its journal
        tick("r1", 10**9, ticked=10**9 - 1)  # a jump over periods it was ticked in
        tick("r1", 2, ticked=1)
        tick("r1", 5)
        tick("r1", 1, ticked=0)
        assert decode(ResultWire, out.get(timeout=30)).k == 1
        with pytest.raises(queue.Empty):
            out.get(timeout=1.0)
        world.put(keys.status, encode({"run": "r1", "state": "finished"}))
        log, _ = agent.communicate(timeout=30)
    finally:
        if agent is not None and agent.poll() is None:
            agent.kill()
            agent.wait()
        world.close()
    text = log.decode()
    assert agent.returncode == 0, text
    assert "this process is in run r1" in text and "not authenticated" in text
    assert "skips periods 1..999999999" in text and "is not k dt" not in text
    assert "skips periods 1..1 but says this agent was last ticked in period 1" in text
    assert "skips periods 1..4 but says this agent was last ticked in period -1" in text
    lines = journal.read_text().splitlines()
    assert json.loads(lines[0])["run"] == "r1" and [json.loads(x)["k"] for x in lines[1:]] == [
        0,
        1,
    ]


@pytest.mark.slow
def test_two_processes_of_one_id_at_the_same_moment(tmp_path):
    """Two `mascot agent --id 1` started at once: the world admits one
    per id (the first token it sees); the other exits with status 2."""
    endpoint = free_endpoint()
    env = dict(os.environ, **{SECRET_ENV: SECRET})
    common = ["--team", "twins"]
    out = tmp_path / "run"
    world_cmd = [*PY, "-v", "world", str(CASE_STUDY), "--out", str(out), "--listen", endpoint]
    world_cmd += [*common, "--horizon", "2", "--no-figures"]

    def agent_cmd(aid: str) -> list[str]:
        return [*PY, "agent", str(CASE_STUDY), "--id", aid, "--endpoint", endpoint, *common]

    def spawn(cmd: list[str]) -> subprocess.Popen:
        return subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            preexec_fn=die_with_parent,
            env=env,
        )

    procs = [spawn(world_cmd)]
    try:
        twins = [spawn(agent_cmd("1")), spawn(agent_cmd("1"))]  # at the same moment
        procs += twins + [spawn(agent_cmd(a)) for a in ("2", "3", "4")]
        deadline = time.monotonic() + RUN_TIMEOUT
        outputs = []
        for p in procs:
            o, _ = p.communicate(timeout=max(1.0, deadline - time.monotonic()))
            outputs.append(o.decode(errors="replace"))
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    assert procs[0].returncode == 0, outputs[0][-3000:]
    codes = sorted(p.returncode for p in twins)
    assert codes == [0, 2], [o[-1500:] for o in outputs[1:3]]
    loser = outputs[1] if twins[0].returncode == 2 else outputs[2]
    assert "agent 1 of team twins is already running" in loser
    run = load_run(out)
    assert run.summary["runtime"]["completed"] and run.summary["runtime"]["agents_lost"] == []
    assert "Traceback" not in loser


@pytest.mark.slow
def test_a_killed_world_leaves_its_last_checkpoint(tmp_path, launches):  # noqa: F811
    """A killed world leaves complete files of its last checkpoint, and `launch` exits 3
    saying the world was killed."""
    launch = Launch(tmp_path / "run", "--checkpoint", "0.5", "--pace", "2", team="ckpt")
    launches.append(launch)
    summary = launch.out / "summary.json"
    deadline = time.monotonic() + RUN_TIMEOUT
    while not summary.exists():  # the first checkpoint
        assert time.monotonic() < deadline and launch.proc.poll() is None, launch.output
        time.sleep(0.1)
    world = json.loads((launch.out / "logs" / "processes.json").read_text())["world"]
    os.kill(world, signal.SIGKILL)
    assert launch.wait() == 3, launch.output
    launch.assert_nothing_left()
    run = load_run(launch.out)
    rt = run.summary["runtime"]
    assert rt["checkpoint"] and not rt["completed"] and 0 < rt["t_end"] < 20.0
    assert run.t_end == pytest.approx(rt["t_end"])
    assert all(len(tr) == len(run.trajectories["1"]) for tr in run.trajectories.values())
    assert "the world was killed (SIGKILL)" in launch.output
    assert "stopped at t" in launch.output
