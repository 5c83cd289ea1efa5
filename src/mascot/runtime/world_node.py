"""The world as a process: simulated dynamics, the radio, the clock and the records of a
distributed run.

The node owns a :class:`~mascot.sim.world.World` whose agents are remote: it reuses
``World.observe`` (positions, neighbours within ``r``, the inbox) and ``World.advance``
(records, message delivery within ``r``, integration of every agent's velocity command through
its robot model; it holds no controller)
unchanged, with :class:`~mascot.runtime.radio.RadioTransport` as the world's transport
(seeded drops, fixed and variable delays, agents that are down). Each period ``k``:

1. for every agent that is up: its inbox messages on ``agent/<id>/inbox/<sender>`` (each
   with a delivery number ``seq``), then its tick on ``agent/<id>/tick`` (time, position,
   the neighbours within ``r`` that are up, the ``seq`` list);
2. the results on ``agent/<id>/out``, validated (:mod:`mascot.runtime.wire`):
   ``lockstep`` waits until every agent that is up has answered (deterministic: the same
   run as the in-process simulator); ``realtime`` waits until the period's wall-clock
   deadline and uses the latest control of an agent that is late;
3. ``World.advance`` with those results (an agent that is down holds still).

One process per agent id is admitted: the first whose liveliness token
``agent/<id>/alive/<instance>`` the world sees holds the id while its token is there;
ticks and the status name it, so a second process of the id learns it is refused and
exits. Agents that die are noticed by their token going (or, for a hung process, by its
own oldest unanswered tick being older than ``answer_timeout`` s, each agent judged by
its own answers): the world records ``agent_lost``, leaves the agent out of everyone's
neighbours and drops messages to and from it, so its partners' formation timeouts fire. A
process that comes back (token again, or a late answer) is recorded as
``agent_rejoined`` and ticked again. With a secret every payload is sealed and every
result unsealed (:mod:`mascot.runtime.auth`).

Every ``checkpoint`` wall seconds the node writes the run files of the part that ran (so a
world killed outright leaves them); at the end of the horizon, or when stopped (SIGINT /
SIGTERM), it writes the final run files with :func:`mascot.sim.run.write_outputs` (every
file atomically; after a checkpoint, as one set replacing the checkpoint's,
:mod:`mascot.run.checkpoint`) and publishes the run's status, which ends the agent processes.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
import uuid
from collections import Counter, defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..agent import FormationStatus, PlanStatus, StepResult, Velocity
from ..agent.events import make_event
from ..errors import MascotError
from ..run.record import RunRecord
from ..scenario import Scenario
from ..sim.run import write_outputs
from ..sim.world import World
from .auth import NO_SECRET, Sealed, check_instance, unseal
from .bus import Bus, BusConfig
from .keys import KeyExprError, Keys
from .options import CLOCKS, RunOptions
from .payloads import to_step_result
from .radio import RadioTransport
from .team import Team
from .transport import ZenohTransport
from .wire import ResultWire, WireError, decode, encode, should_log

__all__ = ["CLOCKS", "WorldOptions", "WorldNode"]

log = logging.getLogger(__name__)

STATUS_WHILE_WAITING = 0.02
"""Seconds between the world's status publications while it waits for its agents: an
agent that starts waits for one to learn whether a process of its id already runs
(:meth:`~mascot.runtime.agent_node.AgentNode.run`), so an agent of a launch comes up about
this long after it starts."""


def _no_hook(point: str) -> None:
    """The default :attr:`WorldNode.between_renames`: nothing."""


@dataclass(frozen=True, kw_only=True)
class WorldOptions(RunOptions):
    """How ``mascot world`` runs: the fields shared with ``mascot launch``
    (:class:`~mascot.runtime.options.RunOptions`) and the world's own.

    Attributes
    ----------
    team, bus
        Namespace and Zenoh configuration.
    out
        Run directory for the output files.
    secret
        The team's secret (:mod:`mascot.runtime.auth`); None: payloads are not
        authenticated.
    """

    team: str
    bus: BusConfig
    out: Path
    secret: bytes | None = field(default=None, repr=False)


@dataclass
class _Peer:
    """The world's view of one agent process."""

    up: bool = False
    last_k: int = -1
    last_answer: float = 0.0
    control: Velocity = Velocity((0.0, 0.0))
    formation: FormationStatus | None = None
    mode: str = "nav"
    goal: str | None = None
    fresh: dict[int, StepResult] = field(default_factory=dict)
    token: bool = False
    ticked: int = -1
    """The last period in which the world ticked this agent (the others saw it up)."""
    asked: dict[int, float] = field(default_factory=dict)
    """Wall time (monotonic) at which each tick not yet answered was published."""
    instance: str | None = None
    """The process admitted for this id (the first whose liveliness token was seen)."""
    plan: PlanStatus | None = None
    """The agent's plan as it last reported it (results carry it only when it changed)."""


class WorldNode:
    """Runs the world of ``scenario`` for the agent processes of ``options.team``."""

    def __init__(self, scenario: Scenario, options: WorldOptions) -> None:
        self.scenario = scenario
        self.options = options
        self.keys = Keys(options.team)
        self.team = Team(scenario)
        self.run_id = uuid.uuid4().hex[:12]
        self.world = World(scenario, agents=())  # the agents step in their own processes
        w = self.world
        self.radio = RadioTransport(
            scenario.comm_radius,
            lambda: w.t,
            w.dt,
            options.drop_rate,
            options.delay,
            options.seed,
            jitter=options.jitter,
        )
        self.world.transport = self.radio
        self.ids = list(self.world.ids)
        self.peers = {a: _Peer() for a in self.ids}
        self.rejected: Counter[str] = Counter()
        self.refused: Counter[str] = Counter()
        """Second processes refused per agent id (one process per id is admitted)."""
        self.lost: list[dict[str, Any]] = []
        self._q: queue.Queue[tuple[str, str, Any]] = queue.Queue()
        self._seq = 0
        self._bus: Bus | None = None
        self._out: Sealed | None = None
        self._running = False
        self._checkpoint_at = 0.0
        self._checkpoints = 0
        #: called at each point between two renames of a checkpoint (a test's hook)
        self.between_renames: Callable[[str], None] = _no_hook
        self.timing: defaultdict[str, float] = defaultdict(float)
        """Wall seconds spent ticking, waiting for answers and advancing, and periods."""
        self.horizon = options.horizon if options.horizon is not None else scenario.horizon
        self.steps = int(round(self.horizon / self.world.dt))

    # ----------------------------------------------------------------- run
    def run(self, stop: threading.Event) -> int:
        """Run to the horizon or until ``stop``; write the files; 0, or 130 when stopped.

        Parameters
        ----------
        stop
            Set (e.g. by a signal handler) to end the run early; the files are written anyway.
        """
        if self.options.secret is None:
            log.warning(NO_SECRET)
        bus = self._bus = Bus(self.options.bus)
        out = self._out = Sealed(bus, self.options.secret)
        self._downlink = ZenohTransport(out, self.keys, self.team)
        completed = False
        try:
            if bus.tokens(self.keys.world_alive, timeout=0.5):
                raise MascotError(f"a world of team {self.options.team} is already running")
            bus.subscribe(self.keys.all_agents("out"), lambda k, p: self._q.put(("out", k, p)))
            bus.watch_liveliness(self.keys.alive("*"), lambda k, up: self._q.put(("alive", k, up)))
            bus.declare_token(self.keys.world_alive)
            log.info(
                "world of team %s (run %s) waiting for agents %s",
                self.options.team,
                self.run_id,
                self.ids,
            )
            if not self._wait_for_agents(stop):
                return 130
            log.info("all agents up; running %.1f s (%s clock)", self.horizon, self.options.clock)
            completed = self._loop(stop)
            return 0 if completed else 130
        finally:
            self._status("finished" if completed else "stopped")
            try:
                if self._running:
                    self._finish(stopped=not completed)
            finally:
                bus.close()

    def _wait_for_agents(self, stop: threading.Event) -> bool:
        deadline = time.monotonic() + self.options.start_timeout
        last_status = 0.0
        while not all(p.token for p in self.peers.values()):
            if stop.is_set():
                return False
            if time.monotonic() > deadline:
                missing = [a for a, p in self.peers.items() if not p.token]
                raise MascotError(
                    f"agents {', '.join(missing)} of team {self.options.team} did not join within "
                    f"{self.options.start_timeout:.0f} s"
                )
            # often: an agent that joins waits for a status to learn whether its id is free
            if time.monotonic() - last_status > STATUS_WHILE_WAITING:
                self._status("waiting")
                last_status = time.monotonic()
            self._drain(STATUS_WHILE_WAITING)
        for p in self.peers.values():
            p.up = True
            p.last_answer = time.monotonic()
        self._running = True
        return True

    def _loop(self, stop: threading.Event) -> bool:
        """The periods; False if stopped before the horizon."""
        w = self.world
        realtime = self.options.clock == "realtime"
        pace = None if realtime else self.options.pace
        t_wall0 = time.monotonic()
        self._checkpoint_at = t_wall0 + self.options.checkpoint
        late = 0
        for k in range(self.steps + 1):
            if stop.is_set():
                return False
            assert w.k == k
            c0 = time.perf_counter()
            self._drain(0.0)
            expected = self._tick_all()
            c1 = time.perf_counter()
            if realtime:
                deadline = t_wall0 + (k + 1) * w.dt
                self._collect_until(deadline, expected, k, stop)
                if any(k not in self.peers[a].fresh for a in expected):
                    late += 1
            else:
                self._collect_lockstep(expected, k, stop)
                if stop.is_set():
                    return False
            c2 = time.perf_counter()
            self._advance(k)
            if k % 10 == 0:
                self._status("running")
            if self.options.checkpoint > 0 and time.monotonic() >= self._checkpoint_at:
                self._checkpoint()
            c3 = time.perf_counter()
            self.timing["tick_s"] += c1 - c0
            self.timing["wait_s"] += c2 - c1
            self.timing["advance_s"] += c3 - c2
            self.timing["periods"] += 1
            if pace is not None:  # lockstep, but not faster than `pace` x real time
                ahead = t_wall0 + (k + 1) * w.dt / pace - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
            if realtime:
                lag = time.monotonic() - (t_wall0 + (k + 1) * w.dt)
                if lag < 0:
                    time.sleep(-lag)
                elif lag > 10 * w.dt and k % 100 == 0:
                    log.warning("realtime clock %.0f ms behind at t = %.2f s", 1e3 * lag, w.t)
        self.timing["loop_s"] = time.monotonic() - t_wall0
        if realtime and late:
            log.info("%d of %d periods had a late answer (control held)", late, self.steps + 1)
        return True

    # --------------------------------------------------------------- ticks
    def _tick_all(self) -> set[str]:
        """Observe every agent (drains inboxes) and tick those that are up."""
        assert self._bus is not None
        w = self.world
        up = {a for a, p in self.peers.items() if p.up}
        expected = set()
        for aid in self.ids:
            obs = w.observe(aid)
            if aid not in up:
                continue
            seqs = []
            for msg in obs.inbox:
                self._seq += 1
                seqs.append(self._seq)
                self._downlink.send(msg, 0.0, seq=self._seq)
            tick = {
                "run": self.run_id,
                "k": w.k,
                "t": obs.t,
                "position": list(obs.position),
                **({} if obs.body is None else {"body": list(obs.body)}),
                "neighbors": {b: list(q) for b, q in obs.neighbors.items() if b in up},
                **(
                    {}
                    if obs.points is None
                    else {"points": {b: list(q) for b, q in obs.points.items() if b in up}}
                ),
                "inbox": seqs,
                "acked": self.peers[aid].last_k,
                "ticked": self.peers[aid].ticked,
                "instance": self.peers[aid].instance,
            }
            self.peers[aid].ticked = w.k
            assert self._out is not None
            self._out.put(self.keys.tick(aid), encode(tick))
            self.peers[aid].asked[w.k] = time.monotonic()
            expected.add(aid)
        return expected

    def _collect_lockstep(self, expected: set[str], k: int, stop: threading.Event) -> None:
        limit = self.options.answer_limit
        waiting = set(expected)
        while True:
            waiting = {a for a in waiting if self.peers[a].up and k not in self.peers[a].fresh}
            if not waiting or stop.is_set():
                return
            for a in self._overdue(waiting):
                self._lose(a, f"no answer for {limit:g} s")
            self._drain(0.05)

    def _overdue(self, agents: set[str]) -> list[str]:
        """The agents among ``agents`` that are up and have left a tick unanswered for
        longer than the answer timeout, each judged by its own oldest unanswered tick (not
        by how long the world waited for the slowest agent)."""
        now = time.monotonic()
        limit = self.options.answer_limit
        out = []
        for a in sorted(agents):
            p = self.peers[a]
            if p.up and p.asked and now - next(iter(p.asked.values())) > limit:
                out.append(a)
        return out

    def _collect_until(
        self, deadline: float, expected: set[str], k: int, stop: threading.Event
    ) -> None:
        while not stop.is_set():
            left = deadline - time.monotonic()
            if left <= 0 or all(k in self.peers[a].fresh or not self.peers[a].up for a in expected):
                break
            self._drain(min(left, 0.05))
        for a in self._overdue(set(self.peers)):
            self._lose(a, f"no answer for {self.options.answer_limit:g} s")

    def _advance(self, k: int) -> None:
        results: dict[str, StepResult] = {}
        for aid in self.ids:
            p = self.peers[aid]
            fresh = [p.fresh.pop(j) for j in sorted(p.fresh) if j <= k]
            if not p.up:
                results[aid] = StepResult(Velocity((0.0, 0.0)), (), (), "nav", None)
                continue
            if fresh:
                # realtime: late results are used once (their messages and events), the
                # latest control is held
                last = fresh[-1]
                outbox = tuple(m for r in fresh for m in r.outbox)
                events = tuple(e for r in fresh for e in r.events)
                results[aid] = StepResult(
                    last.control, outbox, events, last.mode, last.goal, last.plan, last.formation
                )
                p.control, p.mode, p.goal = last.control, last.mode, last.goal
                p.formation = last.formation
            else:
                results[aid] = StepResult(p.control, (), (), p.mode, p.goal, None, p.formation)
        self.world.advance(results)
        self.world.events.extend(self.radio.take_dropped())

    # -------------------------------------------------------------- inputs
    def _drain(self, timeout: float) -> None:
        """Handle every queued input; block up to ``timeout`` s for the first."""
        try:
            item = self._q.get(timeout=timeout) if timeout > 0 else self._q.get_nowait()
        except queue.Empty:
            return
        while True:
            self._handle(*item)
            try:
                item = self._q.get_nowait()
            except queue.Empty:
                return

    def _handle(self, kind: str, key: str, payload: Any) -> None:
        try:
            info = self.keys.parse(key)
            aid = info.agent
            if aid not in self.peers:
                raise WireError(f"agent {aid!r} is not an agent of the team")
            if kind == "alive":
                if info.channel != "alive" or info.instance is None:
                    raise WireError(f"unexpected key {key!r}")
                if not check_instance(self.options.secret, aid, info.instance):
                    raise WireError(f"token {key!r} is not of a process holding the secret")
                self._on_liveliness(aid, info.instance, bool(payload))
                return
            if info.channel != "out":
                raise WireError(f"unexpected key {key!r}")
            w = decode(ResultWire, unseal(self.options.secret, key, payload))
            self.team.check_result(w, agent=aid)
            res = to_step_result(w)
            self._on_result(aid, w, res)
        except Exception as err:  # WireError, KeyExprError, or worse: never fatal
            self.rejected[kind] += 1
            if not isinstance(err, (WireError, KeyExprError)):
                log.exception("world: %s on %s failed", kind, key)
            elif should_log(self.rejected[kind]):
                log.warning("world rejected %s on %s: %s", kind, key, err)

    def _on_result(self, aid: str, w: ResultWire, res: StepResult) -> None:
        p = self.peers[aid]
        if w.k > self.world.k or w.k <= p.last_k:
            log.debug("stale result %d of %s ignored", w.k, aid)
            return
        if not p.up:
            if not p.token:
                return
            self._rejoin(aid, "answered again")
        if w.plan is not None or w.replans is not None:
            old = p.plan
            p.plan = PlanStatus(
                tuple(w.plan.prefix) if w.plan is not None else old.prefix if old else (),
                tuple(w.plan.suffix) if w.plan is not None else old.suffix if old else (),
                w.replans if w.replans is not None else old.replans if old else 0,
            )
        res = replace(res, plan=p.plan)
        p.fresh[w.k] = res
        p.last_k = w.k
        p.last_answer = time.monotonic()
        for j in [j for j in p.asked if j <= w.k]:
            del p.asked[j]

    def _on_liveliness(self, aid: str, instance: str, present: bool) -> None:
        """Admit one process per agent id, first come first served: the first whose
        token the world sees holds the id for as long as its token is there; another
        process of that id is refused (it learns so from the ticks and the status, which
        name the admitted process, and exits)."""
        p = self.peers[aid]
        if present:
            if p.token and p.instance != instance:
                self.refused[aid] += 1
                log.warning(
                    "agent %s: a second process (%s) refused; the id is held by process %s",
                    aid,
                    instance,
                    p.instance,
                )
                return
            p.instance, p.token = instance, True
            if not p.up and self._running:
                self._rejoin(aid, "process up")
        elif instance == p.instance:
            p.token = False
            if p.up:
                self._lose(aid, "liveliness token gone (process ended)")

    def _lose(self, aid: str, reason: str) -> None:
        p = self.peers[aid]
        if not p.up:
            return
        p.up = False
        p.fresh.clear()
        p.asked.clear()
        self.radio.down.add(aid)
        t = self.world.t
        log.warning("agent %s lost at t = %.2f s: %s", aid, t, reason)
        self.lost.append({"agent": aid, "t": round(t, 6), "reason": reason})
        self.world.events.append(make_event(t, "agent_lost", aid, reason=reason).to_dict())

    def _rejoin(self, aid: str, reason: str) -> None:
        p = self.peers[aid]
        p.up = True
        p.last_answer = time.monotonic()
        p.asked.clear()
        self.radio.down.discard(aid)
        t = self.world.t
        log.warning("agent %s rejoined at t = %.2f s (%s)", aid, t, reason)
        self.world.events.append(make_event(t, "agent_rejoined", aid, reason=reason).to_dict())

    def _status(self, state: str) -> None:
        if self._bus is None:
            return
        up = [a for a, p in self.peers.items() if p.token]  # processes on the network
        admitted = {a: p.instance for a, p in self.peers.items() if p.token and p.instance}
        try:
            assert self._out is not None
            self._out.put(
                self.keys.status,
                encode(
                    {
                        "run": self.run_id,
                        "state": state,
                        "k": self.world.k,
                        "t": self.world.t,
                        "alive": up,
                        "admitted": admitted,
                    }
                ),
            )
        except Exception:  # closing down
            log.debug("status not published", exc_info=True)

    # -------------------------------------------------------------- output
    def _checkpoint(self) -> None:
        """Write the run files of the part that ran so far (as a stopped run, no figures),
        so that a world killed outright (SIGKILL) still leaves them.

        The four files are replaced as one set (:func:`mascot.run.checkpoint.write_set`:
        written whole into a fresh directory, which one rename makes the set the run
        directory shows), so a kill at any moment leaves one checkpoint's files, never a
        mix of two. The next checkpoint is due after ``checkpoint`` wall seconds, or ten
        times as long as this one took, whichever is longer (the cost stays below a tenth
        of the run).
        """
        from ..run.checkpoint import write_set

        c0 = time.monotonic()
        try:
            record = self._record(stopped=True, checkpoint=True)
            if record is not None:
                write_set(Path(self.options.out), record, between=self.between_renames)
                self._checkpoints += 1
        except OSError as err:
            log.warning("checkpoint not written: %s", err)
        spent = time.monotonic() - c0
        self.timing["checkpoint_s"] += spent
        self._checkpoint_at = time.monotonic() + max(self.options.checkpoint, 10 * spent)

    def _finish(self, stopped: bool) -> None:
        from ..run.checkpoint import finish_set, has_sets

        out = Path(self.options.out)
        record = self._record(stopped=stopped, checkpoint=False)
        if record is None:
            log.warning("nothing ran; no files written")
            return
        figures = self.options.figures and not stopped
        if has_sets(out):  # the final set replaces the checkpoint's as one set
            finish_set(out, record, between=self.between_renames)
            if figures:
                from ..viz import render_all

                render_all(replace(record, run_dir=out), out)
        else:
            write_outputs(record, out, figures=figures)
        log.info(
            "%s at t = %.2f s; files in %s",
            "stopped" if stopped else "finished",
            self.world.sample_times[-1],
            self.options.out,
        )

    def _record(self, *, stopped: bool, checkpoint: bool) -> RunRecord | None:
        """The run so far as a record, summary.json's ``runtime`` part included; None if
        nothing ran yet."""
        w = self.world
        if not w.sample_times:
            return None
        t_end = w.sample_times[-1]
        runtime = {
            "team": self.options.team,
            "run": self.run_id,
            "clock": self.options.clock,
            "pace": self.options.pace,
            "drop_rate": self.options.drop_rate,
            "delay": self.options.delay,
            "jitter": self.options.jitter,
            "seed": self.options.seed,
            "completed": not stopped,
            "checkpoint": checkpoint,
            "planned_horizon": self.horizon,
            "t_end": t_end,
            "agents_lost": list(self.lost),
            "rejected_payloads": dict(self.rejected),
            "refused_processes": dict(self.refused),
            "authenticated": self.options.secret is not None,
            "timing": {k: round(v, 6) for k, v in self.timing.items()},
        }
        return w.result(t_end if stopped else self.horizon, runtime=runtime)
