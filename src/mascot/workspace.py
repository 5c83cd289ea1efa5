"""The workspace of Section III-A: a bounding disk pi_B and disjoint circular regions.

Each region ``pi_l = B(c_l, r_l)`` carries the atomic proposition named after it (``R0``,
``R1``, ...), so a position is labelled by at most one proposition (Eq. (2)).

A :class:`Workspace` is valid by construction: making one checks, once, the conditions
Section IV-A1 and the navigation functions of [24] assume (finite geometry, at least one
region, unique names, every region strictly inside ``pi_B``, pairwise disjoint), and
raises :class:`~mascot.errors.WorkspaceError` otherwise. Nothing downstream checks again.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import WorkspaceError

_GRID_MAX = 64
"""At most this many cells per side of :meth:`Workspace.region_at`'s grid."""

__all__ = ["Region", "Workspace", "validate_geometry"]


@dataclass(frozen=True)
class Region:
    """A circular region of interest ``B(center, radius)``; its name is its proposition."""

    name: str
    center: tuple[float, float]
    radius: float

    def contains(self, p: Sequence[float]) -> bool:
        """True when ``p`` lies in the closed disk (the paper's ``p in pi_l``).

        Parameters
        ----------
        p
            A point ``(x, y)`` (m).
        """
        dx = float(p[0]) - self.center[0]
        dy = float(p[1]) - self.center[1]
        return dx * dx + dy * dy <= self.radius * self.radius


@dataclass(frozen=True)
class Workspace:
    """The bounding disk ``pi_B = B(center, radius)`` and the regions ``Pi = {pi_1..pi_M}``.

    Attributes
    ----------
    centers, radii
        The regions' centres ``(M, 2)`` and radii ``(M,)`` as numpy arrays, in region order,
        for vectorised geometry.

    Examples
    --------
    >>> from mascot.workspace import Region, Workspace
    >>> regions = (Region("A", (1.0, 0.0), 0.3), Region("B", (-1.0, 0.0), 0.3))
    >>> ws = Workspace((0.0, 0.0), 3.0, regions)
    >>> ws.names, ws.region_at((1.1, 0.0)), ws.region_at((0.0, 0.0))
    (('A', 'B'), 0, None)
    >>> ws.distances_from((0.0, 1.0)).round(3).tolist()
    [1.414, 1.414]
    """

    center: tuple[float, float]
    radius: float
    regions: tuple[Region, ...]
    centers: np.ndarray = field(init=False, repr=False, compare=False)
    radii: np.ndarray = field(init=False, repr=False, compare=False)
    _disks: tuple[tuple[float, float, float], ...] = field(init=False, repr=False, compare=False)
    _by_name: dict[str, int] = field(init=False, repr=False, compare=False)
    _grid: tuple[
        float, float, float, int, tuple[tuple[tuple[int, float, float, float], ...], ...]
    ] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        validate_geometry(self.center, self.radius, self.regions)
        c = np.array([r.center for r in self.regions], dtype=float).reshape(-1, 2)
        rr = np.array([r.radius for r in self.regions], dtype=float)
        c.flags.writeable = False
        rr.flags.writeable = False
        object.__setattr__(self, "centers", c)
        object.__setattr__(self, "radii", rr)
        disks = tuple((r.center[0], r.center[1], r.radius * r.radius) for r in self.regions)
        object.__setattr__(self, "_disks", disks)
        object.__setattr__(self, "_by_name", {r.name: i for i, r in enumerate(self.regions)})
        object.__setattr__(self, "_grid", self._region_grid())

    def _region_grid(
        self,
    ) -> tuple[float, float, float, int, tuple[tuple[tuple[int, float, float, float], ...], ...]]:
        """A uniform grid over ``pi_B``'s bounding square: per cell, the regions whose
        bounding square (padded by a millionth of a cell, more than any rounding of the
        cell arithmetic) meets it, in region order. A point in a region lies in a cell that
        lists it, so :meth:`region_at` tests only the cell's few regions, with the same
        comparison as a scan of all of them, and returns the same index."""
        n = max(1, min(_GRID_MAX, 2 * math.ceil(math.sqrt(len(self.regions)))))
        x0 = float(self.center[0]) - float(self.radius)
        y0 = float(self.center[1]) - float(self.radius)
        inv = n / (2.0 * float(self.radius))
        pad = 1e-6 / inv
        cells: list[list[tuple[int, float, float, float]]] = [[] for _ in range(n * n)]
        for i, ((cx, cy, r2), reg) in enumerate(zip(self._disks, self.regions, strict=True)):
            r = float(reg.radius) + pad
            lo_x, hi_x = (int(max(0.0, min(n - 1.0, (v - x0) * inv))) for v in (cx - r, cx + r))
            lo_y, hi_y = (int(max(0.0, min(n - 1.0, (v - y0) * inv))) for v in (cy - r, cy + r))
            for iy in range(lo_y, hi_y + 1):
                for ix in range(lo_x, hi_x + 1):
                    cells[iy * n + ix].append((i, cx, cy, r2))
        return x0, y0, inv, n, tuple(tuple(c) for c in cells)

    @property
    def names(self) -> tuple[str, ...]:
        """Region names in order."""
        return tuple(r.name for r in self.regions)

    def index(self, name: str) -> int:
        """Index of the region called ``name`` (``KeyError`` if none).

        Parameters
        ----------
        name
            The region name.
        """
        return self._by_name[name]

    def region_at(self, p: Sequence[float]) -> int | None:
        """Index of the region containing ``p`` (closed disks), or ``None`` in free space.

        Parameters
        ----------
        p
            A point ``(x, y)`` (m).
        """
        x, y = float(p[0]), float(p[1])
        x0, y0, inv, n, cells = self._grid
        fx, fy = (x - x0) * inv, (y - y0) * inv
        if 0.0 <= fx < n and 0.0 <= fy < n:  # every region lies inside this square
            for i, cx, cy, r2 in cells[int(fy) * n + int(fx)]:
                dx, dy = x - cx, y - cy
                if dx * dx + dy * dy <= r2:
                    return i
        return None

    def inside(self, p: Sequence[float]) -> bool:
        """True when ``p`` lies strictly inside the bounding disk.

        Parameters
        ----------
        p
            A point ``(x, y)`` (m).
        """
        dx = float(p[0]) - self.center[0]
        dy = float(p[1]) - self.center[1]
        return dx * dx + dy * dy < self.radius * self.radius

    def distance_matrix(self) -> np.ndarray:
        """Euclidean distances between region centres, the weights W of Definition 2."""
        diff = self.centers[:, None, :] - self.centers[None, :, :]
        return np.sqrt(np.sum(diff * diff, axis=2))

    def distances_from(self, p: Sequence[float] | np.ndarray) -> np.ndarray:
        """Distances from the point ``p`` to every region centre.

        Parameters
        ----------
        p
            A point ``(x, y)`` (m).
        """
        return np.sqrt(np.sum((self.centers - np.asarray(p, dtype=float)) ** 2, axis=1))


def _finite(x: object) -> bool:
    return isinstance(x, int | float | np.floating | np.integer) and math.isfinite(float(x))


def validate_geometry(center: Sequence[float], radius: float, regions: Sequence[Region]) -> None:
    """Check the valid workspace of Section IV-A1 and [24]; raise on the first violation.

    ``pi_m subset pi_B`` is read strictly (``||c_m - c_B|| + r_m < r_B``) and
    ``pi_m cap pi_n = {}`` as "the closed disks do not touch" (``||c_m - c_n|| > r_m + r_n``),
    so that ``beta > 0`` holds near every region boundary that is not an obstacle.
    The checks run in the order a reader of the file meets them: the bounding disk, then
    each region (finite, radius > 0, unique name, inside), then the pairs.

    Parameters
    ----------
    center
        ``c_B``, two finite coordinates.
    radius
        ``r_B``, finite and > 0.
    regions
        The regions ``pi_1 .. pi_M`` (at least one).

    Raises
    ------
    WorkspaceError
        Naming the field (``workspace.radius``, ``regions[3] (R3)``, ``regions``) and the
        reason.
    """
    if not (_finite(radius) and float(radius) > 0):
        raise WorkspaceError("workspace.radius", f"must be finite and > 0, got {radius}")
    if len(center) != 2 or not all(_finite(x) for x in center):
        raise WorkspaceError("workspace.center", f"must be two finite numbers, got {center}")
    if not regions:
        raise WorkspaceError("regions", "at least one region is required")
    cbx, cby, rb = float(center[0]), float(center[1]), float(radius)
    seen: dict[str, int] = {}
    for i, r in enumerate(regions):
        where = f"regions[{i}] ({r.name})"
        if len(r.center) != 2 or not all(_finite(x) for x in r.center) or not _finite(r.radius):
            raise WorkspaceError(where, "centre and radius must be finite")
        if not float(r.radius) > 0:
            raise WorkspaceError(where, f"radius must be > 0, got {r.radius}")
        if r.name in seen:
            raise WorkspaceError(where, f"duplicate region name (also regions[{seen[r.name]}])")
        seen[r.name] = i
        reach = math.hypot(float(r.center[0]) - cbx, float(r.center[1]) - cby) + float(r.radius)
        if reach >= rb:
            raise WorkspaceError(
                where,
                f"not strictly inside the workspace disk (|c - c_B| + r = {reach:.6g} >= "
                f"r_B = {rb:.6g}); [24] requires pi_m inside pi_B",
            )
    m = len(regions)
    if m > 1:
        c = np.array([r.center for r in regions], dtype=float)
        rr = np.array([r.radius for r in regions], dtype=float)
        d = np.sqrt(np.sum((c[:, None, :] - c[None, :, :]) ** 2, axis=2))
        gap = d - (rr[:, None] + rr[None, :])
        gap[np.diag_indices(m)] = np.inf
        ii, jj = np.nonzero(gap <= 0)
        if ii.size:
            a, b = int(ii[0]), int(jj[0])
            raise WorkspaceError(
                "regions",
                f"regions {regions[a].name} and {regions[b].name} overlap or touch (centre "
                f"distance {d[a, b]:.6g} <= r_a + r_b = {rr[a] + rr[b]:.6g}); [24] requires "
                "disjoint regions",
            )
