"""The hybrid agent of Figure 1: communication, event monitor, discrete planner and hybrid
controller, as one deterministic object.

Each control period the agent is given an :class:`Observation` (the time, its position,
the positions of the neighbours within the communication radius, and the messages that
reached it) and returns a :class:`StepResult` (its control, the messages it sends and the
events it records). It reads no clock, socket or global, so the in-process simulator and
the distributed runtime run the very same object.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from .control.k_rule import choose_k
from .control.navigation import NavigationField, avoid_set, nav_velocity
from .errors import InfeasibleTaskError
from .monitor import EventMonitor
from .planning.adaptation import Finished, Planner
from .protocol import Message, Protocol, RequestRound, reply_order
from .scenario import ControllerSpec, PlannerSpec, RequestSpec, Scenario, TriggerAt, agent_order_key
from .workspace import Workspace

__all__ = [
    "Observation",
    "Velocity",
    "Follow",
    "StepResult",
    "Event",
    "AgentConfig",
    "Agent",
    "agents_from_scenario",
]

log = logging.getLogger(__name__)


# ----------------------------------------------------------------------- interface


@dataclass(frozen=True)
class Observation:
    """What the world lets an agent observe in one control period."""

    t: float
    position: tuple[float, float]
    neighbors: Mapping[str, tuple[float, float]]
    """Positions of the agent's neighbours that are within the communication radius."""
    inbox: tuple[Message, ...] = ()


@dataclass(frozen=True)
class Velocity:
    """Navigation mode: hold ``u`` over the period (Eq. (1), (11))."""

    u: tuple[float, float]


@dataclass(frozen=True)
class Follow:
    """Formation mode: the world integrates the follower law (13) over the period with the
    leader's motion (see :func:`mascot.control.integrate.integrate_follower`)."""

    leader: str
    law: Any
    forbidden: tuple[int, ...]
    request: str = ""


@dataclass(frozen=True)
class Event:
    """A record for ``events.jsonl`` (docs/outputs.md)."""

    t: float
    type: str
    agent: str
    data: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object written to ``events.jsonl``."""
        return {"t": round(self.t, 6), "type": self.type, "agent": self.agent, **self.data}


@dataclass(frozen=True)
class StepResult:
    """What the agent does in one period."""

    control: Velocity | Follow
    outbox: tuple[Message, ...]
    events: tuple[Event, ...]
    mode: str
    goal: str | None


@dataclass(frozen=True)
class AgentConfig:
    """Everything one agent needs from the scenario."""

    id: str
    start: tuple[float, float]
    neighbors: tuple[str, ...]
    task: str
    workspace: Workspace
    requests: tuple[RequestSpec, ...]
    dwell: float
    controller: ControllerSpec
    planner: PlannerSpec
    k: float
    formation_timeout: float = 1.0
    """Seconds without a partner's state before a formation is abandoned."""
    retry_after_denial: float = 0.5
    """Seconds before a denied request is sent again while the two stay in range (at a
    later meeting it is sent again at once); never less than the dwell time."""
    remeet_after: float = 1.0
    """Seconds out of range after which coming back in range is "a later meeting" (trigger
    ``repeat``); it keeps a pair hovering at the radius from re-sending every period."""


def agents_from_scenario(scenario: Scenario) -> list[Agent]:
    """One :class:`Agent` per scenario agent, in scenario order."""
    ws = scenario.workspace_geometry()
    ctl = scenario.controller
    k = choose_k(ws) if ctl.k == "auto" else float(ctl.k)
    out = []
    for a in scenario.agents:
        cfg = AgentConfig(
            id=a.id,
            start=(float(a.start[0]), float(a.start[1])),
            neighbors=tuple(a.neighbors),
            task=a.task,
            workspace=ws,
            requests=tuple(r for r in scenario.requests if r.from_ == a.id),
            dwell=scenario.dwell_time,
            controller=ctl,
            planner=scenario.planner,
            k=k,
        )
        out.append(Agent(cfg))
    return out


# --------------------------------------------------------------------------- agent


@dataclass
class _Trigger:
    """Sending state of one predefined request (Section IV-C, "request triggers")."""

    spec: RequestSpec
    rounds: int = 0
    current: RequestRound | None = None
    apart_since_finish: bool = False
    apart_since_denial: bool = False
    apart_from: float | None = None
    last_try: float = -math.inf


@dataclass
class _Pending:
    """A message resent until acknowledged (service finish, release)."""

    msg: Message
    last_sent: float


class Agent:
    """One robot of Figure 1. Build it with :func:`agents_from_scenario`."""

    def __init__(self, config: AgentConfig) -> None:
        self.cfg = config
        self.id = config.id
        ws = config.workspace
        self.planner = Planner(
            config.id,
            ws,
            config.task,
            config.start,
            suffix_weight=config.planner.suffix_weight,
            objective=config.planner.objective,
        )
        self.monitor = EventMonitor(ws, config.dwell, config.start)
        self.protocol = Protocol(config.id)
        self.mode = "nav"
        self.follow_law: Any = None
        self.follow_key: str | None = None
        self.follow_leader: str | None = None
        self._triggers = [_Trigger(r) for r in config.requests]
        self._unacked: dict[str, _Pending] = {}
        self._fields: dict[tuple[int, int | None], NavigationField] = {}
        self._leg: tuple[str, int | None] | None = None  # (goal, start region of the leg)
        self._plan_seen: object = None
        self._last_seen: dict[str, float] = {}
        self._started = False

    # -------------------------------------------------------------------- step
    def step(self, obs: Observation) -> StepResult:
        """One control period: monitor, communicate, adapt the plan, control."""
        t = obs.t
        pos = (float(obs.position[0]), float(obs.position[1]))
        out: list[Message] = []
        ev: list[Event] = []
        if not self._started:
            self._started = True
            ev.append(self._event(t, "plan_initial", plan=self.planner.cursor.remaining()))
            self._plan_seen = self.planner.plan
        for name in obs.neighbors:
            self._last_seen[name] = t

        # (a) region crossings; the planner reads every region entered, in every mode
        for rev in self.monitor.observe(t, pos):
            ev.append(self._event(t, f"region_{rev.kind}", region=rev.region))
            if rev.kind == "enter":
                done = self._safely(ev, t, lambda r=rev.region: self.planner.on_region(r, t, pos))
                self._finished(done or [], t, out, ev)

        # (b) messages: replies and finishes first, then requests in priority order
        for msg in reply_order(obs.inbox):
            self._receive(msg, obs, pos, out, ev)

        self._check_partners(t, pos, ev)
        self._send_requests(obs, out, ev)
        self._resend_unacked(obs, out)

        if self.planner.plan is not self._plan_seen:
            self._plan_seen = self.planner.plan
            ev.append(self._event(t, "plan_changed", plan=self.planner.cursor.remaining()))

        control, goal = self._control(pos)
        return StepResult(control, tuple(out), tuple(ev), self.mode, goal)

    # ---------------------------------------------------------------- messages
    def _receive(
        self,
        msg: Message,
        obs: Observation,
        pos: tuple[float, float],
        out: list[Message],
        ev: list[Event],
    ) -> None:
        handler = getattr(self, f"_on_{msg.type}", None)
        if msg.receiver != self.id or handler is None:
            log.warning(
                "agent %s: ignored message %s (%s to %s)",
                self.id,
                msg.msg_id,
                msg.type,
                msg.receiver,
            )
            return
        handler(msg, obs, pos, out, ev)

    def _on_request(self, msg, obs, pos, out, ev) -> None:  # type: ignore[no-untyped-def]
        t = obs.t
        old = self.protocol.replies.get(msg.msg_id)
        if old is not None:  # a retry of a request we answered: answer the same
            out.append(_again(old, t))
            return
        kind = msg.body.get("kind")
        reason = self.protocol.busy_reason()
        if reason is None and kind == "service":
            if not self.planner.can_accept(msg.body["task"], pos, self.monitor.current):
                reason = "infeasible with the local task and the services already confirmed"
        if reason is None and kind == "formation":
            reason = self._awaiting_own_formation(msg) or self._formation_infeasible(msg, obs)
        self._reply(msg, obs, out, ev, reason)
        if reason is not None:
            return
        self.protocol.served[msg.key] = (msg.sender, kind)
        self.monitor.pulse(f"o_{self.id}{msg.sender}", t)
        if kind == "service":
            done = self._safely(
                ev,
                t,
                lambda: self.planner.add_task(
                    msg.key,
                    msg.request,
                    "service",
                    msg.sender,
                    msg.body["task"],
                    t,
                    pos,
                    self.monitor.current,
                ),
            )
            self._finished(done or [], t, out, ev)
        else:
            self._start_following(msg, t, ev)

    def _reply(
        self,
        msg: Message,
        obs: Observation,
        out: list[Message],
        ev: list[Event],
        reason: str | None,
    ) -> None:
        """Confirm ``msg`` (``reason`` is ``None``) or deny it, remembering the reply so a
        duplicate of the request gets the same answer."""
        t = obs.t
        if reason is None:
            reply = self._msg(msg.sender, "confirm", msg.key, t, ref=msg.msg_id)
        else:
            reply = self._msg(
                msg.sender, "deny", msg.key, t, ref=msg.msg_id, body={"reason": reason}
            )
        self.protocol.replies[msg.msg_id] = reply
        out.append(reply)
        ev.append(
            self._event(
                t,
                "request_confirmed" if reason is None else "request_denied",
                peer=msg.sender,
                request=msg.request,
                round=msg.key,
                kind=msg.body.get("kind"),
                reason=reason,
                distance=_dist(obs, msg.sender),
            )
        )

    def _awaiting_own_formation(self, msg: Message) -> str | None:
        """Replies take one period, so two agents can ask each other for a formation before
        either hears the other; with the paper's instantaneous replies one of them would
        already lead. While its own formation request awaits a reply an agent therefore
        denies formation requests, except that of the very peer it asked when that peer
        has the larger id (Section IV-C: larger ids are answered first): it yields, and the
        peer denies the crossing request by the same rule."""
        waiting = [
            r
            for r in self.protocol.rounds.values()
            if r.kind == "formation" and self.protocol.awaiting_reply(r.key)
        ]
        if not waiting:
            return None
        if any(r.peer == msg.sender for r in waiting) and agent_order_key(
            msg.sender
        ) > agent_order_key(self.id):
            return None
        return f"awaiting the reply to its own formation request {waiting[0].key}"

    def _formation_infeasible(self, msg: Message, obs: Observation) -> str | None:
        leader = obs.neighbors.get(msg.sender)
        if leader is None:
            return "leader not in range"
        off = msg.body["offset"]
        e = (leader[0] - obs.position[0] - off[0], leader[1] - obs.position[1] - off[1])
        mu = e[0] * e[0] + e[1] * e[1]
        if mu >= msg.body["rho0"]:
            return f"initial formation error mu = {mu:.4g} >= rho0 = {msg.body['rho0']} (Eq. (5))"
        return None

    def _start_following(self, msg: Message, t: float, ev: list[Event]) -> None:
        from .control.formation import FormationLaw

        b = msg.body
        self.follow_law = FormationLaw(
            leader=msg.sender,
            follower=self.id,
            offset=(float(b["offset"][0]), float(b["offset"][1])),
            rho0=float(b["rho0"]),
            rho_inf=float(b["rho_inf"]),
            rate=float(b["rate"]),
            gain=float(b["gain"]),
            t0=t,
        )
        self.follow_key = msg.key
        self.follow_leader = msg.sender
        self.protocol.following = msg.key
        self._set_mode("form", t, ev, request=msg.request, peer=msg.sender)

    def _on_confirm(self, msg, obs, pos, out, ev) -> None:  # type: ignore[no-untyped-def]
        t = obs.t
        rnd = self.protocol.rounds.get(msg.key)
        if rnd is None or rnd.confirmed_at is not None or rnd.msg_id != msg.ref:
            return  # duplicate or stale
        rnd.confirmed_at = t
        if rnd.kind == "formation" and self.protocol.following is not None:
            # We yielded to a crossing request meanwhile: we cannot lead while we follow.
            rnd.finished_at = None
            self.protocol.leading.discard(msg.key)
            self._release(msg.sender, msg.key, rnd.name, t, out, ev, reason="already following")
            return
        if rnd.kind == "formation":
            spec = self._spec(rnd.name)
            self.protocol.leading.add(msg.key)
            done = self._safely(
                ev,
                t,
                lambda: self.planner.add_task(
                    msg.key,
                    rnd.name,
                    "formation",
                    msg.sender,
                    spec.task,
                    t,
                    pos,
                    self.monitor.current,
                ),
            )
            self._finished(done or [], t, out, ev)

    def _on_deny(self, msg, obs, pos, out, ev) -> None:  # type: ignore[no-untyped-def]
        rnd = self.protocol.rounds.get(msg.key)
        if rnd is not None and rnd.msg_id == msg.ref and rnd.confirmed_at is None:
            rnd.denied_at = obs.t  # retried at a later meeting with a fresh message

    def _on_done(self, msg, obs, pos, out, ev) -> None:  # type: ignore[no-untyped-def]
        out.append(self._msg(msg.sender, "ack", msg.key, obs.t, ref=msg.msg_id))
        rnd = self.protocol.rounds.get(msg.key)
        if rnd is not None and rnd.finished_at is None:
            rnd.confirmed_at = rnd.confirmed_at if rnd.confirmed_at is not None else obs.t
            rnd.finished_at = obs.t
            ev.append(
                self._event(
                    obs.t,
                    "done_received",
                    peer=msg.sender,
                    request=msg.request,
                    round=msg.key,
                    kind="service",
                    distance=_dist(obs, msg.sender),
                )
            )

    def _on_release(self, msg, obs, pos, out, ev) -> None:  # type: ignore[no-untyped-def]
        t = obs.t
        out.append(self._msg(msg.sender, "ack", msg.key, t, ref=msg.msg_id))
        if self.follow_key != msg.key:
            return  # duplicate
        ev.append(
            self._event(
                t,
                "release_received",
                peer=msg.sender,
                request=msg.request,
                round=msg.key,
                kind="formation",
                distance=_dist(obs, msg.sender),
            )
        )
        self.monitor.pulse(f"z_{msg.sender}{self.id}", t)
        self._stop_following(t, pos, ev, reason=f"released from {msg.request}")

    def _on_ack(self, msg, obs, pos, out, ev) -> None:  # type: ignore[no-untyped-def]
        pending = self._unacked.pop(msg.ref, None)
        if pending is not None and pending.msg.type == "release":
            # Only now do we know the follower is free (Section IV-C: j no longer serves our
            # previous formation); a release lost on the way is resent until acknowledged.
            rnd = self.protocol.rounds.get(pending.msg.key)
            if rnd is not None and rnd.finished_at is None:
                rnd.finished_at = obs.t

    def _stop_following(
        self, t: float, pos: tuple[float, float], ev: list[Event], reason: str
    ) -> None:
        if self.follow_key is not None:
            self.protocol.served.pop(self.follow_key, None)
        self.protocol.following = None
        self.follow_key = self.follow_leader = None
        self.follow_law = None
        self._set_mode("nav", t, ev)
        self._safely(ev, t, lambda: self.planner.replan(pos, self.monitor.current))
        self._leg = None

    # ------------------------------------------------------------ finishing
    def _finished(
        self, done: Sequence[Finished], t: float, out: list[Message], ev: list[Event]
    ) -> None:
        for f in done:
            if f.kind == "service":
                self.protocol.served.pop(f.key, None)
                ev.append(
                    self._event(
                        t, "service_done", peer=f.peer, request=f.name, round=f.key, kind="service"
                    )
                )
                self._send_reliably(self._msg(f.peer, "done", f.key, t), t, out)
            else:
                self.protocol.leading.discard(f.key)
                ev.append(
                    self._event(
                        t,
                        "formation_done",
                        peer=f.peer,
                        request=f.name,
                        round=f.key,
                        kind="formation",
                    )
                )
                self._release(f.peer, f.key, f.name, t, out, ev)
                self.monitor.pulse(f"z_{self.id}{f.peer}", t)

    def _release(
        self,
        peer: str,
        key: str,
        name: str,
        t: float,
        out: list[Message],
        ev: list[Event],
        reason: str | None = None,
    ) -> None:
        """Send the release ``z`` of formation ``key`` to its follower (resent until acked)."""
        self._send_reliably(self._msg(peer, "release", key, t), t, out)
        ev.append(
            self._event(
                t,
                "release_sent",
                peer=peer,
                request=name,
                round=key,
                kind="formation",
                reason=reason,
            )
        )

    def _send_reliably(self, msg: Message, t: float, out: list[Message]) -> None:
        self._unacked[msg.msg_id] = _Pending(msg, t)
        out.append(msg)

    def _resend_unacked(self, obs: Observation, out: list[Message]) -> None:
        for p in self._unacked.values():
            if p.msg.receiver in obs.neighbors and obs.t - p.last_sent >= self.cfg.dwell - 1e-9:
                p.last_sent = obs.t
                out.append(_again(p.msg, obs.t))

    # ------------------------------------------------------------- partners
    def _check_partners(self, t: float, pos: tuple[float, float], ev: list[Event]) -> None:
        """A formation partner silent for longer than the timeout is given up (faults)."""
        limit = self.cfg.formation_timeout
        if self.follow_leader is not None:
            seen = self._last_seen.get(self.follow_leader, self.follow_law.t0)
            if t - max(seen, self.follow_law.t0) > limit:
                ev.append(
                    self._event(
                        t,
                        "formation_abandoned",
                        peer=self.follow_leader,
                        request=_name(self.follow_key),
                        reason="leader silent",
                    )
                )
                self._stop_following(t, pos, ev, reason="leader silent")
        for key in sorted(self.protocol.leading):
            rnd = self.protocol.rounds[key]
            seen = max(self._last_seen.get(rnd.peer, -math.inf), rnd.confirmed_at or t)
            if t - seen > limit:
                self.protocol.leading.discard(key)
                rnd.finished_at = None
                ev.append(
                    self._event(
                        t,
                        "formation_abandoned",
                        peer=rnd.peer,
                        request=rnd.name,
                        reason="follower silent",
                    )
                )
                self._safely(
                    ev, t, lambda k=key: self.planner.drop_task(k, pos, self.monitor.current)
                )

    # --------------------------------------------------------------- sending
    def _send_requests(self, obs: Observation, out: list[Message], ev: list[Event]) -> None:
        t = obs.t
        for trg in self._triggers:
            spec = trg.spec
            peer = spec.to
            in_range = peer in obs.neighbors
            cur = trg.current
            if in_range:
                trg.apart_from = None
            elif cur is not None:
                trg.apart_from = t if trg.apart_from is None else trg.apart_from
                if t - trg.apart_from >= self.cfg.remeet_after - 1e-9:
                    # they parted: the next meeting is a new one
                    trg.apart_since_finish = cur.finished_at is not None
                    trg.apart_since_denial = cur.denied_at is not None
            if not in_range or t - trg.last_try < self.cfg.dwell - 1e-9:
                continue
            if cur is not None and cur.denied_at is not None and cur.confirmed_at is None:
                # denied: try again at a later meeting, or after retry_after_denial in this one
                if (
                    not trg.apart_since_denial
                    and t - cur.denied_at < self.cfg.retry_after_denial - 1e-9
                ):
                    continue
            if isinstance(spec.trigger, TriggerAt) and t < spec.trigger.at - 1e-9:
                continue
            if cur is not None and cur.confirmed_at is not None:
                if (
                    spec.trigger != "repeat"
                    or cur.finished_at is None
                    or not trg.apart_since_finish
                ):
                    continue
                cur = None  # Case III: a new round after the previous one finished
            if cur is None:
                if not self.protocol.may_send(spec.kind, peer):
                    continue
                trg.rounds += 1
                cur = RequestRound(f"{spec.name}#{trg.rounds}", spec.name, peer, spec.kind)
                trg.current = cur
                trg.apart_since_finish = False
                self.protocol.rounds[cur.key] = cur
            elif self.protocol.awaiting_reply(cur.key):
                if spec.kind == "formation" and self.protocol.following is not None:
                    continue  # we follow someone now: we may not ask for a formation
                # no reply yet (lost or out of range): resend the same message
                assert cur.msg_id is not None
                trg.last_try = cur.last_try = t
                out.append(
                    self._msg(peer, "request", cur.key, t, body=self._body(spec), msg_id=cur.msg_id)
                )
                continue
            elif not self.protocol.may_send(spec.kind, peer):
                continue
            # first try, or a retry after a denial: a fresh message
            trg.apart_since_denial = False
            cur.msg_id = self.protocol.new_id()
            cur.denied_at = None
            cur.sent_at = cur.sent_at if cur.sent_at is not None else t
            trg.last_try = cur.last_try = t
            out.append(
                self._msg(peer, "request", cur.key, t, body=self._body(spec), msg_id=cur.msg_id)
            )
            ev.append(
                self._event(
                    t,
                    "request_sent",
                    peer=peer,
                    request=spec.name,
                    round=cur.key,
                    kind=spec.kind,
                    distance=_dist(obs, peer),
                )
            )

    def _body(self, spec: RequestSpec) -> dict[str, Any]:
        body: dict[str, Any] = {"kind": spec.kind, "task": spec.task}
        if spec.kind == "formation":
            body.update(
                offset=list(spec.offset or (0.0, 0.0)),
                rho0=spec.rho0,
                rho_inf=spec.rho_inf,
                rate=spec.rate,
                gain=spec.gain if spec.gain is not None else self.cfg.controller.formation_gain,
            )
        return body

    def _spec(self, name: str) -> RequestSpec:
        for r in self.cfg.requests:
            if r.name == name:
                return r
        raise KeyError(name)

    # --------------------------------------------------------------- control
    def _control(self, pos: tuple[float, float]) -> tuple[Velocity | Follow, str | None]:
        if self.mode == "form":
            return (
                Follow(
                    self.follow_leader or "",
                    self.follow_law,
                    self.planner.forbidden_regions(),
                    _name(self.follow_key) or "",
                ),
                None,
            )
        goal = self.planner.next_goal()
        ws = self.cfg.workspace
        g = ws.index(goal)
        if self._leg is None or self._leg[0] != goal:
            here = ws.region_at(pos)
            self._leg = (goal, None if here == g else here)
        start_region = self._leg[1]
        key = (g, start_region)
        fld = self._fields.get(key)
        if fld is None:
            fld = NavigationField(ws, g, avoid_set(ws, g, start_region), self.cfg.k)
            self._fields[key] = fld
        ctl = self.cfg.controller
        try:
            u = nav_velocity(fld, pos, ctl.speed, ctl.slow_radius, dt=ctl.dt)
        except ValueError:
            # Outside the field's free space (e.g. released inside a region that is not
            # the leg's start): rebuild the leg from the region the agent is in.
            here = ws.region_at(pos)
            fld = NavigationField(ws, g, avoid_set(ws, g, None if here == g else here), self.cfg.k)
            self._leg = (goal, here)
            u = nav_velocity(fld, pos, ctl.speed, ctl.slow_radius, dt=ctl.dt)
        return Velocity((float(u[0]), float(u[1]))), goal

    def _set_mode(self, mode: str, t: float, ev: list[Event], **data: Any) -> None:
        if mode != self.mode:
            self.mode = mode
            ev.append(self._event(t, "mode_changed", mode=mode, **data))

    # ----------------------------------------------------------------- helpers
    def _safely(self, ev: list[Event], t: float, fn):  # type: ignore[no-untyped-def]
        """Run a planner update; a violated or infeasible task is recorded, not raised."""
        try:
            return fn()
        except InfeasibleTaskError as err:
            log.warning("agent %s at t=%.3f: %s", self.id, t, err)
            ev.append(self._event(t, "task_violated", reason=str(err)))
            return None

    def _msg(
        self, to: str, kind: str, key: str, t: float, *, ref: str = "", body=None, msg_id=None
    ) -> Message:  # type: ignore[no-untyped-def]
        return Message(
            msg_id=msg_id or self.protocol.new_id(),
            sender=self.id,
            receiver=to,
            type=kind,  # type: ignore[arg-type]
            key=key,
            t=t,
            ref=ref,
            body=body or {},
        )

    def _event(self, t: float, type_: str, /, **data: Any) -> Event:
        return Event(t, type_, self.id, {k: v for k, v in data.items() if v is not None})


def _again(msg: Message, t: float) -> Message:
    """The same message (same id) sent again at ``t``."""
    return Message(msg.msg_id, msg.sender, msg.receiver, msg.type, msg.key, t, msg.ref, msg.body)


def _dist(obs: Observation, peer: str) -> float | None:
    q = obs.neighbors.get(peer)
    return None if q is None else math.dist(obs.position, q)


def _name(key: str | None) -> str | None:
    return None if key is None else key.rsplit("#", 1)[0]
