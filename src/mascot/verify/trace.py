"""The region trace of an agent, derived from its logged trajectory (Section IV-B (a)).

The trace is the discrete-time signal the agent's LTL tasks are judged on: the label
``L(pi_0)`` of the start position (a region or none, Definition 2), then every region the
agent *entered*, where entering needs the dwell time: the agent has been inside the region
for at least ``delta_d``, exactly the rule of :class:`mascot.agent.monitor.EventMonitor` (also a
*leave* needs ``delta_d`` outside). The samples are labelled in one vectorised pass; the
dwell rule then walks the runs of equal labels, not the samples.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..epsilons import TIME_EPS
from ..run.record import AgentTrajectory

__all__ = [
    "Regions",
    "RegionCrossing",
    "RegionTrace",
    "sample_labels",
    "region_trace",
    "runs_of",
    "positions_at",
]

log = logging.getLogger(__name__)

DWELL_EPS = TIME_EPS
"""The float tolerance of the dwell comparison, as in
:class:`~mascot.agent.monitor.EventMonitor`."""


@dataclass(frozen=True, eq=False)
class Regions:
    """The regions ``pi_l = B(c_l, r_l)`` of Eq. (2) and the workspace ``pi_B``, as arrays.

    Attributes
    ----------
    names
        Region names (their propositions), in scenario order.
    centers, radii
        ``(M, 2)`` and ``(M,)`` float arrays.
    bound_center, bound_radius
        The workspace disk ``pi_B``.
    """

    names: tuple[str, ...]
    centers: np.ndarray
    radii: np.ndarray
    bound_center: tuple[float, float]
    bound_radius: float

    @classmethod
    def from_scenario(cls, scenario: Mapping[str, Any]) -> Regions:
        """From the resolved scenario of summary.json (``regions``, ``workspace``).

        Parameters
        ----------
        scenario
            The ``scenario`` object of summary.json.
        """
        regs = scenario.get("regions", [])
        ws = scenario.get("workspace", {})
        c = ws.get("center", (0.0, 0.0))
        return cls(
            names=tuple(str(r["name"]) for r in regs),
            centers=np.array([r["center"] for r in regs], dtype=float).reshape(-1, 2),
            radii=np.array([r["radius"] for r in regs], dtype=float),
            bound_center=(float(c[0]), float(c[1])),
            bound_radius=float(ws.get("radius", np.inf)),
        )

    def index(self, name: str) -> int:
        """Index of region ``name`` (``KeyError`` if none).

        Parameters
        ----------
        name
            The region name.
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(name) from None

    def name_of(self, index: int) -> str | None:
        """Region name of a label index (``-1``: none).

        Parameters
        ----------
        index
            A label index (``-1`` for no region).
        """
        return None if index < 0 else self.names[index]


def sample_labels(x: np.ndarray, y: np.ndarray, regions: Regions) -> np.ndarray:
    """Label of every sample: index of the region containing it (closed disk), or ``-1``.

    Regions are disjoint (Section III-A), so at most one contains a point; the first in
    scenario order is taken otherwise, as :meth:`mascot.workspace.Workspace.region_at`.

    Parameters
    ----------
    x
        The x coordinates of the samples (m).
    y
        The y coordinates of the samples (m).
    regions
        The regions of the workspace.
    """
    if not regions.names:
        return np.full(x.shape, -1, dtype=np.intp)
    dx = x[:, None] - regions.centers[None, :, 0]
    dy = y[:, None] - regions.centers[None, :, 1]
    with np.errstate(over="ignore"):  # absurd but finite sizes: inf <= inf is still inside
        inside = dx * dx + dy * dy <= regions.radii[None, :] ** 2
    lab = np.argmax(inside, axis=1).astype(np.intp)
    lab[~inside.any(axis=1)] = -1
    return lab


@dataclass(frozen=True)
class RegionCrossing:
    """A region event derived from the trajectory: ``kind`` is ``enter`` or ``leave``.

    ``t`` is when the dwell was complete (the event time), ``since`` the first sample of
    the dwell (inside for an entry, outside for a leave).
    """

    kind: str
    region: str
    t: float
    since: float


@dataclass(frozen=True, eq=False)
class RegionTrace:
    """The trace of one agent: the start label, then every region entered.

    Attributes
    ----------
    agent
        The agent id.
    start
        ``L(pi_0)``: the region of the first sample, or ``None``.
    t0
        Time of the first sample.
    crossings
        Every enter and leave, in time order (the events EventMonitor would emit).
    sample_t, labels
        Sample times and per-sample label indices (``-1``: none), for segment look-ups.
    regions
        The regions the indices refer to.
    """

    agent: str
    start: str | None
    t0: float
    crossings: tuple[RegionCrossing, ...]
    sample_t: np.ndarray
    labels: np.ndarray
    regions: Regions

    @property
    def entries(self) -> tuple[RegionCrossing, ...]:
        """The region entries, in time order."""
        return tuple(c for c in self.crossings if c.kind == "enter")

    def letters(self) -> tuple[list[str | None], list[float]]:
        """The whole trace and the time of each letter (the first sample, then entries)."""
        ent = self.entries
        return [self.start, *(e.region for e in ent)], [self.t0, *(e.t for e in ent)]

    def label_at(self, t: float) -> str | None:
        """The region the agent is in at ``t`` as far as its events go: entered (after the
        dwell time) and not yet left, crossings at ``t`` included. This is the label a task
        received at ``t`` starts with (the agent's planner uses the event monitor's
        current region, not the raw sample, so that a region it entered and is still
        leaving counts).

        Parameters
        ----------
        t
            The time (s).
        """
        current = self.start
        for c in self.crossings:
            if c.t > t + TIME_EPS:
                break
            if c.kind == "enter":
                current = c.region
            elif c.region == current:
                current = None
        return current

    def segment(
        self, t_from: float, t_to: float = np.inf, *, eps: float = TIME_EPS
    ) -> tuple[list[str | None], list[float]]:
        """The trace of a task received at ``t_from``: the label there, then the regions
        entered after ``t_from`` up to ``t_to`` (Section IV-B (c)-(d)), with their times.

        An entry at ``t_from`` itself is already in the label (the agent reads region
        events before messages in a period).

        Parameters
        ----------
        t_from
            The time the task was received (s).
        t_to
            The end of the trace (s); the whole run by default.
        eps
            Tolerance on event times (s).
        """
        labels: list[str | None] = [self.label_at(t_from)]
        times = [t_from]
        for e in self.entries:
            if t_from + eps < e.t <= t_to + eps:
                labels.append(e.region)
                times.append(e.t)
        return labels, times


def region_trace(
    traj: AgentTrajectory, regions: Regions, dwell: float, *, labels: np.ndarray | None = None
) -> RegionTrace:
    """Derive the trace of one agent from its samples with the dwell-time rule.

    Parameters
    ----------
    traj
        The agent's samples (trajectory.csv).
    regions
        The regions of the scenario.
    dwell
        ``delta_d`` (s), the scenario's ``dwell_time``.
    labels
        Precomputed :func:`sample_labels` of ``traj`` (computed when omitted).

    Returns
    -------
    RegionTrace
        The same enter / leave events as :class:`mascot.agent.monitor.EventMonitor` fed the same
        samples: a change of label starts a dwell at that sample; once the label has held
        for ``delta_d`` (``t - since >= delta_d - 1e-9``) and differs from the current
        region, the current region is left and the new one (if any) entered.

    References
    ----------
    Section IV-B (a) of the paper; Remark 2 (the dwell time rules out Zeno behaviour).
    """
    t = traj.t
    lab = sample_labels(traj.x, traj.y, regions) if labels is None else labels
    n = int(t.shape[0])
    crossings: list[RegionCrossing] = []
    current = int(lab[0]) if n else -1
    if n:
        change = np.flatnonzero(lab[1:] != lab[:-1]) + 1
        starts = np.concatenate(([0], change))
        ends = np.concatenate((change, [n]))
        for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
            here = int(lab[s])
            if here == current:
                continue
            since = float(t[s])
            held = np.flatnonzero(t[s:e] - since >= dwell - DWELL_EPS)
            if held.size == 0:
                continue
            te = float(t[s + int(held[0])])
            if current >= 0:
                crossings.append(RegionCrossing("leave", regions.names[current], te, since))
            if here >= 0:
                crossings.append(RegionCrossing("enter", regions.names[here], te, since))
            current = here
    log.debug("agent %s: %d region crossings", traj.agent, len(crossings))
    return RegionTrace(
        agent=traj.agent,
        start=regions.name_of(int(lab[0])) if n else None,
        t0=float(t[0]) if n else 0.0,
        crossings=tuple(crossings),
        sample_t=t,
        labels=lab,
        regions=regions,
    )


def runs_of(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs ``[start, end)`` of ``True`` in a boolean array.

    Parameters
    ----------
    mask
        A one-dimensional boolean array.
    """
    if not mask.any():
        return []
    m = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def positions_at(traj: AgentTrajectory, times: Sequence[float] | np.ndarray) -> np.ndarray:
    """Positions ``(k, 2)`` at ``times``, linear between samples, held beyond the ends.

    At a logged time this is the logged sample itself.

    Parameters
    ----------
    traj
        One agent's logged trajectory.
    times
        The times to evaluate (s).
    """
    tt = np.asarray(times, dtype=float)
    return np.column_stack((np.interp(tt, traj.t, traj.x), np.interp(tt, traj.t, traj.y)))
