"""mascot.verify.trace: the region trace against EventMonitor, closed-disk labels."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from mascot.agent.monitor import EventMonitor
from mascot.run.record import AgentTrajectory
from mascot.verify.trace import Regions, region_trace, sample_labels
from mascot.workspace import Region, Workspace

from .verify_helpers import (
    DT,
    REGIONS,
    no_fsync,  # noqa: F401 (autouse fixture)
)


def _random_walk(rng: random.Random, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.round(np.arange(n) * DT, 6)
    x, y = np.empty(n), np.empty(n)
    px, py = 0.8, 2.0
    for k in range(n):
        if rng.random() < 0.05:  # jump somewhere near a region edge now and then
            c = rng.choice(REGIONS)
            ang = rng.uniform(0, 2 * math.pi)
            rad = c["radius"] * rng.uniform(0.8, 1.2)
            px, py = c["center"][0] + rad * math.cos(ang), c["center"][1] + rad * math.sin(ang)
        px += rng.gauss(0, 0.02)
        py += rng.gauss(0, 0.02)
        x[k], y[k] = px, py
    return t, x, y


@pytest.mark.parametrize("seed", range(6))
def test_trace_equals_event_monitor(seed: int) -> None:
    """The vectorised dwell rule gives exactly EventMonitor's crossings (a second
    implementation: the one the agents run)."""
    rng = random.Random(seed)
    t, x, y = _random_walk(rng, 1500)
    dwell = rng.choice([0.03, 0.1, 0.25])
    ws = Workspace(
        (2.0, 2.0), 2.35, tuple(Region(r["name"], tuple(r["center"]), r["radius"]) for r in REGIONS)
    )
    mon = EventMonitor(ws, dwell, (x[0], y[0]))
    expected = []
    for k in range(len(t)):
        expected += [
            (e.kind, e.region, e.t, e.since) for e in mon.observe(float(t[k]), (x[k], y[k]))
        ]
    regions = Regions.from_scenario(
        {"regions": REGIONS, "workspace": {"center": [2, 2], "radius": 2.35}}
    )
    traj = AgentTrajectory("1", t, x, y, np.array(["nav"] * len(t)), np.array([""] * len(t)))
    got = [(c.kind, c.region, c.t, c.since) for c in region_trace(traj, regions, dwell).crossings]
    assert got == expected
    assert len(got) > 4  # the walk does cross regions


def test_sample_labels_closed_disks() -> None:
    regions = Regions.from_scenario(
        {"regions": REGIONS, "workspace": {"center": [2, 2], "radius": 2.35}}
    )
    x = np.array([2.0, 2.3, 2.3001, 0.8, 3.2, 1.0])
    y = np.array([2.0, 2.0, 2.0, 2.25, 2.0, 1.0])
    assert sample_labels(x, y, regions).tolist() == [0, 0, -1, 1, 2, -1]
