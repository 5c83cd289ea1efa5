"""Writing a run directory's files (docs/outputs.md), each atomically.

A run's files are the serialisation of its :class:`~mascot.run.record.RunRecord`
(:func:`write_run`); the ``write_*`` functions write one file each from rows, so that the
distributed runtime and tests can write one file alone. Every file is written atomically
(:func:`atomic_write_bytes`): an interrupted run never leaves a file that looks complete.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .record import (
    EVENTS_FILE,
    FORMATION_COLUMNS,
    FORMATION_FILE,
    MODES,
    SUMMARY_FILE,
    THETA_COLUMN,
    TRAJECTORY_COLUMNS,
    TRAJECTORY_FILE,
    RunRecord,
    event_value,
    json_default,
)
from .summary import Summary

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "json_default",
    "write_trajectory",
    "write_events",
    "write_formation",
    "write_summary",
    "write_logs",
    "write_run",
]

PathLike = str | os.PathLike[str]


def atomic_write_bytes(path: PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically.

    The bytes go to ``NAME.tmp`` in the same directory, are flushed and fsynced, and the
    temporary file is renamed over ``path`` (:func:`os.replace`). Parent directories are
    created. On failure the temporary file is removed and ``path`` is left as it was.

    Parameters
    ----------
    path
        The file to write.
    data
        Its new content.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)
    return path


def atomic_write_text(path: PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically.

    See :func:`atomic_write_bytes`.

    Parameters
    ----------
    path
        The file to write.
    text
        Its new content.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def fsync_dir(directory: Path) -> None:
    """Flush a directory's entries (a rename in it) to disk, where the system allows it.

    Parameters
    ----------
    directory
        The directory.
    """
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # not supported (Windows) or not permitted: the rename stands anyway
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _dumps(obj: Any, **kw: Any) -> str:
    return json.dumps(obj, allow_nan=False, default=json_default, **kw)


def _row(row: Sequence[Any] | Mapping[str, Any], columns: Sequence[str], k: int) -> list[Any]:
    if isinstance(row, Mapping):
        try:
            return [row[c] if c != "goal" else row.get("goal") for c in columns]
        except KeyError as err:
            raise ValueError(f"row {k}: missing key {err.args[0]!r}") from None
    vals = list(row)
    if len(vals) != len(columns):
        raise ValueError(f"row {k}: expected {len(columns)} values, got {len(vals)}")
    return vals


def _finite(v: Any, name: str, k: int) -> float:
    f = float(v)
    if not math.isfinite(f):
        raise ValueError(f"row {k}: {name} = {f} is not finite")
    return f


def _csv_text(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def write_trajectory(path: PathLike, rows: Iterable[Sequence[Any] | Mapping[str, Any]]) -> Path:
    """Write trajectory.csv: header ``t,agent,x,y,mode,goal,theta``, one line per row.

    Parameters
    ----------
    path
        The file to write (atomically).
    rows
        Tuples ``(t, agent, x, y, mode, goal)`` or ``(t, agent, x, y, mode, goal, theta)``
        or mappings with those keys (``theta`` optional), already ordered by ``t`` then by
        agent in scenario order. ``t`` is printed with 6 decimals, ``x``, ``y`` and
        ``theta`` exactly (shortest round-trip repr); ``goal`` may be ``None`` or ``""``,
        ``theta`` ``None`` (a single integrator: the field is empty).

    Raises
    ------
    ValueError
        A row of the wrong length, a non-finite number, or a mode other than nav / form.
    """
    out = []
    for k, row in enumerate(rows):
        if isinstance(row, Mapping):
            theta = row.get(THETA_COLUMN)
        else:
            row = list(row)
            theta = row.pop() if len(row) == len(TRAJECTORY_COLUMNS) + 1 else None
        t, agent, x, y, mode, goal = _row(row, TRAJECTORY_COLUMNS, k)
        if mode not in MODES:
            raise ValueError(f"row {k}: mode {mode!r} is not one of {', '.join(MODES)}")
        out.append(
            (
                f"{_finite(t, 't', k):.6f}",
                str(agent),
                repr(_finite(x, "x", k)),
                repr(_finite(y, "y", k)),
                mode,
                "" if goal is None else str(goal),
                "" if theta is None else repr(_finite(theta, "theta", k)),
            )
        )
    return atomic_write_text(path, _csv_text((*TRAJECTORY_COLUMNS, THETA_COLUMN), out))


def write_formation(path: PathLike, rows: Iterable[Sequence[Any] | Mapping[str, Any]]) -> Path:
    """Write formation.csv: header ``t,leader,follower,mu,rho,h,request``.

    Parameters
    ----------
    path
        The file to write (atomically). Write it (header only) also when no formation ran.
    rows
        Tuples ``(t, leader, follower, mu, rho, h, request)`` or mappings with those keys,
        one per active formation per logged time, ordered by ``t``. ``t`` is printed with 6
        decimals, ``mu`` and ``rho`` exactly, ``h`` (a bool) as ``true`` / ``false``.

    Raises
    ------
    ValueError
        A row of the wrong length, a non-finite number, or an ``h`` that is not a bool.
    """
    out = []
    for k, row in enumerate(rows):
        t, leader, follower, mu, rho, h, request = _row(row, FORMATION_COLUMNS, k)
        if not isinstance(h, bool | np.bool_):
            raise ValueError(f"row {k}: h = {h!r} is not a bool")
        out.append(
            (
                f"{_finite(t, 't', k):.6f}",
                str(leader),
                str(follower),
                repr(_finite(mu, "mu", k)),
                repr(_finite(rho, "rho", k)),
                "true" if h else "false",
                str(request),
            )
        )
    return atomic_write_text(path, _csv_text(FORMATION_COLUMNS, out))


def write_events(path: PathLike, events: Iterable[Mapping[str, Any]]) -> Path:
    """Write events.jsonl: one JSON object per event, keys ``t``, ``type``, ``agent`` first.

    Parameters
    ----------
    path
        The file to write (atomically).
    events
        Mappings in time order, each with at least ``t``, ``type`` and ``agent``; other keys
        follow in their own order. ``t`` is written as a float; numpy scalars and arrays are
        converted.

    Raises
    ------
    ValueError
        An event without ``t``, ``type`` or ``agent``, or a NaN / infinite number.
    """
    lines = []
    for k, ev in enumerate(events):
        try:
            obj = event_value(ev)
        except ValueError as err:
            raise ValueError(f"event {k}: {str(err).removeprefix('event: ')}") from None
        lines.append(_dumps(obj) + "\n")
    return atomic_write_text(path, "".join(lines))


def write_summary(path: PathLike, summary: Summary | Mapping[str, Any]) -> Path:
    """Write summary.json (indented JSON, a final newline).

    Parameters
    ----------
    path
        The file to write (atomically).
    summary
        The :class:`~mascot.run.summary.Summary`, or its JSON object (at least
        ``scenario``, ``requests`` and ``agents``, docs/outputs.md).

    Raises
    ------
    ValueError
        A NaN / infinite number, or a missing required key.
    """
    obj = summary.to_json() if isinstance(summary, Summary) else summary
    for key in ("scenario", "requests", "agents"):
        if key not in obj:
            raise ValueError(f"summary: missing key {key!r}")
    return atomic_write_text(path, _dumps(obj, indent=2) + "\n")


def write_logs(run_dir: PathLike, run: RunRecord) -> list[Path]:
    """Write the three logs of ``run`` (trajectory.csv, events.jsonl, formation.csv) into
    ``run_dir``: all of :func:`write_run` but summary.json.

    Parameters
    ----------
    run_dir
        The run directory (created when missing).
    run
        The run to write.

    Returns
    -------
    list of Path
        The files written.
    """
    d = Path(run_dir)
    text = _trajectory_text(run)
    form = _formation_text(run)
    return [
        write_trajectory(d / TRAJECTORY_FILE, run.trajectory_rows())
        if text is None
        else atomic_write_text(d / TRAJECTORY_FILE, text),
        write_events(d / EVENTS_FILE, run.events),
        write_formation(d / FORMATION_FILE, run.formation_rows())
        if form is None
        else atomic_write_text(d / FORMATION_FILE, form),
    ]


def _plain(values: Iterable[str]) -> bool:
    """Whether ``csv`` writes every one of ``values`` as it is (no quoting)."""
    return not any(c in v for v in values for c in ',"\r\n')


def _trajectory_text(run: RunRecord) -> str | None:
    """trajectory.csv of ``run``, the bytes :func:`write_trajectory` writes of
    ``run.trajectory_rows()``, made column by column (a run of 64 agents has 384 k rows);
    ``None`` when a value needs :func:`write_trajectory`'s own handling (a non-finite
    number, a mode other than nav / form, a string the CSV would quote), which then says
    which row."""
    trs = list(run.trajectories.values())
    if not trs:
        return None
    times = np.concatenate([tr.t for tr in trs])
    stamp = _file_times(times)  # the agents share their sample times: each printed once
    if stamp is None:
        return None
    lines: list[str] = []
    for tr in trs:
        t, x, y = map(stamp.__getitem__, tr.t.tolist()), tr.x.tolist(), tr.y.tolist()
        mode, goal = tr.mode.tolist(), tr.goal.tolist()
        if not (np.isfinite(tr.x).all() and np.isfinite(tr.y).all()):
            return None
        if not set(mode) <= set(MODES) or not _plain({tr.agent, *goal}):
            return None
        if tr.theta is None:
            th = [""] * len(tr)
        elif np.isfinite(tr.theta).all():
            th = list(map(repr, tr.theta.tolist()))
        else:
            return None
        a = tr.agent
        lines += [
            f"{ti},{a},{xi!r},{yi!r},{m},{g},{h}\n"
            for ti, xi, yi, m, g, h in zip(t, x, y, mode, goal, th, strict=True)
        ]
    # the rows' order of trajectory_rows: by t, then agent in scenario order (both sorts
    # are stable, so equal keys keep the concatenation's order)
    order = np.repeat(np.arange(len(trs)), [len(tr) for tr in trs])
    idx = np.lexsort((order, times)).tolist()
    header = ",".join((*TRAJECTORY_COLUMNS, THETA_COLUMN)) + "\n"
    return header + "".join(map(lines.__getitem__, idx))


def _file_times(times: np.ndarray) -> dict[float, str] | None:
    """Each distinct time of ``times`` printed once with 6 decimals; ``None`` when one is
    not finite or is -0.0 (which prints differently from 0.0 but is the same key)."""
    if not np.isfinite(times).all() or np.signbit(times[times == 0.0]).any():
        return None
    return {v: f"{v:.6f}" for v in set(times.tolist())}


def _formation_text(run: RunRecord) -> str | None:
    """formation.csv of ``run``, the bytes :func:`write_formation` writes of
    ``run.formation_rows()``, made column by column; ``None`` when a value needs
    :func:`write_formation`'s own handling (as :func:`_trajectory_text`)."""
    fts = list(run.formations.values())
    if not fts:
        return None
    times = np.concatenate([ft.t for ft in fts])
    stamp = _file_times(times)
    if stamp is None:
        return None
    index = {a: i for i, a in enumerate(run.trajectories)}
    lines: list[str] = []
    for ft in fts:
        if not (np.isfinite(ft.mu).all() and np.isfinite(ft.rho).all()):
            return None
        if not _plain((ft.leader, ft.follower, ft.request)):
            return None
        head = f"{ft.leader},{ft.follower}"
        lines += [
            f"{stamp[t]},{head},{mu!r},{rho!r},{'true' if h else 'false'},{ft.request}\n"
            for t, mu, rho, h in zip(
                ft.t.tolist(), ft.mu.tolist(), ft.rho.tolist(), ft.h.tolist(), strict=True
            )
        ]
    # formation_rows' order: by t, then follower in scenario order, then request
    # first-seen order (stable sorts: equal keys keep the concatenation's order)
    sizes = [len(ft) for ft in fts]
    order = np.repeat(np.arange(len(fts)), sizes)
    follower = np.repeat([index.get(ft.follower, len(index)) for ft in fts], sizes)
    idx = np.lexsort((order, follower, times)).tolist()
    return ",".join(FORMATION_COLUMNS) + "\n" + "".join(map(lines.__getitem__, idx))


def write_run(run_dir: PathLike, run: RunRecord) -> list[Path]:
    """Write the four files of ``run`` into ``run_dir``: its serialisation.

    Parameters
    ----------
    run_dir
        The run directory (created when missing).
    run
        The run to write.

    Returns
    -------
    list of Path
        The files written (summary.json last, so that a directory with a summary is whole).
    """
    return [*write_logs(run_dir, run), write_summary(Path(run_dir) / SUMMARY_FILE, run.summary)]
