"""summary.json as a type: :class:`Summary`, built in one place from the scenario and the
run's logs (:meth:`Summary.build`), serialised once (:func:`~mascot.run.write.write_summary`).

The optional parts are fields too: ``runtime`` (the distributed runtime's record,
docs/runtime.md) and ``verdict`` (what ``mascot run`` found verifying the run). A writer
builds the whole summary, with the parts it adds, before it writes the file. The schema is
docs/outputs.md; :func:`~mascot.run.read.load_run` gives back an equal :class:`Summary`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Summary", "request_timeline", "agent_entry", "REQUEST_TIMES"]

REQUEST_TIMES = ("sent_at", "confirmed_at", "finished_at")
"""The times of a request round (``null`` where it did not happen)."""

_REQUIRED = ("scenario", "requests", "agents")


@dataclass(frozen=True)
class Summary:
    """summary.json (docs/outputs.md): the resolved scenario, the request rounds, each
    agent's plans, and the optional parts.

    Attributes
    ----------
    scenario
        The resolved scenario, as JSON data (what ``mascot plan --json`` prints).
    requests
        One entry per request round (:func:`request_timeline`).
    agents
        One entry per agent, in scenario order (:func:`agent_entry`).
    dt, horizon
        The log period and the horizon (s); ``None`` when not known.
    max_normalised_error
        The largest ``mu / rho`` of each formation (``"leader->follower"``), Eqs. (3)-(5).
    runtime
        The distributed runtime's record (docs/runtime.md), or ``None``. Read from a file,
        whatever the file holds (consumers check it is an object).
    verdict
        The verdict of the run's verification (``mascot run`` adds it), or ``None``. Read
        from a file, whatever the file holds.
    extra
        Keys of a summary.json read from a file that this type does not name (kept, so
        that a record read and written again keeps them).
    key_order
        The order of the keys of the summary.json read (empty: docs/outputs.md's order);
        :meth:`to_json` follows it, so that a file read and written again is the same bytes.
    """

    scenario: dict[str, Any]
    requests: list[dict[str, Any]]
    agents: list[dict[str, Any]]
    dt: float | None = None
    horizon: float | None = None
    max_normalised_error: dict[str, float] | None = None
    runtime: Any = None
    verdict: Any = None
    extra: dict[str, Any] = field(default_factory=dict)
    key_order: tuple[str, ...] = field(default=(), compare=False, repr=False)

    @classmethod
    def build(
        cls,
        scenario: Any,
        events: Sequence[Mapping[str, Any]],
        plans: Mapping[str, Any],
        *,
        dt: float,
        horizon: float,
        max_normalised_error: Mapping[str, float],
        runtime: Mapping[str, Any] | None = None,
        verdict: Mapping[str, Any] | None = None,
    ) -> Summary:
        """The summary of a run (the one place it is made).

        Parameters
        ----------
        scenario
            The :class:`~mascot.scenario.Scenario` run.
        events
            The run's events, in time order.
        plans
            Each agent's last reported plan (a :class:`~mascot.agent.PlanStatus`, or
            ``None`` when it never reported one).
        dt, horizon
            The log period and the horizon (s).
        max_normalised_error
            The largest ``mu / rho`` of each formation pair.
        runtime, verdict
            The optional parts.
        """
        from .record import json_value

        initial = {e["agent"]: e["plan"] for e in events if e["type"] == "plan_initial"}
        agents = [agent_entry(a, initial.get(a.id), plans.get(a.id)) for a in scenario.agents]
        return cls(
            scenario=json_value(scenario.resolved()),
            requests=json_value(request_timeline(scenario, events)),
            agents=json_value(agents),
            dt=dt,
            horizon=horizon,
            max_normalised_error=json_value(max_normalised_error),
            runtime=None if runtime is None else json_value(runtime),
            verdict=None if verdict is None else json_value(verdict),
        )

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> Summary:
        """The summary of a parsed summary.json (checked by the reader).

        Parameters
        ----------
        obj
            The JSON object, with at least ``scenario``, ``requests`` and ``agents``.

        Raises
        ------
        ValueError
            A required key is missing.
        """
        for key in _REQUIRED:
            if key not in obj:
                raise ValueError(f"summary: missing key {key!r}")
        names = {f.name for f in dataclasses.fields(cls)} - {"extra", "key_order"}
        known = {k: v for k, v in obj.items() if k in names}
        extra = {k: v for k, v in obj.items() if k not in names}
        return cls(**known, extra=extra, key_order=tuple(obj))

    def to_json(self) -> dict[str, Any]:
        """summary.json's object: the keys in the order of docs/outputs.md (or of the file
        read, :attr:`key_order`), the optional parts only when present, then :attr:`extra`."""
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "requests": self.requests,
            "agents": self.agents,
            "dt": self.dt,
            "horizon": self.horizon,
        }
        for key in ("max_normalised_error", "runtime", "verdict"):
            value = getattr(self, key)
            if value is not None:
                out[key] = value
        out.update(self.extra)
        if self.key_order:
            first = {k: out[k] for k in self.key_order if k in out}
            out = first | out
        return out

    def replace(self, **changes: Any) -> Summary:
        """This summary with some fields changed (e.g. ``verdict=...``).

        Parameters
        ----------
        **changes
            Field names and their new values.
        """
        return dataclasses.replace(self, **changes)

    # read access by key, as to the parsed file, for scripts written against summary.json
    def __getitem__(self, key: str) -> Any:
        return self.to_json()[key]

    def get(self, key: str, default: Any = None) -> Any:
        """The value of summary.json's ``key``, ``default`` when absent.

        Parameters
        ----------
        key
            A key of summary.json.
        default
            What to return when the key is absent.
        """
        return self.to_json().get(key, default)

    def __contains__(self, key: object) -> bool:
        return key in self.to_json()


def agent_entry(spec: Any, initial_plan: Any, last: Any) -> dict[str, Any]:
    """One agent's entry of summary.json's ``agents``.

    Parameters
    ----------
    spec
        The agent's :class:`~mascot.scenario.AgentSpec`.
    initial_plan
        The plan of its ``plan_initial`` event (``None`` when none).
    last
        Its last reported :class:`~mascot.agent.PlanStatus` (``None`` when none).
    """
    return {
        "id": spec.id,
        "initial_plan": initial_plan,
        "final_plan": None if last is None else last.remaining(),
        "replans": 0 if last is None else last.replans,
    }


def request_timeline(scenario: Any, events: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One entry per request round, from the events: sent, confirmed, finished.

    Requests that were never sent appear once with ``null`` times. For a formation,
    ``finished_at`` is when the leader met its formation task and sent the release.

    Parameters
    ----------
    scenario
        The scenario (its ``requests``).
    events
        The run's events, in time order.
    """
    specs = {r.name: r for r in scenario.requests}
    rounds: dict[str, dict[str, Any]] = {}
    for e in events:
        key = e.get("round")
        if key is None or e.get("request") not in specs:
            continue
        entry = rounds.setdefault(key, _entry(specs[e["request"]], key))
        kind = e["type"]
        if kind == "request_sent" and entry["sent_at"] is None:
            entry["sent_at"] = e["t"]
        elif kind == "request_confirmed" and entry["confirmed_at"] is None:
            entry["confirmed_at"] = e["t"]
        elif kind in ("service_done", "formation_done") and entry["finished_at"] is None:
            entry["finished_at"] = e["t"]
    out = sorted(
        rounds.values(), key=lambda r: (r["sent_at"] is None, r["sent_at"] or 0.0, r["round"])
    )
    seen = {r["name"] for r in out}
    out += [_entry(spec, None) for spec in scenario.requests if spec.name not in seen]
    return out


def _entry(spec: Any, key: str | None) -> dict[str, Any]:
    return {
        "name": spec.name,
        "round": key,
        "from": spec.from_,
        "to": spec.to,
        "kind": spec.kind,
        "task": spec.task,
        "sent_at": None,
        "confirmed_at": None,
        "finished_at": None,
    }
