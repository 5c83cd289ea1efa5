"""Check 4: the protocol invariants of Section IV-C, from events.jsonl and the trajectories.

Three checks per agent, one module each:

* **messages** (:mod:`~mascot.verify.messages`): every message to a neighbour ``N_i``,
  within the communication radius ``r`` (Section III-A), received no sooner than the
  radio delivers.
* **requests sent** (:mod:`~mascot.verify.requests_sent`): a request the scenario defines,
  as often as its trigger allows, and only when ``r^s`` / ``r^f`` allow it.
* **replies** (:mod:`~mascot.verify.replies`): a receiver in a formation denies, a free one
  confirms unless its reason holds, within one latency, first come first served, in the
  order of priority.

The protocol variables (:mod:`~mascot.verify.protocol_state`) are rebuilt by walking
events.jsonl once in its order (which within a time stamp is the order in which the agent
acted), one handler per event type.
"""

from __future__ import annotations

import logging
from typing import Any

from .context import RunContext
from .messages import check_messages
from .protocol_state import EventIndex, Findings, LoggedEvent, ProtocolState
from .replies import after_the_walk, on_formation_end, on_reply
from .report import CheckResult, Violation, status_of
from .requests_sent import on_request_sent

__all__ = ["check_protocol", "ProtocolChecks"]

log = logging.getLogger(__name__)


class ProtocolChecks:
    """The three protocol checks of every agent, computed in one pass over the events.

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.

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
        found = Findings()
        self.messages: dict[str, list[Violation]] = found.messages
        self.sent: dict[str, list[Violation]] = found.sent
        self.replies: dict[str, list[Violation]] = found.replies
        self.counts: dict[str, dict[str, Any]] = found.counts
        ix = EventIndex(ctx)
        check_messages(ix, found)
        self._walk(ix, found)

    def _walk(self, ix: EventIndex, found: Findings) -> None:
        """Replay events.jsonl once, one handler per event type, over a
        :class:`~mascot.verify.protocol_state.ProtocolState`."""
        st = ProtocolState()
        for raw in self.ctx.run.events:
            e = LoggedEvent.of(raw)
            match e.type:
                case "request_sent" if e.peer is not None:
                    on_request_sent(ix, st, found, e)
                case "request_confirmed" | "request_denied" if e.peer is not None:
                    on_reply(ix, st, found, e)
                case "service_done":
                    st.serving[e.agent].pop(e.key, None)
                case "release_received" | "formation_abandoned":
                    on_formation_end(st, e)
                case _:
                    pass
        after_the_walk(ix, st, found)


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
