"""Which request round a summary.json entry or an event of events.jsonl concerns.

A request may be sent in several rounds (its trigger ``repeat``, Section IV-C); summary
entries and events name their round in ``round`` and, in records without it, only the
request's name. Every check that pairs an event with a round uses these two functions.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["round_key", "same_round"]


def round_key(entry: Mapping[str, Any]) -> str:
    """The round a summary request entry or an event concerns (``round``, else its name).

    Parameters
    ----------
    entry
        A summary.json request entry or an event record.
    """
    r = entry.get("round")
    return str(r) if r else str(entry.get("request") or entry.get("name"))


def same_round(entry: Mapping[str, Any], event: Mapping[str, Any]) -> bool:
    """Whether ``event`` concerns the request round ``entry`` of summary.json: the same
    ``round`` when both name one, else the same request name.

    Parameters
    ----------
    entry
        A request entry of summary.json.
    event
        An event record of events.jsonl.
    """
    if entry.get("round") and event.get("round"):
        return str(entry["round"]) == str(event["round"])
    return str(entry.get("name")) == str(event.get("request"))
