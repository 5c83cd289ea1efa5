"""One robot as a process in field mode: its agent, its port, its journal and its radio,
with no world.

:class:`RobotNode` is the shell around :class:`~mascot.field.loop.RobotLoop`: it keeps the
clocks and the sockets the loop does without. Every ``controller.dt`` of the robot's
clock (:class:`~mascot.field.schedule.Schedule`, drift-free, late periods counted) it

1. takes in what arrived on the team's Zenoh network: the pose broadcasts of the others
   (``field/<id>/pose``) and the messages sent to it (``field/<self>/msg/<sender>``),
   each unsealed with the team's secret (:mod:`mascot.runtime.auth`) and passed through
   the two gates (schema: :mod:`mascot.field.wire` with :mod:`mascot.runtime.wire`'s
   codec; team: :class:`~mascot.runtime.team.Team` for messages, the key's robot for a
   pose); a payload that fails, or provokes any exception, is counted, logged and
   dropped: nothing a peer sends stops the process;
2. reads its pose from its port (:mod:`mascot.field.ports`), steps the agent, writes the
   command to the port;
3. journals the period (:mod:`mascot.field.journal`, before anything is sent), broadcasts
   its pose, sends its messages, one key per receiver, and publishes the journal line for
   recorders (``field/<id>/log``), all sealed, through a :class:`~mascot.field.sender.Sender`
   (a thread of its own: nothing the network does holds up a period). The pose is
   published best effort, everything else reliably: given ``udp/`` locators beside the
   ``tcp/`` ones, the robot holds two links per peer (:func:`pose_links`) and its poses
   take UDP, where a lost datagram costs one sample instead of a TCP stall.

The robot's clock counts seconds from the run's start (an agreed wall time, or the time
a start file names): on one host every robot reads the same clock. ``pace`` X runs the
robot's clock X times as fast as the wall clock (a trial at X = 1 is real time).

One process per id: the robot declares the liveliness token ``field/<id>/alive/<instance>``
and refuses to start while another process of its id holds one. A restarted process
replays its journal of the same run (the agent is deterministic: the same observations
rebuild its state), puts its port back at the last journaled pose when the port can
(:meth:`~mascot.field.ports.SimPort.resume`) and goes on with the period that is due.
It ends at the horizon, or on SIGINT / SIGTERM, stopping its robot first.
"""

from __future__ import annotations

import gc
import logging
import queue
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..agent import agent_from_scenario
from ..errors import MascotError
from ..runtime.auth import NO_SECRET, Sealed, instance_name, unseal
from ..runtime.bus import Bus, BusConfig, BusError, protocol_of
from ..runtime.keys import KeyExprError
from ..runtime.payloads import message_payload, to_message
from ..runtime.team import Team
from ..runtime.wire import WireError, decode, encode, should_log
from ..scenario import Scenario
from .journal import FieldJournal, journal_text, log_payload
from .loop import RobotLoop
from .ports import PortFactory, RobotPort, port_factory
from .schedule import Schedule
from .sender import Sender
from .wire import FieldKeys, FieldMessageWire, PoseWire

__all__ = ["RobotOptions", "RobotNode", "wait_for_start", "pose_links"]

log = logging.getLogger(__name__)

_SWITCH_INTERVAL = 2e-4
"""The interpreter's thread switch interval in a robot process (s)."""


@dataclass(frozen=True)
class RobotOptions:
    """How ``mascot robot`` runs.

    Attributes
    ----------
    team
        The team namespace (``mascot/<team>/field/...``).
    bus
        The Zenoh session's configuration.
    run
        The run's id (the journal's head names it).
    start
        The wall time (``time.time()``) at which the robot's clock reads 0; None: the
        time ``start_file`` names, once it is written (read after the robot is ready).
    start_file
        Where the start time is written (when ``start`` is None).
    start_timeout
        Wall seconds to wait for the start file.
    journal
        The journal file (None: no journal; a restart starts afresh).
    secret
        The team's secret; None: nothing is authenticated.
    pace
        The robot's clock runs ``pace`` times as fast as the wall clock.
    max_age
        The age bound of a neighbour's pose (s; None: 3 dt).
    horizon
        The last period's time (s; None: the scenario's horizon).
    """

    team: str
    bus: BusConfig
    run: str
    start: float | None
    start_file: Path | None = None
    start_timeout: float = 60.0
    journal: Path | None = None
    secret: bytes | None = field(default=None, repr=False)
    pace: float = 1.0
    max_age: float | None = None
    horizon: float | None = None


BEST_EFFORT_PROTOCOLS = frozenset({"udp"})
"""Zenoh link protocols that carry best-effort traffic (no retransmission)."""
LINK_SETTINGS: tuple[tuple[str, Any], ...] = (
    ("transport/unicast/open_timeout", 2000),
    ("transport/link/tx/keep_alive", 10),
)
"""Zenoh settings of a robot with UDP links (unless a Zenoh file is given). A UDP link's
handshake is not retransmitted. When the datagram lost is the last (the accepting side's
``OpenAck``), the accepting side holds a link the opening side never completed, and sends
its poses into it, until the opening side, still waiting, receives a keep-alive or a
pose on it, answers ``Close`` and tries again; otherwise until the link's lease (10 s)
runs out. So a keep-alive every second (ten per lease, not four) and an open timeout of
2 s: longer than that second, shorter than Zenoh's 10 s for any other datagram lost."""
LINK_ORDER_TIMEOUT = 5.0
"""How long a robot with UDP links waits, opening its session, for a TCP link to every
reliable endpoint it was given, one after the other (wall s); if one is not up by then it
opens the session again and connects to them all in the background, in any order."""
POSE_COPIES = 2
"""How many times a robot with UDP links sends each pose broadcast, back to back. A lost
datagram makes the neighbour's newest pose a period older when it is used, which often
puts it past the age bound (a period plus the network's delay is near it already): the
neighbour drops out for that period, and a follower that loses its leader for a period
has no estimate of the leader's velocity in the next (the sampled law (13) takes it from
two sightings one period apart, control/sampled.py). Two copies lose a broadcast only
when both are lost (0.25 % at 5 % independent loss); the receiver keeps the newest
broadcast, so the second copy changes nothing else."""
LINK_WAIT = 5.0
"""How long a robot with UDP links waits, before it is ready, for a link to each endpoint
it was given (wall s); it goes on without those still missing (they are retried), with a
warning."""


def pose_links(config: BusConfig, ordered: bool = True) -> BusConfig:
    """``config`` with a link per protocol to each peer where its locators name a
    best-effort protocol (``udp/``) beside a reliable one (``tcp/``, ``tls/``, ...): Zenoh's
    ``max_links`` the number of protocols, unless ``config`` sets it, and the settings
    :data:`LINK_SETTINGS` unless a Zenoh file is given. Zenoh sends each message on the
    link whose reliability matches, so the best-effort pose broadcasts go over UDP and the
    messages, journal lines and Zenoh's own declarations over TCP. Otherwise ``config``
    unchanged.

    A transport's first link carries everything until the second opens, and a UDP
    handshake is quicker than TCP's: ``ordered`` connects to the reliable endpoints first,
    one after the other, each until it is up (Zenoh's per-endpoint ``exit_on_failure``),
    within :data:`LINK_ORDER_TIMEOUT` in all (``connect/timeout_ms``; the session does not
    open if one is not up by then), and only then to the UDP ones, so that no declaration
    travels over UDP.

    Parameters
    ----------
    config
        The robot's bus configuration (``--listen``, ``--endpoint``).
    ordered
        Connect the reliable endpoints first (see above).
    """
    protocols = {protocol_of(e) for e in (*config.listen, *config.connect)}
    if config.max_links is not None or len(protocols) < 2:
        return config
    if not protocols & BEST_EFFORT_PROTOCOLS:
        return config
    settings = LINK_SETTINGS if config.config_file is None else ()
    connect = config.connect
    if ordered:
        first = [e for e in connect if protocol_of(e) not in BEST_EFFORT_PROTOCOLS]
        then = [e for e in connect if protocol_of(e) in BEST_EFFORT_PROTOCOLS]
        if first and then:
            mark = "exit_on_failure=true"
            connect = tuple(f"{e};{mark}" if "#" in e else f"{e}#{mark}" for e in first)
            connect += tuple(then)
            settings += (("connect/timeout_ms", round(1000 * LINK_ORDER_TIMEOUT)),)
    return replace(
        config,
        connect=connect,
        max_links=len(protocols),
        settings=settings + config.settings,
    )


def wait_for_start(path: Path, stop: threading.Event, timeout: float) -> float | None:
    """The start time written to ``path`` (one number, wall seconds), waiting for the file.

    Parameters
    ----------
    path
        The start file (written atomically by whoever starts the team).
    stop
        Set to stop waiting.
    timeout
        Seconds to wait at most.

    Raises
    ------
    MascotError
        The file did not appear in time, or does not hold one number.
    """
    t0 = time.monotonic()
    while not path.exists():
        if stop.is_set():
            return None
        if time.monotonic() - t0 > timeout:
            raise MascotError(f"--start-file {path}: not written within {timeout:g} s")
        time.sleep(0.02)
    text = path.read_text(encoding="utf-8", errors="replace")[:100].strip()
    try:
        return float(text)
    except ValueError:
        raise MascotError(f"--start-file {path}: not a number: {text[:40]!r}") from None


class RobotNode:
    """Runs robot ``agent_id`` of ``scenario`` in field mode.

    Parameters
    ----------
    scenario
        The scenario (the same file on every robot).
    agent_id
        The robot's agent id.
    options
        How to run.
    port
        The port's factory (default: the ``sim`` port), or a port's name
        (:func:`~mascot.field.ports.port_factory`).
    """

    def __init__(
        self,
        scenario: Scenario,
        agent_id: str,
        options: RobotOptions,
        port: PortFactory | str = "sim",
    ) -> None:
        specs = {a.id: a for a in scenario.agents}
        if agent_id not in specs:
            raise MascotError(
                f"no agent {agent_id!r} in scenario {scenario.name} (agents: {', '.join(specs)})"
            )
        if not options.pace > 0:
            raise MascotError(f"--pace must be > 0, got {options.pace}")
        self.scenario = scenario
        self.id = agent_id
        self.options = options
        self.keys = FieldKeys(options.team)
        self.team = Team(scenario)
        self.dt = scenario.controller.dt
        self.horizon = scenario.horizon if options.horizon is None else options.horizon
        self.rejected: Counter[str] = Counter()
        self._q: queue.Queue[tuple[str, bytes]] = queue.Queue()
        self._secret = options.secret
        self.instance = instance_name(self._secret, agent_id)
        # the robot's clock: wall seconds since the start, times the pace, read on the
        # monotonic clock (an NTP step of the wall clock mid-run moves nothing)
        self._mono0 = 0.0 if options.start is None else self._monotonic_of(options.start)
        factory = port_factory(port) if isinstance(port, str) else port
        self.port: RobotPort = factory(specs[agent_id], self.clock)
        self.loop = RobotLoop(
            scenario, agent_id, agent_from_scenario(scenario, agent_id), options.max_age
        )
        self.journal = FieldJournal(options.journal, agent_id) if options.journal else None
        self.head: dict[str, Any] = {}
        self._pose_copies = 1

    def _open_bus(self) -> Bus:
        """The robot's Zenoh session: with UDP links, its TCP links first (:func:`pose_links`),
        or, if a peer is not up within :data:`LINK_ORDER_TIMEOUT`, all in the background."""
        config = self.options.bus
        ordered = pose_links(config)
        if ordered.connect == pose_links(config, ordered=False).connect:
            return Bus(ordered)
        try:
            return Bus(ordered)
        except BusError:
            log.warning(
                "robot %s: not linked over TCP to every endpoint within %g s; connecting to "
                "them in the background (a UDP link may open first and carry what is reliable "
                "until the TCP one is up)",
                self.id,
                LINK_ORDER_TIMEOUT,
            )
            return Bus(pose_links(config, ordered=False))

    @staticmethod
    def _monotonic_of(wall: float) -> float:
        return time.monotonic() + (wall - time.time())

    def clock(self) -> float:
        """The robot's clock: seconds since the run's start (negative before it)."""
        return self.options.pace * (time.monotonic() - self._mono0)

    # ----------------------------------------------------------------- run
    def run(self, stop: threading.Event) -> int:
        """Run the robot to the horizon or until ``stop`` is set; return the exit status.

        Parameters
        ----------
        stop
            Set (e.g. by a signal handler) to stop early.

        Raises
        ------
        MascotError
            Another process of this robot's id is on the network.
        """
        if self._secret is None:
            log.warning(NO_SECRET)
        try:
            bus = self._open_bus()
        except Exception:
            self.port.stop()  # the port may hold a session of its own (the ros2 port's)
            raise
        # every publication from a thread of its own: the network never holds up a period
        out = Sender(Sealed(bus, self._secret), self.id)
        try:
            # with UDP links, linked to every endpoint given before anything is declared
            # (a declaration takes TCP, not a UDP link opened first) and before ready
            # (the journal's head): the poses then take UDP from the first period
            udp = bus.config is not self.options.bus  # pose_links gave it UDP links
            short = bus.wait_for_links(self.options.bus.connect, LINK_WAIT) if udp else []
            self._pose_copies = POSE_COPIES if udp else 1
            if short:
                log.warning(
                    "robot %s: no %s link yet to some of its endpoints after %g s; "
                    "going on (retried meanwhile)",
                    self.id,
                    "/".join(short),
                    LINK_WAIT,
                )
            if bus.tokens(self.keys.alive(self.id), timeout=0.5):
                raise MascotError(f"robot {self.id} of team {self.options.team} is already running")
            # the broadcasts of its graph's neighbours only: no other pose is ever used
            for b in sorted(self.team.neighbors[self.id]):
                bus.subscribe(self.keys.pose(b), lambda k, p: self._q.put((k, p)))
            bus.subscribe(self.keys.inbox(self.id), lambda k, p: self._q.put((k, p)))
            bus.declare_token(self.keys.alive(self.id, self.instance))
            first = self._resume()
            self._publish(out, "null")  # the head alone: a recorder learns of the robot
            if self.options.start is None:
                if self.options.start_file is None:
                    raise MascotError("a robot needs a start time or a start file")
                start = wait_for_start(self.options.start_file, stop, self.options.start_timeout)
                if start is None:
                    return 0
                self._mono0 = self._monotonic_of(start)
            late = self.clock() - self.horizon
            if late > self.dt:
                raise MascotError(
                    f"the run's start is {late + self.horizon:.3f} s of the robot's clock ago: "
                    f"its horizon of {self.horizon:g} s is over (check --start-at)"
                )
            # what start-up made stays: the collector no longer walks it in the periods
            gc.collect()
            gc.freeze()
            # a period that wakes while a Zenoh thread runs a callback waits for the GIL
            # at most this long (Python's default is 5 ms, half a period)
            sys.setswitchinterval(_SWITCH_INTERVAL)
            sched = Schedule(
                self.dt / self.options.pace, self._mono0, time.monotonic, time.sleep, name=self.id
            )
            sched.resume_at(first)
            steps = int(round(self.horizon / self.dt))
            log.info(
                "robot %s of team %s up (process %s, %s), run %s from period %d",
                self.id,
                self.options.team,
                self.instance,
                "authenticated" if self._secret is not None else "NOT authenticated",
                self.options.run,
                first,
            )
            log.info("robot %s: links %s", self.id, "; ".join(bus.links()) or "none yet")
            while not stop.is_set():
                k = sched.wait()
                if k > steps:
                    break
                self._period(k, out)
            self._end(sched, out)
            log.info("robot %s: links at the end %s", self.id, "; ".join(bus.links()) or "none")
            return 0
        finally:
            try:
                self.port.stop()
            finally:
                if self.journal is not None:
                    self.journal.close()
                out.close(timeout=5.0)
                bus.close()

    def _resume(self) -> int:
        """Replay the journal of this run, if any; the first period to run."""
        self.head = {
            "run": self.options.run,
            "agent": self.id,
            "field": 1,
            "dt": self.dt,
            "max_age": self.loop.max_age,
            "clock_sync_bound": 0.0,
            "pace": self.options.pace,
            "horizon": self.horizon,
        }
        if self.journal is None:
            return 0
        n, last_k, last = 0, -1, None
        for k, obs, entry in self.journal.replay(self.options.run):
            self.loop.step(obs)
            last_k, last, n = k, entry, n + 1
        self.journal.open(self.head, keep=n > 0)
        if n and last is not None:
            resume = getattr(self.port, "resume", None)
            if callable(resume):
                resume(last)
            log.warning(
                "robot %s rejoins run %s: replayed %d journaled periods (to k = %d)",
                self.id,
                self.options.run,
                n,
                last_k,
            )
        return last_k + 1

    def _period(self, k: int, out: Sender) -> None:
        # the pose first, as close to the period's start as the clock allows (what
        # arrived is then taken in: it is predicted to the pose's time either way)
        pose = self.port.read()
        self._drain()
        # the agent steps at its period's time k dt (its flows count periods: the
        # follower's memory of the leader is of the period before); the pose keeps the
        # time stamp the port gave it (the trajectory's row)
        res = self.loop.period(k, k * self.dt, pose)
        self.port.command(res.result.control)
        line = journal_text(res.entry)  # once: the journal's line is the published one
        if self.journal is not None:
            self.journal.append_text(line)
        # latest-value data: best effort (a lost one is replaced by the next period's)
        bcast = encode(res.pose)
        for _ in range(self._pose_copies):
            out.put(self.keys.pose(self.id), bcast, droppable=True, best_effort=True)
        self._publish(out, line, droppable=True)
        for m in res.result.outbox:
            payload = {"message": message_payload(m), "sender_body": list(pose.body)}
            out.put(self.keys.message(m.receiver, self.id), encode(payload))

    def _drain(self) -> None:
        """Take in everything that arrived since the last period."""
        while True:
            try:
                key, payload = self._q.get_nowait()
            except queue.Empty:
                return
            try:
                self._accept(key, payload)
            except (WireError, KeyExprError) as err:
                self._reject(key, err)
            except Exception as err:  # nothing a peer sends may take the process down
                log.exception("robot %s: payload on %s failed", self.id, key)
                self._reject(key, err)

    def _accept(self, key: str, payload: bytes) -> None:
        robot, channel, sender = self.keys.parse(key)
        data = unseal(self._secret, key, payload)
        if channel == "pose":
            if robot == self.id:
                return  # its own broadcast
            w = decode(PoseWire, data)
            if w.agent != robot:
                raise WireError(f"pose of {w.agent!r} on the key of {robot!r}")
            if robot not in self.team.neighbors:
                raise WireError(f"pose of {robot!r}, not an agent of the team")
            ahead = w.t - self.clock()
            if self.loop.max_age is not None and ahead > self.loop.max_age:
                # a sample from the future would stay "newest" and hide the real ones
                raise WireError(f"pose of {robot!r} stamped {ahead:.3f} s ahead of this clock")
            self.loop.hear_pose(w)
            return
        assert sender is not None
        if robot != self.id:
            raise WireError(f"message on {key!r} is not for robot {self.id}")
        m = decode(FieldMessageWire, data)
        self.team.check_message(m.message, sender=sender, receiver=self.id)
        self.loop.hear_message(to_message(m.message), m.sender_body)

    def _reject(self, key: str, err: Exception) -> None:
        kind = "pose" if key.endswith("/pose") else "message"
        self.rejected[kind] += 1
        if should_log(self.rejected[kind]):
            log.warning("robot %s rejected %s on %s: %s", self.id, kind, key, err)

    def _publish(self, out: Sender, line: str, droppable: bool = False) -> None:
        """Publish a journal line's text (:func:`journal_text`, after it is journaled) with
        the head, for recorders (a period's line is droppable: the journal keeps it)."""
        out.put(self.keys.log(self.id), log_payload(self.head, line), droppable=droppable)

    def _end(self, sched: Schedule, out: Sender) -> None:
        stats: dict[str, Any] = {
            "late": sched.late,
            "missed": sched.missed,
            "max_lateness_s": round(sched.max_lateness * self.options.pace, 6),
            "rejected_payloads": dict(self.rejected),
            "dropped_out_of_range": self.loop.dropped_total,
        }
        # a port's own figures (the ros2 port's largest pose correction, for verify)
        port_stats = getattr(self.port, "stats", None)
        if callable(port_stats):
            stats.update(port_stats())
        line = journal_text({"end": stats})
        if self.journal is not None:
            self.journal.append_text(line)
        self._publish(out, line)
        log.info(
            "robot %s: run %s ended; %d late and %d missed periods (max lateness %.1f ms)",
            self.id,
            self.options.run,
            sched.late,
            sched.missed,
            1e3 * sched.max_lateness,
        )
