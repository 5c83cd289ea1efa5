"""The case study in field mode across several emulated hosts under network faults (issue
21, item 7; docs/runtime.md, "Several hosts").

Each robot runs as ``mascot robot`` in a network namespace of its own, the recorder has
one, and a hub namespace links them (tests/netns.py): a veth pair from each host into
the hub, IP forwarding off in the hub, so robots reach one another only through the relay
that runs there (tests/netns_relay.py). Zenoh cannot bypass it: multicast scouting is off
(``BusConfig``), and a locator a peer learns by gossip (a robot's own address) has no
route from another host; the test checks that such a direct connection fails.

The faults:

* **delay and jitter** 20 ms +- 10 ms on every path robot -> robot: ``netem`` on the
  links where the kernel has it; this kernel has none (``tc qdisc add ... netem``:
  "Specified qdisc kind is unknown"), so the relay holds every chunk (TCP) and datagram
  (UDP) for a delay drawn from [10, 30] ms, order kept. The test records which was used
  (``emulation``).
* **loss** 5 % of the packets on every path, each direction, UDP and TCP alike: ``netem
  loss`` where there is netem, else an nftables rule in the hub (``numgen random mod 20 ==
  0 drop`` on the packets the hub receives, written over netlink). TCP retransmits; the
  test checks that it had to.
* **a partition**: robot 2's link is taken down at the hub for 2 s of wall time, at
  robot time 10 s (1 s of robot time at pace 0.5), then brought up again. Robot 2 is
  then between its service S12 (finished by about 6.3 s) and its formation F24 (asked at
  about 12.5 s), near robot 1 in most runs: no robot hears robot 2 while the link is
  down, nor robot 2 them, each carries on alone, and TCP delivers what was held back
  once the link is up (the datagrams sent meanwhile are lost).

Every robot listens, and connects to the robots started before it, on a ``tcp/`` and a
``udp/`` locator each (``--listen``/``--endpoint``): its Zenoh transport to a peer then holds
a TCP and a UDP link (``mascot.field.node.pose_links``), and Zenoh sends each message on
the link whose reliability matches. The pose broadcasts are best effort, so they take
UDP: a lost datagram costs one sample, and the next period's replaces it. The messages of
Section IV-C and the journal lines for the recorder are reliable, so they take TCP, which
retransmits what is lost. The test shows both: each robot's log names its links (a UDP one
best effort, a TCP one reliable, per peer), the UDP datagrams each robot's namespace sent
number its pose broadcasts to its neighbours, and every message a robot sent was taken in
(or dropped as out of range) by its receiver, none lost. The recorder listens on TCP only.

The robots run at ``--pace 0.5`` (half real time: the four robots, the relay and the
machine's other load share two cores) with the default age bound, 3 dt = 30 ms: a
neighbour's broadcast is at least one period old when it is used and the relay adds up to
30 ms of wall time (15 ms of robot time at pace 0.5), so a broadcast delayed most, or
lost, leaves the observation for a period or two (a formation request judged in such a
period is denied as out of range, its reason saying that no broadcast of the leader was
young enough, which verify accepts in a field run; it is asked again). A larger
``--max-age`` is refused at load for the case study: Theorem S4 (docs/control.md 9.12)
guarantees its 1 cm funnels only with poses up to 11.8 ms old, and 3 dt is the default it
keeps with a warning. So the funnels are judged by ``mascot verify`` with its field slack.
A message lost on TCP waits for its retransmission (a round trip or a 200 ms timeout of
wall time): the verdict is
judged with the message latency the network gave this run (verify's ``--tolerance
latency=``: the largest transit of a message, from its send time on the sender's clock to
the period of the receiver's that took it in, read from the journals and bounded by
``MAX_TRANSIT``; the partition's messages aside) where it exceeds the age bound verify
takes for a field run.

The passive recorder (``mascot record --listen``) runs in its own namespace; every robot
connects to it through the relay, as to its peers. After the run ``mascot record
--merge`` merges the robots' journals with the recorder's copies.

The run must complete: every request sent, confirmed and finished, ``mascot verify``
without a violation, every robot's journal complete (robot 2's included; a period the
schedule passed over on the busy machine is counted, and none is stalled by the
network), what the recorder heard equal to the robots' own record, and the run files
merged holding exactly what the journals hold, nothing lost.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from mascot.field.journal import read_journal
from mascot.field.node import POSE_COPIES
from mascot.runtime.team import Team
from mascot.scenario import load_scenario

from .conftest import CASE_STUDY, ROOT
from .netns import RTO_MAX_FILE, RTO_MAX_MS, Hub, netem_available, netns_problem

pytestmark = pytest.mark.slow

ROBOTS = ("1", "2", "3", "4")
HOSTS = tuple(f"r{a}" for a in ROBOTS) + ("rec",)
PORT = 7447
TEAM = "netns"
PACE = 0.5
MAX_AGE = 0.03  # the default age bound, 3 dt (robot time)
MAX_TRANSIT = 0.4
"""The largest message transit delay, jitter and loss may cause (s of robot time): the
relay's 30 ms and a few TCP retransmissions (200 ms, then 400 ms of wall time) at pace
0.5. A message to or from robot 2 that the partition held back is taken in once it heals
instead; so is one sent after the heal while TCP has not yet tried the link again, which
the namespaces' capped retransmission timeout (``netns.RTO_MAX_MS``) keeps to a second of
wall time."""
DT = 0.01
DELAY, JITTER = 0.020, 0.010
LOSS_ONE_IN = 20  # 5 %
CUT, CUT_AT, CUT_FOR = "2", 10.0, 2.0
PERIODS = 2000  # the horizon, 20 s, in periods of dt = 0.01 s
RELAY = ROOT / "tests" / "netns_relay.py"
RUN_FILES = ("trajectory.csv", "events.jsonl", "formation.csv")


@dataclass
class NetnsRun:
    """What the fixture's run left for the tests to judge."""

    out: Path
    journals: dict[str, Path]
    exits: dict[str, int]
    logs: Path
    emulation: str
    relay: dict[str, Any] = field(default_factory=dict)
    retransmits: int = 0
    udp_sent: dict[str, int] = field(default_factory=dict)
    direct_path: str = ""
    forwarding: str = ""
    rto_max: dict[str, str] = field(default_factory=dict)
    cut_wall: tuple[float, float] = (0.0, 0.0)
    start: float = 0.0
    merge: subprocess.CompletedProcess[str] | None = None
    recorder_exit: int | None = None
    copies: dict[str, Path] = field(default_factory=dict)
    peers: dict[str, set[str]] = field(default_factory=dict)
    hub_addresses: set[str] = field(default_factory=set)


def _log_tail(path: Path, n: int = 3000) -> str:
    return path.read_text(errors="replace")[-n:] if path.exists() else "(no log)"


def _robot_command(hub: Hub, aid: str, tmp: Path, run: str, secret: Path) -> list[str]:
    i = ROBOTS.index(aid)
    host = f"r{aid}"
    # -v: the robot logs its links (tests the transport each kind of traffic takes)
    cmd = [sys.executable, "-m", "mascot", "-v", "robot", str(CASE_STUDY), "--id", aid]
    cmd += ["--team", TEAM, "--run", run, "--start-file", str(tmp / "start")]
    cmd += ["--journal", str(tmp / "journal" / f"robot-{aid}.jsonl")]
    # a TCP and a UDP link to each peer: the poses take UDP, the rest TCP
    cmd += ["--listen", f"tcp/{hub.address(host)}:{PORT}", "--secret-file", str(secret)]
    cmd += ["--listen", f"udp/{hub.address(host)}:{PORT}"]
    cmd += ["--pace", repr(PACE), "--start-timeout", "90"]  # the default age bound, 3 dt
    cmd += ["--endpoint", f"tcp/{hub.hub_address('rec')}:{PORT}"]  # the recorder: TCP only
    for b in ROBOTS[:i]:  # a full mesh through the relay
        cmd += ["--endpoint", f"tcp/{hub.hub_address(f'r{b}')}:{PORT}"]
        cmd += ["--endpoint", f"udp/{hub.hub_address(f'r{b}')}:{PORT}"]
    return cmd


def _recorder_command(hub: Hub, tmp: Path, run: str, secret: Path) -> list[str]:
    cmd = [
        sys.executable,
        "-m",
        "mascot",
        "record",
        str(CASE_STUDY),
        "--out",
        str(tmp / "recorded"),
    ]
    cmd += ["--team", TEAM, "--run", run, "--secret-file", str(secret), "--no-figures"]
    cmd += ["--listen", f"tcp/{hub.address('rec')}:{PORT}", "--idle", "30", "--wait", "120"]
    return cmd


def _direct_connect(hub: Hub, src: str, dst: str) -> str:
    """Try robot ``src``'s host -> robot ``dst``'s own address, bypassing the relay."""
    code = (
        "import socket\n"
        "try:\n"
        f"    socket.create_connection(('{hub.address(dst)}', {PORT}), timeout=1.5)\n"
        "    print('connected')\n"
        "except OSError as e:\n"
        "    print('failed:', e)\n"
    )
    p = subprocess.run(
        ["ip", "netns", "exec", hub.ns[src], sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    return p.stdout.strip()


def _wait(cond, timeout: float, what: str, procs: dict[str, subprocess.Popen[bytes]]) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        dead = {a: p.returncode for a, p in procs.items() if p.poll() is not None}
        assert not dead, f"{what}: robot(s) exited early {dead}"
        assert time.monotonic() < deadline, f"{what}: not within {timeout} s"
        time.sleep(0.05)


@pytest.fixture(scope="module")
def netns_run(tmp_path_factory) -> NetnsRun:
    problem = netns_problem()
    if problem is not None:
        pytest.fail(
            f"network namespaces unavailable, the field test cannot run: {problem}", pytrace=False
        )
    tmp = tmp_path_factory.mktemp("netns")
    (tmp / "journal").mkdir()
    logs = tmp / "logs"
    logs.mkdir()
    secret = tmp / "team.secret"
    secret.write_text(secrets.token_hex(32) + "\n")
    secret.chmod(0o600)
    run_id = f"netns{os.getpid()}"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    with Hub(HOSTS) as hub:
        res = NetnsRun(
            out=tmp / "run",
            journals={a: tmp / "journal" / f"robot-{a}.jsonl" for a in ROBOTS},
            exits={},
            logs=logs,
            emulation="",
        )
        res.forwarding = hub.sysctl(hub.hub, "net/ipv4/ip_forward")
        if RTO_MAX_FILE.exists():
            res.rto_max = {
                ns: hub.sysctl(ns, "net/ipv4/tcp_rto_max_ms") for ns in (hub.hub, *hub.ns.values())
            }
        relay_cmd = [sys.executable, str(RELAY), "--seed", "21", "--udp"]
        relay_cmd += ["--ready", str(tmp / "relay.ready"), "--stats", str(tmp / "relay.json")]
        for h in HOSTS:
            relay_cmd += ["--map", f"{hub.hub_address(h)}:{PORT}={hub.address(h)}:{PORT}"]
        if netem_available(hub.hub, "r1"):
            # delay and loss by the kernel: half of each on either end of every link, so
            # that a path robot -> hub -> robot gets 20 ms +- 10 ms and about 5 % loss
            res.emulation = "netem"
            for h in HOSTS:
                for ns, dev in ((hub.hub, h), (hub.ns[h], "eth0")):
                    subprocess.run(
                        ["tc", "-n", ns, "qdisc", "add", "dev", dev, "root", "netem",
                         "delay", "10ms", "5ms", "loss", "2.5%"],
                        check=True,
                    )  # fmt: skip
            relay_cmd += ["--delay", "0", "--jitter", "0"]
        else:
            res.emulation = "relay delay + nftables loss"
            relay_cmd += ["--delay", repr(DELAY), "--jitter", repr(JITTER)]
            relay_cmd += ["--drop-one-in", str(LOSS_ONE_IN)]
        relay = hub.start(hub.hub, relay_cmd, logs / "relay.log", env)
        deadline = time.monotonic() + 30
        while not (tmp / "relay.ready").exists():
            assert relay.poll() is None, _log_tail(logs / "relay.log")
            assert time.monotonic() < deadline, "relay not ready"
            time.sleep(0.05)
        # the recorder listens in its own namespace; every robot connects to it (through
        # the relay, as to its peers)
        recorder = hub.start(
            hub.ns["rec"], _recorder_command(hub, tmp, run_id, secret), logs / "recorder.log", env
        )
        _wait(lambda: hub.listening(hub.ns["rec"], PORT), 60, "recorder", {"rec": recorder})
        procs = {
            a: hub.start(
                hub.ns[f"r{a}"], _robot_command(hub, a, tmp, run_id, secret), logs / f"{a}.log", env
            )
            for a in ROBOTS
        }
        # ready: every journal's head is written (the robot is connected and waits)
        _wait(lambda: all(j.exists() for j in res.journals.values()), 90, "ready", procs)
        res.direct_path = _direct_connect(hub, "r1", "r2")
        res.start = time.time() + 1.5
        (tmp / "start.tmp").write_text(f"{res.start!r}\n")
        (tmp / "start.tmp").rename(tmp / "start")
        cut_at = res.start + CUT_AT / PACE
        while time.time() < cut_at:
            assert all(p.poll() is None for p in procs.values()), "a robot exited before the cut"
            time.sleep(0.02)
        hub.cut(f"r{CUT}")
        t0 = time.time()  # the link is down
        time.sleep(CUT_FOR)
        res.cut_wall = (t0, time.time())  # until it is brought up
        hub.heal(f"r{CUT}")
        # mid-run: every connection a robot holds is one to the relay in the hub
        res.peers = {a: hub.peers(hub.ns[f"r{a}"]) for a in ROBOTS}
        res.hub_addresses = {hub.hub_address(h) for h in HOSTS}
        end = res.start + 20.0 / PACE + 60
        for a, p in procs.items():
            try:
                res.exits[a] = p.wait(max(1.0, end - time.time()))
            except subprocess.TimeoutExpired:
                res.exits[a] = hub.stop(p)
        try:
            res.recorder_exit = recorder.wait(60)
        except subprocess.TimeoutExpired:
            res.recorder_exit = hub.stop(recorder)
        res.retransmits = sum(hub.tcp_retransmits(hub.ns[f"r{a}"]) for a in ROBOTS)
        res.retransmits += hub.tcp_retransmits(hub.hub)
        res.udp_sent = {a: hub.udp_datagrams(hub.ns[f"r{a}"])[0] for a in ROBOTS}
        hub.stop(relay)
        if (tmp / "relay.json").exists():
            res.relay = json.loads((tmp / "relay.json").read_text())
    res.copies = {a: tmp / "recorded" / "heard" / f"robot-{a}.jsonl" for a in ROBOTS}
    copies = [str(c) for c in res.copies.values() if c.exists()]
    res.merge = subprocess.run(
        [sys.executable, "-m", "mascot", "record", str(CASE_STUDY), "--merge",
         *(str(res.journals[a]) for a in ROBOTS), *copies, "--out", str(res.out),
         "--no-figures"],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    return res


def test_the_hosts_reach_each_other_only_through_the_relay(netns_run, record_property):
    r = netns_run
    record_property("network_emulation", r.emulation)
    print(f"network emulation: {r.emulation}")  # shown with -rP
    assert r.forwarding == "0"
    # every namespace retries a healed link within RTO_MAX_MS (where the kernel has it)
    assert set(r.rto_max.values()) <= {str(RTO_MAX_MS)}, r.rto_max
    assert bool(r.rto_max) == RTO_MAX_FILE.exists()
    assert r.direct_path.startswith("failed"), r.direct_path
    for a in ROBOTS:
        assert r.peers[a] and r.peers[a] <= r.hub_addresses, (a, r.peers[a])
    # a full mesh of four robots: six connections, each through the relay
    assert r.relay.get("connections", 0) >= 6, r.relay
    assert r.relay["chunks"] > 1000 and r.relay["bytes"] > 0, r.relay
    if r.emulation != "netem":
        assert DELAY - JITTER <= r.relay["max_delay"]
        # packets were dropped, and TCP had to send them again
        assert r.retransmits > 0


_LINKS = re.compile(r"robot (\S+): links at the end (.*)$", re.M)


def _links(r: NetnsRun, aid: str) -> list[tuple[str, str]]:
    """Robot ``aid``'s links at the end of its run, from its log: (protocol, reliability)."""
    m = _LINKS.search((r.logs / f"{aid}.log").read_text(errors="replace"))
    assert m is not None and m.group(1) == aid, _log_tail(r.logs / f"{aid}.log")
    out = []
    for link in m.group(2).split("; "):
        src, _, rest = link.partition(" -> ")
        out.append((src.split("/")[0], rest.rpartition(" (")[2].rstrip(")")))
    return out


def test_poses_take_udp_and_the_protocol_tcp(netns_run):
    r = netns_run
    team = Team(load_scenario(CASE_STUDY))
    for a in ROBOTS:
        links = _links(r, a)
        # a reliable TCP link to each peer and the recorder, a best-effort UDP link to each
        # peer: Zenoh sends a message on the link of its reliability
        assert links.count(("tcp", "reliable")) == len(ROBOTS), (a, links)
        assert links.count(("udp", "best effort")) == len(ROBOTS) - 1, (a, links)
        assert set(links) == {("tcp", "reliable"), ("udp", "best effort")}, (a, links)
        # the poses went over UDP: a datagram per copy of a broadcast to each graph
        # neighbour (the cut robot's during the partition are lost at its own link)
        data = read_journal(r.journals[a])
        poses = len(data.entries) * len(team.neighbors[a]) * POSE_COPIES
        assert 0.9 * poses <= r.udp_sent[a] <= 1.1 * poses, (a, r.udp_sent[a], poses)
    assert r.relay["udp_datagrams"] > 0.8 * sum(r.udp_sent.values()), r.relay
    assert r.relay["udp_max_delay"] <= DELAY + JITTER + 0.005, r.relay


def test_no_message_is_lost(netns_run):
    """Every message a robot sent was taken in by its receiver, or dropped as sent from
    beyond the range (recorded): over TCP, a lost packet is sent again."""
    r = netns_run
    data = {a: read_journal(r.journals[a]) for a in ROBOTS}
    sent = {m["msg_id"]: m for d in data.values() for e in d.entries for m in e["sent"]}
    taken = {m["msg_id"] for d in data.values() for e in d.entries for m in e["obs"]["inbox"]}
    dropped = {
        ev["msg_id"]
        for d in data.values()
        for e in d.entries
        for ev in e["events"]
        if ev["type"] == "message_dropped"
    }
    # a message sent near the horizon may arrive after its receiver's last period
    late = {i for i, m in sent.items() if m["t"] > PERIODS * DT - MAX_TRANSIT}
    assert len(sent) > 20
    assert set(sent) - late <= taken | dropped, sorted(set(sent) - late - taken - dropped)


def test_every_robot_completes_its_run(netns_run):
    r = netns_run
    for a in ROBOTS:
        assert r.exits[a] == 0, f"robot {a} ({r.emulation}):\n" + _log_tail(r.logs / f"{a}.log")
    for a in ROBOTS:
        data = read_journal(r.journals[a])
        ks = [e["k"] for e in data.entries]
        assert data.end is not None, a
        # every period is journaled, the cut robot's too, but those the schedule passed
        # over (counted: a busy machine holds a process up now and then); none stalls
        # for longer, whatever the network does (a blocked send would)
        assert ks == sorted(set(ks)) and ks[0] == 0 and ks[-1] == PERIODS, a
        assert len(ks) + data.end["missed"] == PERIODS + 1, (a, data.end)
        assert max(k1 - k0 for k0, k1 in zip(ks, ks[1:], strict=False)) <= 5, a
        assert not data.end["rejected_payloads"], (a, data.end)


def _robot_times(r: NetnsRun) -> tuple[float, float]:
    """The partition in robot time (s)."""
    return ((r.cut_wall[0] - r.start) * PACE, (r.cut_wall[1] - r.start) * PACE)


def test_the_robot_cut_off_is_heard_by_no_one_and_hears_no_one(netns_run):
    r = netns_run
    lo, hi = _robot_times(r)
    assert lo == pytest.approx(CUT_AT, abs=0.1) and hi - lo == pytest.approx(
        CUT_FOR * PACE, abs=0.1
    )
    lo += MAX_AGE + DT  # what it broadcast before the cut is too old to use by then
    for a in ROBOTS:
        for e in read_journal(r.journals[a]).entries:
            if lo <= e["obs"]["t"] <= hi:
                if a == CUT:
                    assert not e["obs"]["neighbors"] and not e["obs"]["inbox"], e["obs"]
                else:
                    assert CUT not in e["obs"]["neighbors"], (a, e["obs"])
                    assert all(m["sender"] != CUT for m in e["obs"]["inbox"]), (a, e["obs"])


@dataclass(frozen=True)
class Transit:
    """One message's way (times in s of robot time)."""

    sender: str
    receiver: str
    sent: float  # its send time, on the sender's clock
    taken: float  # the period of the receiver's that took it in


def _transits(r: NetnsRun) -> list[Transit]:
    """Every message the robots took in, from their journals."""
    return [
        Transit(str(m["sender"]), a, float(m["t"]), float(e["obs"]["t"]))
        for a in ROBOTS
        for e in read_journal(r.journals[a]).entries
        for m in e["obs"]["inbox"]
    ]


def _held_by_the_partition(r: NetnsRun, m: Transit) -> bool:
    """Whether ``m`` was to or from the robot cut off, sent while (or just before) it was,
    or after the heal before TCP tried the link again."""
    lo, hi = _robot_times(r)
    # after the heal TCP tries the link again within its (capped) retransmission timeout
    retry = RTO_MAX_MS / 1000 * PACE if r.rto_max else 0.0
    return CUT in (m.sender, m.receiver) and lo - MAX_TRANSIT <= m.sent <= hi + retry


S13_TASK = 4.9
"""How long S13's task takes robot 3 from its confirmation (s; 8.64 -> 13.56 s in the
simulated case study)."""


def test_every_request_is_sent_confirmed_and_finished(netns_run):
    """Every request is sent, confirmed and finished; S13 may be confirmed too late to
    finish. As in test_field_processes: the robots' clocks and the network decide the order
    in which messages meet the periods, and when robot 3 is already executing F31's task
    it denies S13 (Section IV-C); the retry may then be confirmed less than S13's task
    before the 20 s horizon (one run: confirmed at 16.37 s)."""
    r = netns_run
    assert r.merge is not None and r.merge.returncode == 0, r.merge and r.merge.stderr
    summary = json.loads((r.out / "summary.json").read_text())
    assert len(summary["requests"]) == 6
    for q in summary["requests"]:
        assert q["sent_at"] is not None, q
        assert q["confirmed_at"] is not None, q
        late = q["name"] == "S13" and q["confirmed_at"] > PERIODS * DT - S13_TASK
        assert q["finished_at"] is not None or late, q


def test_the_run_verifies(netns_run):
    r = netns_run
    transits = _transits(r)
    held = [m for m in transits if _held_by_the_partition(r, m)]
    free = [m.taken - m.sent for m in transits if m not in held]
    assert free and max(free) <= MAX_TRANSIT, sorted(free)[-5:]
    # what the partition held back is taken in once it heals (TCP sends it again when
    # its retransmission timer, backed off over the 2 s, next fires: within 2 s of wall
    # time; where the kernel lets the namespaces cap it, within netns.RTO_MAX_MS of a try
    # lost to the relay's loss)
    _, hi = _robot_times(r)
    assert all(m.taken <= hi + CUT_FOR * PACE for m in held), held
    # the latency of the verdict: a reply is sent in the period that took its request in;
    # never less than what verify takes for a field run (the age bound). verify judges a
    # reply from its request's send time, so a request held back by the partition would
    # be judged late: the case study sends none to or from robot 2 between S12's
    # confirmation (about 1.8 s) and F24 (about 12.5 s); what the partition may hold is
    # S12's done and its ack
    latency = max(max(free) + DT / 2, MAX_AGE)
    p = subprocess.run(
        [sys.executable, "-m", "mascot", "verify", str(r.out), "--scenario", str(CASE_STUDY),
         "--tolerance", f"latency={latency:.3f}", "--json"],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert p.returncode in (0, 1), p.stderr
    found = json.loads(p.stdout)["violations"]
    assert found == [], found


def test_the_merged_record_is_the_union_of_the_journals(netns_run):
    r = netns_run
    data = {a: read_journal(r.journals[a]) for a in ROBOTS}
    rows = [row.split(",") for row in (r.out / "trajectory.csv").read_text().splitlines()[1:]]
    merged = sorted((row[1], round(float(row[0]), 6)) for row in rows)
    journaled = sorted(
        (a, round(float(e["pose"]["t"]), 6)) for a, d in data.items() for e in d.entries
    )
    assert merged == journaled  # every sample, the cut robot's during the cut too
    events = [json.loads(x) for x in (r.out / "events.jsonl").read_text().splitlines()]
    logged = [e for d in data.values() for entry in d.entries for e in entry["events"]]
    key = lambda e: json.dumps(e, sort_keys=True)  # noqa: E731
    assert sorted(map(key, events)) == sorted(map(key, logged))
    lo, hi = _robot_times(r)
    assert sum(lo <= t <= hi for a, t in merged if a == CUT) >= (hi - lo) / DT - 5


def test_the_recorder_heard_the_robots_and_the_journals_fill_its_gaps(netns_run):
    r = netns_run
    assert r.recorder_exit == 0, _log_tail(r.logs / "recorder.log")
    for a in ROBOTS:
        kept = {e["k"]: e for e in read_journal(r.journals[a]).entries}
        heard = read_journal(r.copies[a])
        # what the recorder heard is the robot's own record, period by period
        assert heard.entries and all(kept[e["k"]] == e for e in heard.entries), a
    # the merged record (journals and copies, above) is the journals' union: the robot
    # cut off lost nothing, whether the recorder heard its periods late or not at all
