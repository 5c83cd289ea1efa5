"""The workspace of Section III-A (mascot.workspace): valid by construction, labels, distances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mascot.errors import WorkspaceError
from mascot.workspace import Region, Workspace, validate_geometry

A = Region("A", (-1.0, 0.0), 0.3)
B = Region("B", (1.0, 0.0), 0.3)


@pytest.mark.parametrize(
    "center, radius, regions, field, fragment",
    [
        ((0.0, 0.0), 2.0, (A, Region("B", (-0.5, 0.0), 0.3)), "regions", "regions A and B overlap"),
        ((0.0, 0.0), 2.0, (A, Region("B", (-0.4, 0.0), 0.3)), "regions", "overlap or touch"),
        ((0.0, 0.0), 2.0, (Region("A", (1.6, 0.0), 0.5),), "regions[0] (A)", "not strictly inside"),
        ((0.0, 0.0), 2.0, (Region("A", (1.5, 0.0), 0.5),), "regions[0] (A)", "not strictly inside"),
        ((0.0, 0.0), 2.0, (Region("A", (0.0, 0.0), 0.0),), "regions[0] (A)", "radius must be > 0"),
        ((0.0, 0.0), 2.0, (Region("A", (math.nan, 0.0), 0.3),), "regions[0] (A)", "finite"),
        ((0.0, 0.0), 2.0, (Region("A", (0.0, 0.0), math.inf),), "regions[0] (A)", "finite"),
        ((0.0, 0.0), 2.0, (A, Region("A", (1.0, 0.0), 0.3)), "regions[1] (A)", "duplicate"),
        ((0.0, 0.0), 2.0, (), "regions", "at least one region"),
        ((0.0, 0.0), -1.0, (A,), "workspace.radius", "finite and > 0"),
        ((0.0, 0.0), math.nan, (A,), "workspace.radius", "finite and > 0"),
        ((math.inf, 0.0), 2.0, (A,), "workspace.center", "finite"),
    ],
)
def test_an_invalid_workspace_cannot_be_made(center, radius, regions, field, fragment):
    with pytest.raises(WorkspaceError) as info:
        Workspace(center, radius, regions)
    assert info.value.field == field
    assert fragment in info.value.reason
    assert isinstance(info.value, ValueError)


def test_validate_geometry_accepts_what_workspace_accepts():
    validate_geometry((0.0, 0.0), 2.0, (A, B))
    ws = Workspace((0.0, 0.0), 2.0, (A, B))
    assert ws.names == ("A", "B")
    assert ws.index("B") == 1


def test_labels_are_closed_disks_and_free_space_is_none():
    ws = Workspace((0.0, 0.0), 2.0, (A, B))
    assert ws.region_at((-1.0, 0.3)) == 0  # on the boundary: inside the closed disk
    assert ws.region_at((0.0, 0.0)) is None
    assert ws.inside((0.0, 1.99)) and not ws.inside((0.0, 2.0))


@given(st.integers(13, 30))
def test_vectorised_and_scalar_region_lookup_agree(m):
    regions = tuple(Region(f"r{i}", (-6.0 + 0.9 * i / 2, (-1) ** i * 0.5), 0.2) for i in range(m))
    ws = Workspace((0.0, 0.0), 20.0, regions)
    for r in regions:
        assert ws.region_at(r.center) == ws.index(r.name)
    d = ws.distance_matrix()
    assert d.shape == (m, m) and np.allclose(d, d.T) and np.all(np.diag(d) == 0)
    assert np.allclose(ws.distances_from((0.0, 0.0)), np.hypot(ws.centers[:, 0], ws.centers[:, 1]))


def _scan(ws: Workspace, p: tuple[float, float]) -> int | None:
    """The definition: the first region (in order) whose closed disk holds ``p``."""
    for i, r in enumerate(ws.regions):
        dx, dy = p[0] - r.center[0], p[1] - r.center[1]
        if dx * dx + dy * dy <= r.radius * r.radius:
            return i
    return None


@given(
    m=st.integers(1, 120),
    seed=st.integers(0, 2**16),
    pts=st.lists(st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)), max_size=30),
)
def test_grid_region_lookup_is_the_scan_of_every_region(m, seed, pts):
    """region_at looks only in its grid cell; it returns what a scan of every region does,
    on region boundaries, at centres and anywhere in (and beyond) pi_B."""
    rng = np.random.default_rng(seed)
    regions: list[Region] = []
    while len(regions) < m:
        c, r = rng.uniform(-4.0, 4.0, 2) + (0.1, -0.2), float(rng.uniform(0.05, 0.6))
        if math.hypot(c[0] - 0.1, c[1] + 0.2) + r < 4.9 and all(
            math.dist(c, q.center) > r + q.radius for q in regions
        ):
            regions.append(Region(f"r{len(regions)}", (float(c[0]), float(c[1])), r))
        elif rng.uniform() < 0.01:
            break
    ws = Workspace((0.1, -0.2), 5.0, tuple(regions))
    probes = [(4.0 * x + 0.1, 4.0 * y - 0.2) for x, y in pts]
    for r in regions:
        probes += [
            r.center,
            (r.center[0] + r.radius, r.center[1]),
            (r.center[0], r.center[1] - r.radius),
        ]
    for p in probes:
        assert ws.region_at(p) == _scan(ws, p)
