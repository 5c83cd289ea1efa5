"""Run directories: the one module that writes and reads the files of docs/outputs.md.

A run directory holds ``trajectory.csv``, ``events.jsonl``, ``formation.csv`` and
``summary.json`` (and ``figures/``). The simulator and the distributed runtime write them
with the ``write_*`` functions below; ``mascot verify``, the figures and users' scripts read
them with :func:`load_run`. Every file is written atomically (:func:`atomic_write_text`), so
an interrupted run never leaves a file that looks complete.

Reading validates at the boundary: a missing or malformed file raises one
:class:`~mascot.errors.RunDirError` whose message is a single line naming the file, the
line and the reason, e.g. ``run/trajectory.csv: line 17: expected 6 columns, got 5``.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from .errors import RunDirError
from .tolerances import TIME_EPS

__all__ = [
    "TRAJECTORY_FILE",
    "EVENTS_FILE",
    "FORMATION_FILE",
    "SUMMARY_FILE",
    "TRAJECTORY_COLUMNS",
    "THETA_COLUMN",
    "FORMATION_COLUMNS",
    "MODES",
    "AgentTrajectory",
    "FormationTrace",
    "RunRecord",
    "atomic_write_text",
    "atomic_write_bytes",
    "write_trajectory",
    "write_events",
    "write_formation",
    "write_summary",
    "write_run",
    "RUN_DIR_ENTRIES",
    "is_run_dir",
    "check_destination",
    "staged_run_dir",
    "trajectory_rows",
    "formation_rows",
    "load_run",
]

log = logging.getLogger(__name__)

TRAJECTORY_FILE = "trajectory.csv"
EVENTS_FILE = "events.jsonl"
FORMATION_FILE = "formation.csv"
SUMMARY_FILE = "summary.json"
TRAJECTORY_COLUMNS = ("t", "agent", "x", "y", "mode", "goal")
#: The column written after ``TRAJECTORY_COLUMNS`` since the robot models (heading of a
#: unicycle, rad; empty for a single integrator). Files without it still load.
THETA_COLUMN = "theta"
FORMATION_COLUMNS = ("t", "leader", "follower", "mu", "rho", "h", "request")
MODES = ("nav", "form")
_REQUEST_TIMES = ("sent_at", "confirmed_at", "finished_at")

_EVENT_STRINGS = ("peer", "request", "round", "kind", "region", "msg_type", "reason", "mode")
MAX_SUMMARY_BYTES = 16 * 2**20
"""Largest summary.json :func:`load_run` reads (16 MiB); larger is a :class:`RunDirError`."""
MAX_EVENTS_BYTES = 64 * 2**20
"""Largest events.jsonl :func:`load_run` reads (64 MiB)."""
MAX_CSV_BYTES = 128 * 2**20
"""Largest trajectory.csv / formation.csv :func:`load_run` reads (128 MiB)."""

PathLike = str | os.PathLike[str]


# ---------------------------------------------------------------------------- records


def _frozen_array(values: Any, dtype: Any) -> np.ndarray:
    a = np.asarray(values, dtype=dtype)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class AgentTrajectory:
    """The logged samples of one agent, in time order (one row of trajectory.csv each).

    Attributes
    ----------
    agent
        The agent id.
    t, x, y
        Float arrays ``(n,)``: time (s) and position ``p_i(t)`` (m). Read-only.
    mode, goal
        String arrays ``(n,)``: hybrid mode (``nav`` / ``form``, Figure 2) and the
        navigation goal region (``""`` when none). Read-only.
    theta
        Float array ``(n,)``: the heading of a unicycle (rad), NaN where the file has none
        (a single integrator, or a file written before the column existed); ``None`` when
        the agent has no heading at all. Read-only.
    """

    agent: str
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    mode: np.ndarray
    goal: np.ndarray
    theta: np.ndarray | None = None

    @classmethod
    def from_columns(
        cls,
        agent: str,
        t: Sequence[float],
        x: Sequence[float],
        y: Sequence[float],
        mode: Sequence[str],
        goal: Sequence[str],
        theta: Sequence[float],
    ) -> AgentTrajectory:
        """The read-only trajectory of the columns of one agent, as trajectory.csv holds
        them (``theta`` NaN where a row has none; no heading at all when every row has none).

        Parameters
        ----------
        agent
            The agent id.
        t, x, y, mode, goal, theta
            The columns, one value per sample.
        """
        no_heading = all(math.isnan(v) for v in theta)
        return cls(
            agent=agent,
            t=_frozen_array(t, float),
            x=_frozen_array(x, float),
            y=_frozen_array(y, float),
            mode=_frozen_array(mode, str),
            goal=_frozen_array(goal, str),
            theta=None if no_heading else _frozen_array(theta, float),
        )

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def positions(self) -> np.ndarray:
        """Positions as an ``(n, 2)`` array."""
        return np.column_stack((self.x, self.y))

    def index_at(self, t: float) -> int:
        """Index of the last sample at or before ``t`` (0 when ``t`` precedes the first).

        Parameters
        ----------
        t
            Time (s).
        """
        k = int(np.searchsorted(self.t, t + TIME_EPS, side="right")) - 1
        return max(k, 0)

    def position_at(self, t: float) -> tuple[float, float]:
        """Position of the last sample at or before ``t`` (zero-order hold).

        Parameters
        ----------
        t
            Time (s).
        """
        k = self.index_at(t)
        return float(self.x[k]), float(self.y[k])


@dataclass(frozen=True, eq=False)
class FormationTrace:
    """The rows of formation.csv of one formation request (all its rounds, in time order).

    Attributes
    ----------
    request
        The formation request's name.
    leader, follower
        Agents ``i`` (the requester) and ``j`` (who holds the relative position).
    t, mu, rho
        Float arrays: time, ``mu_ij = e_ij^T e_ij`` (Eq. (3)) and ``rho_ij(t)`` (Eq. (5)).
    h
        Bool array: the proposition ``h_ij`` of Eq. (6) as logged.
    """

    request: str
    leader: str
    follower: str
    t: np.ndarray
    mu: np.ndarray
    rho: np.ndarray
    h: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @classmethod
    def from_columns(
        cls,
        request: str,
        leader: str,
        follower: str,
        t: Sequence[float],
        mu: Sequence[float],
        rho: Sequence[float],
        h: Sequence[bool],
    ) -> FormationTrace:
        """The read-only trace of the formation.csv columns of one request.

        Parameters
        ----------
        request, leader, follower
            As the attributes.
        t, mu, rho, h
            The columns, one value per sample.
        """
        return cls(
            request=request,
            leader=leader,
            follower=follower,
            t=_frozen_array(t, float),
            mu=_frozen_array(mu, float),
            rho=_frozen_array(rho, float),
            h=_frozen_array(h, bool),
        )


@dataclass(frozen=True, eq=False)
class RunRecord:
    """Everything a run directory holds, as read by :func:`load_run`.

    Attributes
    ----------
    run_dir
        The directory read.
    summary
        summary.json as parsed JSON.
    trajectories
        ``agent id -> AgentTrajectory``, in scenario order.
    events
        events.jsonl, one dict per line, in time order (``t`` always a float).
    formations
        ``request name -> FormationTrace``, in order of first appearance in formation.csv.
    """

    run_dir: Path
    summary: dict[str, Any]
    trajectories: dict[str, AgentTrajectory]
    events: tuple[dict[str, Any], ...]
    formations: dict[str, FormationTrace]

    @property
    def agents(self) -> tuple[str, ...]:
        """Agent ids in scenario order."""
        return tuple(self.trajectories)

    @property
    def scenario(self) -> dict[str, Any]:
        """The resolved scenario of summary.json."""
        return self.summary["scenario"]

    @property
    def requests(self) -> list[dict[str, Any]]:
        """The request rounds of summary.json."""
        return self.summary["requests"]

    @property
    def t_start(self) -> float:
        """First logged time."""
        return min(float(tr.t[0]) for tr in self.trajectories.values())

    @property
    def t_end(self) -> float:
        """Last logged time (the end of the run)."""
        return max(float(tr.t[-1]) for tr in self.trajectories.values())

    @property
    def dt(self) -> float:
        """The log period: summary's ``dt``, else the median sample spacing."""
        dt = self.summary.get("dt")
        if isinstance(dt, int | float) and not isinstance(dt, bool) and dt > 0:
            return float(dt)
        diffs = [np.diff(tr.t) for tr in self.trajectories.values() if len(tr) > 1]
        return float(np.median(np.concatenate(diffs))) if diffs else 0.0

    def events_of(self, type_: str) -> list[dict[str, Any]]:
        """The events of one type, in time order.

        Parameters
        ----------
        type_
            The event type (the ``type`` field of events.jsonl).
        """
        return [e for e in self.events if e["type"] == type_]


# ---------------------------------------------------------------------------- writing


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
    _fsync_dir(path.parent)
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


def _fsync_dir(directory: Path) -> None:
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


def json_default(obj: Any) -> Any:
    """``json.dumps(default=...)`` for numpy scalars and arrays, paths and sets."""
    if isinstance(obj, set | frozenset):
        return sorted(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def _dumps(obj: Any, **kw: Any) -> str:
    return json.dumps(obj, allow_nan=False, default=json_default, **kw)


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
        missing = [key for key in ("t", "type", "agent") if key not in ev]
        if missing:
            raise ValueError(f"event {k}: missing key {missing[0]!r}")
        obj = {"t": float(ev["t"]), "type": str(ev["type"]), "agent": str(ev["agent"])}
        obj.update((key, v) for key, v in ev.items() if key not in obj)
        lines.append(_dumps(obj) + "\n")
    return atomic_write_text(path, "".join(lines))


def write_summary(path: PathLike, summary: Mapping[str, Any]) -> Path:
    """Write summary.json (indented JSON, a final newline).

    Parameters
    ----------
    path
        The file to write (atomically).
    summary
        At least ``scenario``, ``requests`` and ``agents`` (docs/outputs.md).

    Raises
    ------
    ValueError
        A NaN / infinite number, or a missing required key.
    """
    for key in ("scenario", "requests", "agents"):
        if key not in summary:
            raise ValueError(f"summary: missing key {key!r}")
    return atomic_write_text(path, _dumps(summary, indent=2) + "\n")


def trajectory_rows(
    run: RunRecord,
) -> list[tuple[float, str, float, float, str, str, float | None]]:
    """The rows of trajectory.csv for ``run``: ordered by ``t``, then agent in scenario order;
    the last field is the heading ``theta`` (``None`` for a robot without one).

    Parameters
    ----------
    run
        The run.
    """
    keys, rows = [], []
    for order, tr in enumerate(run.trajectories.values()):
        for k in range(len(tr)):
            keys.append((float(tr.t[k]), order))
            rows.append(
                (
                    float(tr.t[k]),
                    tr.agent,
                    float(tr.x[k]),
                    float(tr.y[k]),
                    str(tr.mode[k]),
                    str(tr.goal[k]),
                    None if tr.theta is None else float(tr.theta[k]),
                )
            )
    idx = sorted(range(len(rows)), key=keys.__getitem__)
    return [rows[i] for i in idx]


def formation_rows(run: RunRecord) -> list[tuple[float, str, str, float, float, bool, str]]:
    """The rows of formation.csv for ``run``: ordered by ``t``, then request first-seen order.

    Parameters
    ----------
    run
        The run.
    """
    keys, rows = [], []
    for order, ft in enumerate(run.formations.values()):
        for k in range(len(ft)):
            keys.append((float(ft.t[k]), order))
            rows.append(
                (
                    float(ft.t[k]),
                    ft.leader,
                    ft.follower,
                    float(ft.mu[k]),
                    float(ft.rho[k]),
                    bool(ft.h[k]),
                    ft.request,
                )
            )
    idx = sorted(range(len(rows)), key=keys.__getitem__)
    return [rows[i] for i in idx]


def write_run(run_dir: PathLike, run: RunRecord) -> list[Path]:
    """Write all four files of ``run`` into ``run_dir`` (e.g. a tampered copy for tests).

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
    return [
        write_summary(d / SUMMARY_FILE, run.summary),
        write_trajectory(d / TRAJECTORY_FILE, trajectory_rows(run)),
        write_events(d / EVENTS_FILE, run.events),
        write_formation(d / FORMATION_FILE, formation_rows(run)),
    ]


# ------------------------------------------------------------------ whole run directories

RUN_DIR_ENTRIES = frozenset(
    {TRAJECTORY_FILE, EVENTS_FILE, FORMATION_FILE, SUMMARY_FILE, "figures", "logs", "journal"}
)
"""The names a run directory may hold: the four files, ``figures/``, and the distributed
runtime's ``logs/`` and ``journal/`` (``NAME.tmp`` leftovers of an interrupted write too)."""


def is_run_dir(path: PathLike) -> bool:
    """Whether ``path`` is a directory that holds only what a run directory holds.

    Parameters
    ----------
    path
        A directory.

    Returns
    -------
    bool
        ``True`` for an empty directory or one whose every entry is in
        :data:`RUN_DIR_ENTRIES` (or is such a name with ``.tmp`` appended).
    """
    d = Path(path)
    if not d.is_dir():
        return False
    for entry in d.iterdir():
        name = entry.name.removesuffix(".tmp")
        if name not in RUN_DIR_ENTRIES:
            return False
    return True


def _fail(path: Path, reason: str) -> NoReturn:
    raise RunDirError(f"{path}: {reason}")


def check_destination(out: PathLike, *, force: bool = False) -> Path:
    """Check, before any work, that a run can be written to the directory ``out``.

    A destination is accepted when it does not exist (its parents are created), or is an
    empty directory, or a previous run directory (:func:`is_run_dir`), or, with ``force``,
    any directory; it must be on a file system where a directory can be made next to it
    (the run is staged there, see :func:`staged_run_dir`).

    Parameters
    ----------
    out
        The run directory asked for (``--out``).
    force
        Accept a non-empty directory that is not a run directory (it will be replaced).

    Returns
    -------
    Path
        ``out`` as an absolute path.

    Raises
    ------
    RunDirError
        One line naming ``out`` and the reason: an existing file, a foreign non-empty
        directory without ``force``, the current directory (or one that contains it), or a
        place where nothing can be written.
    """
    dest = Path(os.path.abspath(out))
    here = Path.cwd()
    if dest == here or dest in here.parents:
        _fail(dest, "is the current directory or contains it; give a directory below it")
    try:
        if dest.exists() and not dest.is_dir():
            _fail(dest, "exists and is not a directory")
        if dest.is_dir() and not force and not is_run_dir(dest):
            _fail(
                dest,
                "is not empty and not a mascot run directory; choose another --out, "
                "or give --force to replace it",
            )
        dest.parent.mkdir(parents=True, exist_ok=True)
        probe = tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".check", dir=dest.parent)
        os.rmdir(probe)
    except OSError as err:
        _fail(dest, f"cannot write here ({err.strerror or err})")
    return dest


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def staged_run_dir(out: PathLike, *, force: bool = False) -> Iterator[Path]:
    """A fresh directory next to ``out`` to write a run into; renamed to ``out`` when the
    ``with`` block completes, so that ``out`` is always one whole run.

    The destination is checked first (:func:`check_destination`). The run is written into
    ``.NAME.XXXX.part`` in ``out``'s parent; when the block ends without an exception an
    existing ``out`` (a previous run, or with ``force`` any directory) is renamed aside and
    removed, and the staging directory renamed to ``out``. On an exception (or a kill) the
    staging directory is removed (or left as a hidden ``.part`` directory) and ``out`` is
    left as it was.

    Parameters
    ----------
    out
        The run directory to create or replace.
    force
        Replace a non-empty directory that is not a run directory.

    Yields
    ------
    Path
        The staging directory (write every file there).

    Raises
    ------
    RunDirError
        The destination cannot take a run (raised before the block runs).
    """
    dest = check_destination(out, force=force)
    stage = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".part", dir=dest.parent))
    try:
        os.chmod(stage, 0o777 & ~_umask())
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    old: Path | None = None
    if dest.exists() or dest.is_symlink():
        old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".old", dir=dest.parent))
        os.replace(dest, old / dest.name)
    os.replace(stage, dest)
    _fsync_dir(dest.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


# ---------------------------------------------------------------------------- reading


class _Where:
    """The file being read; builds the one-line error messages."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, reason: str, line: int | None = None) -> NoReturn:
        where = f"{self.path}: line {line}: " if line is not None else f"{self.path}: "
        raise RunDirError(where + reason) from None

    def text(self, limit: int) -> str:
        """The file as text: a regular file (a symlink to one is followed) of at most
        ``limit`` bytes, UTF-8. Devices, FIFOs and sockets are refused before reading, so
        that neither ``/dev/zero`` nor a FIFO without a writer can hang or exhaust memory."""
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            self.fail("file not found")
        except OSError as err:
            self.fail(f"cannot be read ({err.strerror or err})")
        if stat.S_ISDIR(st.st_mode):
            self.fail("is a directory, not a file")
        if not stat.S_ISREG(st.st_mode):
            self.fail("not a regular file (a device, FIFO or socket)")
        if st.st_size > limit:
            self.fail(f"{st.st_size} bytes, more than the limit of {limit} bytes")
        try:
            fd = os.open(self.path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
            with os.fdopen(fd, "rb") as fh:
                if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                    self.fail("not a regular file (a device, FIFO or socket)")
                data = fh.read(limit + 1)
        except FileNotFoundError:
            self.fail("file not found")
        except OSError as err:
            self.fail(f"cannot be read ({err.strerror or err})")
        if len(data) > limit:
            self.fail(f"more than the limit of {limit} bytes")
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError as err:
            line = data[: err.start].count(b"\n") + 1
            self.fail(f"not UTF-8 text (byte {err.start})", line)

    def json(self, text: str, line: int | None = None) -> Any:
        """Parse ``text`` as strict JSON: ``NaN`` / ``Infinity``, nesting too deep for the
        parser, and numbers Python cannot hold are one-line errors, never a traceback."""
        try:
            return json.loads(text, parse_constant=_reject_constant)
        except json.JSONDecodeError as err:
            self.fail(f"not valid JSON ({err.msg} at column {err.colno})", line or err.lineno)
        except _NonFinite as err:
            self.fail(f"not valid JSON ({err} is not a finite number)", line)
        except RecursionError:
            self.fail("not valid JSON (nested too deeply)", line)
        except ValueError as err:
            self.fail(f"not valid JSON ({str(err)[:80]})", line)


class _NonFinite(ValueError):
    """A JSON ``NaN``, ``Infinity`` or ``-Infinity``."""


def _reject_constant(name: str) -> NoReturn:
    raise _NonFinite(name)


def _parse_float(s: str, column: str, where: _Where, line: int) -> float:
    try:
        f = float(s)
    except ValueError:
        where.fail(f"column {column}: {s!r} is not a number", line)
    if not math.isfinite(f):
        where.fail(f"column {column}: {s!r} is not a finite number", line)
    return f


def _csv_rows(where: _Where, columns: Sequence[str]) -> Iterator[tuple[int, list[str]]]:
    """Yield ``(line number, fields)`` of each data row after checking the header."""
    reader = csv.reader(io.StringIO(where.text(MAX_CSV_BYTES), newline=""))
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


def _load_summary(where: _Where) -> dict[str, Any]:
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
    return data


def _check_request(req: Any, field: str, where: _Where) -> None:
    if not isinstance(req, dict):
        where.fail(f"{field}: expected a JSON object")
    for key in ("name", "from", "to"):
        if not isinstance(req.get(key), str):
            where.fail(f"{field}.{key}: expected a string, got {req.get(key)!r}")
    if req.get("kind") not in ("service", "formation"):
        where.fail(f"{field}.kind: expected 'service' or 'formation', got {req.get('kind')!r}")
    for key in _REQUEST_TIMES:
        if key not in req:
            where.fail(f"{field}.{key}: missing (null when it did not happen)")
        v = req[key]
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)):
            where.fail(f"{field}.{key}: expected a number or null, got {v!r}")


def _load_trajectory(where: _Where, known: Sequence[str]) -> dict[str, AgentTrajectory]:
    cols: dict[str, tuple[list[float], list[float], list[float], list[str], list[str]]] = {}
    thetas: dict[str, list[float]] = {}
    if known:
        cols = {a: ([], [], [], [], []) for a in known}
    t_prev = -math.inf
    head = where.text(MAX_CSV_BYTES).split("\n", 1)[0].strip().split(",")
    has_theta = len(head) > len(TRAJECTORY_COLUMNS) and head[len(TRAJECTORY_COLUMNS)] == (
        THETA_COLUMN
    )
    for line, f in _csv_rows(where, TRAJECTORY_COLUMNS):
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


def _load_events(where: _Where, known: Sequence[str]) -> tuple[dict[str, Any], ...]:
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
        if t < t_prev:
            where.fail(f"t = {t} is before the previous event's t = {t_prev}", line)
        t_prev = ev["t"] = float(t)
        events.append(ev)
    return tuple(events)


def _load_formation(where: _Where, known: Sequence[str]) -> dict[str, FormationTrace]:
    cols: dict[str, tuple[str, str, list[float], list[float], list[float], list[bool]]] = {}
    for line, f in _csv_rows(where, FORMATION_COLUMNS):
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


def load_run(run_dir: PathLike) -> RunRecord:
    """Read and validate a run directory (docs/outputs.md).

    Parameters
    ----------
    run_dir
        A directory holding summary.json, trajectory.csv, events.jsonl and formation.csv.
        Extra columns at the end of the CSV files, and extra keys, are accepted.

    Returns
    -------
    RunRecord

    Raises
    ------
    RunDirError
        A missing file or malformed content; the message is one line naming the file, the
        line (or JSON field) and the reason.
    """
    d = Path(run_dir)
    if not d.is_dir():
        raise RunDirError(f"{d}: not a directory" if d.exists() else f"{d}: no such directory")
    summary = _load_summary(_Where(d / SUMMARY_FILE))
    known = [a["id"] for a in summary["scenario"].get("agents", [])]
    trajectories = _load_trajectory(_Where(d / TRAJECTORY_FILE), known)
    events = _load_events(_Where(d / EVENTS_FILE), known)
    formations = _load_formation(_Where(d / FORMATION_FILE), known)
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
