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
