"""The rule for k = "auto" (mascot.control.k_rule): spurious minima of Eq. (10) and choose_k."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mascot.control.k_rule import K_LADDER, _samples, _spurious_minima, choose_k, spurious_minima
from mascot.control.navigation import NavigationField, avoid_set, nav_velocity
from mascot.scenario import load_scenario
from mascot.workspace import Region, Workspace

CASE = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case_study.toml"
WS = load_scenario(CASE).workspace_geometry()
M = len(WS.regions)
SPEED, SLOW, DT = 1.0, 0.3, 0.01
K_CASE = 8.0  # choose_k(WS), asserted below


def field(goal: int, k: float = K_CASE, start: int | None = None) -> NavigationField:
    return NavigationField(WS, goal, avoid_set(WS, goal, start), k)


def test_rule_for_k_on_the_case_study():
    assert choose_k(WS) == K_CASE
    smp = _samples(WS)  # what spurious_minima builds on each call, built once
    for g in range(M):
        for s in [None, *[j for j in range(M) if j != g]]:
            assert _spurious_minima(field(g, K_CASE, s), smp).size == 0
    assert spurious_minima(field(0, K_CASE)).size == 0


def test_spurious_minima_found_at_small_k_are_real_traps():
    """The certificate can fail: at k = 2 it reports minima, and the law (11) started next to
    one does not reach the goal."""
    f = field(0, 2.0)
    mins = spurious_minima(f)
    assert mins.shape[0] >= 1
    p = mins[0] + 1e-3 * np.array([0.6, 0.8])
    q = p.copy()
    for _ in range(2000):
        q = q + DT * nav_velocity(f, q, SPEED, SLOW, dt=DT)
    assert not WS.regions[0].contains(q)
    assert np.linalg.norm(q - mins[0]) < 0.05


def test_rule_for_k_raises_when_no_candidate_works():
    with pytest.raises(ValueError, match="no k in"):
        choose_k(WS, ladder=(2.0, 3.0))  # the case study has spurious minima at k = 2


def test_the_ladder_is_increasing_and_starts_above_one():
    assert all(a < b for a, b in zip(K_LADDER, K_LADDER[1:], strict=False))
    assert K_LADDER[0] > 1.0  # Eq. (10) needs k > 1


def test_two_far_apart_regions_need_only_the_second_rung():
    """An easy layout: no spurious minimum at the first k, so the rule returns the second."""
    ws = Workspace((0.0, 0.0), 3.0, (Region("A", (-1.5, 0.0), 0.3), Region("B", (1.5, 0.0), 0.3)))
    assert choose_k(ws) == K_LADDER[1]


def test_no_spurious_minimum_reported_for_a_single_region():
    ws = Workspace((0.0, 0.0), 2.0, (Region("A", (0.5, 0.0), 0.3),))
    f = NavigationField(ws, 0, (), 4.0)
    assert spurious_minima(f).shape == (0, 2)
    assert math.isfinite(choose_k(ws))
    assert np.all(np.isfinite(_samples(ws).grid))
