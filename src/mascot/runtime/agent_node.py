"""One agent as a process: the shell around an unchanged :class:`~mascot.agent.Agent`.

Each period the world publishes the agent's observation on ``agent/<id>/tick`` (time,
position, the neighbours within range that are up, and the ``seq`` of the messages it
delivered on ``agent/<id>/inbox/<sender>``). The node waits until those messages are in,
builds the :class:`~mascot.agent.Observation`, journals it, steps the agent and publishes
the :class:`~mascot.agent.StepResult` on ``agent/<id>/out`` and its state on
``agent/<id>/state``. Every payload is unsealed with the team's secret
(:mod:`mascot.runtime.auth`: only the world's ticks, status and inbox messages count) and
passes the two gates of :mod:`mascot.runtime.wire`; a payload that fails, or provokes any
exception, is logged, counted and dropped: nothing a peer sends can stop the process.

Lifecycle: the node declares the liveliness token ``agent/<id>/alive/<instance>`` with a
name of its own (the world waits for every agent's token before it starts, admits one
process per id, the first whose token it sees, and notices a process that dies by its
token going); it refuses to start if the world already sees a process of its id, and exits
with :class:`DuplicateAgent` (status 2) when the world's ticks or status name another live
process of its id. The first tick it accepts names its run for good: a tick of another run
is rejected, as is a tick whose time is not ``k dt`` or that skips periods the world says
it ticked. On that first tick it replays its journal of the same run, if any
(:mod:`mascot.runtime.journal`): a restarted process rejoins with the state it had. If it
missed periods while it was down, it first steps once on what it observed meanwhile
(nothing: no neighbours, no messages), so the agent's own formation timeout fires as its
partner's did. It exits when the world reports the run finished or stopped, or on SIGINT /
SIGTERM (status 0).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..agent import Agent, Observation, StepResult, Velocity, agent_from_scenario
from ..agent.events import Event, make_event
from ..agent.messages import Message
from ..epsilons import TIME_EPS
from ..errors import MascotError
from ..scenario import Scenario
from .auth import NO_SECRET, Sealed, instance_name, unseal
from .bus import Bus, BusConfig
from .journal import Journal
from .keys import KeyExprError, Keys
from .payloads import result_payload
from .team import Team
from .transport import ZenohTransport
from .wire import StatusWire, TickWire, WireError, decode, encode, should_log

__all__ = ["AgentOptions", "AgentNode"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AgentOptions:
    """How ``mascot agent`` runs.

    Attributes
    ----------
    team
        The team namespace (``mascot/<team>/...``).
    bus
        The Zenoh session's configuration.
    journal
        The journal file (``None``: no journal, a restarted process starts afresh).
    inbox_wait
        Seconds to wait for the messages a tick lists before stepping without them.
    secret
        The team's secret (:mod:`mascot.runtime.auth`): ticks, status and inbox messages
        are accepted only sealed with it, and results are sealed. None: nothing is
        authenticated.
    """

    team: str
    bus: BusConfig
    journal: Path | None = None
    inbox_wait: float = 2.0
    secret: bytes | None = field(default=None, repr=False)


class DuplicateAgent(MascotError):
    """Another process runs this agent id and the world admitted it (exit status 2)."""


class AgentNode:
    """Runs agent ``agent_id`` of ``scenario`` on the team's Zenoh network."""

    def __init__(self, scenario: Scenario, agent_id: str, options: AgentOptions) -> None:
        ids = [a.id for a in scenario.agents]
        if agent_id not in ids:
            raise MascotError(
                f"no agent {agent_id!r} in scenario {scenario.name} (agents: {', '.join(ids)})"
            )
        self.scenario = scenario
        self.id = agent_id
        self.options = options
        self.keys = Keys(options.team)
        self.team = Team(scenario)
        self.dt = scenario.controller.dt
        self.agent = self._fresh_agent()
        self.rejected: Counter[str] = Counter()
        self.timing: defaultdict[str, float] = defaultdict(float)
        """Wall seconds spent handling inputs, stepping and publishing, and periods."""
        self.run_id: str | None = None
        self.last_k = -1
        self._q: queue.Queue[tuple[str, str, bytes]] = queue.Queue()
        self._transport: ZenohTransport | None = None
        self._journal = Journal(options.journal, agent_id) if options.journal else None
        self._sent_plan: Any = None
        self._sent_replans: int | None = None
        self._sent_state: tuple[str, str | None] | None = None
        self._state_every = max(1, round(0.1 / self.dt))
        self._bus: Bus | None = None
        self._out: Sealed | None = None
        self._secret = options.secret
        self.instance = instance_name(self._secret, agent_id)
        """This process's name in its liveliness token (``agent/<id>/alive/<instance>``)."""

    def _fresh_agent(self) -> Agent:
        return agent_from_scenario(self.scenario, self.id)

    # ----------------------------------------------------------------- run
    def run(self, stop: threading.Event) -> int:
        """Serve ticks until the run ends or ``stop`` is set; return the exit status.

        Parameters
        ----------
        stop
            Set (e.g. by a signal handler) to stop early.
        """
        if self.options.secret is None:
            log.warning(NO_SECRET)
        bus = self._bus = Bus(self.options.bus)
        self._out = Sealed(bus, self._secret)
        self._transport = ZenohTransport(bus, self.keys, self.team)
        try:
            if not self._wait_for_world(bus, stop):
                return 0
            if self._already_running(bus, stop):
                raise MascotError(f"agent {self.id} of team {self.options.team} is already running")
            bus.subscribe(self.keys.inbox_all(self.id), lambda k, p: self._q.put(("inbox", k, p)))
            bus.subscribe(self.keys.tick(self.id), lambda k, p: self._q.put(("tick", k, p)))
            bus.subscribe(self.keys.status, lambda k, p: self._q.put(("status", k, p)))
            bus.declare_token(self.keys.alive(self.id, self.instance))
            log.info(
                "agent %s of team %s up (process %s, %s)",
                self.id,
                self.options.team,
                self.instance,
                "authenticated" if self._secret is not None else "NOT authenticated",
            )
            while not stop.is_set():
                try:
                    kind, key, payload = self._q.get(timeout=0.2)
                except queue.Empty:
                    continue
                c0 = time.perf_counter()
                end = self._handle(kind, key, payload, stop) == "end"
                self.timing["handle_s"] += time.perf_counter() - c0
                if end:
                    break
            return 0
        finally:
            if self.rejected:
                log.warning(
                    "agent %s rejected %d payloads: %s",
                    self.id,
                    sum(self.rejected.values()),
                    dict(self.rejected),
                )
            if self._journal is not None:
                self._journal.close()
            n = max(1, self.timing["periods"])
            log.info(
                "agent %s: %d periods; per period %.3f ms handling, of which %.3f ms stepping "
                "and %.3f ms publishing",
                self.id,
                self.timing["periods"],
                1e3 * self.timing["handle_s"] / n,
                1e3 * self.timing["step_s"] / n,
                1e3 * self.timing["publish_s"] / n,
            )
            bus.close()

    def _wait_for_world(self, bus: Bus, stop: threading.Event) -> bool:
        """Block until the team's world is on the network (False if stopped first)."""
        seen = threading.Event()
        bus.watch_liveliness(self.keys.world_alive, lambda k, up: seen.set() if up else None)
        t0 = time.monotonic()
        while not seen.wait(0.2):
            if stop.is_set():
                return False
            if time.monotonic() - t0 > 10.0:
                log.info("agent %s: waiting for the world of team %s", self.id, self.options.team)
                t0 = time.monotonic()
        return True

    def _already_running(self, bus: Bus, stop: threading.Event) -> bool:
        """Whether a process with this agent's id is on the network: the world's status
        lists the agents whose liveliness token it sees (it is connected to all of them);
        without a status within 2 s, ask the network for the token."""
        got: list[StatusWire] = []
        seen = threading.Event()

        def on_status(key: str, payload: bytes) -> None:
            if not seen.is_set():
                try:
                    got.append(decode(StatusWire, unseal(self._secret, key, payload)))
                    seen.set()
                except WireError:
                    pass

        unsubscribe = bus.subscribe(self.keys.status, on_status)
        try:
            deadline = time.monotonic() + 2.0
            while not seen.wait(0.1):
                if stop.is_set() or time.monotonic() > deadline:
                    return bool(bus.tokens(self.keys.alive(self.id), timeout=1.0))
            return self.id in got[0].alive
        finally:
            unsubscribe()

    def _handle(self, kind: str, key: str, payload: bytes, stop: threading.Event) -> str | None:
        try:
            info = self.keys.parse(key)
            if kind == "inbox":
                self._on_inbox(key, payload)
            elif kind == "tick":
                if info.agent != self.id or info.channel != "tick":
                    raise WireError(f"tick on {key!r} is not for agent {self.id}")
                self._on_tick(decode(TickWire, unseal(self._secret, key, payload)), stop)
            else:
                st = decode(StatusWire, unseal(self._secret, key, payload))
                self._check_admitted(st.admitted.get(self.id))
                if st.state in ("finished", "stopped") and st.run == self.run_id:
                    log.info("agent %s: run %s %s at t = %.2f s", self.id, st.run, st.state, st.t)
                    return "end"
        except (WireError, KeyExprError) as err:
            self._reject(kind, key, err)
        except DuplicateAgent:
            raise
        except Exception as err:  # nothing a peer sends may take the process down
            log.exception("agent %s: %s on %s failed", self.id, kind, key)
            self._reject(kind, key, err)
        return None

    def _check_admitted(self, instance: str | None) -> None:
        """The world names ``instance`` as the process it admitted for this id: if that is
        another process and its token is on the network, this one is the duplicate.

        Raises
        ------
        DuplicateAgent
            Another live process holds the id.
        """
        if instance is None or instance == self.instance or self._bus is None:
            return
        if self._bus.tokens(self.keys.alive(self.id, instance), timeout=1.0):
            raise DuplicateAgent(
                f"agent {self.id} of team {self.options.team} is already running "
                f"(the world admitted process {instance}, not this one)"
            )

    def _reject(self, kind: str, key: str, err: Exception) -> None:
        self.rejected[kind] += 1
        if should_log(self.rejected[kind]):
            log.warning("agent %s rejected %s on %s: %s", self.id, kind, key, err)

    # --------------------------------------------------------------- inbox
    def _on_inbox(self, key: str, payload: bytes) -> None:
        assert self._transport is not None
        self._transport.accept(key, unseal(self._secret, key, payload), receiver=self.id)

    def _collect(self, tick: TickWire, stop: threading.Event) -> tuple[Message, ...]:
        """The messages ``tick`` lists, waiting (bounded) for those not yet arrived."""
        tr = self._transport
        assert tr is not None
        if tick.inbox is None:
            return tr.receive(self.id)
        deadline = time.monotonic() + self.options.inbox_wait
        deferred: list[tuple[str, str, bytes]] = []
        while not tr.has(self.id, tick.inbox) and not stop.is_set():
            left = deadline - time.monotonic()
            if left <= 0:
                break
            try:
                item = self._q.get(timeout=left)
            except queue.Empty:
                continue
            if item[0] == "inbox":
                try:
                    self._on_inbox(item[1], item[2])
                except Exception as err:  # WireError, KeyExprError, or worse: never fatal
                    self._reject("inbox", item[1], err)
            else:
                deferred.append(item)
        for item in deferred:
            self._q.put(item)
        msgs, missing = tr.take(self.id, tick.inbox)
        if missing:
            log.warning(
                "agent %s: tick %d: messages %s did not arrive; stepping without them",
                self.id,
                tick.k,
                missing,
            )
        return msgs

    # ---------------------------------------------------------------- tick
    def _on_tick(self, tick: TickWire, stop: threading.Event) -> None:
        self.team.check_tick(tick, agent=self.id)
        if tick.instance is not None and tick.instance != self.instance:
            self._check_admitted(tick.instance)
            raise WireError(f"tick {tick.k} is for process {tick.instance}, not this one")
        if self.run_id is not None and tick.run != self.run_id:
            raise WireError(f"tick of run {tick.run!r}; this process is in run {self.run_id}")
        self._check_clock(tick)
        extra: list[Event] = []
        joined = self.run_id is None
        if joined:
            extra = self._join(tick)
        if tick.k <= self.last_k:
            log.debug("agent %s: stale tick %d ignored", self.id, tick.k)
            return
        if tick.k > self.last_k + 1 and self.last_k >= 0:
            # The world ticks an agent that is up every period; it skips periods only of
            # an agent it took for lost after it last ticked it (last_k <= ticked < k - 1).
            if not joined and not self.last_k <= tick.ticked < tick.k - 1:
                raise WireError(
                    f"tick {tick.k} skips periods {self.last_k + 1}..{tick.k - 1} but says "
                    f"this agent was last ticked in period {tick.ticked}"
                )
            extra += self._silence(tick)
        inbox = self._collect(tick, stop)
        obs = Observation(
            tick.t,
            tick.position,
            dict(tick.neighbors),
            inbox,
            tick.body,
            None if tick.points is None else dict(tick.points),
        )
        if self._journal is not None:
            self._journal.append(tick.k, obs)
        c0 = time.perf_counter()
        res = self._step(obs)
        c1 = time.perf_counter()
        self.last_k = tick.k
        self._publish(tick, res, extra)
        self.timing["step_s"] += c1 - c0
        self.timing["publish_s"] += time.perf_counter() - c1
        self.timing["periods"] += 1

    def _step(self, obs: Observation) -> StepResult:
        try:
            return self.agent.step(obs)
        except Exception as err:  # the agent must not take the process down
            log.exception("agent %s: step at t = %.3f failed", self.id, obs.t)
            ev = make_event(obs.t, "agent_error", self.id, reason=f"{type(err).__name__}: {err}")
            return StepResult(Velocity((0.0, 0.0)), (), (ev,), "nav", None)

    def _check_clock(self, tick: TickWire) -> None:
        """A tick's time is its period's: ``t = k dt`` (the world's clock has no other)."""
        if abs(tick.t - tick.k * self.dt) > TIME_EPS * max(1.0, tick.t):
            raise WireError(f"tick {tick.k}: t = {tick.t!r} is not k dt = {tick.k * self.dt!r}")

    def _join(self, tick: TickWire) -> list[Event]:
        """First tick this process accepts: it joins that run for good (a tick of another
        run is rejected from then on) and replays the journal of the run, if any."""
        self.run_id = tick.run
        extra: list[Event] = []
        if self._journal is None:
            return extra
        t0 = time.perf_counter()
        n = 0
        last: StepResult | None = None
        for k, obs in self._journal.replay(tick.run):
            last = self._step(obs)
            self.last_k = k
            n += 1
        self._journal.open(tick.run, keep=n > 0)
        if n:
            log.warning(
                "agent %s rejoins run %s: replayed %d journaled periods (to k = %d) in %.2f s",
                self.id,
                tick.run,
                n,
                self.last_k,
                time.perf_counter() - t0,
            )
            if last is not None and tick.acked < self.last_k:
                extra.extend(last.events)  # the world never got the last period's result
        return extra

    def _silence(self, tick: TickWire) -> list[Event]:
        """Periods missed while down: step once on what was observed then (nothing).

        The step is timed so that the agent's own partner timeout fires exactly when its
        partners' did: they last saw it in period ``tick.ticked``, which may be one later
        than the last period it stepped on (it died before answering that tick).
        """
        k = tick.k - 1
        lag = max(0, tick.ticked - self.last_k) if tick.ticked >= 0 else 0
        t = tick.t - self.dt * (1 + lag)
        obs = Observation(t, tick.position, {}, ())
        log.warning(
            "agent %s: down from k = %d to %d; stepping on silence at t = %.2f",
            self.id,
            self.last_k + 1,
            k,
            t,
        )
        if self._journal is not None:
            self._journal.append(k, obs)
        res = self._step(obs)
        self.last_k = k
        return list(res.events)

    def _publish(self, tick: TickWire, res: StepResult, extra: list[Event]) -> None:
        assert self._bus is not None
        plan = res.plan.remaining() if res.plan is not None else self._sent_plan
        replans = res.plan.replans if res.plan is not None else self._sent_replans
        payload = result_payload(
            tick.k,
            self.id,
            tick.t,
            res,
            plan=plan if plan != self._sent_plan else None,
            replans=replans if replans != self._sent_replans else None,
            extra_events=extra,
        )
        self._sent_plan, self._sent_replans = plan, replans
        assert self._out is not None
        self._out.put(self.keys.out(self.id), encode(payload))
        # the state at 10 Hz and whenever the mode or the goal changes
        now = (res.mode, res.goal)
        if now != self._sent_state or tick.k % self._state_every == 0:
            self._sent_state = now
            state = {
                "agent": self.id,
                "k": tick.k,
                "t": tick.t,
                "position": list(tick.position),
                "mode": res.mode,
                "goal": res.goal,
            }
            self._out.put(self.keys.state(self.id), encode(state))
