"""Reading a run directory back into its :class:`~mascot.run.record.RunRecord`.

Reading validates at the boundary: a missing or malformed file raises one
:class:`~mascot.errors.RunDirError` whose message is a single line naming the file, the
line and the reason, e.g. ``run/trajectory.csv: line 17: expected 6 columns, got 5``.
Files are read with :mod:`mascot.safe_input` (bounded reads of regular files, strict JSON).
"""

from __future__ import annotations

import csv
import io
import logging
import math
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

from ..agent.events import EVENT_FIELDS
from ..errors import RunDirError
from ..safe_input import InputError, parse_json, read_text
from .record import (
    EVENTS_FILE,
    FORMATION_COLUMNS,
    FORMATION_FILE,
    MODES,
    SUMMARY_FILE,
    THETA_COLUMN,
    TRAJECTORY_COLUMNS,
    TRAJECTORY_FILE,
    AgentTrajectory,
    FormationTrace,
    RunRecord,
)
from .summary import REQUEST_TIMES, Summary

__all__ = [
    "load_run",
    "read_summary_json",
    "MAX_SUMMARY_BYTES",
    "MAX_EVENTS_BYTES",
    "MAX_CSV_BYTES",
]

log = logging.getLogger(__name__)

_EVENT_STRINGS = ("peer", "request", "round", "kind", "region", "msg_type", "reason", "mode")
MAX_SUMMARY_BYTES = 16 * 2**20
"""Largest summary.json :func:`load_run` reads (16 MiB); larger is a :class:`RunDirError`."""
MAX_EVENTS_BYTES = 64 * 2**20
"""Largest events.jsonl :func:`load_run` reads (64 MiB)."""
MAX_CSV_BYTES = 128 * 2**20
"""Largest trajectory.csv / formation.csv :func:`load_run` reads (128 MiB)."""


class _RunFile:
    """One file of the run directory being read: reads it safely and turns every problem
    into the one-line :class:`RunDirError` naming the file (and the line)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, reason: str, line: int | None = None) -> NoReturn:
        where = f"{self.path}: line {line}: " if line is not None else f"{self.path}: "
        raise RunDirError(where + reason) from None

    def text(self, limit: int) -> str:
        """The file as UTF-8 text: a regular file of at most ``limit`` bytes
        (:func:`mascot.safe_input.read_text`)."""
        try:
            return read_text(self.path, limit)
        except InputError as err:
            self.fail(err.reason, err.line)

    def json(self, text: str, line: int | None = None) -> Any:
        """``text`` as strict JSON (:func:`mascot.safe_input.parse_json`); ``line`` is the
        file's line that ``text`` is (events.jsonl), else the error's own line."""
        try:
            return parse_json(text)
        except InputError as err:
            self.fail(err.reason, line if line is not None else err.line)


def _parse_float(s: str, column: str, where: _RunFile, line: int) -> float:
    try:
        f = float(s)
    except ValueError:
        where.fail(f"column {column}: {s!r} is not a number", line)
    if not math.isfinite(f):
        where.fail(f"column {column}: {s!r} is not a finite number", line)
    return f


def _csv_rows(
    text: str, where: _RunFile, columns: Sequence[str]
) -> Iterator[tuple[int, list[str]]]:
    """Yield ``(line number, fields)`` of each data row after checking the header."""
    reader = csv.reader(io.StringIO(text, newline=""))
    want = ",".join(columns)
    try:
        header = next(reader, None)
        if header is None:
            where.fail(f"empty file, expected the header {want}", 1)
        if tuple(header[: len(columns)]) != tuple(columns):
            where.fail(f"expected the header {want}, got {','.join(header)}", 1)
        n = len(header)
        for fields in reader:
            if not fields:
                continue
            if len(fields) != n:
                where.fail(f"expected {n} columns, got {len(fields)}", reader.line_num)
            yield reader.line_num, fields
    except csv.Error as err:
        where.fail(f"malformed CSV ({err})", reader.line_num)


def _load_summary(where: _RunFile) -> Summary:
    data = where.json(where.text(MAX_SUMMARY_BYTES))
    if not isinstance(data, dict):
        where.fail(f"expected a JSON object, got {type(data).__name__}")
    for key, typ in (("scenario", dict), ("requests", list), ("agents", list)):
        if key not in data:
            where.fail(f"missing key {key!r}")
        if not isinstance(data[key], typ):
            where.fail(f"{key}: expected a JSON {'object' if typ is dict else 'array'}")
    for key in ("dt", "horizon"):
        v = data.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float) or v <= 0):
            where.fail(f"{key}: expected a positive number or null, got {v!r}")
    for k, req in enumerate(data["requests"]):
        _check_request(req, f"requests[{k}]", where)
    agents = data["scenario"].get("agents", [])
    if not isinstance(agents, list) or not all(
        isinstance(a, dict) and isinstance(a.get("id"), str) for a in agents
    ):
        where.fail("scenario.agents: expected a list of objects with a string 'id'")
    return Summary.from_json(data)


def _check_request(req: Any, field: str, where: _RunFile) -> None:
    if not isinstance(req, dict):
        where.fail(f"{field}: expected a JSON object")
    for key in ("name", "from", "to"):
        if not isinstance(req.get(key), str):
            where.fail(f"{field}.{key}: expected a string, got {req.get(key)!r}")
    if req.get("kind") not in ("service", "formation"):
        where.fail(f"{field}.kind: expected 'service' or 'formation', got {req.get('kind')!r}")
    for key in REQUEST_TIMES:
        if key not in req:
            where.fail(f"{field}.{key}: missing (null when it did not happen)")
        v = req[key]
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)):
            where.fail(f"{field}.{key}: expected a number or null, got {v!r}")


def _load_trajectory(where: _RunFile, known: Sequence[str]) -> dict[str, AgentTrajectory]:
    cols: dict[str, tuple[list[float], list[float], list[float], list[str], list[str]]] = {}
    thetas: dict[str, list[float]] = {}
    if known:
        cols = {a: ([], [], [], [], []) for a in known}
    t_prev = -math.inf
    text = where.text(MAX_CSV_BYTES)
    head = text.split("\n", 1)[0].strip().split(",")
    has_theta = len(head) > len(TRAJECTORY_COLUMNS) and head[len(TRAJECTORY_COLUMNS)] == (
        THETA_COLUMN
    )
    for line, f in _csv_rows(text, where, TRAJECTORY_COLUMNS):
        t = _parse_float(f[0], "t", where, line)
        agent = f[1]
        if agent not in cols:
            if known:
                where.fail(f"agent {agent!r} is not an agent of summary.json's scenario", line)
            cols[agent] = ([], [], [], [], [])
        c = cols[agent]
        if t < t_prev:
            where.fail(f"t = {f[0]} goes back in time (rows are ordered by t)", line)
        if c[0] and t <= c[0][-1]:
            where.fail(f"agent {agent}: t = {f[0]} is not after its previous sample", line)
        if f[4] not in MODES:
            where.fail(f"column mode: {f[4]!r} is not one of {', '.join(MODES)}", line)
        t_prev = t
        c[0].append(t)
        c[1].append(_parse_float(f[2], "x", where, line))
        c[2].append(_parse_float(f[3], "y", where, line))
        c[3].append(f[4])
        c[4].append(f[5])
        th = f[len(TRAJECTORY_COLUMNS)] if has_theta else ""
        thetas.setdefault(agent, []).append(
            math.nan if th == "" else _parse_float(th, THETA_COLUMN, where, line)
        )
    if not any(c[0] for c in cols.values()):
        where.fail("no data rows")
    out = {}
    for agent, (ts, xs, ys, modes, goals) in cols.items():
        if not ts:
            where.fail(f"no rows for agent {agent}")
        out[agent] = AgentTrajectory.from_columns(agent, ts, xs, ys, modes, goals, thetas[agent])
    return out


def _scenario_requests(summary: Summary) -> dict[str, str]:
    """``name -> kind`` of the requests of summary.json's scenario (the kinds the events
    must carry); entries without a string name are left to the scenario's own checks."""
    reqs = summary.scenario.get("requests")
    out: dict[str, str] = {}
    for q in reqs if isinstance(reqs, list) else []:
        if isinstance(q, dict) and isinstance(q.get("name"), str):
            out[q["name"]] = str(q.get("kind"))
    return out


def _check_event_record(
    ev: dict[str, Any], requests: dict[str, str], where: _RunFile, line: int
) -> None:
    """The event against the format and the run's scenario: its type is one the format
    defines (:data:`mascot.agent.events.EVENT_FIELDS`), a ``request`` it names is one of
    the scenario's, with the scenario's ``kind``, and a ``round`` is a round of it."""
    if ev["type"] not in EVENT_FIELDS:
        where.fail(
            f"type: {ev['type']!r} is not an event type of the format (docs/outputs.md)"[:200], line
        )
    name = ev.get("request")
    if name is None:
        return
    if name not in requests:
        where.fail(f"request: {name!r} is not a request of summary.json's scenario"[:200], line)
    kind = ev.get("kind")
    if kind is not None and kind != requests[name]:
        what = f"{requests[name]} in summary.json's scenario"
        where.fail(f"kind: {kind!r}, but request {name!r} is a {what}"[:200], line)
    key = ev.get("round")
    if key is not None:
        head, sep, n = key.rpartition("#")
        if head != name or not sep or not n.isdecimal():
            where.fail(
                f"round: {key!r} is not a round of request {name!r} (<request>#<n>)"[:200], line
            )


def _load_events(
    where: _RunFile, known: Sequence[str], requests: dict[str, str]
) -> tuple[dict[str, Any], ...]:
    events = []
    t_prev = -math.inf
    for line, raw in enumerate(where.text(MAX_EVENTS_BYTES).split("\n"), start=1):
        if not raw.strip():
            continue
        ev = where.json(raw, line)
        if not isinstance(ev, dict):
            where.fail(f"expected a JSON object, got {type(ev).__name__}", line)
        for key in ("t", "type", "agent"):
            if key not in ev:
                where.fail(f"missing key {key!r}", line)
        t = ev["t"]
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
            where.fail(f"t: expected a finite number, got {t!r}", line)
        if not isinstance(ev["type"], str) or not ev["type"]:
            where.fail(f"type: expected a non-empty string, got {ev['type']!r}", line)
        if not isinstance(ev["agent"], str):
            where.fail(f"agent: expected a string, got {ev['agent']!r}", line)
        for key in _EVENT_STRINGS:
            if ev.get(key) is not None and not isinstance(ev[key], str):
                where.fail(f"{key}: expected a string, got {ev[key]!r}"[:200], line)
        if known and ev["agent"] not in known:
            where.fail(f"agent {ev['agent']!r} is not an agent of summary.json's scenario", line)
        _check_event_record(ev, requests, where, line)
        if t < t_prev:
            where.fail(f"t = {t} is before the previous event's t = {t_prev}", line)
        t_prev = ev["t"] = float(t)
        events.append(ev)
    return tuple(events)


def _load_formation(where: _RunFile, known: Sequence[str]) -> dict[str, FormationTrace]:
    cols: dict[str, tuple[str, str, list[float], list[float], list[float], list[bool]]] = {}
    for line, f in _csv_rows(where.text(MAX_CSV_BYTES), where, FORMATION_COLUMNS):
        t = _parse_float(f[0], "t", where, line)
        leader, follower, name = f[1], f[2], f[6]
        for role, a in (("leader", leader), ("follower", follower)):
            if known and a not in known:
                where.fail(f"{role} {a!r} is not an agent of summary.json's scenario", line)
        if not name:
            where.fail("column request: empty", line)
        if f[5] not in ("true", "false"):
            where.fail(f"column h: {f[5]!r} is not true or false", line)
        c = cols.setdefault(name, (leader, follower, [], [], [], []))
        if (c[0], c[1]) != (leader, follower):
            where.fail(
                f"request {name}: leader {leader}, follower {follower} differ from its earlier "
                f"rows (leader {c[0]}, follower {c[1]})",
                line,
            )
        if c[2] and t <= c[2][-1]:
            where.fail(f"request {name}: t = {f[0]} is not after its previous row", line)
        c[2].append(t)
        c[3].append(_parse_float(f[3], "mu", where, line))
        c[4].append(_parse_float(f[4], "rho", where, line))
        c[5].append(f[5] == "true")
    return {name: FormationTrace.from_columns(name, *c) for name, c in cols.items()}


def read_summary_json(run_dir: str | os.PathLike[str]) -> dict[str, Any] | None:
    """A run's summary.json as parsed JSON, unvalidated (``None``: the run wrote none), read
    as every run file is: bounded, strict JSON. The launchers' reports read it from a run
    that may have stopped early; :func:`load_run` validates it.

    Parameters
    ----------
    run_dir
        The run directory.

    Raises
    ------
    RunDirError
        One line naming the file: unreadable, not strict JSON, or not a JSON object.
    """
    path = Path(run_dir) / SUMMARY_FILE
    if not path.exists():
        return None
    try:
        summary = parse_json(read_text(path, MAX_SUMMARY_BYTES))
    except InputError as err:
        raise RunDirError(f"{path}: {err.reason}") from None
    if not isinstance(summary, dict):
        raise RunDirError(f"{path}: not a JSON object")
    return summary


def load_run(run_dir: str | os.PathLike[str]) -> RunRecord:
    """Read and validate a run directory (docs/outputs.md).

    Parameters
    ----------
    run_dir
        A directory holding summary.json, trajectory.csv, events.jsonl and formation.csv.
        Extra columns at the end of the CSV files, and extra keys, are accepted.

    Returns
    -------
    RunRecord
        Equal to the record the run was written from.

    Raises
    ------
    RunDirError
        A missing file or malformed content; the message is one line naming the file, the
        line (or JSON field) and the reason.
    """
    d = Path(run_dir)
    if not d.is_dir():
        raise RunDirError(f"{d}: not a directory" if d.exists() else f"{d}: no such directory")
    summary = _load_summary(_RunFile(d / SUMMARY_FILE))
    known = [a["id"] for a in summary.scenario.get("agents", [])]
    trajectories = _load_trajectory(_RunFile(d / TRAJECTORY_FILE), known)
    events = _load_events(_RunFile(d / EVENTS_FILE), known, _scenario_requests(summary))
    formations = _load_formation(_RunFile(d / FORMATION_FILE), known)
    log.debug(
        "read %s: %d agents, %d events, %d formations",
        d,
        len(trajectories),
        len(events),
        len(formations),
    )
    return RunRecord(
        run_dir=d,
        summary=summary,
        trajectories=trajectories,
        events=events,
        formations=formations,
    )
