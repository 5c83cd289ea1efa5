"""Real-time event monitoring (Section IV-B): region crossings with a dwell time.

Event (a): an agent *enters* region ``pi_l`` once it has been inside it for at least the
dwell time ``delta_d`` ("setting the crossing event true only if agent i has been inside
region pi_l for at least time period of length delta_d"), and *leaves* it once it has been
outside it for ``delta_d``. The dwell time filters chattering at a region's edge and rules
out Zeno behaviour (Remark 2). Sampling: positions are seen once per control period, so a
crossing is timed to within one period.

Events (b)-(d) (requests and replies, service and formation finish) come from the
protocol and the planner. The observational and releasing propositions ``o`` and ``z`` of
Section IV-B are not kept as separate state: the record's events carry them at both ends
(``o_ji``: ``request_confirmed`` at the confirmer, ``confirm_received`` at the requester;
``z_ij``: ``release_sent`` at the leader, ``release_received`` at the follower), which is
what ``mascot verify`` reads (docs/deviations.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from ..epsilons import TIME_EPS
from ..workspace import Workspace

__all__ = ["RegionEvent", "EventMonitor"]


@dataclass(frozen=True)
class RegionEvent:
    """A region crossing: ``kind`` is ``enter`` or ``leave``; ``since`` is the first sample
    of the dwell (inside for an entry, outside for a leave)."""

    kind: str
    region: str
    t: float
    since: float


@dataclass
class EventMonitor:
    """Region enter/leave detection with dwell time for one agent.

    Parameters
    ----------
    workspace
        The regions.
    dwell
        ``delta_d`` (s).
    start
        ``p_i(0)``: the region containing it counts as entered at ``t = 0`` (it is the
        label ``L(pi_0)`` of Definition 2).
    """

    workspace: Workspace
    dwell: float
    start: Sequence[float]
    current: str | None = field(init=False)
    """The region the agent is in, as far as events go (entered and not left)."""
    _candidate: str | None = field(init=False, default=None)
    _since: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        i = self.workspace.region_at(self.start)
        self.current = None if i is None else self.workspace.regions[i].name
        self._candidate = self.current

    def observe(self, t: float, p: Sequence[float]) -> Sequence[RegionEvent]:
        """Feed one position sample; return the crossings it completes.

        Parameters
        ----------
        t
            The sample's time (s).
        p
            The agent's position ``p_i(t)`` (m).
        """
        i = self.workspace.region_at(p)
        here = None if i is None else self.workspace.regions[i].name
        if here != self._candidate:
            self._candidate = here
            self._since = t
        if here == self.current:
            return ()  # (most periods)
        events: list[RegionEvent] = []
        # Wait for the dwell; the tolerance absorbs float error of t = k * dt.
        if t - self._since >= self.dwell - TIME_EPS:
            if self.current is not None:
                events.append(RegionEvent("leave", self.current, t, self._since))
            if here is not None:
                events.append(RegionEvent("enter", here, t, self._since))
            self.current = here
        return events
