"""A run as pandas DataFrames: trajectories, events and formation errors.

pandas is an optional dependency (``pip install 'mascot[pandas]'``); this module imports it
only when called. The frames have the columns of the run files (docs/outputs.md), so a
script written against ``pandas.read_csv("run/trajectory.csv")`` works on them unchanged:

* ``trajectory``: ``t, agent, x, y, mode, goal, theta`` (one row per agent per logged time,
  ordered by ``t`` then agent in scenario order; ``goal`` is ``""`` when none);
* ``events``: ``t, type, agent`` and then the union of every event's other keys, in order
  of first appearance (missing values are ``NaN``; lists stay Python lists);
* ``formation``: ``t, leader, follower, mu, rho, h, request`` with ``mu_ij = e^T e``
  (Eq. (3)), ``rho_ij(t)`` (Eq. (5)) and ``h_ij`` (Eq. (6)), ordered by ``t``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd

    from .api import RunLike
    from .runfiles import RunRecord

__all__ = [
    "RunFrames",
    "to_pandas",
    "trajectory_frame",
    "events_frame",
    "formation_frame",
    "PANDAS_HINT",
]

PANDAS_HINT = "mascot.to_pandas needs pandas: pip install 'mascot[pandas]' (or pandas itself)"
"""The message of the ``ImportError`` raised when pandas is missing."""


def _pandas() -> Any:
    try:
        import pandas
    except ImportError as err:
        raise ImportError(PANDAS_HINT) from err
    return pandas


@dataclass(frozen=True)
class RunFrames:
    """The three tables of a run as DataFrames (see the module docstring for columns).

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


def trajectory_frame(run: RunRecord) -> pd.DataFrame:
    """trajectory.csv of ``run`` as a DataFrame.

    Parameters
    ----------
    run
        A read run (:func:`mascot.runfiles.load_run` or :func:`mascot.sim.to_record`).

    Returns
    -------
    pandas.DataFrame
        Columns ``t, agent, x, y, mode, goal``; ordered by ``t``, then agent in scenario
        order; a fresh index.
    """
    from .runfiles import THETA_COLUMN, TRAJECTORY_COLUMNS, trajectory_rows

    pd = _pandas()
    columns = [*TRAJECTORY_COLUMNS, THETA_COLUMN]  # theta: NaN for a single integrator
    return pd.DataFrame(trajectory_rows(run), columns=columns).astype({THETA_COLUMN: float})


def formation_frame(run: RunRecord) -> pd.DataFrame:
    """formation.csv of ``run`` as a DataFrame (empty, with the columns, when none ran).

    Parameters
    ----------
    run
        A read run.

    Returns
    -------
    pandas.DataFrame
        Columns ``t, leader, follower, mu, rho, h, request``; ``h`` is bool.
    """
    from .runfiles import FORMATION_COLUMNS, formation_rows

    pd = _pandas()
    frame = pd.DataFrame(formation_rows(run), columns=list(FORMATION_COLUMNS))
    return frame.astype({"t": float, "mu": float, "rho": float, "h": bool})


def events_frame(run: RunRecord) -> pd.DataFrame:
    """events.jsonl of ``run`` as a DataFrame, one row per event in time order.

    Parameters
    ----------
    run
        A read run.

    Returns
    -------
    pandas.DataFrame
        Columns ``t, type, agent`` first, then every other key in order of first
        appearance; ``NaN`` where an event has no such key.
    """
    pd = _pandas()
    columns: dict[str, None] = dict.fromkeys(("t", "type", "agent"))
    for ev in run.events:
        columns.update(dict.fromkeys(ev))
    return pd.DataFrame.from_records(list(run.events), columns=list(columns))


def to_pandas(run: RunLike) -> RunFrames:
    """A run's trajectories, events and formation errors as pandas DataFrames.

    Parameters
    ----------
    run
        A ``RunResult`` (in memory), a ``RunRecord`` or a run directory.

    Returns
    -------
    RunFrames
        ``.trajectory``, ``.events`` and ``.formation``.

    Raises
    ------
    ImportError
        pandas is not installed (the message says how to install it).
    RunDirError
        A run directory that is missing or malformed.

    Examples
    --------
    >>> frames = mascot.to_pandas("out/run")                      # doctest: +SKIP
    >>> frames.trajectory.groupby("agent")["mode"].value_counts()  # doctest: +SKIP
    """
    from .api import as_record

    _pandas()
    rec = as_record(run)
    return RunFrames(
        trajectory=trajectory_frame(rec),
        events=events_frame(rec),
        formation=formation_frame(rec),
    )
