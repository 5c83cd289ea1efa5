"""The transition system of Definition 2 (planning/fts.py): weights are the distances
between region centres, labels the regions, and ``pi_0`` labelled by the region that
contains the start; judged by ``math.dist`` and the disks themselves."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings

from mascot.planning import StartState, TransitionSystem
from mascot.workspace import Region, Workspace

from .strategies import layouts


@settings(max_examples=40, deadline=None)
@given(layouts())
def test_weights_are_the_distances_between_centres(inst):
    ws, _ = inst
    fts = TransitionSystem(ws)
    want = [[math.dist(a.center, b.center) for b in ws.regions] for a in ws.regions]
    np.testing.assert_allclose(fts.weights, want, rtol=1e-12, atol=1e-12)
    assert fts.names == tuple(r.name for r in ws.regions) and fts.num_regions == len(want)


def test_the_weights_cannot_be_changed():
    fts = TransitionSystem(_ws())
    with pytest.raises(ValueError, match="read-only"):
        fts.weights[0, 1] = 0.0


@settings(max_examples=40, deadline=None)
@given(layouts())
def test_the_start_is_labelled_by_the_region_that_contains_it(inst):
    ws, start = inst
    inside = [r.name for r in ws.regions if math.dist(start, r.center) <= r.radius]
    s = StartState.initial(ws, start, (0, 2))
    assert s.label == (inside[0] if inside else None) and len(inside) <= 1
    assert s.position == (float(start[0]), float(start[1]))
    assert s.states == frozenset({0, 2}) and not s.read


def test_a_start_on_a_region_boundary_is_inside_it():
    """The regions are closed disks (Definition 2's ``R_l``)."""
    s = StartState.initial(_ws(), (-1.0, 0.5), (0,))
    assert s.label == "r0"
    assert StartState.initial(_ws(), (-1.0, 0.5001), (0,)).label is None


def _ws() -> Workspace:
    return Workspace(
        (0.0, 0.0), 3.0, (Region("r0", (-1.0, 0.0), 0.5), Region("r1", (1.0, 0.0), 0.3))
    )
