"""Check 4, ``replies``: every delivered request answered by the rules of Section IV-C.

A receiver that follows or leads a formation denies (it leads from its ``confirm_received``
of the confirmation, when it knows: its ``o^f_ji``, exact under any delay; in records
without it, the confirmation plus one ``latency``); a free receiver confirms unless it
states a reason that holds (an infeasible service, an initial error ``mu >= rho0``, a
leader out of range); every delivered request is answered within one ``latency``; a round
is confirmed once; formation requests are answered first come, first served; requests
answered together go formations first, then the larger sender id first.
"""

from __future__ import annotations

import math
from typing import Any

from ..scenario import agent_order_key
from .field import STALE_BROADCAST
from .protocol_state import EventIndex, Findings, Follow, LoggedEvent, ProtocolState
from .report import Violation
from .rounds import round_key

__all__ = ["on_reply", "on_formation_end", "after_the_walk"]


def on_reply(ix: EventIndex, st: ProtocolState, found: Findings, e: LoggedEvent) -> None:
    """``request_confirmed`` / ``request_denied``: the rules for replies (Section IV-C).

    Parameters
    ----------
    ix
        The run's events, indexed.
    st
        The protocol variables, updated.
    found
        Where the findings (``found.replies``) and counts go.
    e
        The reply event (with a ``peer``).
    """
    a, p, key, t = e.agent, str(e.peer), e.key, e.t
    eps = ix.ctx.tol.time_eps
    found.counts[a]["replies"] += 1
    if e.type == "request_confirmed":
        _once_confirmed(st, found, e)
    t_sent = st.last_request.get((p, a, key))
    if t_sent is None:
        found.replies[a].append(
            Violation(
                a,
                t,
                "reply without a request",
                None,
                f"{e.type.replace('_', ' ')} {key} from {p}: no request_sent of it before",
            )
        )
    _answer_latency(ix, st, found, e)
    if e.kind == "formation" and key in st.own[p]:
        st.own[p][key].answered = t
    # a's own formation requests still awaiting their reply (until a hears it: its
    # confirm_received / deny_received)
    waiting = [
        o.peer
        for k, o in st.own[a].items()
        if o.sent <= t + eps and (o.answered is None or t <= ix.heard_at(a, k, o.answered) + eps)
    ]
    busy = ix.busy(st, a, t)
    if e.type == "request_confirmed" and busy is not None:
        found.replies[a].append(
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
        why = _unjustified(ix, e.raw, a, p, waiting)
        if why is not None:
            found.replies[a].append(Violation(a, t, "request denied while free", None, why))
    st.together[(a, t)].append(e.raw)
    if e.kind == "formation":
        st.form_replies[a].append((t, t_sent if t_sent is not None else t, key))
    if e.type == "request_confirmed":
        if e.kind == "formation":
            st.following[a] = Follow(round=key, leader=p)
        elif e.kind == "service":
            st.serving[a][key] = p


def on_formation_end(st: ProtocolState, e: LoggedEvent) -> None:
    """``release_received`` / ``formation_abandoned``: the follower is free again.

    Parameters
    ----------
    st
        The protocol variables, updated.
    e
        The event.
    """
    cur = st.following.get(e.agent)
    if cur is None:
        return
    if e.type == "formation_abandoned" or cur.round == e.key or cur.leader == e.peer:
        st.following[e.agent] = None


def after_the_walk(ix: EventIndex, st: ProtocolState, found: Findings) -> None:
    """The rules judged on the whole walk: requests left unanswered, the priority of
    requests answered together, first come first served.

    Parameters
    ----------
    ix
        The run's events, indexed.
    st
        The protocol variables at the end of the walk.
    found
        Where the findings (``found.replies``) go.
    """
    _unanswered(ix, st, found)
    _priorities(st.together, found)
    _first_come(ix, st.form_replies, found)


def _answer_latency(ix: EventIndex, st: ProtocolState, found: Findings, e: LoggedEvent) -> None:
    """The requests this reply answers, each answered within one latency."""
    a, p, key, t = e.agent, str(e.peer), e.key, e.t
    eps, lat = ix.ctx.tol.time_eps, ix.ctx.tol.lat
    answered = [
        u for u in st.unanswered if u.agent == p and u.peer == a and u.key == key and u.t < t + eps
    ]
    for u in answered:
        if t - u.t > lat + eps:
            found.replies[a].append(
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


def _once_confirmed(st: ProtocolState, found: Findings, e: LoggedEvent) -> None:
    """A round is confirmed once: a second confirmation of it is a finding."""
    first = st.confirmed.setdefault(e.key, e.t)
    same_time = st.together.get((e.agent, e.t), [])
    again = any(x["type"] == "request_confirmed" and round_key(x) == e.key for x in same_time)
    if first != e.t or again:
        found.replies[e.agent].append(
            Violation(
                e.agent,
                e.t,
                "round confirmed twice",
                None,
                f"{e.key} from {e.peer} confirmed again at {e.t:.3f} s (first at {first:.3f} s)",
            )
        )


def _unanswered(ix: EventIndex, st: ProtocolState, found: Findings) -> None:
    """Delivered requests with no reply within one latency before the end of the run."""
    eps, lat = ix.ctx.tol.time_eps, ix.ctx.tol.lat
    for u in st.unanswered:
        if u.t + lat + eps < ix.ctx.t_end:
            recv = str(u.peer)
            found.replies[recv].append(
                Violation(
                    recv,
                    u.t,
                    "request not answered",
                    None,
                    f"{u.kind} request {u.key} from {u.agent} sent at {u.t:.3f} s and "
                    f"not recorded as dropped: no reply within {lat:.3f} s",
                )
            )


STALE_GOALS = "confirmed after the formation request was sent"
"""The end of a follower's denial of a formation request whose goals predate its leader's
plan (the agent's ``mascot.agent.rounds.STALE_GOALS``; tests/test_agent_protocol.py checks
that the two agree)."""


def _confirmed_service_after(
    ix: EventIndex, leader: str, follower: str, key: str, t: float
) -> bool:
    """Whether ``leader`` confirmed a service request of ``follower``'s after it last sent
    the formation request ``key`` (its ``request_sent`` of that round) and before the
    denial at ``t`` could have heard of it (``t`` plus one latency: two clocks)."""
    eps, lat = ix.ctx.tol.time_eps, ix.ctx.tol.lat
    until = t + lat + eps
    events = ix.ctx.run.events
    sent = [
        float(e["t"])
        for e in events
        if e["type"] == "request_sent"
        and str(e["agent"]) == leader
        and round_key(e) == key
        and float(e["t"]) <= until
    ]
    if not sent:
        return False
    since = max(sent) + eps
    return any(
        e["type"] == "request_confirmed"
        and str(e["agent"]) == leader
        and str(e.get("peer")) == follower
        and e.get("kind") == "service"
        and since < float(e["t"]) <= until
        for e in events
    )


def _unjustified(
    ix: EventIndex, e: dict[str, Any], a: str, p: str, waiting: list[str]
) -> str | None:
    """Why a denial by a free receiver does not hold, or ``None`` when it does."""
    ctx = ix.ctx
    t = e["t"]
    reason = str(e.get("reason", ""))
    kind = e.get("kind")
    key = round_key(e)
    if kind == "service" and "infeasible" in reason:
        return None  # the planner's feasibility check (not recomputable from the files)
    if kind == "service" and reason.startswith("awaiting the reply to its own formation"):
        # docs/control.md section 9.11: the plan a formation request describes is kept
        # until its reply arrives
        if waiting:
            return None
        return f"denied service {key} from {p} as awaiting its own reply, but none was pending"
    if kind == "formation" and reason.startswith(
        (
            "the follower could not hold the funnel",
            "the leader's path cannot be replayed",
            "awaiting the reply to its own service request",
        )
    ):
        # the confirm check of docs/control.md section 9.11 (a replay of the path the
        # request describes, and a crossing service request of the follower's to the
        # leader; accepted as stated)
        return None
    if kind == "formation" and reason.endswith(STALE_GOALS):
        # docs/control.md section 9.11: the leader confirmed a service of the denier's
        # after it sent this formation request, so the goals it states predate its plan
        if _confirmed_service_after(ix, p, a, key, t):
            return None
        return (
            f"denied formation {key} from {p} as sent before {p} confirmed a service of "
            f"{a}'s, but {p} confirmed none between the request and the denial"
        )
    if kind == "formation" and reason.startswith("awaiting the reply to its own formation"):
        # docs/verification.md: with a reply latency, an agent whose own formation
        # request is unanswered denies formation requests, but yields to the very peer
        # it asked when that peer has the larger id
        if waiting and not (p in waiting and agent_order_key(p) > agent_order_key(a)):
            return None
        if not waiting:
            return (
                f"denied formation {key} from {p} as awaiting its own reply, but none was pending"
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
        if ctx.field is not None and STALE_BROADCAST in reason:
            # a field robot senses a neighbour only through a broadcast younger than the
            # age bound; it states that none was (the network lost or delayed it)
            return None
        d = ctx.distance(p, a, t)
        if d > ctx.comm_radius - ctx.tol.distance - ctx.pair_slack(p, a, t):
            return None
        return f"denied formation {key} from {p} as out of range, but they are {d:.4f} m apart"
    return (
        f"denied {kind} {key} from {p} ('{reason}') while following and leading no "
        f"formation; Section IV-C requires a confirmation"
    )


def _priorities(together: dict[tuple[str, float], list[dict[str, Any]]], found: Findings) -> None:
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
            found.replies[a].append(
                Violation(
                    a,
                    t,
                    "simultaneous requests answered out of priority",
                    None,
                    f"answered {order}; Section IV-C: formations before services, larger id first",
                )
            )


def _first_come(
    ix: EventIndex, form_replies: dict[str, list[tuple[float, float, str]]], found: Findings
) -> None:
    """Formation requests answered in the order they were sent (first come, first served)."""
    for a, rs in form_replies.items():
        for (t1, s1, k1), (t2, s2, k2) in zip(rs, rs[1:], strict=False):
            if s2 < s1 - ix.ctx.tol.time_eps:
                found.replies[a].append(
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
