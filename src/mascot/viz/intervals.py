"""Who serves whom, when: the engagement intervals of a run (no plotting here).

Derived from summary.json's ``requests`` (one entry per round), or, when a summary lists
none, from the protocol events of events.jsonl. Used by the engagement chart (Figure 4,
left) and to decide which formation lines a snapshot draws (Figure 3).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..run.record import RunRecord

__all__ = ["Engagement", "engagements"]


@dataclass(frozen=True)
class Engagement:
    """One confirmed round of a request: agent ``server`` works for agent ``requester``.

    Attributes
    ----------
    name
        The request's name (e.g. ``S12``).
    kind
        ``service`` or ``formation``.
    requester, server
        Agents ``i`` (who sent it; the leader of a formation) and ``j`` (who confirmed it:
        the server of a service, the follower of a formation). Label ``S_ij`` / ``F_ij``.
    start, end
        Confirmation time and finish time (s); ``end`` is the end of the run when unfinished.
    finished
        Whether the request finished within the run.
    round
        0 for the first round of this request, 1 for the next (trigger ``repeat``), ...
    """

    name: str
    kind: str
    requester: str
    server: str
    start: float
    end: float
    finished: bool
    round: int = 0


def engagements(run: RunRecord) -> list[Engagement]:
    """Every confirmed request round of ``run``, in order of confirmation.

    Parameters
    ----------
    run
        A run read by :func:`mascot.run.read.load_run`.

    Returns
    -------
    list of Engagement
        From summary.json ``requests`` when it lists any, else from the events
        ``request_confirmed`` / ``service_done`` / ``formation_done`` / ``release_sent``.
    """
    out = _from_summary(run) if run.requests else _from_events(run)
    return sorted(out, key=lambda e: (e.start, e.name, e.round))


def _from_summary(run: RunRecord) -> list[Engagement]:
    t_end = run.t_end
    rounds: dict[str, int] = {}
    out = []
    for req in run.requests:
        name = req["name"]
        k = rounds[name] = rounds.get(name, -1) + 1
        if req["confirmed_at"] is None:
            continue
        fin = req["finished_at"]
        out.append(
            Engagement(
                name=name,
                kind=req["kind"],
                requester=req["from"],
                server=req["to"],
                start=float(req["confirmed_at"]),
                end=max(float(fin) if fin is not None else t_end, float(req["confirmed_at"])),
                finished=fin is not None,
                round=k,
            )
        )
    return out


def _scenario_kinds(run: RunRecord) -> dict[str, str]:
    reqs = run.scenario.get("requests", [])
    return {r["name"]: r["kind"] for r in reqs if isinstance(r, dict) and "name" in r}


def _from_events(run: RunRecord) -> list[Engagement]:
    kinds = _scenario_kinds(run)
    open_: dict[tuple[str, str, str], tuple[float, str]] = {}
    rounds: dict[str, int] = {}
    out = []

    def close(key: tuple[str, str, str], t: float, finished: bool) -> None:
        start, kind = open_.pop(key)
        name, requester, server = key
        k = rounds[name] = rounds.get(name, -1) + 1
        out.append(Engagement(name, kind, requester, server, start, t, finished, k))

    for ev in run.events:
        typ, name, peer = ev["type"], ev.get("request"), ev.get("peer")
        if not isinstance(name, str) or not isinstance(peer, str):
            continue
        if typ == "request_confirmed":  # agent = receiver (server), peer = requester
            kind = ev.get("kind") or kinds.get(name, "service")
            open_[(name, peer, ev["agent"])] = (ev["t"], kind)
        elif typ == "service_done":  # agent = server, peer = requester
            key = (name, peer, ev["agent"])
            if key in open_:
                close(key, ev["t"], True)
        elif typ in ("formation_done", "release_sent"):  # agent = leader, peer = follower
            key = (name, ev["agent"], peer)
            if key in open_:
                close(key, ev["t"], True)
    for key in list(open_):
        close(key, max(run.t_end, open_[key][0]), False)
    return out
