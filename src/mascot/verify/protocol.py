"""Check 4: the protocol invariants of Section IV-C, from events.jsonl and the trajectories.

* **messages**: every message goes to a neighbour of the scenario (``N_i``, Section
  III-A), and no message crosses more than the communication radius ``r``. Distances are
  recomputed from the trajectories, never read from the events. A *send*
  (``request_sent``, the reply of ``request_confirmed`` / ``request_denied``,
  ``service_done``, ``release_sent``) is judged at its time unless a ``message_dropped``
  record says it was not delivered; a *delivery* (the request a reply answers, a
  ``release_received``) is judged over ``[t - latency, t]``, when it was in flight. A
  logged receipt (``confirm_received``, ``deny_received``, ``done_received``,
  ``release_received``) comes no sooner than one period plus the run's delay after its
  message was sent.
* **requests sent**: a request the scenario defines, between its two agents, in no more
  rounds than its trigger allows (``once``, ``at``: one); a service to ``j`` only if ``j``
  does not still serve ``i``'s previous service (``r_ji^s = false``); a formation only if
  ``i`` follows nobody and ``j`` does not still hold ``i``'s previous formation
  (``r_ij^f = false``).
* **replies**: a receiver that follows or leads a formation denies (it leads from its
  ``confirm_received`` of the confirmation, when it knows: its ``o^f_ji``, exact under any
  delay; in records without it, the confirmation plus one ``latency``); a free receiver
  confirms unless it
  states a reason that holds (an infeasible service, an initial error ``mu >= rho0``, a
  leader out of range); every delivered request is answered within one ``latency``; a
  round is confirmed once; formation requests are answered first come, first served;
  requests answered together go formations first, then the larger sender id first.

The protocol variables are rebuilt by walking events.jsonl once in its order (which within
a time stamp is the order in which the agent acted), one handler per event type over a
:class:`_WalkState`.
"""

from __future__ import annotations

import logging
import math
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

from ..scenario import agent_order_key
from .context import RunContext
from .delays import transits
from .report import CheckResult, Violation, status_of
from .rounds import round_key

__all__ = ["check_protocol", "ProtocolChecks"]

log = logging.getLogger(__name__)

_SENDS = {  # event type -> (msg_type of message_dropped, what the message is)
    "request_sent": ("request", "request"),
    "request_confirmed": ("confirm", "confirmation"),
    "request_denied": ("deny", "denial"),
    "service_done": ("done", "service finish (done)"),
    "release_sent": ("release", "release"),
}
_BEYOND = "message beyond the communication radius"
_FORBIDDEN_SEND = "request sent when the protocol forbids it"


@dataclass(frozen=True)
class _Ev:
    """The fields of one event the protocol rules read (``raw``: the event itself)."""

    t: float
    type: str
    agent: str
    peer: str | None
    key: str
    kind: str | None
    raw: dict[str, Any]

    @classmethod
    def of(cls, e: dict[str, Any]) -> _Ev:
        peer = e.get("peer")
        kind = e.get("kind")
        return cls(
            t=float(e["t"]),
            type=str(e["type"]),
            agent=str(e["agent"]),
            peer=None if peer is None else str(peer),
            key=round_key(e),
            kind=None if kind is None else str(kind),
            raw=e,
        )


@dataclass(frozen=True)
class _Follow:
    """A follower's current formation: the round and its leader (``r^f`` of the follower)."""

    round: str
    leader: str


@dataclass
class _OwnRequest:
    """One of an agent's own formation requests: to whom, when sent, when answered."""

    peer: str
    sent: float
    answered: float | None = None


@dataclass
class _WalkState:
    """The protocol variables of every agent, rebuilt event by event (Section IV-C).

    Attributes
    ----------
    serving
        ``server -> round -> requester`` of services confirmed and not yet done (``r^s``).
    following
        ``agent -> _Follow`` of the formation it follows, or ``None``.
    last_request
        ``(requester, receiver, round) -> t`` of the latest ``request_sent``.
    unanswered
        Requests delivered (not recorded as dropped) and not answered yet.
    together
        ``(receiver, t) -> replies`` given at one time stamp (for the priority rule).
    form_replies
        ``receiver -> [(t reply, t sent, round)]`` of formation replies (first come, first
        served).
    own
        ``requester -> round -> _OwnRequest`` of its own formation requests.
    rounds_sent
        ``request name -> rounds sent`` (for the trigger rule).
    confirmed
        ``round -> t`` of its first confirmation.
    """

    serving: dict[str, dict[str, str]] = field(default_factory=lambda: defaultdict(dict))
    following: dict[str, _Follow | None] = field(default_factory=dict)
    last_request: dict[tuple[str, str, str], float] = field(default_factory=dict)
    unanswered: list[_Ev] = field(default_factory=list)
    together: dict[tuple[str, float], list[dict[str, Any]]] = field(
        default_factory=lambda: defaultdict(list)
    )
    form_replies: dict[str, list[tuple[float, float, str]]] = field(
        default_factory=lambda: defaultdict(list)
    )
    own: dict[str, dict[str, _OwnRequest]] = field(default_factory=lambda: defaultdict(dict))
    rounds_sent: dict[str, set[str]] = field(default_factory=lambda: defaultdict(set))
    confirmed: dict[str, float] = field(default_factory=dict)


class ProtocolChecks:
    """The three protocol checks of every agent, computed in one pass over the events.

    Attributes
    ----------
    messages, sent, replies
        ``agent -> list[Violation]`` for the checks ``messages``, ``requests sent`` and
        ``replies``.
    counts
        ``agent -> dict`` of what was looked at (messages, requests, replies, drops).
    """

    def __init__(self, ctx: RunContext) -> None:
        self.ctx = ctx
        self.messages: dict[str, list[Violation]] = defaultdict(list)
        self.sent: dict[str, list[Violation]] = defaultdict(list)
        self.replies: dict[str, list[Violation]] = defaultdict(list)
        self.counts: dict[str, dict[str, Any]] = defaultdict(
            lambda: {"messages": 0, "max_distance": 0.0, "dropped": 0, "requests": 0, "replies": 0}
        )
        self._drops = self._dropped()
        self._heard = self._receipts()
        self._leading = self._leading_intervals()
        self._range()
        self._receipts_ok()
        self._walk()

    # ------------------------------------------------------------------ helpers
    def _dropped(self) -> set[tuple[float, str, str, str]]:
        out = set()
        for e in self.ctx.run.events:
            if e["type"] == "message_dropped":
                out.add(
                    (round(e["t"], 6), e["agent"], str(e.get("peer")), str(e.get("msg_type", "")))
                )
                self.counts[e["agent"]]["dropped"] += 1
        return out

    def _receipts(self) -> dict[tuple[str, str], list[float]]:
        """``(requester, round) -> times`` of its ``confirm_received`` / ``deny_received``:
        when it heard the replies to its requests."""
        out: dict[tuple[str, str], list[float]] = defaultdict(list)
        for e in self.ctx.run.events:
            if e["type"] in ("confirm_received", "deny_received"):
                out[(str(e["agent"]), round_key(e))].append(float(e["t"]))
        return out

    def _heard_at(self, agent: str, key: str, replied: float) -> float:
        """When ``agent`` heard the reply to its request ``key`` given at ``replied``: its
        first receipt of that round since, else (records without receipts) one latency
        after the reply."""
        eps = self.ctx.tol.time_eps
        got = [t for t in self._heard.get((agent, key), ()) if t >= replied - eps]
        return min(got) if got else replied + self.ctx.tol.lat

    def _was_dropped(self, t: float, sender: str, receiver: str, msg_type: str) -> bool:
        return (round(t, 6), sender, receiver, msg_type) in self._drops

    def _leading_intervals(self) -> dict[str, list[tuple[float, float, str]]]:
        """``leader -> [(from, until, round)]``: when it executes its own formation task
        (``r_ii^f``): from its receipt of the follower's confirmation (``confirm_received``;
        in records without it the confirmation plus one latency) until its
        ``formation_done`` / ``release_sent`` / ``formation_abandoned``."""
        ev = self.ctx.run.events
        out: dict[str, list[tuple[float, float, str]]] = defaultdict(list)
        for k, e in enumerate(ev):
            if e["type"] != "request_confirmed" or e.get("kind") != "formation":
                continue
            leader, key, name = str(e.get("peer")), round_key(e), e.get("request")
            until = math.inf
            for f in ev[k + 1 :]:
                if f["agent"] != leader:
                    continue
                ends = f["type"] in ("formation_done", "release_sent") and round_key(f) == key
                gone = f["type"] == "formation_abandoned" and f.get("request") == name
                if ends or gone:
                    until = f["t"]
                    break
            out[leader].append((self._heard_at(leader, key, e["t"]), until, key))
        return out

    def _leads(self, agent: str, t: float) -> str | None:
        eps = self.ctx.tol.time_eps
        for start, until, key in self._leading[agent]:
            if start - eps <= t < until - eps:
                return key
        return None

    # ------------------------------------------------------------------ range
    def _send_ok(
        self, e: dict[str, Any], sender: str, receiver: str, msg_type: str, what: str
    ) -> None:
        ctx = self.ctx
        t = e["t"]
        d = ctx.distance(sender, receiver, t)
        c = self.counts[sender]
        c["messages"] += 1
        if self._was_dropped(t, sender, receiver, msg_type):
            return
        c["max_distance"] = max(c["max_distance"], d)
        if d > ctx.comm_radius + ctx.tol.distance:
            self.messages[sender].append(
                Violation(
                    sender,
                    t,
                    _BEYOND,
                    d - ctx.comm_radius,
                    f"{what} of {round_key(e)} ({e['type']}) from {sender} to {receiver} sent "
                    f"across {d:.4f} m > r = {ctx.comm_radius:g} m (distance from the "
                    f"trajectories), not recorded as dropped",
                )
            )

    def _delivery_ok(self, e: dict[str, Any], sender: str, receiver: str, what: str) -> None:
        ctx = self.ctx
        t = e["t"]
        d = ctx.min_distance(sender, receiver, t - ctx.tol.lat, t)
        if d > ctx.comm_radius + ctx.tol.distance:
            self.messages[sender].append(
                Violation(
                    sender,
                    t,
                    _BEYOND,
                    d - ctx.comm_radius,
                    f"{what} of {round_key(e)} from {sender} delivered to {receiver} at {t:.3f} s, "
                    f"but they were at least {d:.4f} m > r = {ctx.comm_radius:g} m apart "
                    f"throughout [{t - ctx.tol.lat:.3f}, {t:.3f}] s",
                )
            )

    def _range(self) -> None:
        for e in self.ctx.run.events:
            typ, a, p = e["type"], e["agent"], e.get("peer")
            if p is None or p not in self.ctx.run.trajectories:
                continue
            p = str(p)
            if typ in _SENDS:
                self._send_ok(e, a, p, *_SENDS[typ])
                nbrs = self.ctx.neighbors.get(a, frozenset())
                if p not in nbrs:
                    self.messages[a].append(
                        Violation(
                            a,
                            e["t"],
                            "message to a non-neighbour",
                            None,
                            f"{_SENDS[typ][1]} of {round_key(e)} ({typ}) from {a} to {p}, who is "
                            f"not in N_{a} = {{{', '.join(sorted(nbrs))}}} "
                            "of the scenario (Section III-A)",
                        )
                    )
            if typ in ("request_confirmed", "request_denied"):
                self._delivery_ok(e, p, a, "request")
            elif typ == "release_received":
                self._delivery_ok(e, p, a, "release")

    def _receipts_ok(self) -> None:
        """No receipt (``confirm_received``, ``deny_received``, ``done_received``,
        ``release_received``) sooner after its message was sent than the radio can deliver:
        the next period plus the run's delay (a late result only makes a message later)."""
        ctx = self.ctx
        eps, soonest = ctx.tol.time_eps, ctx.dt + ctx.delay
        for e, t0 in transits(ctx.run):
            t, gap = float(e["t"]), float(e["t"]) - t0
            if gap < soonest - eps:
                receiver, sender = str(e["agent"]), str(e.get("peer"))
                self.messages[receiver].append(
                    Violation(
                        receiver,
                        t,
                        "message received before it could arrive",
                        soonest - gap,
                        f"{e['type']} of {round_key(e)} from {sender} at {t:.3f} s, "
                        f"{gap:.3f} s after it was sent at {t0:.3f} s; a message takes at "
                        f"least one period plus the delay ({soonest:.3f} s)",
                    )
                )

    # ------------------------------------------------------------------ rules
    def _walk(self) -> None:
        """Replay events.jsonl once, one handler per event type, over a :class:`_WalkState`."""
        st = _WalkState()
        for raw in self.ctx.run.events:
            e = _Ev.of(raw)
            match e.type:
                case "request_sent" if e.peer is not None:
                    self._on_request_sent(st, e)
                case "request_confirmed" | "request_denied" if e.peer is not None:
                    self._on_reply(st, e)
                case "service_done":
                    st.serving[e.agent].pop(e.key, None)
                case "release_received" | "formation_abandoned":
                    self._on_formation_end(st, e)
                case _:
                    pass
        self._unanswered(st)
        self._priorities(st.together)
        self._first_come(st.form_replies)

    def _forbid(self, e: _Ev, detail: str) -> None:
        self.sent[e.agent].append(Violation(e.agent, e.t, _FORBIDDEN_SEND, None, detail))

    def _against_scenario(self, st: _WalkState, e: _Ev) -> None:
        """A request the scenario defines, between its two agents, as often as its trigger
        allows (``once`` and ``at``: one round; ``repeat``: any number)."""
        a, p, key = e.agent, str(e.peer), e.key
        name = str(e.raw.get("request"))
        spec = self.ctx.specs.get(name)
        if spec is None:
            self._forbid(e, f"{key} to {p}: the scenario defines no request {name!r}")
            return
        if (str(spec.get("from")), str(spec.get("to"))) != (a, p):
            self._forbid(
                e,
                f"{key} from {a} to {p}: the scenario's request {name} is from "
                f"{spec.get('from')} to {spec.get('to')}",
            )
        rounds = st.rounds_sent[name]
        rounds.add(key)
        if spec.get("trigger", "once") != "repeat" and len(rounds) > 1:
            self._forbid(
                e,
                f"{key}: round {len(rounds)} of {name}, whose trigger "
                f"{spec.get('trigger', 'once')!r} allows one",
            )

    def _on_request_sent(self, st: _WalkState, e: _Ev) -> None:
        """``request_sent``: allowed by ``r^s`` / ``r^f`` (Section IV-C)? Then in flight."""
        a, p, key = e.agent, str(e.peer), e.key
        self.counts[a]["requests"] += 1
        self._against_scenario(st, e)
        if e.kind == "service":
            prev = [r for r, who in st.serving[p].items() if who == a and r != key]
            if prev:
                self._forbid(
                    e,
                    f"service {key} to {p} while {p} still serves {a}'s service {prev[0]} "
                    f"(r^s_{p}{a} true, Section IV-C)",
                )
        elif e.kind == "formation":
            mine = st.following.get(a)
            if mine is not None:
                self._forbid(
                    e,
                    f"formation {key} to {p} while {a} follows formation {mine.round} of "
                    f"{mine.leader} (Section IV-C)",
                )
            theirs = st.following.get(p)
            if theirs is not None and theirs.leader == a and theirs.round != key:
                self._forbid(
                    e,
                    f"formation {key} to {p} while {p} still holds {a}'s formation "
                    f"{theirs.round} (r^f_{a}{p} true, Section IV-C)",
                )
            if self._exclusive:
                busy = self._busy(st, a, e.t)
                if busy is not None:
                    self._forbid(
                        e,
                        f"formation {key} to {p} while {a} {busy} (exclusive engagement: no "
                        "formation request while engaged)",
                    )
            st.own[a][key] = _OwnRequest(peer=p, sent=e.t)
        st.last_request[(a, p, key)] = e.t
        if not self._was_dropped(e.t, a, p, "request"):
            st.unanswered.append(e)

    def _answer_latency(self, st: _WalkState, e: _Ev) -> None:
        """The requests this reply answers, each answered within one latency."""
        a, p, key, t = e.agent, str(e.peer), e.key, e.t
        eps, lat = self.ctx.tol.time_eps, self.ctx.tol.lat
        answered = [
            u
            for u in st.unanswered
            if u.agent == p and u.peer == a and u.key == key and u.t < t + eps
        ]
        for u in answered:
            if t - u.t > lat + eps:
                self.replies[a].append(
                    Violation(
                        a,
                        t,
                        "request answered late",
                        t - u.t,
                        f"{e.kind} request {key} from {p} sent at {u.t:.3f} s, answered at "
                        f"{t:.3f} s (latency {lat:.3f} s; Section III-B: replies are immediate)",
                    )
                )
        st.unanswered = [u for u in st.unanswered if not any(u is x for x in answered)]

    def _once_confirmed(self, st: _WalkState, e: _Ev) -> None:
        """A round is confirmed once: a second confirmation of it is a finding."""
        first = st.confirmed.setdefault(e.key, e.t)
        same_time = st.together.get((e.agent, e.t), [])
        again = any(x["type"] == "request_confirmed" and round_key(x) == e.key for x in same_time)
        if first != e.t or again:
            self.replies[e.agent].append(
                Violation(
                    e.agent,
                    e.t,
                    "round confirmed twice",
                    None,
                    f"{e.key} from {e.peer} confirmed again at {e.t:.3f} s "
                    f"(first at {first:.3f} s)",
                )
            )

    def _busy(self, st: _WalkState, agent: str, t: float) -> str | None:
        """Why ``agent`` must deny at ``t``, or ``None``: it follows or leads a formation
        (Section IV-C); under the ``exclusive`` reading (the scenario's ``engagement``) also
        while it serves a service."""
        cur = st.following.get(agent)
        if cur is not None:
            return f"follows formation {cur.round} of {cur.leader}"
        lead = self._leads(agent, t)
        if lead is not None:
            return f"leads its own formation {lead}"
        if self._exclusive and st.serving[agent]:
            return f"serves service {min(st.serving[agent])} (exclusive engagement)"
        return None

    @property
    def _exclusive(self) -> bool:
        return self.ctx.scenario.get("engagement", "literal") == "exclusive"

    def _on_reply(self, st: _WalkState, e: _Ev) -> None:
        """``request_confirmed`` / ``request_denied``: the rules for replies (Section IV-C)."""
        a, p, key, t = e.agent, str(e.peer), e.key, e.t
        eps = self.ctx.tol.time_eps
        self.counts[a]["replies"] += 1
        if e.type == "request_confirmed":
            self._once_confirmed(st, e)
        t_sent = st.last_request.get((p, a, key))
        if t_sent is None:
            self.replies[a].append(
                Violation(
                    a,
                    t,
                    "reply without a request",
                    None,
                    f"{e.type.replace('_', ' ')} {key} from {p}: no request_sent of it before",
                )
            )
        self._answer_latency(st, e)
        if e.kind == "formation" and key in st.own[p]:
            st.own[p][key].answered = t
        # a's own formation requests still awaiting their reply (until a hears it: its
        # confirm_received / deny_received)
        waiting = [
            o.peer
            for k, o in st.own[a].items()
            if o.sent <= t + eps
            and (o.answered is None or t <= self._heard_at(a, k, o.answered) + eps)
        ]
        busy = self._busy(st, a, t)
        if e.type == "request_confirmed" and busy is not None:
            self.replies[a].append(
                Violation(
                    a,
                    t,
                    "request confirmed while in a formation",
                    None,
                    f"confirmed {e.kind} {key} from {p} while it {busy}; "
                    "Section IV-C requires a denial",
                )
            )
        if e.type == "request_denied" and busy is None:
            why = self._unjustified(e.raw, a, p, waiting)
            if why is not None:
                self.replies[a].append(Violation(a, t, "request denied while free", None, why))
        st.together[(a, t)].append(e.raw)
        if e.kind == "formation":
            st.form_replies[a].append((t, t_sent if t_sent is not None else t, key))
        if e.type == "request_confirmed":
            if e.kind == "formation":
                st.following[a] = _Follow(round=key, leader=p)
            elif e.kind == "service":
                st.serving[a][key] = p

    def _on_formation_end(self, st: _WalkState, e: _Ev) -> None:
        """``release_received`` / ``formation_abandoned``: the follower is free again."""
        cur = st.following.get(e.agent)
        if cur is None:
            return
        if e.type == "formation_abandoned" or cur.round == e.key or cur.leader == e.peer:
            st.following[e.agent] = None

    def _unanswered(self, st: _WalkState) -> None:
        """Delivered requests with no reply within one latency before the end of the run."""
        eps, lat = self.ctx.tol.time_eps, self.ctx.tol.lat
        for u in st.unanswered:
            if u.t + lat + eps < self.ctx.t_end:
                recv = str(u.peer)
                self.replies[recv].append(
                    Violation(
                        recv,
                        u.t,
                        "request not answered",
                        None,
                        f"{u.kind} request {u.key} from {u.agent} sent at {u.t:.3f} s and "
                        f"not recorded as dropped: no reply within {lat:.3f} s",
                    )
                )

    def _unjustified(self, e: dict[str, Any], a: str, p: str, waiting: list[str]) -> str | None:
        """Why a denial by a free receiver does not hold, or ``None`` when it does."""
        ctx = self.ctx
        t = e["t"]
        reason = str(e.get("reason", ""))
        kind = e.get("kind")
        key = round_key(e)
        if kind == "service" and "infeasible" in reason:
            return None  # the planner's feasibility check (not recomputable from the files)
        if kind == "formation" and reason.startswith("awaiting the reply to its own formation"):
            # docs/verification.md: with a reply latency, an agent whose own formation
            # request is unanswered denies formation requests, but yields to the very peer
            # it asked when that peer has the larger id
            if waiting and not (p in waiting and agent_order_key(p) > agent_order_key(a)):
                return None
            if not waiting:
                return (
                    f"denied formation {key} from {p} as awaiting its own reply, "
                    "but none was pending"
                )
            return (
                f"denied formation {key} from {p}, who asked it at the same time and has the "
                "larger id: it should have yielded (Section IV-C, larger ids first)"
            )
        if kind == "formation" and reason.startswith("initial formation error"):
            spec = ctx.specs.get(str(e.get("request")), {})
            off = spec.get("offset") or (0.0, 0.0)
            rho0 = float(spec.get("rho0", math.inf))
            err = ctx.position(p, t) - ctx.position(a, t) - off
            mu = float(err @ err)
            if mu >= rho0 * (1 - ctx.tol.numeric):
                return None
            return (
                f"denied formation {key} from {p} with '{reason}', but mu = {mu:.4g} < "
                f"rho0 = {rho0:g} at {t:.3f} s (Eq. (5))"
            )
        if kind == "formation" and reason.startswith("leader not in range"):
            d = ctx.distance(p, a, t)
            if d > ctx.comm_radius - ctx.tol.distance:
                return None
            return f"denied formation {key} from {p} as out of range, but they are {d:.4f} m apart"
        return (
            f"denied {kind} {key} from {p} ('{reason}') while following and leading no "
            f"formation; Section IV-C requires a confirmation"
        )

    def _priorities(self, together: dict[tuple[str, float], list[dict[str, Any]]]) -> None:
        """Requests answered together: formations first, then the larger sender id first."""
        for (a, t), evs in together.items():
            if len(evs) < 2:
                continue
            keys = [
                (0 if e.get("kind") == "formation" else 1, _neg(agent_order_key(str(e["peer"]))))
                for e in evs
            ]
            if keys != sorted(keys):
                order = ", ".join(f"{e.get('kind')} {round_key(e)} from {e['peer']}" for e in evs)
                self.replies[a].append(
                    Violation(
                        a,
                        t,
                        "simultaneous requests answered out of priority",
                        None,
                        f"answered {order}; Section IV-C: formations before services, "
                        "larger id first",
                    )
                )

    def _first_come(self, form_replies: dict[str, list[tuple[float, float, str]]]) -> None:
        """Formation requests answered in the order they were sent (first come, first served)."""
        for a, rs in form_replies.items():
            for (t1, s1, k1), (t2, s2, k2) in zip(rs, rs[1:], strict=False):
                if s2 < s1 - self.ctx.tol.time_eps:
                    self.replies[a].append(
                        Violation(
                            a,
                            t2,
                            "formation requests not first come, first served",
                            s1 - s2,
                            f"answered {k1} (sent {s1:.3f} s) at {t1:.3f} s before {k2} "
                            f"(sent earlier, {s2:.3f} s) at {t2:.3f} s",
                        )
                    )


def _neg(k: tuple[int, int | str]) -> tuple[int, Any]:
    """Sort key for "larger id first" under :func:`~mascot.scenario.agent_order_key`."""
    group, v = k
    if isinstance(v, int):
        return (-group, -v)
    return (-group, tuple(-ord(ch) for ch in v) + (0,))


def check_protocol(ctx: RunContext, agent: str, checks: ProtocolChecks) -> list[CheckResult]:
    """The ``messages``, ``requests sent`` and ``replies`` checks of ``agent``.

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.
    agent
        The agent id.
    checks
        The protocol findings of every agent, computed once for the run.

    References
    ----------
    Section III-A (communication radius ``r``) and Section IV-C of the paper.
    """
    c = checks.counts[agent]
    msgs = tuple(sorted(checks.messages[agent], key=lambda v: v.t))
    sent = tuple(sorted(checks.sent[agent], key=lambda v: v.t))
    reps = tuple(sorted(checks.replies[agent], key=lambda v: v.t))
    return [
        CheckResult(
            "messages",
            status_of(msgs, True),
            f"{c['messages']} message(s) sent, {c['dropped']} recorded as dropped; farthest "
            f"delivered at {c['max_distance']:.3f} m (r = {ctx.comm_radius:g} m)",
            violations=msgs,
            data={k: c[k] for k in ("messages", "dropped", "max_distance")},
        ),
        CheckResult(
            "requests sent",
            status_of(sent, True),
            f"{c['requests']} request(s) sent" + ("" if sent else ", each allowed by Section IV-C"),
            violations=sent,
            data={"requests": c["requests"]},
        ),
        CheckResult(
            "replies",
            status_of(reps, True),
            f"{c['replies']} reply(ies) given"
            + ("" if reps else ", each by the rules of Section IV-C"),
            violations=reps,
            data={"replies": c["replies"]},
        ),
    ]
