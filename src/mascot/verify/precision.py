"""The precision a run's files carry, and the slack it gives the log-consistency checks.

A robot's log rounds what it records (positions to 0.1 mm, say), and a number recomputed
from rounded positions differs from the one the robot computed from its exact state by up
to what the rounding allows. So the slack of each comparison of
:mod:`~mascot.verify.consistency` and of the start check of
:mod:`~mascot.verify.kinematics` is the relative ``numeric`` tolerance plus the rounding of
the columns involved, propagated through the recomputation:

* a column whose values all have at most ``d`` decimals is rounded by at most half a unit
  of its last decimal, ``q = 0.5 * 10**-d`` (:func:`quantum`); a column written with the
  shortest round-trip form (trajectory.csv's ``x``, ``y``, formation.csv's ``mu``, ``rho``
  by mascot's writers) has ``q = 0``;
* a difference of two positions, each coordinate rounded by ``q_p``, is off by at most
  ``dp = 2 sqrt(2) q_p`` (:attr:`Precision.position_difference`);
* ``mu = ||e||^2`` (Eq. (3)) with ``e`` off by ``dp`` is off by ``2 sqrt(mu) dp + dp^2``
  (:meth:`Precision.mu_slack`), plus the rounding of formation.csv's ``mu``;
* ``rho(t)`` (Eq. (5)) is off by ``|rho'(t)| q_t`` through the rounding of ``t`` (at most
  :data:`TIME_QUANTUM`: times are written with 6 decimals), plus the rounding of
  formation.csv's ``rho``;
* ``h = (mu < rho)`` is decided by the file only where ``|mu - rho|`` exceeds the rounding
  of both columns (:meth:`Precision.h_undecided`).

The rounding is read from the values themselves (no column can claim a precision it does
not show); it can only be as coarse as :data:`COARSEST`: a coarser log is judged with the
slack of :data:`COARSEST`, so that rounding a doctored file to centimetres does not hide a
doctored number. ``mascot verify --tolerance numeric=...`` widens the relative slack on top.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..run.record import RunRecord

__all__ = ["Precision", "quantum", "decimals", "COARSEST", "MAX_DECIMALS", "TIME_QUANTUM"]

MAX_DECIMALS = 9
"""Columns with more decimals than this count as exact (``q = 0``)."""
TIME_QUANTUM = 0.5e-6
"""The rounding of a logged time (s): the run files write ``t`` with 6 decimals."""
COARSEST = 0.5e-3
"""The coarsest rounding the slack follows (m, or the column's unit): 1 mm logs; a log
rounded more coarsely is judged as if rounded to 1 mm."""


def decimals(values: Iterable[float] | np.ndarray) -> int | None:
    """The fewest decimals with which every value is written exactly, or ``None`` when
    more than :data:`MAX_DECIMALS` are needed (full precision).

    Parameters
    ----------
    values
        The values of one column (finite).
    """
    v = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    for d in range(MAX_DECIMALS + 1):
        scaled = v * 10.0**d
        # a value read from d decimals is within a few ulps of an integer once scaled
        slack = 1e-6 + 8 * np.finfo(float).eps * np.abs(scaled)
        if np.all(np.abs(scaled - np.rint(scaled)) <= slack):
            return d
    return None


def quantum(values: Iterable[float] | np.ndarray) -> float:
    """Half a unit of the last decimal the values carry (0 at full precision), at most
    :data:`COARSEST`.

    Parameters
    ----------
    values
        The values of one column.
    """
    d = decimals(values)
    return 0.0 if d is None else min(0.5 * 10.0**-d, COARSEST)


@dataclass(frozen=True)
class Precision:
    """The rounding of each column a log-consistency check compares (half a unit of its
    last decimal; 0 at full precision).

    Attributes
    ----------
    position
        trajectory.csv's ``x`` and ``y`` (m), the coarser of the two over every agent.
    time
        trajectory.csv's and formation.csv's ``t`` (s).
    mu
        formation.csv's ``mu`` (m^2).
    rho
        formation.csv's ``rho`` (m^2).
    distance
        The ``distance`` of events.jsonl's protocol events (m).
    """

    position: float = 0.0
    time: float = 0.0
    mu: float = 0.0
    rho: float = 0.0
    distance: float = 0.0

    @classmethod
    def of(cls, run: RunRecord) -> Precision:
        """The precision of ``run``'s files, read from their values.

        Parameters
        ----------
        run
            The loaded run.
        """
        trs = list(run.trajectories.values())
        fts = list(run.formations.values())

        def cat(arrays: list[np.ndarray]) -> np.ndarray:
            return np.concatenate(arrays) if arrays else np.zeros(0)

        dist = [
            float(e["distance"])
            for e in run.events
            if isinstance(e.get("distance"), int | float) and not isinstance(e["distance"], bool)
        ]
        return cls(
            position=max(quantum(cat([t.x for t in trs])), quantum(cat([t.y for t in trs]))),
            # times on a common grid (0.01 s steps) look coarse; the format writes 6
            # decimals, so their rounding is at most half a unit of the sixth
            time=min(
                TIME_QUANTUM,
                max(quantum(cat([t.t for t in trs])), quantum(cat([f.t for f in fts]))),
            ),
            mu=quantum(cat([f.mu for f in fts])),
            rho=quantum(cat([f.rho for f in fts])),
            distance=quantum(dist),
        )

    @property
    def position_difference(self) -> float:
        """How far the difference of two logged positions may be off (m):
        ``2 sqrt(2)`` times the position rounding."""
        return 2.0 * math.sqrt(2.0) * self.position

    def mu_slack(self, mu: np.ndarray) -> np.ndarray:
        """How far ``mu`` recomputed from the logged positions may be from the robot's own
        (Eq. (3)), plus the rounding of formation.csv's ``mu``.

        Parameters
        ----------
        mu
            The recomputed ``mu`` (m^2).
        """
        dp = self.position_difference
        return 2.0 * np.sqrt(np.abs(mu)) * dp + dp * dp + self.mu

    def rho_slack(self, rate: float, rho0: float, rho_inf: float, rho: np.ndarray) -> np.ndarray:
        """How far ``rho`` recomputed at the logged times may be from the robot's (Eq. (5)):
        ``|rho'(t)| q_t`` plus the rounding of formation.csv's ``rho``.

        Parameters
        ----------
        rate
            ``l_ij`` (1/s).
        rho0
            ``rho_ij,0`` (m^2).
        rho_inf
            ``rho_ij,inf`` (m^2).
        rho
            The recomputed ``rho`` (m^2).
        """
        del rho0  # rho'(t) = -l (rho(t) - rho_inf)
        return abs(rate) * np.abs(rho - rho_inf) * self.time + self.rho

    def h_undecided(self, mu: np.ndarray, rho: np.ndarray) -> np.ndarray:
        """Rows where the logged ``mu`` and ``rho`` are too close for their rounding to
        decide ``h = (mu < rho)``.

        Parameters
        ----------
        mu
            formation.csv's ``mu``.
        rho
            formation.csv's ``rho``.
        """
        return np.abs(np.asarray(mu) - np.asarray(rho)) <= self.mu + self.rho

    def as_dict(self) -> dict[str, float]:
        """JSON-ready form (the report's ``precision``)."""
        return {
            "position": self.position,
            "time": self.time,
            "mu": self.mu,
            "rho": self.rho,
            "distance": self.distance,
        }
