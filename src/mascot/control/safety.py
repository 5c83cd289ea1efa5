"""Beyond the paper: a formation follower keeps its own safety.

The formation law (13) moves the follower with no regard for the regions its own local task
forbids (``G !R``): in the case study R3 (``G !R0``) follows R4 at offset 0.3 m and can clip
pi_0. Two mechanisms make Theorem 4's claim "every local task holds" true:

1. **The guarantee: a safety filter on the follower** (:class:`SafetyFilter`), applied by
   the follower to its held command (:func:`mascot.control.sampled.follower_command`, one
   substep of length ``dt``) and, in the tests' continuous-time reference
   (``tests/reference_integrate.py``), on every substep. It is a
   discrete-time control barrier function per forbidden disk, in closed form. For a
   forbidden disk ``B(c_o, r_o)`` let ``R_o = r_o + margin``, ``d_o = ||p - c_o||``,
   ``n_o = (p - c_o) / d_o``. Over a substep of length ``h`` the follower's displacement
   ``Delta`` must satisfy

       n_o . Delta >= -gamma (d_o - R_o),    gamma = min(1, alpha h),

   i.e. the continuous-time CBF condition ``n_o . u >= -alpha (d_o - R_o)``. Then
   ``n_o . (p + Delta - c_o) >= R_o + (1 - gamma)(d_o - R_o) >= R_o`` and so
   ``||p + Delta - c_o|| >= R_o > r_o``: the new point is outside the inflated disk for
   any step length (the half-plane lies outside the disk), so the follower never enters a
   forbidden region, in the numerics and not only in the limit h -> 0. The filtered
   displacement is the minimally invasive one: the Euclidean projection of the nominal
   displacement onto the intersection of these half-planes (a 2-D QP, solved exactly by
   enumerating active sets of size <= 2). Optionally (``keep_inside``) the same is done for
   the workspace disk, ``-n_B . Delta >= -gamma (r_B - margin - ||p - c_B||)``.

2. **Prevention (optional): the leader gives the follower room.**
   :func:`inflate_for_follower` returns a workspace in which the regions forbidden to the
   follower are inflated by ``||c_ij|| + margin`` (as far as the Rimon-Koditschek validity
   conditions allow); a leader navigating by Eq. (12) in it keeps its follower's slot out
   of those regions once the formation has converged, so that safety and prescribed
   performance need not conflict.

Conflict policy (safety wins). When the filter changes a substep the result reports
``safety_override``. If the filtered position leaves the funnel (``mu_hat >= 1``, i.e.
``h_ij`` of Eq. (6) is false) the barrier is declared broken: ``barrier_broken`` is
reported, the run does not stop, and the funnel is re-initialised at the current error
(:meth:`~mascot.control.formation.FormationLaw.restarted`: ``rho0' = mu / 0.5``, same
``rho_inf``, rate and gain) so that (13) stays defined and the follower re-converges with
prescribed performance once it has cleared the region. Without an override, ``mu_hat >= 1``
is a numerical failure and raises :class:`~mascot.errors.BarrierViolationError`.

Public API
----------
SafetyFilter(workspace, forbidden, margin=0.02, alpha=10.0, keep_inside=True)
    ``filter_displacement(p, delta, h) -> (delta_safe, modified)``.
inflate_for_follower(workspace, forbidden, offset, *, margin, position=None, keep=())
    The leader's inflated workspace.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .. import defaults
from ..epsilons import LENGTH_EPS
from ..workspace import Region, Workspace

__all__ = ["SafetyFilter", "inflate_for_follower", "DEFAULT_ALPHA"]

#: Rate ``alpha`` (1/s) of the barrier condition ``n . u >= -alpha (d - R)``: the filter starts
#: acting when the follower approaches at ``v`` m/s within ``v / alpha`` of an inflated disk.
DEFAULT_ALPHA = 10.0
#: The clearance always kept, even with ``margin = 0`` (m).
_MIN_MARGIN = LENGTH_EPS


@dataclass(frozen=True)
class SafetyFilter:
    """The follower's safety filter (module docstring).

    Parameters
    ----------
    workspace
        The workspace (region geometry).
    forbidden
        Indices of the regions the follower must never enter.
    margin
        Clearance kept from the forbidden disks (and from the workspace boundary), m
        (``controller.safety_margin``); at least 1e-9 m is always kept.
    alpha
        Barrier rate (1/s), :data:`DEFAULT_ALPHA`.
    keep_inside
        Also keep the follower inside ``pi_B`` shrunk by ``margin`` (best effort: a
        forbidden region always wins over the boundary).
    """

    workspace: Workspace
    forbidden: tuple[int, ...]
    margin: float = defaults.SAFETY_MARGIN
    alpha: float = DEFAULT_ALPHA
    keep_inside: bool = True
    _disks: tuple[tuple[float, float, float, float], ...] = field(
        init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        m = len(self.workspace.regions)
        forb = tuple(sorted({int(i) for i in self.forbidden}))
        for i in forb:
            if not 0 <= i < m:
                raise ValueError(f"`forbidden` must hold region indices in [0, {m}), got {i}")
        if not (math.isfinite(self.margin) and self.margin >= 0):
            raise ValueError(f"`margin` must be finite and >= 0, got {self.margin!r}")
        if not (math.isfinite(self.alpha) and self.alpha > 0):
            raise ValueError(f"`alpha` must be finite and > 0, got {self.alpha!r}")
        object.__setattr__(self, "forbidden", forb)
        mg = max(float(self.margin), _MIN_MARGIN)
        disks = tuple(
            (
                float(self.workspace.centers[i, 0]),
                float(self.workspace.centers[i, 1]),
                float(self.workspace.radii[i]),
                float(self.workspace.radii[i]) + mg,
            )
            for i in forb
        )
        object.__setattr__(self, "_disks", disks)

    @property
    def active(self) -> bool:
        """True when the filter has anything to enforce."""
        return bool(self._disks) or self.keep_inside

    def filter_displacement(
        self, p: Sequence[float], delta: Sequence[float], h: float
    ) -> tuple[tuple[float, float], bool]:
        """The minimally invasive safe displacement over one substep.

        Solves ``min ||D - delta||^2`` subject to ``n_o . D >= -gamma (d_o - R_o)`` for every
        forbidden disk (and the boundary constraint when ``keep_inside``),
        ``gamma = min(1, alpha h)``.

        Parameters
        ----------
        p
            The follower's position at the start of the substep.
        delta
            The nominal displacement (from the formation law (13)).
        h
            The substep length (s), > 0.

        Returns
        -------
        (delta_safe, modified)
            The displacement to apply and whether it differs from ``delta``.
        """
        px, py = float(p[0]), float(p[1])
        dx, dy = float(delta[0]), float(delta[1])
        gamma = min(1.0, self.alpha * float(h))
        reach = 2.0 * math.hypot(dx, dy)
        hard: list[tuple[float, float, float]] = []  # (a_x, a_y, b): a . D >= b, |a| = 1
        for cx, cy, _r, big_r in self._disks:
            vx, vy = px - cx, py - cy
            d = math.hypot(vx, vy)
            slack = gamma * (d - big_r)
            if slack > reach:  # cannot become active for any |D| <= 2 |delta|
                continue
            if d == 0.0:
                vx, vy, d = 1.0, 0.0, 1.0
            hard.append((vx / d, vy / d, -slack))
        soft: list[tuple[float, float, float]] = []
        if self.keep_inside:
            cbx, cby = self.workspace.center
            vx, vy = px - cbx, py - cby
            d = math.hypot(vx, vy)
            rin = float(self.workspace.radius) - max(float(self.margin), _MIN_MARGIN)
            slack = gamma * (rin - d)
            if slack <= reach and d > 0:
                soft.append((-vx / d, -vy / d, -slack))
        if not hard and not soft:
            return (dx, dy), False
        sol = _project(dx, dy, hard + soft)
        if sol is None and soft:
            sol = _project(dx, dy, hard)
        if sol is None:  # only possible when starting inside a margin band: relax to b <= 0
            sol = _project(dx, dy, [(ax, ay, min(b, 0.0)) for ax, ay, b in hard])
        assert sol is not None  # D = 0 satisfies every relaxed constraint
        sx, sy = sol
        modified = (sx, sy) != (dx, dy)
        return (sx, sy), modified


#: Relative feasibility slack of the 2-D projection's candidate points.
_QP_RTOL = 1e-12
#: Constraint lines whose normals' determinant is below this are treated as parallel.
_PARALLEL_BELOW = 1e-12


def _project(
    dx: float, dy: float, cons: Sequence[tuple[float, float, float]]
) -> tuple[float, float] | None:
    """Euclidean projection of ``(dx, dy)`` onto ``{D : a_i . D >= b_i}`` in 2-D.

    The optimum has at most two active constraints, so it is the closest feasible point
    among the unconstrained point, the projections onto each line and the intersections of
    each pair of lines; ``None`` if none is feasible.
    """
    tol = _QP_RTOL

    def feasible(x: float, y: float) -> bool:
        return all(ax * x + ay * y >= b - tol * (1.0 + abs(b)) for ax, ay, b in cons)

    if feasible(dx, dy):
        return dx, dy
    best: tuple[float, float] | None = None
    best_d = math.inf
    cands: list[tuple[float, float]] = []
    for ax, ay, b in cons:
        viol = b - (ax * dx + ay * dy)
        if viol > 0:
            cands.append((dx + viol * ax, dy + viol * ay))
    for i in range(len(cons)):
        a1x, a1y, b1 = cons[i]
        for j in range(i + 1, len(cons)):
            a2x, a2y, b2 = cons[j]
            det = a1x * a2y - a1y * a2x
            if abs(det) < _PARALLEL_BELOW:
                continue
            cands.append(((b1 * a2y - a1y * b2) / det, (a1x * b2 - b1 * a2x) / det))
    for x, y in cands:
        if feasible(x, y):
            dd = (x - dx) ** 2 + (y - dy) ** 2
            if dd < best_d:
                best, best_d = (x, y), dd
    if best is None:
        return None
    # make the active constraints hold exactly despite rounding (nudge along their normals)
    x, y = best
    for ax, ay, b in cons:
        v = b - (ax * x + ay * y)
        if v > 0:
            x, y = x + v * ax, y + v * ay
    return x, y


def inflate_for_follower(
    workspace: Workspace,
    forbidden: Sequence[int],
    offset: Sequence[float],
    *,
    margin: float = defaults.SAFETY_MARGIN,
    position: Sequence[float] | None = None,
    keep: Sequence[int] = (),
) -> Workspace:
    """The leader's workspace with the follower's forbidden regions inflated (prevention).

    Each region in ``forbidden`` (except those in ``keep``, e.g. the leader's goal) gets
    radius ``r + min(||offset|| + margin, room)``, where ``room`` is 90 % of what keeps the
    layout valid for [24] (inside ``pi_B``, disjoint from every other, already inflated,
    region) and keeps ``position`` (the leader at ``t_0^f``) outside it. A leader navigating
    by Eq. (12) in the result keeps its follower's slot ``p_i - c_ij`` out of the forbidden
    regions once ``||e_ij|| < margin``. Use it with a ``NavigationField`` built on the
    returned workspace; the geometry of the real regions is unchanged for everything else.

    Parameters
    ----------
    workspace
        The real workspace.
    forbidden
        The follower's forbidden region indices.
    offset
        ``c_ij``.
    margin
        Extra clearance (m).
    position
        The leader's position when the field is built, or ``None``.
    keep
        Indices never inflated.

    Returns
    -------
    Workspace
        Same names, order and centres; some radii larger.
    """
    c = workspace.centers
    r = workspace.radii.astype(float).copy()
    want = math.hypot(float(offset[0]), float(offset[1])) + float(margin)
    cb = np.asarray(workspace.center, dtype=float)
    keep_set = {int(i) for i in keep}
    for o in sorted({int(i) for i in forbidden}):
        if o in keep_set:
            continue
        room = float(workspace.radius) - float(np.linalg.norm(c[o] - cb)) - r[o]
        others = [j for j in range(len(r)) if j != o]
        if others:
            gaps = np.linalg.norm(c[others] - c[o], axis=1) - r[others] - r[o]
            room = min(room, float(np.min(gaps)))
        if position is not None:
            room = min(room, float(np.linalg.norm(np.asarray(position, dtype=float) - c[o])) - r[o])
        extra = min(want, 0.9 * room)
        if extra > 0:
            r[o] += extra
    regions = tuple(
        Region(reg.name, reg.center, float(r[i])) for i, reg in enumerate(workspace.regions)
    )
    return Workspace(workspace.center, workspace.radius, regions)
