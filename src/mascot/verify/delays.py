"""The message delay and jitter a distributed run claims, judged against its events.

The simulator delivers every message in the next period; the radio of a distributed run
(docs/runtime.md) delays each by ``runtime.delay`` and up to ``runtime.jitter`` more, which
summary.json records. A claim widens the verifier's latency only when the run bears it
out: no reply comes sooner than the delay (:func:`plausible_delay`), and a variable delay
shows as different exact transit times (:func:`transits`, :func:`plausible_jitter`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from ..run.record import RunRecord
from .rounds import round_key

__all__ = ["plausible_delay", "plausible_jitter", "reply_gaps", "transits"]


def plausible_delay(claimed: Any, reply_gaps: Sequence[float], eps: float) -> float | None:
    """The message delay of a distributed run, if the run bears it out.

    Parameters
    ----------
    claimed
        summary.json's ``runtime.delay`` (anything; a non-number counts as none).
    reply_gaps
        Every answered request's time from ``request_sent`` to its reply (s).
    eps
        Time comparison slack (s).

    Returns
    -------
    float or None
        ``0.0`` when nothing is claimed, the delay when it is a finite number ``>= 0`` and
        no reply came sooner than it (the radio delays every message by at least the delay,
        docs/runtime.md), ``None`` when the claim is implausible (the caller reports it and
        uses no delay).
    """
    if claimed is None:
        return 0.0
    if isinstance(claimed, bool) or not isinstance(claimed, int | float):
        return None
    d = float(claimed)
    if not math.isfinite(d) or d < 0:
        return None
    if reply_gaps and min(reply_gaps) < d - eps:
        return None
    return d


def plausible_jitter(claimed: Any, transit_gaps: Sequence[float], eps: float) -> float | None:
    """The variable message delay of a distributed run, if the run bears it out.

    Parameters
    ----------
    claimed
        summary.json's ``runtime.jitter`` (anything; a non-number counts as none).
    transit_gaps
        The exact transit times of the messages whose sending and receipt are both logged
        and none of whose copies was dropped in between (s, :func:`transits`).
    eps
        Time comparison slack (s).

    Returns
    -------
    float or None
        ``0.0`` when nothing (or 0) is claimed, the jitter when it is a finite number
        ``> 0`` and the transit times differ by more than ``eps`` (a radio with a fixed
        delay delivers every message equally late, docs/runtime.md), ``None`` when the
        claim is implausible (the caller reports it and uses no jitter). A jitter larger
        than the run's delays cannot be refuted from the files: the latency it gives is
        reported in the ``claims`` check's data.
    """
    if claimed is None:
        return 0.0
    if isinstance(claimed, bool) or not isinstance(claimed, int | float):
        return None
    j = float(claimed)
    if not math.isfinite(j) or j < 0:
        return None
    if j == 0.0:
        return 0.0
    if not transit_gaps or max(transit_gaps) - min(transit_gaps) <= eps:
        return None
    return j


def reply_gaps(run: RunRecord) -> list[float]:
    """Time from each ``request_sent`` to its reply, for every answered request (s).

    Parameters
    ----------
    run
        The run files.
    """
    sent: dict[tuple[str, str, str], float] = {}
    gaps = []
    for e in run.events:
        if e.get("peer") is None:
            continue
        if e["type"] == "request_sent":
            sent[(str(e["agent"]), str(e["peer"]), round_key(e))] = float(e["t"])
        elif e["type"] in ("request_confirmed", "request_denied"):
            t0 = sent.get((str(e["peer"]), str(e["agent"]), round_key(e)))
            if t0 is not None:
                gaps.append(float(e["t"]) - t0)
    return gaps


_RECEIPTS = {  # receipt -> (the send it receives, msg_type of its message_dropped)
    "confirm_received": ("request_confirmed", "confirm"),
    "deny_received": ("request_denied", "deny"),
    "done_received": ("service_done", "done"),
    "release_received": ("release_sent", "release"),
}


_SENDS = frozenset(send for send, _ in _RECEIPTS.values())


def transits(run: RunRecord) -> list[tuple[dict[str, Any], float]]:
    """``(receipt, time of its send)`` of every message whose sending and receipt are both
    logged (:data:`_RECEIPTS`; the send is the latest of the round from the peer before the
    receipt), leaving out those with a copy of the message dropped in between (a resend,
    not logged, would then be the one received).

    Parameters
    ----------
    run
        The run files.
    """
    sent: dict[tuple[str, str, str, str], float] = {}
    drops: list[tuple[float, tuple[str, str, str, str]]] = []
    out: list[tuple[dict[str, Any], float]] = []
    for e in run.events:
        typ, peer = e["type"], e.get("peer")
        if peer is None:
            continue
        if typ == "message_dropped":
            key = (str(e["agent"]), str(peer), str(e.get("request")), str(e.get("msg_type")))
            drops.append((float(e["t"]), key))
        elif typ in _SENDS:
            sent[(typ, str(e["agent"]), str(peer), round_key(e))] = float(e["t"])
        elif typ in _RECEIPTS:
            send, msg_type = _RECEIPTS[typ]
            t0 = sent.get((send, str(peer), str(e["agent"]), round_key(e)))
            if t0 is None:
                continue
            t1, name = float(e["t"]), str(e.get("request"))
            link = (str(peer), str(e["agent"]), name, msg_type)
            if any(t0 <= t <= t1 and d == link for t, d in drops):
                continue
            out.append((e, t0))
    return out
