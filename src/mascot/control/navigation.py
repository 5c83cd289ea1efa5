"""Navigation functions of Rimon and Koditschek: Eq. (10)-(12), the law (11) and Lemma 1.

The navigation function of Eq. (10) for a goal region ``pi_g = B(c_g, r_g)`` is

    Phi(p) = gamma / (gamma^k + beta)^(1/k),
    gamma  = ||p - c_g||^2,
    beta   = beta_B * prod_{j in avoid} beta_j,
    beta_B = r_B^2 - ||p - c_B||^2,   beta_j = ||p - c_j||^2 - r_j^2.

Its gradient factors exactly as

    grad Phi = (gamma^k + beta)^(-1 - 1/k) * beta * w(p),
    w(p)     = grad gamma - (gamma / k) * grad(log beta),

so on the free space (``beta > 0``) ``-grad Phi`` and ``-w`` point the same way. The
prefactor vanishes quickly with k (about 1e-7 at k = 8 in the case-study geometry, an IEEE
underflow to 0 beyond k ~ 300), whereas ``w`` is a plain sum of O(1) terms: the controller
uses ``w`` for the direction and never the raw gradient. ``grad(log beta)`` is a sum over
regions, so no product of up to M factors is ever formed (it over- or underflows at
M = 100).

Public API
----------
NavigationField(workspace, goal, avoid, k)
    ``phi(p)``, ``gradient(p)`` (analytic, log-space), ``direction(p)`` (unit vector of
    ``-grad Phi``), ``clearance(p)``, ``is_free(p)``.
avoid_set(workspace, goal, start_region=None, *, formation_leader=False)
    The regions to avoid in Eq. (10) / Eq. (12).
nav_velocity(field, p, speed, slow_radius, *, dt=None, step_fraction=0.5)
    The law (11) with the speed profile documented below (Lemma 1: ``||u|| <= speed``).
nav_command(field, p, speed, slow_radius, *, dt=None, step_fraction=0.5)
    The same law as a ``(u, clearance)`` pair of floats, for the control period's hot path.
check_law_parameters(speed, slow_radius, dt, step_fraction), law11(...)
    The law's parameter checks, and the law without them (a flow checks once, then
    evaluates every period).

The validity conditions of [24] (regions strictly inside pi_B, pairwise disjoint) hold by
construction of :class:`~mascot.workspace.Workspace`, which checks them once. The rule for
``k = "auto"`` and the search for spurious minima live in :mod:`mascot.control.k_rule`.

Everything here is pure and deterministic: no clock, no globals, no randomness.

References
----------
Paper Section IV-A1, Eq. (10)-(12), Lemma 1; E. Rimon and D. E. Koditschek, "Exact robot
navigation using artificial potential functions", IEEE T-RA 8(5), 1992 (the paper's [24]).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..workspace import Workspace

__all__ = [
    "NavigationField",
    "avoid_set",
    "nav_velocity",
    "nav_command",
    "check_law_parameters",
    "law11",
    "STEP_FRACTION",
]


def avoid_set(
    workspace: Workspace,
    goal: int,
    start_region: int | None = None,
    *,
    formation_leader: bool = False,
) -> tuple[int, ...]:
    """The regions a navigation field must avoid, Eq. (10) or Eq. (12).

    Eq. (10): every region but the start region ``pi_s`` and the goal ``pi_g``
    (``j != s, g``). Eq. (12), the formation leader at the request time ``t_0^f``: if the
    leader lies inside a region ``pi_s`` then as Eq. (10), otherwise every region but the
    goal (``beta_g``). Both are "every region but the goal and the region the agent is in
    when the field is built", so the two cases differ only in what the caller passes:

    * a plain navigation leg (Eq. (10)): ``start_region`` = the region the leg starts from
      (the region just reached; ``None`` when the leg starts in free space, e.g. at t = 0
      outside every region or after a formation release in free space);
    * a formation leader (Eq. (12), ``formation_leader=True``): ``start_region`` =
      ``workspace.region_at(p_i(t_0^f))``, i.e. ``None`` unless the leader is inside a region
      at the request time.

    Parameters
    ----------
    workspace
        The workspace.
    goal
        Index of the goal region ``pi_g``.
    start_region
        Index of ``pi_s`` or ``None``.
    formation_leader
        Cite Eq. (12) instead of Eq. (10); the rule is the same (see above).

    Returns
    -------
    tuple of int
        Region indices in increasing order, never containing ``goal`` or ``start_region``.
    """
    m = len(workspace.regions)
    _check_index(goal, m, "goal")
    if start_region is not None:
        _check_index(start_region, m, "start_region")
    del formation_leader  # same rule; kept so call sites say which equation they use
    return tuple(j for j in range(m) if j != goal and j != start_region)


def _check_index(i: int, m: int, what: str) -> None:
    if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= int(i) < m:
        raise ValueError(f"`{what}` must be a region index in [0, {m}), got {i!r}")


# --------------------------------------------------------------------------- the field

STEP_FRACTION = 0.5
"""The share of the clearance one step of the law (11) may use by default (see
:func:`nav_velocity`)."""

#: Up to this many avoided disks, the field is evaluated with plain floats (see ``_w``).
_SMALL_AVOID = 40


@dataclass(frozen=True)
class NavigationField:
    """The navigation function ``Phi`` of Eq. (10) (or ``Phi^f`` of Eq. (12)).

    Parameters
    ----------
    workspace
        The workspace (valid by construction, see :mod:`mascot.workspace`).
    goal
        Index of the goal region ``pi_g``.
    avoid
        Indices of the regions in ``beta`` (see :func:`avoid_set`); must not contain ``goal``.
    k
        The exponent ``k > 1`` of Eq. (10) (:func:`mascot.control.k_rule.choose_k` gives one).

    Notes
    -----
    All methods take a point ``p`` of shape ``(2,)``. ``phi`` and ``gradient`` are defined
    on the free space ``F = {p : beta(p) > 0}`` (inside ``pi_B``, outside every avoided
    region); ``direction`` and :func:`nav_velocity` raise ``ValueError`` outside ``F``
    rather than return NaN.
    """

    workspace: Workspace
    goal: int
    avoid: tuple[int, ...]
    k: float
    _cg: np.ndarray = field(init=False, repr=False, compare=False)
    _ca: np.ndarray = field(init=False, repr=False, compare=False)
    _ra2: np.ndarray = field(init=False, repr=False, compare=False)
    _ra: np.ndarray = field(init=False, repr=False, compare=False)
    _geo: tuple[float, float, float, float, float] = field(init=False, repr=False, compare=False)
    _small: tuple[tuple[float, float, float, float], ...] | None = field(
        init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        ws = self.workspace
        m = len(ws.regions)
        _check_index(self.goal, m, "goal")
        avoid = tuple(int(a) for a in self.avoid)
        for a in avoid:
            _check_index(a, m, "avoid")
        if len(set(avoid)) != len(avoid):
            raise ValueError(f"`avoid` has duplicates: {avoid}")
        if int(self.goal) in avoid:
            raise ValueError(f"`avoid` must not contain the goal region {self.goal}")
        k = float(self.k)
        if not (math.isfinite(k) and k > 1.0):
            raise ValueError(f"`k` must be finite and > 1 (Eq. (10)), got {self.k!r}")
        object.__setattr__(self, "goal", int(self.goal))
        object.__setattr__(self, "avoid", avoid)
        object.__setattr__(self, "k", k)
        idx = np.array(avoid, dtype=int)
        ca = ws.centers[idx].reshape(-1, 2).copy()
        ra = ws.radii[idx].copy()
        for arr in (ca, ra):
            arr.flags.writeable = False
        cg = ws.centers[self.goal].copy()
        cg.flags.writeable = False
        object.__setattr__(self, "_cg", cg)
        object.__setattr__(self, "_ca", ca)
        object.__setattr__(self, "_ra", ra)
        ra2 = ra * ra
        ra2.flags.writeable = False
        object.__setattr__(self, "_ra2", ra2)
        cb = ws.center
        geo = (float(cg[0]), float(cg[1]), float(cb[0]), float(cb[1]), float(ws.radius))
        object.__setattr__(self, "_geo", geo)
        small = None
        if 0 < len(avoid) <= _SMALL_AVOID:
            small = tuple(
                (float(c[0]), float(c[1]), float(r), float(r2))
                for c, r, r2 in zip(ca, ra, ra2, strict=True)
            )
        object.__setattr__(self, "_small", small)

    # ------------------------------------------------------------------ pieces

    def _w(
        self, p: Sequence[float], need_log: bool = True
    ) -> tuple[float, float, float, float, float]:
        """``(w_x, w_y, gamma, log beta, clearance)``; ``clearance <= 0`` outside F.

        ``w = grad gamma - (gamma / k) grad(log beta)``, the well-scaled factor of
        ``grad Phi`` (module docstring). Not meaningful where ``clearance <= 0``;
        ``log beta`` is NaN unless ``need_log``.
        """
        px, py = float(p[0]), float(p[1])
        cgx, cgy, cbx, cby, rb = self._geo
        gx, gy = px - cgx, py - cgy
        gamma = gx * gx + gy * gy
        bx, by = px - cbx, py - cby
        dist_b = math.sqrt(bx * bx + by * by)
        beta_b = rb * rb - dist_b * dist_b
        clear = rb - dist_b
        lx = ly = 0.0
        log_beta = math.nan
        if beta_b > 0:
            lx, ly = -2.0 * bx / beta_b, -2.0 * by / beta_b
            if need_log:
                log_beta = math.log(beta_b)
        small = self._small
        if small is not None:
            # few avoided disks (every control period): plain floats beat numpy's
            # per-call overhead; same operations in the same order as the array branch.
            # One pass: the terms of grad(log beta) are summed before the clearance is
            # known and kept only when it is positive (outside F they are not meaningful).
            cl = math.inf
            sx = sy = 0.0
            sqrt = math.sqrt
            try:
                for cx, cy, ra, ra2 in small:
                    dx, dy = px - cx, py - cy
                    dd = dx * dx + dy * dy
                    c = sqrt(dd) - ra
                    if c < cl:  # min(cl, c), without the call
                        cl = c
                    c = 2.0 / (dd - ra2)
                    sx += c * dx
                    sy += c * dy
            except ZeroDivisionError:
                # p on an avoided disk's boundary (bj = 0, so clearance <= 0): only the
                # clearance is meaningful there
                cl = math.inf
                for cx, cy, ra, _ in small:
                    dx, dy = px - cx, py - cy
                    cl = min(cl, math.sqrt(dx * dx + dy * dy) - ra)
            clear = min(clear, cl)
            if clear > 0:
                lx += sx
                ly += sy
                if need_log:  # the value of Phi (not asked every period): beta_j again
                    log_beta += sum(
                        math.log((px - cx) * (px - cx) + (py - cy) * (py - cy) - ra2)
                        for cx, cy, _, ra2 in small
                    )
        elif self._ra.size:
            d = np.array((px, py)) - self._ca
            dd = np.einsum("ij,ij->i", d, d)
            bj = dd - self._ra2
            cl = float(np.min(np.sqrt(dd) - self._ra))
            clear = min(clear, cl)
            if clear > 0:
                sx, sy = (2.0 / bj) @ d
                lx += float(sx)
                ly += float(sy)
                if need_log:
                    log_beta += float(np.sum(np.log(bj)))
        kinv = gamma / self.k
        return 2.0 * gx - kinv * lx, 2.0 * gy - kinv * ly, gamma, log_beta, clear

    def _clearance(self, p: Sequence[float]) -> float:
        """The clearance of :meth:`_w` alone, with the same operations (the same value),
        without the terms of ``w``: :meth:`is_free` is asked every period a leader checks
        its Eq. (12) field."""
        small = self._small
        if small is None:
            return self._w(p, need_log=False)[4]
        px, py = float(p[0]), float(p[1])
        _, _, cbx, cby, rb = self._geo
        bx, by = px - cbx, py - cby
        clear = rb - math.sqrt(bx * bx + by * by)
        cl = math.inf
        for cx, cy, ra, _ in small:
            dx, dy = px - cx, py - cy
            c = math.sqrt(dx * dx + dy * dy) - ra
            if c < cl:
                cl = c
        return min(clear, cl)

    def _require_free(self, p: Sequence[float], clear: float) -> None:
        if not clear > 0:
            ws = self.workspace
            where = ws.region_at(p)
            if not ws.inside(p):
                why = "outside the workspace disk pi_B"
            elif where is not None and where in self.avoid:
                why = f"inside region {ws.names[where]}, which this field avoids"
            else:
                why = "on the boundary of the free space"
            raise ValueError(
                f"p = ({float(p[0]):.6g}, {float(p[1]):.6g}) is {why}: the navigation function "
                f"to {ws.names[self.goal]} (Eq. (10)) is undefined there"
            )

    # ------------------------------------------------------------------ public

    def clearance(self, p: Sequence[float]) -> float:
        """Distance from ``p`` to the boundary of the free space (negative outside it).

        The minimum of ``r_B - ||p - c_B||`` and ``||p - c_j|| - r_j`` over avoided ``j``.

        Parameters
        ----------
        p
            The position ``(x, y)`` (m).
        """
        return self._clearance(p)

    def is_free(self, p: Sequence[float]) -> bool:
        """True when ``p`` lies in the free space ``pi_B minus Pi_avoid`` (``beta > 0``).

        Parameters
        ----------
        p
            The position ``(x, y)`` (m).
        """
        return self._clearance(p) > 0

    def log_beta(self, p: Sequence[float]) -> float:
        """``log beta(p)`` on the free space (``-inf`` outside it), Eq. (10).

        Parameters
        ----------
        p
            The position ``(x, y)`` (m).
        """
        w = self._w(p)
        return w[3] if w[4] > 0 else -math.inf

    def phi(self, p: Sequence[float]) -> float:
        """The navigation function ``Phi(p) in [0, 1)`` of Eq. (10), on the free space.

        Computed as ``(1 + beta / gamma^k)^(-1/k)`` in log space, so it neither overflows
        for large k nor loses the goal's neighbourhood to rounding.

        Parameters
        ----------
        p
            The position ``(x, y)`` (m).

        Raises
        ------
        ValueError
            If ``p`` is outside the free space.
        """
        _, _, gamma, log_beta, clear = self._w(p)
        self._require_free(p, clear)
        if gamma == 0.0:
            return 0.0
        lr = log_beta - self.k * math.log(gamma)  # log(beta / gamma^k)
        return math.exp(-float(np.logaddexp(0.0, lr)) / self.k)

    def gradient(self, p: Sequence[float]) -> np.ndarray:
        """The analytic gradient ``grad Phi(p)`` of Eq. (10).

        ``grad Phi = (gamma^k + beta)^(-1-1/k) * beta * w`` with the scalar prefactor
        evaluated in log space. For large k it is tiny (and underflows to exactly 0 beyond
        about k = 300 in the case study); use :meth:`direction` for control.

        Parameters
        ----------
        p
            The position ``(x, y)`` (m).

        Raises
        ------
        ValueError
            If ``p`` is outside the free space.
        """
        wx, wy, gamma, log_beta, clear = self._w(p)
        self._require_free(p, clear)
        if wx == 0.0 and wy == 0.0:
            return np.zeros(2)
        lg = self.k * math.log(gamma) if gamma > 0 else -math.inf
        log_s = float(np.logaddexp(lg, log_beta))
        coef = math.exp(-(1.0 + 1.0 / self.k) * log_s + log_beta)
        return np.array([coef * wx, coef * wy])

    def direction(self, p: Sequence[float]) -> np.ndarray:
        """Unit vector of ``-grad Phi(p)`` (Eq. (11)), computed from ``-w``.

        ``w = grad gamma - (gamma/k) grad(log beta)`` is parallel to
        ``beta grad gamma - (gamma/k) grad beta`` and to ``grad Phi``; it does not underflow.
        Returns ``(0, 0)`` at a critical point (the goal centre, or exactly on a saddle:
        a set of measure zero, [24]).

        Parameters
        ----------
        p
            The position ``(x, y)`` (m).

        Raises
        ------
        ValueError
            If ``p`` is outside the free space.
        """
        dx, dy, _ = self._direction_clearance(p)
        return np.array([dx, dy])

    def _direction_clearance(self, p: Sequence[float]) -> tuple[float, float, float]:
        """:meth:`direction` as floats, with the clearance: the navigation law's step."""
        wx, wy, _, _, clear = self._w(p, need_log=False)
        if not clear > 0:
            self._require_free(p, clear)
        n = math.hypot(wx, wy)
        if n == 0.0:
            return 0.0, 0.0, clear
        return -wx / n, -wy / n, clear


def _w_jac_batch(
    f: NavigationField, pts: np.ndarray, *, jacobian: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised ``w`` (n, 2), ``Dw`` (n, 2, 2) and clearance (n,) at points ``pts`` (n, 2)."""
    cb = np.asarray(f.workspace.center, dtype=float)
    rb = float(f.workspace.radius)
    g = pts - f._cg  # (n, 2)
    gamma = np.sum(g * g, axis=1)
    b = pts - cb
    db2 = np.sum(b * b, axis=1)
    beta_b = rb * rb - db2
    clear = rb - np.sqrt(db2)
    with np.errstate(divide="ignore", invalid="ignore"):
        lvec = -2.0 * b / beta_b[:, None]
        d = pts[:, None, :] - f._ca[None, :, :]  # (n, m, 2)
        dd = np.sum(d * d, axis=2)
        bj = dd - f._ra2[None, :]
        if f._ra.size:
            clear = np.minimum(clear, np.min(np.sqrt(dd) - f._ra[None, :], axis=1))
        lvec = lvec + np.sum(2.0 * d / bj[:, :, None], axis=1)
        w = 2.0 * g - (gamma / f.k)[:, None] * lvec
        if not jacobian:
            return w, np.empty((0, 2, 2)), clear
        eye = np.eye(2)
        # D(grad log beta) = -2I/beta_B - 4 b b^T/beta_B^2 + sum_j (2I/b_j - 4 d d^T / b_j^2)
        dl = (-2.0 / beta_b)[:, None, None] * eye - 4.0 * np.einsum("ni,nj->nij", b, b) / (
            beta_b**2
        )[:, None, None]
        dl = dl + np.sum(2.0 / bj, axis=1)[:, None, None] * eye
        dl = dl - 4.0 * np.einsum("nmi,nmj,nm->nij", d, d, 1.0 / bj**2)
        # Dw = 2I - (1/k) (lvec (grad gamma)^T + gamma DL), grad gamma = 2 g
        jac = 2.0 * eye - (1.0 / f.k) * (
            np.einsum("ni,nj->nij", lvec, 2.0 * g) + gamma[:, None, None] * dl
        )
    return w, jac, clear


# --------------------------------------------------------------------------- the law


def nav_velocity(
    field: NavigationField,
    p: Sequence[float],
    speed: float,
    slow_radius: float,
    *,
    dt: float | None = None,
    step_fraction: float = STEP_FRACTION,
) -> np.ndarray:
    """The navigation law (11) with a direction-preserving speed profile.

    ``u = v(p) * d(p)`` where ``d`` is the unit vector of ``-grad Phi``
    (:meth:`NavigationField.direction`) and

        v(p) = min( speed,
                    speed * ||p - c_g|| / slow_radius,        # linear slow-down at the goal
                    step_fraction * clearance(p) / dt )       # only when dt is given

    The first two terms are the speed cap and the slow-down within ``slow_radius`` of the
    goal centre: the agent enters ``pi_g`` in finite time (it moves at least at speed
    ``speed * r_g / slow_radius`` until it is inside the goal disk). The third term is the
    discrete-time guard: with ``p += dt * u`` a step is at most ``step_fraction`` (< 1)
    of the distance to the nearest avoided disk or to the workspace boundary, so a step
    can never cross into an avoided region or out of ``pi_B`` whatever k is (it is active
    only within ``dt * speed / step_fraction`` = 2 cm of an obstacle at the defaults).
    None of the terms changes the direction of (11), so the paths are those of [24].

    Parameters
    ----------
    field
        The navigation field (goal and regions to avoid).
    p
        Position, shape ``(2,)``, in the free space.
    speed
        Speed cap (m/s), ``controller.speed``.
    slow_radius
        Slow-down radius (m), ``controller.slow_radius``.
    dt
        The control period with which the caller integrates ``p += dt * u``; pass it
        (``controller.dt``) to get the discrete-time guarantee.
    step_fraction
        Fraction of the clearance one step may use, in ``(0, 1)``.

    Returns
    -------
    numpy.ndarray
        ``u``, shape ``(2,)``, with ``||u|| <= speed`` (Lemma 1).

    Raises
    ------
    ValueError
        If ``p`` is outside the free space of ``field`` or a parameter is invalid.
    """
    ux, uy, _ = nav_command(field, p, speed, slow_radius, dt=dt, step_fraction=step_fraction)
    return np.array([ux, uy])


def nav_command(
    field: NavigationField,
    p: Sequence[float],
    speed: float,
    slow_radius: float,
    *,
    dt: float | None = None,
    step_fraction: float = STEP_FRACTION,
) -> tuple[float, float, float]:
    """:func:`nav_velocity` as plain floats, with the clearance it used.

    The agent calls this every control period: it saves the array round trip and a second
    evaluation of the field when the leader's rate limit needs the clearance again.

    Parameters
    ----------
    field, p, speed, slow_radius, dt, step_fraction
        As for :func:`nav_velocity`.

    Returns
    -------
    tuple
        ``(u_x, u_y, clearance)``: the law (11) at ``p`` and ``p``'s distance to the
        boundary of the free space.

    Raises
    ------
    ValueError
        If ``p`` is outside the free space of ``field`` or a parameter is invalid.
    """
    check_law_parameters(speed, slow_radius, dt, step_fraction)
    return law11(field, p, speed, slow_radius, dt, step_fraction)


def check_law_parameters(
    speed: float, slow_radius: float, dt: float | None, step_fraction: float = STEP_FRACTION
) -> None:
    """Raise ``ValueError`` unless the parameters of :func:`nav_velocity` are valid.

    Parameters
    ----------
    speed, slow_radius, dt, step_fraction
        As for :func:`nav_velocity`.
    """
    if not (speed > 0 and math.isfinite(speed)):
        raise ValueError(f"`speed` must be finite and > 0, got {speed!r}")
    if not (slow_radius > 0 and math.isfinite(slow_radius)):
        raise ValueError(f"`slow_radius` must be finite and > 0, got {slow_radius!r}")
    if not 0 < step_fraction < 1:
        raise ValueError(f"`step_fraction` must be in (0, 1), got {step_fraction!r}")
    if dt is not None and not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"`dt` must be finite and > 0, got {dt!r}")


def law11(
    field: NavigationField,
    p: Sequence[float],
    speed: float,
    slow_radius: float,
    dt: float | None,
    step_fraction: float,
) -> tuple[float, float, float]:
    """The navigation law (11) as :func:`nav_command` computes it, for parameters that
    :func:`check_law_parameters` accepted: a flow that checks them once calls this every
    period.

    Parameters
    ----------
    field, p, speed, slow_radius, dt, step_fraction
        As for :func:`nav_velocity`.

    Returns
    -------
    tuple
        As :func:`nav_command`.

    Raises
    ------
    ValueError
        If ``p`` is outside the free space of ``field``.
    """
    dx, dy, clear = field._direction_clearance(p)
    cgx, cgy = field._geo[0], field._geo[1]
    dist = math.hypot(float(p[0]) - cgx, float(p[1]) - cgy)
    v = min(speed, speed * dist / slow_radius)
    if dt is not None:
        v = min(v, step_fraction * clear / dt)
    return v * dx, v * dy, clear
