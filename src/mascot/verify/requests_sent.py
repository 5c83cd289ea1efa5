"""Check 4, ``requests sent``: a request only when the protocol of Section IV-C allows it.

A request the scenario defines, between its two agents, in no more rounds than its trigger
allows (``once``, ``at``: one); a service to ``j`` only if ``j`` does not still serve
``i``'s previous service (``r_ji^s = false``); a formation only if ``i`` follows nobody and
``j`` does not still hold ``i``'s previous formation (``r_ij^f = false``); under the
``exclusive`` reading of the scenario's ``engagement``, no formation request while engaged.
"""

from __future__ import annotations

from .protocol_state import EventIndex, Findings, LoggedEvent, OwnRequest, ProtocolState
from .report import Violation

__all__ = ["on_request_sent"]

_FORBIDDEN_SEND = "request sent when the protocol forbids it"


def on_request_sent(ix: EventIndex, st: ProtocolState, found: Findings, e: LoggedEvent) -> None:
    """``request_sent``: allowed by ``r^s`` / ``r^f`` (Section IV-C)? Then in flight.

    Parameters
    ----------
    ix
        The run's events, indexed.
    st
        The protocol variables, updated.
    found
        Where the findings (``found.sent``) and counts go.
    e
        The ``request_sent`` event (with a ``peer``).
    """
    a, p, key = e.agent, str(e.peer), e.key
    found.counts[a]["requests"] += 1
    _against_scenario(ix, st, found, e)
    if e.kind == "service":
        prev = [r for r, who in st.serving[p].items() if who == a and r != key]
        if prev:
            _forbid(
                found,
                e,
                f"service {key} to {p} while {p} still serves {a}'s service {prev[0]} "
                f"(r^s_{p}{a} true, Section IV-C)",
            )
    elif e.kind == "formation":
        mine = st.following.get(a)
        if mine is not None:
            _forbid(
                found,
                e,
                f"formation {key} to {p} while {a} follows formation {mine.round} of "
                f"{mine.leader} (Section IV-C)",
            )
        theirs = st.following.get(p)
        if theirs is not None and theirs.leader == a and theirs.round != key:
            _forbid(
                found,
                e,
                f"formation {key} to {p} while {p} still holds {a}'s formation "
                f"{theirs.round} (r^f_{a}{p} true, Section IV-C)",
            )
        if ix.exclusive:
            busy = ix.busy(st, a, e.t)
            if busy is not None:
                _forbid(
                    found,
                    e,
                    f"formation {key} to {p} while {a} {busy} (exclusive engagement: no "
                    "formation request while engaged)",
                )
        st.own[a][key] = OwnRequest(peer=p, sent=e.t)
    st.last_request[(a, p, key)] = e.t
    if not ix.was_dropped(e.t, a, p, "request"):
        st.unanswered.append(e)


def _forbid(found: Findings, e: LoggedEvent, detail: str) -> None:
    found.sent[e.agent].append(Violation(e.agent, e.t, _FORBIDDEN_SEND, None, detail))


def _against_scenario(ix: EventIndex, st: ProtocolState, found: Findings, e: LoggedEvent) -> None:
    """A request the scenario defines, between its two agents, as often as its trigger
    allows (``once`` and ``at``: one round; ``repeat``: any number)."""
    a, p, key = e.agent, str(e.peer), e.key
    name = str(e.raw.get("request"))
    spec = ix.ctx.specs.get(name)
    if spec is None:
        _forbid(found, e, f"{key} to {p}: the scenario defines no request {name!r}")
        return
    if (str(spec.get("from")), str(spec.get("to"))) != (a, p):
        _forbid(
            found,
            e,
            f"{key} from {a} to {p}: the scenario's request {name} is from "
            f"{spec.get('from')} to {spec.get('to')}",
        )
    rounds = st.rounds_sent[name]
    rounds.add(key)
    if spec.get("trigger", "once") != "repeat" and len(rounds) > 1:
        _forbid(
            found,
            e,
            f"{key}: round {len(rounds)} of {name}, whose trigger "
            f"{spec.get('trigger', 'once')!r} allows one",
        )
