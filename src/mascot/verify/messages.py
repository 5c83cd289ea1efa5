"""Check 4, ``messages``: every message to a neighbour, within the radius, no sooner than
the radio delivers (Sections III-A and IV-C).

Every message goes to a neighbour of the scenario (``N_i``, Section III-A), and no message
crosses more than the communication radius ``r``. Distances are recomputed from the
trajectories, never read from the events. A *send* (``request_sent``, the reply of
``request_confirmed`` / ``request_denied``, ``service_done``, ``release_sent``) is judged at
its time unless a ``message_dropped`` record says it was not delivered; a *delivery* (the
request a reply answers, a ``release_received``) is judged over ``[t - latency, t]``, when
it was in flight. A logged receipt (``confirm_received``, ``deny_received``,
``done_received``, ``release_received``) comes no sooner than one period plus the run's
delay after its message was sent.
"""

from __future__ import annotations

from typing import Any

from .delays import transits
from .protocol_state import EventIndex, Findings
from .report import Violation
from .rounds import round_key

__all__ = ["check_messages", "SENDS"]

SENDS = {  # event type -> (msg_type of message_dropped, what the message is)
    "request_sent": ("request", "request"),
    "request_confirmed": ("confirm", "confirmation"),
    "request_denied": ("deny", "denial"),
    "service_done": ("done", "service finish (done)"),
    "release_sent": ("release", "release"),
}
"""The events that send a message: ``type -> (msg_type of its message_dropped, what)``."""

_BEYOND = "message beyond the communication radius"


def check_messages(ix: EventIndex, found: Findings) -> None:
    """Judge every message of the run; the findings go to ``found.messages``.

    Parameters
    ----------
    ix
        The run's events, indexed.
    found
        Where the findings and counts go.

    References
    ----------
    Section III-A (neighbours ``N_i``, communication radius ``r``) of the paper.
    """
    for e in ix.ctx.run.events:
        if e["type"] == "message_dropped":
            found.counts[e["agent"]]["dropped"] += 1
    _range(ix, found)
    _receipts_ok(ix, found)


def _send_ok(
    ix: EventIndex,
    found: Findings,
    e: dict[str, Any],
    sender: str,
    receiver: str,
    msg_type: str,
    what: str,
) -> None:
    ctx = ix.ctx
    t = e["t"]
    d = ctx.distance(sender, receiver, t)
    c = found.counts[sender]
    c["messages"] += 1
    if ix.was_dropped(t, sender, receiver, msg_type):
        return
    c["max_distance"] = max(c["max_distance"], d)
    # a field run's distance is known within the two robots' slack at t (verify.field)
    if d > ctx.comm_radius + ctx.tol.distance + ctx.pair_slack(sender, receiver, t):
        found.messages[sender].append(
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


def _delivery_ok(
    ix: EventIndex, found: Findings, e: dict[str, Any], sender: str, receiver: str, what: str
) -> None:
    ctx = ix.ctx
    t = e["t"]
    d, slack = ctx.closest(sender, receiver, t - ctx.tol.lat, t)
    if d > ctx.comm_radius + ctx.tol.distance + slack:
        found.messages[sender].append(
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


def _range(ix: EventIndex, found: Findings) -> None:
    ctx = ix.ctx
    for e in ctx.run.events:
        typ, a, p = e["type"], e["agent"], e.get("peer")
        if p is None or p not in ctx.run.trajectories:
            continue
        p = str(p)
        if typ in SENDS:
            _send_ok(ix, found, e, a, p, *SENDS[typ])
            nbrs = ctx.neighbors.get(a, frozenset())
            if p not in nbrs:
                found.messages[a].append(
                    Violation(
                        a,
                        e["t"],
                        "message to a non-neighbour",
                        None,
                        f"{SENDS[typ][1]} of {round_key(e)} ({typ}) from {a} to {p}, who is "
                        f"not in N_{a} = {{{', '.join(sorted(nbrs))}}} "
                        "of the scenario (Section III-A)",
                    )
                )
        if typ in ("request_confirmed", "request_denied"):
            _delivery_ok(ix, found, e, p, a, "request")
        elif typ == "release_received":
            _delivery_ok(ix, found, e, p, a, "release")


def _receipts_ok(ix: EventIndex, found: Findings) -> None:
    """No receipt (``confirm_received``, ``deny_received``, ``done_received``,
    ``release_received``) sooner after its message was sent than the radio can deliver:
    the next period plus the run's delay (a late result only makes a message later)."""
    ctx = ix.ctx
    eps, soonest = ctx.tol.time_eps, ctx.dt + ctx.delay
    if ctx.field is not None:
        # stamped by two clocks: a receipt may read up to the clock bound before its send
        soonest = -ctx.field.clock_sync
    for e, t0 in transits(ctx.run):
        t, gap = float(e["t"]), float(e["t"]) - t0
        if gap < soonest - eps:
            receiver, sender = str(e["agent"]), str(e.get("peer"))
            found.messages[receiver].append(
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
