"""The rule for ``k = "auto"``: the "sufficiently large k" of Section IV-A1, measured.

Eq. (10) is a navigation function (one minimum, at the goal) only for k large enough
([24], Section IV-A1). The analytic bounds of [24] are valid but orders of magnitude
larger than needed, so :func:`choose_k` searches the actual layout instead: for every goal
(and start) the field of Eq. (10) is searched for spurious minima
(:func:`spurious_minima`) along a ladder of k values (:data:`K_LADDER`).

:func:`choose_k` samples the workspace once and computes the parts of ``psi`` that do not
depend on k once per goal and per region (:class:`_Terms`), with the same floating-point
operations as the direct formula, so the ladder search gives the same k to the bit.

Everything here is pure and deterministic: no clock, no globals, no randomness.

References
----------
Paper Section IV-A1, Eq. (10); E. Rimon and D. E. Koditschek, "Exact robot navigation
using artificial potential functions", IEEE T-RA 8(5), 1992 (the paper's [24]);
docs/control.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..workspace import Workspace
from .navigation import NavigationField, _w_jac_batch, avoid_set

__all__ = ["choose_k", "spurious_minima", "K_LADDER"]

#: Candidate values of k tried, in order, by :func:`choose_k`.
K_LADDER: tuple[float, ...] = (
    2.0,
    3.0,
    4.0,
    5.0,
    6.0,
    8.0,
    10.0,
    12.0,
    16.0,
    20.0,
    24.0,
    32.0,
    48.0,
    64.0,
    96.0,
    128.0,
    192.0,
    256.0,
    384.0,
    512.0,
)


_NEWTON_ITERS = 40
_NEWTON_TRUST = 0.8

# Phi = (1 + exp(psi))^(-1/k) with psi = log(beta) - k log(gamma), so Phi is a decreasing
# function of psi and the local minima of Phi on the free space are exactly the local maxima
# of psi (psi -> -inf on the boundary of the free space, +inf at the goal centre).
# grad psi = -(k / gamma) w, so the critical points are the zeros of w as well.


@dataclass(frozen=True)
class _Samples:
    """Sample points of a workspace for the search of spurious minima.

    Polar rings around every region (radial offsets geometric from 1e-5 r_B, so narrow
    channels between a region and the boundary or another region are resolved) and a
    Cartesian grid of the workspace disk. ``log_all`` is ``log beta_B + sum_j log|beta_j|``
    at every point; ``inside`` the region containing the point (-1 for none, -2 outside
    pi_B).
    """

    polar: np.ndarray  # (M, R, A, 2)
    grid: np.ndarray  # (G, G, 2)
    log_polar: np.ndarray  # (M, R, A)
    log_grid: np.ndarray  # (G, G)
    in_polar: np.ndarray
    in_grid: np.ndarray


def _samples(ws: Workspace, rings: int = 32, angles: int = 96, grid: int = 160) -> _Samples:
    c, r = ws.centers, ws.radii
    rb = float(ws.radius)
    cb = np.asarray(ws.center, dtype=float)
    off = np.geomspace(1e-5 * rb, 0.4 * rb, rings)
    th = np.linspace(0.0, 2 * np.pi, angles, endpoint=False)
    rad = r[:, None] + off[None, :]  # (M, R)
    polar = (
        c[:, None, None, :]
        + rad[:, :, None, None] * np.stack([np.cos(th), np.sin(th)], axis=1)[None, None, :, :]
    )
    xs = np.linspace(cb[0] - rb, cb[0] + rb, grid)
    ys = np.linspace(cb[1] - rb, cb[1] + rb, grid)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    cart = np.stack([gx, gy], axis=2)

    def logs(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        flat = pts.reshape(-1, 2)
        out = np.empty(flat.shape[0])
        ins = np.full(flat.shape[0], -1, dtype=int)
        for a in range(0, flat.shape[0], 8192):
            q = flat[a : a + 8192]
            bb = rb * rb - np.sum((q - cb) ** 2, axis=1)
            dd = np.sum((q[:, None, :] - c[None, :, :]) ** 2, axis=2) - (r * r)[None, :]
            with np.errstate(divide="ignore"):
                out[a : a + 8192] = np.log(np.abs(bb)) + np.sum(np.log(np.abs(dd)), axis=1)
            neg = dd <= 0
            blk = np.where(neg.any(axis=1), np.argmax(neg, axis=1), -1)
            blk[bb <= 0] = -2
            ins[a : a + 8192] = blk
        return out.reshape(pts.shape[:-1]), ins.reshape(pts.shape[:-1])

    lp, ip = logs(polar)
    lg, ig = logs(cart)
    return _Samples(polar, cart, lp, lg, ip, ig)


def _local_max_mask(psi: np.ndarray, periodic_last: bool, finite: np.ndarray) -> np.ndarray:
    """Points not lower than any of their (up to) 8 neighbours; -inf marks non-free points.

    The neighbourhood is over the last two axes; the last one wraps around when
    ``periodic_last`` (the angles of a polar ring). A finite point is a local maximum when
    it is not lower than the maximum of its 3 x 3 neighbourhood (itself included), taken as
    a separable maximum filter: comparisons only, so the mask is exact. ``finite`` is
    ``isfinite(psi)``, which the caller has already.
    """
    rows = psi.copy()  # max over the rows i-1, i, i+1 (axis -2); missing rows count as -inf
    np.maximum(rows[..., 1:, :], psi[..., :-1, :], out=rows[..., 1:, :])
    np.maximum(rows[..., :-1, :], psi[..., 1:, :], out=rows[..., :-1, :])
    nb = rows.copy()  # then over the columns j-1, j, j+1 (axis -1)
    np.maximum(nb[..., 1:], rows[..., :-1], out=nb[..., 1:])
    np.maximum(nb[..., :-1], rows[..., 1:], out=nb[..., :-1])
    if periodic_last:
        np.maximum(nb[..., 0], rows[..., -1], out=nb[..., 0])
        np.maximum(nb[..., -1], rows[..., 0], out=nb[..., -1])
    return finite & (psi >= nb)


_LINE_SEARCH_TRIALS = 10


def _line_search(
    field: NavigationField,
    xa: np.ndarray,
    na: np.ndarray,
    step: np.ndarray,
    alpha: np.ndarray,
    todo: np.ndarray,
) -> np.ndarray:
    """Backtracking on ``||w||`` for the rows ``todo`` of ``xa``: the first of the step
    lengths ``alpha, alpha / 2, ..., alpha / 2^9`` that stays in the free space and decreases
    ``||w||`` enough (Armijo, ``1e-4``) is taken. ``xa`` and ``na`` are updated in place for
    the rows that move; returns the rows that found no step.

    The full step is tried first for every row; the rows that reject it then try all nine
    shorter steps in one evaluation of ``w``. Every row's trial points and tests are the same
    floating-point operations as trying the steps one by one (``w`` is evaluated row by row,
    and halving is repeated, not raised to a power), so the result is the same.

    Parameters
    ----------
    field
        The navigation field.
    xa
        Current points (n, 2); updated in place.
    na
        ``||w||`` at ``xa`` (n,); updated in place.
    step
        Newton steps (n, 2).
    alpha
        Initial step lengths (n,) (the trust region applied).
    todo
        Rows to search (n,) bool.
    """
    pending = todo.copy()
    pi = np.nonzero(pending)[0]
    if pi.size == 0:
        return pending
    trial = xa[pi] + step[pi] * alpha[pi, None]
    tw, _, tcl = _w_jac_batch(field, trial, jacobian=False)
    tn = np.linalg.norm(tw, axis=1)
    ok = (tcl > 0) & np.isfinite(tn) & (tn <= (1 - 1e-4 * alpha[pi]) * na[pi])
    acc = pi[ok]
    xa[acc] = trial[ok]
    na[acc] = tn[ok]
    pending[acc] = False
    ri = pi[~ok]
    if ri.size == 0:
        return pending
    halves = [alpha[ri] * 0.5]
    for _ in range(_LINE_SEARCH_TRIALS - 2):
        halves.append(halves[-1] * 0.5)
    al = np.stack(halves, axis=1)  # (r, 9): alpha / 2, ..., alpha / 2^9
    trial = (xa[ri][:, None, :] + step[ri][:, None, :] * al[:, :, None]).reshape(-1, 2)
    tw, _, tcl = _w_jac_batch(field, trial, jacobian=False)
    tn = np.linalg.norm(tw, axis=1).reshape(al.shape)
    tcl = tcl.reshape(al.shape)
    ok2 = (tcl > 0) & np.isfinite(tn) & (tn <= (1 - 1e-4 * al) * na[ri][:, None])
    hit = ok2.any(axis=1)
    first = np.argmax(ok2, axis=1)
    rows = np.nonzero(hit)[0]
    acc = ri[rows]
    xa[acc] = trial.reshape(*al.shape, 2)[rows, first[rows]]
    na[acc] = tn[rows, first[rows]]
    pending[acc] = False
    return pending


def _newton_critical(field: NavigationField, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Newton's method on ``w = 0`` from the rows of ``x``, with a backtracking line search on
    ``||w||`` and a trust region of ``0.8 * clearance``; returns points and a converged mask."""
    x = x.copy()
    size = 2.0 * np.sqrt(np.sum((x - field._cg) ** 2, axis=1))
    wx, _, cl = _w_jac_batch(field, x, jacobian=False)
    nw = np.linalg.norm(wx, axis=1)
    conv = (cl > 0) & np.isfinite(nw) & (nw <= 1e-8 * (1 + size))
    active = (cl > 0) & np.isfinite(nw) & ~conv
    for _ in range(_NEWTON_ITERS):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        xa = x[idx]
        wa, ja, ca = _w_jac_batch(field, xa)
        na = np.linalg.norm(wa, axis=1)
        det = ja[:, 0, 0] * ja[:, 1, 1] - ja[:, 0, 1] * ja[:, 1, 0]
        good = np.isfinite(det) & (det != 0)
        sd = np.where(good, det, 1.0)
        step = -np.stack(
            [
                (ja[:, 1, 1] * wa[:, 0] - ja[:, 0, 1] * wa[:, 1]) / sd,
                (-ja[:, 1, 0] * wa[:, 0] + ja[:, 0, 0] * wa[:, 1]) / sd,
            ],
            axis=1,
        )
        ln = np.linalg.norm(step, axis=1)
        cap = _NEWTON_TRUST * ca
        alpha = np.where(ln > cap, cap / np.where(ln > 0, ln, 1.0), 1.0)
        pending = _line_search(field, xa, na, step, alpha, good)
        x[idx] = xa
        moved = good & ~pending
        now_conv = moved & (na <= 1e-8 * (1 + size[idx]))
        conv[idx[now_conv]] = True
        active[idx[~moved | now_conv]] = False
    return x, conv


def _flow_reaches_goal(field: NavigationField, x: np.ndarray, steps: int = 4000) -> np.ndarray:
    """Follow the direction field (the law (11)) from the rows of ``x``; True where it
    reaches the goal disk. Steps are ``min(0.01 r_B, clearance / 2, distance to goal)``."""
    x = x.copy()
    cg = field._cg
    rg = float(field.workspace.radii[field.goal])
    rb = float(field.workspace.radius)
    done = np.sum((x - cg) ** 2, axis=1) <= rg * rg
    # a deterministic nudge off any stable manifold of a saddle, well inside the free space
    _, _, cl0 = _w_jac_batch(field, x, jacobian=False)
    x = x + (0.1 * np.minimum(np.maximum(cl0, 0.0), 1e-3 * rb))[:, None] * np.array([0.6, 0.8])
    for _ in range(steps):
        act = ~done
        if not act.any():
            break
        w, _, cl = _w_jac_batch(field, x[act], jacobian=False)
        n = np.linalg.norm(w, axis=1)
        dist = np.sqrt(np.sum((x[act] - cg) ** 2, axis=1))
        h = np.minimum(np.minimum(0.01 * rb, 0.5 * np.maximum(cl, 0.0)), dist)
        d = -w / np.where(n > 0, n, 1.0)[:, None]
        x[act] = x[act] + h[:, None] * d
        done[act] = np.sum((x[act] - cg) ** 2, axis=1) <= rg * rg
    return done


#: Memory the per-goal and per-region terms of a :class:`_Terms` may keep (bytes); beyond
#: it further terms are recomputed at every use (same values, only slower).
_TERMS_BUDGET = 128 * 2**20


class _Terms:
    """The parts of ``psi`` on the samples that do not depend on k: built once per workspace.

    ``psi = log beta - k log gamma`` on the sample points is, for goal ``g`` and the
    regions ``missing`` left out of ``beta`` besides ``g``,

        psi = A_g - k B_g - sum_{j in missing} C_j,
        A_g = log beta_all - log|gamma - r_g^2|,   B_g = log gamma,   C_j = log|beta_j|,

    where ``log beta_all`` (:class:`_Samples`) holds every region. ``A_g``, ``B_g`` and
    ``C_j`` depend only on the points, the goal and the region, so :func:`choose_k` computes
    them once per workspace instead of once per ``(goal, start, k)``; each is formed by the
    same floating-point operations, in the same order, as the direct formula, so ``psi`` is
    the same to the last bit. Also kept: the free mask ``(inside none) | (inside g)`` and
    ``gamma > r_g^2`` per goal, and ``inside j`` per region.

    The terms are memoised in this object (which the caller owns; nothing is module-level)
    up to :data:`_TERMS_BUDGET` bytes, then recomputed at every use.

    Parameters
    ----------
    workspace
        The workspace.
    samples
        Its sample points (:func:`_samples`).
    """

    def __init__(self, workspace: Workspace, samples: _Samples) -> None:
        self.workspace = workspace
        self.samples = samples
        self.sets = (
            (samples.polar, samples.log_polar, samples.in_polar, True),
            (samples.grid, samples.log_grid, samples.in_grid, False),
        )
        self._goal: dict[int, tuple[tuple[np.ndarray, ...], ...]] = {}
        self._region: dict[int, tuple[tuple[np.ndarray, np.ndarray], ...]] = {}
        self._bytes = 0

    def _keep(self, terms: tuple[tuple[np.ndarray, ...], ...]) -> bool:
        size = sum(a.nbytes for t in terms for a in t)
        if self._bytes + size > _TERMS_BUDGET:
            return False
        self._bytes += size
        return True

    def goal(self, g: int) -> tuple[tuple[np.ndarray, ...], ...]:
        """Per sample set: ``(A_g, B_g, free_g, gamma > r_g^2)``.

        Parameters
        ----------
        g
            Index of the goal region.
        """
        hit = self._goal.get(g)
        if hit is not None:
            return hit
        ws = self.workspace
        cg = ws.centers[g]
        rg = float(ws.radii[g])
        out = []
        for pts, logs, ins, _ in self.sets:
            gam = np.sum((pts - cg) ** 2, axis=-1)
            with np.errstate(divide="ignore"):
                a = logs - np.log(np.abs(gam - rg * rg))
                b = np.log(gam)
            free = (ins == -1) | (ins == g)
            out.append((a, b, free, gam > rg * rg))
        terms = tuple(out)
        if self._keep(terms):
            self._goal[g] = terms
        return terms

    def region(self, j: int) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """Per sample set: ``(C_j, inside j)``.

        Parameters
        ----------
        j
            Index of a region left out of ``beta``.
        """
        hit = self._region.get(j)
        if hit is not None:
            return hit
        ws = self.workspace
        out = []
        for pts, _, ins, _ in self.sets:
            with np.errstate(divide="ignore"):
                c = np.log(np.abs(np.sum((pts - ws.centers[j]) ** 2, axis=-1) - ws.radii[j] ** 2))
            out.append((c, ins == j))
        terms = tuple(out)
        if self._keep(terms):
            self._region[j] = terms
        return terms


def _candidate_masks(field: NavigationField, terms: _Terms) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(psi, candidates)`` per sample set (polar rings, then grid): ``psi`` on the samples
    (``-inf`` off the free space) and the mask of its discrete local maxima outside the goal.
    """
    ws = field.workspace
    g = field.goal
    avoid = set(field.avoid)
    m = len(ws.regions)
    missing = [j for j in range(m) if j != g and j not in avoid]
    goal = terms.goal(g)
    regions = [terms.region(j) for j in missing]
    out = []
    for n, (_, _, _, periodic) in enumerate(terms.sets):
        a, b, free, outside = goal[n]
        with np.errstate(divide="ignore"):
            psi = np.multiply(b, field.k)
            np.subtract(a, psi, out=psi)  # A_g - k B_g
            for reg in regions:
                np.subtract(psi, reg[n][0], out=psi)
        if regions:  # a region left out of beta is free space too
            free = free.copy()
            for reg in regions:
                free |= reg[n][1]
        live = np.isfinite(psi)
        live &= free
        np.copyto(psi, -np.inf, where=~live)
        mask = _local_max_mask(psi, periodic, live)
        mask &= outside
        if periodic:  # the first and last ring lack a full neighbourhood
            mask[:, 0, :] = False
            mask[:, -1, :] = False
        out.append((psi, mask))
    return out


def _spurious_minima(
    field: NavigationField, terms: _Terms, *, first_only: bool = False
) -> np.ndarray:
    """:func:`spurious_minima` on the samples of ``terms`` (reused across calls); with
    ``first_only`` it stops at the first minimum confirmed."""
    found = [
        pts[mask]
        for (pts, _, _, _), (_, mask) in zip(
            terms.sets, _candidate_masks(field, terms), strict=True
        )
        if mask.any()
    ]
    if not found:
        return np.zeros((0, 2))
    return _classify(field, np.concatenate(found), first_only=first_only)


def _classify(field: NavigationField, cand: np.ndarray, *, first_only: bool) -> np.ndarray:
    """Refine the candidates ``cand`` (n, 2) by Newton's method and keep the minima outside
    the goal disk, and the candidates that do not converge from which the law (11) does not
    reach the goal."""
    ws = field.workspace
    cg = field._cg
    rg = float(ws.radii[field.goal])
    x, conv = _newton_critical(field, cand)
    _, jx, _ = _w_jac_batch(field, x)
    eig = np.linalg.eigvalsh(0.5 * (jx + np.transpose(jx, (0, 2, 1))))
    in_goal = np.sum((x - cg) ** 2, axis=1) <= rg * rg
    minimum = conv & ~in_goal & (eig[:, 0] > 0)
    unresolved = ~conv & ~in_goal
    if first_only and minimum.any():
        return x[minimum][:1]
    if unresolved.any():  # settle the rest operationally: does the law (11) escape?
        trapped = ~_flow_reaches_goal(field, cand[unresolved])
        unresolved[np.nonzero(unresolved)[0][~trapped]] = False
    pts = x[minimum | unresolved]
    if pts.shape[0] > 1:  # merge duplicates
        uniq: list[np.ndarray] = []
        for q in pts:
            if all(np.linalg.norm(q - u) > 1e-6 * ws.radius for u in uniq):
                uniq.append(q)
        pts = np.array(uniq)
    return pts


def spurious_minima(field: NavigationField) -> np.ndarray:
    """Local minima of ``Phi`` other than the goal, as found by a sampled search.

    ``Phi = (1 + e^psi)^(-1/k)`` with ``psi = log beta - k log gamma``, so the minima of
    ``Phi`` are the maxima of the well-conditioned ``psi``. Candidates are the discrete local
    maxima of ``psi`` on polar rings around every region (radial offsets from ``1e-5 r_B``,
    which resolves narrow channels) and on a 160 x 160 grid of ``pi_B``; each is refined by
    Newton's method on ``w = 0`` and kept unless it converges to a saddle (a negative
    eigenvalue of ``Dw``, which is proportional to ``Hess Phi`` there) or into the goal disk.

    Parameters
    ----------
    field
        The navigation field.

    Returns
    -------
    numpy.ndarray
        Shape ``(n, 2)``: the spurious minima (or unresolved candidates) found; empty when
        the field behaves as a navigation function on the samples.
    """
    ws = field.workspace
    return _spurious_minima(field, _Terms(ws, _samples(ws)))


def choose_k(
    workspace: Workspace,
    *,
    ladder: Sequence[float] = K_LADDER,
    all_starts: bool | None = None,
) -> float:
    """The rule for ``k = "auto"``: the smallest k in ``ladder`` without spurious minima,
    one rung up.

    For every goal region ``g`` (and, when ``all_starts``, every start region ``s`` left out
    of ``beta``) the field of Eq. (10) is searched for spurious minima
    (:func:`spurious_minima`). ``k_0`` is the smallest ladder value for which none is found;
    the result is the next ladder value (a margin: the minima of [24] turn into saddles as k
    grows, and one rung more keeps the saddles away from degeneracy). This is the
    "sufficiently large k" of Section IV-A1 measured on the actual layout; the analytic
    bounds of [24] are valid but orders of magnitude larger.

    Parameters
    ----------
    workspace
        The workspace (valid by construction).
    ladder
        Candidate values, increasing.
    all_starts
        Also check every ``(goal, start)`` pair. Default: when there are at most 12 regions.

    Returns
    -------
    float
        The chosen k.

    Raises
    ------
    ValueError
        If no value in ``ladder`` (but the last) passes.
    """
    m = len(workspace.regions)
    if all_starts is None:
        all_starts = m <= 12
    terms = _Terms(workspace, _samples(workspace))
    ks = [float(k) for k in ladder]
    pairs = [
        (g, s)
        for g in range(m)
        for s in ([None, *[j for j in range(m) if j != g]] if all_starts else [None])
    ]
    for i, k in enumerate(ks[:-1]):
        for n, (g, s) in enumerate(pairs):
            f = NavigationField(workspace, g, avoid_set(workspace, g, s), k)
            if _spurious_minima(f, terms, first_only=True).size:
                pairs.insert(0, pairs.pop(n))  # the hardest case first at the next k
                break
        else:
            return ks[i + 1]
    raise ValueError(
        f"no k in {tuple(ks[:-1])} gives a field without spurious minima on this layout: "
        "pass a larger k explicitly or give the regions more room"
    )
