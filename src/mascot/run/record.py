"""The record of a run: one typed, column-based value, built once at the end of a run.

:class:`RunRecord` is what a run produced, as numpy columns: each agent's trajectory
(:class:`AgentTrajectory`), each formation request's errors (:class:`FormationTrace`), the
events, and the summary (:class:`~mascot.run.summary.Summary`). The simulator's world
builds it when the run ends (:meth:`RunRecord.from_logs`, as ``solve_ivp`` builds its
``OdeResult``); :func:`~mascot.run.read.load_run` builds the same value from the files of a
run directory; the files are its serialisation (:mod:`mascot.run.write`). The values a file
cannot hold exactly are made file-shaped here, once (:func:`file_time`, :func:`json_value`),
so that the record the world builds and the record read back from its files are equal.

``RunRecord.to_pandas()`` gives its three tables as pandas DataFrames (pandas stays
optional and is imported only then); the frames have the columns of the run files
(docs/outputs.md):

* ``trajectory``: ``t, agent, x, y, mode, goal, theta`` (one row per agent per logged time,
  ordered by ``t`` then agent in scenario order; ``goal`` is ``""`` when none);
* ``events``: ``t, type, agent`` and then the union of every event's other keys, in order
  of first appearance (missing values are ``NaN``; lists stay Python lists);
* ``formation``: ``t, leader, follower, mu, rho, h, request`` with ``mu_ij = e^T e``
  (Eq. (3)), ``rho_ij(t)`` (Eq. (5)) and ``h_ij`` (Eq. (6)), ordered by ``t``.

This module does no I/O: verification, figures and the wire import the type from here.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..epsilons import TIME_EPS
from .summary import Summary

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "TRAJECTORY_FILE",
    "EVENTS_FILE",
    "FORMATION_FILE",
    "SUMMARY_FILE",
    "TRAJECTORY_COLUMNS",
    "THETA_COLUMN",
    "FORMATION_COLUMNS",
    "MODES",
    "PANDAS_HINT",
    "AgentTrajectory",
    "FormationTrace",
    "RunRecord",
    "RunFrames",
    "TrajectoryRow",
    "AgentColumns",
    "FormationRow",
    "file_time",
    "json_value",
    "json_default",
    "event_value",
]

TRAJECTORY_FILE = "trajectory.csv"
EVENTS_FILE = "events.jsonl"
FORMATION_FILE = "formation.csv"
SUMMARY_FILE = "summary.json"
TRAJECTORY_COLUMNS = ("t", "agent", "x", "y", "mode", "goal")
#: The column written after ``TRAJECTORY_COLUMNS``: the heading of a unicycle (rad; empty
#: for a single integrator). Files without it still load.
THETA_COLUMN = "theta"
FORMATION_COLUMNS = ("t", "leader", "follower", "mu", "rho", "h", "request")
MODES = ("nav", "form")

PANDAS_HINT = "mascot.to_pandas needs pandas: pip install 'mascot[pandas]' (or pandas itself)"
"""The message of the ``ImportError`` raised when pandas is missing."""

TrajectoryRow = tuple[float, str, float, float, str, "str | None", "float | None"]
"""One logged sample ``(t, agent, x, y, mode, goal, theta)``: body position, hybrid mode,
navigation goal (``None`` when none) and heading (``None`` for a single integrator)."""
AgentColumns = tuple[
    Sequence[float], Sequence[float], Sequence[float], Sequence[str], Sequence[str], Sequence[float]
]
"""One agent's samples as columns ``(t, x, y, mode, goal, theta)``: file times, body
position, hybrid mode, navigation goal (``""`` when none), heading (NaN when none)."""
FormationRow = tuple[float, str, str, float, float, bool, str]
"""One formation sample ``(t, leader, follower, mu, rho, h, request)``."""


def file_time(t: float) -> float:
    """``t`` as trajectory.csv and formation.csv hold it: 6 decimals.

    Parameters
    ----------
    t
        A time (s).

    Examples
    --------
    >>> file_time(0.1 + 0.2)
    0.3
    """
    return float(f"{float(t):.6f}")


def json_value(obj: Any) -> Any:
    """``obj`` as plain JSON data, as a JSON file gives it back: tuples and sets become
    lists (sets sorted), numpy scalars and arrays Python numbers and lists, paths strings,
    mapping keys strings.

    Parameters
    ----------
    obj
        A value of JSON data, numpy values and paths.

    Examples
    --------
    >>> json_value({"p": (np.float64(1.5), 2), 3: {"a"}})
    {'p': [1.5, 2], '3': ['a']}
    """
    if obj is None or isinstance(obj, str | bool | int | float):
        return obj
    if isinstance(obj, Mapping):
        return {_json_key(k): json_value(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_value(v) for v in obj]
    if isinstance(obj, set | frozenset):
        return [json_value(v) for v in sorted(obj)]
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return json_value(obj.tolist())
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def json_default(obj: Any) -> Any:
    """``json.dumps(default=...)`` for numpy scalars and arrays, paths and sets.

    Parameters
    ----------
    obj
        A value :mod:`json` cannot encode by itself.
    """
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


def _json_key(k: Any) -> str:
    # what json.dumps makes of a key
    if isinstance(k, str):
        return k
    if isinstance(k, bool):
        return "true" if k else "false"
    if k is None:
        return "null"
    return repr(float(k)) if isinstance(k, float) else str(int(k))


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
        Float array ``(n,)``: the heading of a unicycle (rad), NaN where the file has none;
        ``None`` when the agent has no heading at all (a single integrator). Read-only.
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


@dataclass(frozen=True)
class RunFrames:
    """The three tables of a run as DataFrames (columns in :mod:`mascot.run.record`).

    Attributes
    ----------
    trajectory
        trajectory.csv: ``t, agent, x, y, mode, goal, theta`` (theta NaN where empty).
    events
        events.jsonl: ``t, type, agent, ...``.
    formation
        formation.csv: ``t, leader, follower, mu, rho, h, request``.
    """

    trajectory: pd.DataFrame
    events: pd.DataFrame
    formation: pd.DataFrame


def _pandas() -> Any:
    try:
        import pandas
    except ImportError as err:
        raise ImportError(PANDAS_HINT) from err
    return pandas


@dataclass(frozen=True, eq=False)
class RunRecord:
    """Everything a run records: what the world builds at its end, and what
    :func:`~mascot.run.read.load_run` reads back from its files (the two are equal).

    Attributes
    ----------
    run_dir
        The directory read (for a run in memory, what messages and reports call it).
    summary
        summary.json (:class:`~mascot.run.summary.Summary`).
    trajectories
        ``agent id -> AgentTrajectory``, in scenario order.
    events
        events.jsonl, one dict per line, in time order (``t`` always a float).
    formations
        ``request name -> FormationTrace``, in order of first appearance in formation.csv.
    """

    run_dir: Path
    summary: Summary
    trajectories: dict[str, AgentTrajectory]
    events: tuple[dict[str, Any], ...]
    formations: dict[str, FormationTrace]

    @classmethod
    def from_logs(
        cls,
        summary: Summary,
        trajectory: Iterable[Sequence[Any]],
        events: Iterable[Mapping[str, Any]],
        formation: Iterable[Sequence[Any]],
        *,
        agents: Sequence[str] = (),
        run_dir: str | os.PathLike[str] | None = None,
    ) -> RunRecord:
        """The record of a run's logs, as its files will hold them: times of the CSV files
        to 6 decimals (:func:`file_time`), events as JSON data (:func:`json_value`).

        Parameters
        ----------
        summary
            The run's summary.
        trajectory
            :data:`TrajectoryRow` s ``(t, agent, x, y, mode, goal, theta)`` in time order.
        events
            Event mappings with ``t``, ``type`` and ``agent``, in time order.
        formation
            :data:`FormationRow` s ``(t, leader, follower, mu, rho, h, request)``.
        agents
            The agent ids in scenario order (their trajectories come in this order).
        run_dir
            What the record calls its directory; default ``<NAME>`` with the scenario's name.
        """
        cols: dict[str, tuple[list[float], ...]] = {}
        modes: dict[str, tuple[list[str], list[str]]] = {}
        stamps: dict[Any, float] = {}  # file_time of each period's time, once a period
        for a in agents:
            cols[a], modes[a] = ([], [], [], []), ([], [])
        for t, agent, x, y, mode, goal, *rest in trajectory:
            aid = str(agent)
            if aid not in cols:
                cols[aid], modes[aid] = ([], [], [], []), ([], [])
            theta = rest[0] if rest else None
            c, m = cols[aid], modes[aid]
            ft = stamps.get(t)
            if ft is None:
                ft = file_time(t)
                if type(t) is float and t != 0.0:  # (0.0 and -0.0 are one key)
                    stamps[t] = ft
            c[0].append(ft)
            c[1].append(float(x))
            c[2].append(float(y))
            c[3].append(math.nan if theta is None else float(theta))
            m[0].append(str(mode))
            m[1].append("" if goal is None else str(goal))
        columns = {a: (c[0], c[1], c[2], *modes[a], c[3]) for a, c in cols.items()}
        return cls.from_columns(summary, columns, events, formation, run_dir=run_dir)

    @classmethod
    def from_columns(
        cls,
        summary: Summary,
        columns: Mapping[str, AgentColumns],
        events: Iterable[Mapping[str, Any]],
        formation: Iterable[Sequence[Any]],
        *,
        run_dir: str | os.PathLike[str] | None = None,
    ) -> RunRecord:
        """The record of a run whose trajectories are already columns, one set an agent
        (the simulator's world records them so); otherwise as :meth:`from_logs`.

        Parameters
        ----------
        summary
            The run's summary.
        columns
            By agent id, in scenario order: :data:`AgentColumns` ``(t, x, y, mode, goal,
            theta)``, the times already file times (:func:`file_time`), ``theta`` NaN where
            a sample has none.
        events, formation, run_dir
            As for :meth:`from_logs`.
        """
        trajectories = {a: AgentTrajectory.from_columns(a, *c) for a, c in columns.items()}
        forms: dict[str, tuple[str, str, list[float], list[float], list[float], list[bool]]] = {}
        for t, leader, follower, mu, rho, h, request in formation:
            f = forms.setdefault(str(request), (str(leader), str(follower), [], [], [], []))
            f[2].append(file_time(t))
            f[3].append(float(mu))
            f[4].append(float(rho))
            f[5].append(bool(h))
        name = summary.scenario.get("name", "run")
        return cls(
            run_dir=Path(run_dir) if run_dir is not None else Path(f"<{name}>"),
            summary=summary,
            trajectories=trajectories,
            events=tuple(event_value(e) for e in events),
            formations={n: FormationTrace.from_columns(n, *f) for n, f in forms.items()},
        )

    @property
    def agents(self) -> tuple[str, ...]:
        """Agent ids in scenario order."""
        return tuple(self.trajectories)

    @property
    def scenario(self) -> dict[str, Any]:
        """The resolved scenario of summary.json."""
        return self.summary.scenario

    @property
    def requests(self) -> list[dict[str, Any]]:
        """The request rounds of summary.json."""
        return self.summary.requests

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
        dt = self.summary.dt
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

    def trajectory_rows(self) -> list[tuple[float, str, float, float, str, str, float | None]]:
        """The rows of trajectory.csv: ordered by ``t``, then agent in scenario order; the
        last field is the heading ``theta`` (``None`` for a robot without one)."""
        keys, rows = [], []
        for order, tr in enumerate(self.trajectories.values()):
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

    def formation_rows(self) -> list[FormationRow]:
        """The rows of formation.csv: ordered by ``t``, then by follower in scenario order
        (as the world logs them; a follower holds one formation at a time), then request
        first-seen order."""
        index = {a: i for i, a in enumerate(self.trajectories)}
        keys, rows = [], []
        for order, ft in enumerate(self.formations.values()):
            follower = index.get(ft.follower, len(index))
            for k in range(len(ft)):
                keys.append((float(ft.t[k]), follower, order))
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

    def to_pandas(self) -> RunFrames:
        """The run's trajectories, events and formation errors as pandas DataFrames.

        Returns
        -------
        RunFrames
            ``.trajectory``, ``.events`` and ``.formation`` (columns in the module
            docstring).

        Raises
        ------
        ImportError
            pandas is not installed (the message says how to install it).
        """
        pd = _pandas()
        columns = [*TRAJECTORY_COLUMNS, THETA_COLUMN]  # theta: NaN for a single integrator
        trajectory = pd.DataFrame(self.trajectory_rows(), columns=columns)
        formation = pd.DataFrame(self.formation_rows(), columns=list(FORMATION_COLUMNS))
        event_columns: dict[str, None] = dict.fromkeys(("t", "type", "agent"))
        for ev in self.events:
            event_columns.update(dict.fromkeys(ev))
        return RunFrames(
            trajectory=trajectory.astype({THETA_COLUMN: float}),
            events=pd.DataFrame.from_records(list(self.events), columns=list(event_columns)),
            formation=formation.astype({"t": float, "mu": float, "rho": float, "h": bool}),
        )


def event_value(ev: Mapping[str, Any]) -> dict[str, Any]:
    """One event as events.jsonl holds it: ``t`` (a float), ``type`` and ``agent`` first,
    the other keys in their own order, as JSON data (:func:`json_value`).

    Parameters
    ----------
    ev
        The event, with at least ``t``, ``type`` and ``agent``.

    Raises
    ------
    ValueError
        ``t``, ``type`` or ``agent`` is missing.
    """
    missing = [key for key in ("t", "type", "agent") if key not in ev]
    if missing:
        raise ValueError(f"event: missing key {missing[0]!r}")
    obj: dict[str, Any] = {"t": float(ev["t"]), "type": str(ev["type"]), "agent": str(ev["agent"])}
    obj.update((k, json_value(v)) for k, v in ev.items() if k not in obj)
    return obj
