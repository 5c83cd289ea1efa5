"""The rule for k = "auto" (mascot.control.k_rule): spurious minima of Eq. (10) and choose_k."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from mascot.control.k_rule import (
    K_LADDER,
    _candidate_masks,
    _flow_reaches_goal,
    _newton_critical,
    _Samples,
    _samples,
    _spurious_minima,
    _Terms,
    choose_k,
    spurious_minima,
)
from mascot.control.navigation import NavigationField, _w_jac_batch, avoid_set, nav_velocity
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
    terms = _Terms(WS, _samples(WS))  # what spurious_minima builds on each call, built once
    for g in range(M):
        for s in [None, *[j for j in range(M) if j != g]]:
            assert _spurious_minima(field(g, K_CASE, s), terms).size == 0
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


# ----------------------------------------------------------------- the fast path, judged
#
# choose_k reuses the k-independent parts of psi (k_rule._Terms), finds local maxima with a
# separable maximum filter and batches the line search of the Newton refinement. The judge
# below is the straightforward formula, evaluated afresh on every call: psi from the
# points, np.pad for the neighbourhoods, one halving of the step at a time. The fast path
# must agree with it to the last bit.


def layout(m: int, seed: int, gap: float = 0.25) -> Workspace:
    """The regions of ``mascot generate --regions m --seed seed`` (its first draws), fixed
    here so that the recorded k values below do not move with the generator."""
    rng = random.Random(seed)
    radius = round(2.35 * math.sqrt(max(m, 7) / 7.0), 4)
    regions: list[Region] = []
    while len(regions) < m:
        r = round(rng.uniform(0.1, 0.3), 3)
        ang = rng.uniform(0.0, 2.0 * math.pi)
        rad = (radius - r) * math.sqrt(rng.random())
        c = (round(2.0 + rad * math.cos(ang), 4), round(2.0 + rad * math.sin(ang), 4))
        if math.dist(c, (2.0, 2.0)) + r >= radius - 0.05:
            continue
        if all(math.dist(c, o.center) > r + o.radius + gap for o in regions):
            regions.append(Region(f"R{len(regions)}", c, r))
    return Workspace((2.0, 2.0), radius, tuple(regions))


def ref_local_max(psi: np.ndarray, periodic_last: bool) -> np.ndarray:
    pad = np.pad(psi, [(0, 0)] * (psi.ndim - 2) + [(1, 1), (0, 0)], constant_values=-np.inf)
    if periodic_last:
        pad = np.concatenate([pad[..., -1:], pad, pad[..., :1]], axis=-1)
    else:
        pad = np.pad(pad, [(0, 0)] * (psi.ndim - 1) + [(1, 1)], constant_values=-np.inf)
    n0, n1 = psi.shape[-2], psi.shape[-1]
    ok = np.isfinite(psi)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if (di, dj) != (0, 0):
                ok &= psi >= pad[..., 1 + di : 1 + di + n0, 1 + dj : 1 + dj + n1]
    return ok


def ref_candidates(f: NavigationField, smp: _Samples) -> list[tuple[np.ndarray, np.ndarray]]:
    """psi = log beta - k log gamma and its discrete local maxima, per sample set."""
    ws = f.workspace
    g = f.goal
    missing = [j for j in range(len(ws.regions)) if j != g and j not in f.avoid]
    cg = ws.centers[g]
    rg = float(ws.radii[g])
    out = []
    for pts, logs, ins, periodic in (
        (smp.polar, smp.log_polar, smp.in_polar, True),
        (smp.grid, smp.log_grid, smp.in_grid, False),
    ):
        gam = np.sum((pts - cg) ** 2, axis=-1)
        with np.errstate(divide="ignore"):
            psi = logs - np.log(np.abs(gam - rg * rg)) - f.k * np.log(gam)
            for j in missing:
                psi = psi - np.log(
                    np.abs(np.sum((pts - ws.centers[j]) ** 2, axis=-1) - ws.radii[j] ** 2)
                )
        free = (ins == -1) | (ins == g)
        for j in missing:
            free |= ins == j
        psi = np.where(free & np.isfinite(psi), psi, -np.inf)
        mask = ref_local_max(psi, periodic) & (gam > rg * rg)
        if periodic:
            mask[:, 0, :] = False
            mask[:, -1, :] = False
        out.append((psi, mask))
    return out


def ref_newton(
    f: NavigationField, x: np.ndarray, halvings: list[int] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    x = x.copy()
    size = 2.0 * np.sqrt(np.sum((x - f._cg) ** 2, axis=1))
    wx, _, cl = _w_jac_batch(f, x, jacobian=False)
    nw = np.linalg.norm(wx, axis=1)
    conv = (cl > 0) & np.isfinite(nw) & (nw <= 1e-8 * (1 + size))
    active = (cl > 0) & np.isfinite(nw) & ~conv
    for _ in range(40):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        xa = x[idx]
        wa, ja, ca = _w_jac_batch(f, xa)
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
        cap = 0.8 * ca
        alpha = np.where(ln > cap, cap / np.where(ln > 0, ln, 1.0), 1.0)
        pending = good.copy()
        for _ in range(10):  # one halving at a time
            if not pending.any():
                break
            pi = np.nonzero(pending)[0]
            trial = xa[pi] + step[pi] * alpha[pi, None]
            tw, _, tcl = _w_jac_batch(f, trial, jacobian=False)
            tn = np.linalg.norm(tw, axis=1)
            ok = (tcl > 0) & np.isfinite(tn) & (tn <= (1 - 1e-4 * alpha[pi]) * na[pi])
            xa[pi[ok]] = trial[ok]
            na[pi[ok]] = tn[ok]
            pending[pi[ok]] = False
            alpha[pi[~ok]] *= 0.5
            if halvings is not None:
                halvings.append(int(np.count_nonzero(~ok)))
        x[idx] = xa
        moved = good & ~pending
        now_conv = moved & (na <= 1e-8 * (1 + size[idx]))
        conv[idx[now_conv]] = True
        active[idx[~moved | now_conv]] = False
    return x, conv


def ref_spurious_minima(f: NavigationField, smp: _Samples, first_only: bool) -> np.ndarray:
    ws = f.workspace
    cg = f._cg
    rg = float(ws.radii[f.goal])
    sets = (smp.polar, smp.grid)
    masks = [mask for _, mask in ref_candidates(f, smp)]
    found = [p[mask] for p, mask in zip(sets, masks, strict=True) if mask.any()]
    if not found:
        return np.zeros((0, 2))
    cand = np.concatenate(found)
    x, conv = ref_newton(f, cand)
    _, jx, _ = _w_jac_batch(f, x)
    eig = np.linalg.eigvalsh(0.5 * (jx + np.transpose(jx, (0, 2, 1))))
    in_goal = np.sum((x - cg) ** 2, axis=1) <= rg * rg
    minimum = conv & ~in_goal & (eig[:, 0] > 0)
    unresolved = ~conv & ~in_goal
    if first_only and minimum.any():
        return x[minimum][:1]
    if unresolved.any():
        trapped = ~_flow_reaches_goal(f, cand[unresolved])
        unresolved[np.nonzero(unresolved)[0][~trapped]] = False
    pts = x[minimum | unresolved]
    if pts.shape[0] > 1:
        uniq: list[np.ndarray] = []
        for q in pts:
            if all(np.linalg.norm(q - u) > 1e-6 * ws.radius for u in uniq):
                uniq.append(q)
        pts = np.array(uniq)
    return pts


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


JUDGED = {  # workspace: (goals, starts per goal, k values)
    "case study": (WS, range(M), 3, (2.0, 8.0, 48.0)),
    "M=6 seed 1": (layout(6, 1), range(6), 2, (2.0, 4.0, 10.0)),
    "M=12 seed 2": (layout(12, 2), (0, 5, 11), 2, (2.0, 16.0, 48.0)),
    "M=4 seed 7": (layout(4, 7), range(4), 3, (2.0, 3.0)),
    "M=30 seed 1": (layout(30, 1), (0, 29), 2, (4.0, 96.0)),
}


@pytest.mark.parametrize("name", list(JUDGED))
def test_fast_psi_and_candidates_match_the_direct_formula_bit_for_bit(name):
    ws, goals, n_starts, ks = JUDGED[name]
    smp = _samples(ws)
    terms = _Terms(ws, smp)  # one per workspace, reused across goals, starts and k
    m = len(ws.regions)
    checked = 0
    for g in goals:
        for s in [None, *[j for j in range(m) if j != g][: n_starts - 1]]:
            for k in ks:
                f = NavigationField(ws, g, avoid_set(ws, g, s), k)
                ref = ref_candidates(f, smp)
                got = _candidate_masks(f, terms)
                for (rp, rm), (gp, gm) in zip(ref, got, strict=True):
                    assert same_bits(rp, gp), (name, g, s, k)
                    assert np.array_equal(rm, gm), (name, g, s, k)
                checked += 1
    assert checked >= 6


@pytest.mark.parametrize("name", ["case study", "M=6 seed 1", "M=12 seed 2", "M=4 seed 7"])
def test_fast_spurious_minima_match_the_direct_search_bit_for_bit(name):
    """At small k there are minima and unresolved candidates to classify, so the Newton
    refinement and its line search are exercised, not only the candidate masks."""
    ws, goals, _, ks = JUDGED[name]
    smp = _samples(ws)
    terms = _Terms(ws, smp)
    found = 0
    big = len(ws.regions) >= 12  # where the flow of the law (11) takes long: fewer cases
    for g in [11] if big else list(goals)[:3]:
        s = (g + 1) % len(ws.regions)
        for k in ks[:1] if big else ks[:2]:
            f = NavigationField(ws, g, avoid_set(ws, g, s), k)
            for first_only in (False, True):
                ref = ref_spurious_minima(f, smp, first_only)
                assert same_bits(_spurious_minima(f, terms, first_only=first_only), ref)
                found += ref.shape[0]
    assert spurious_minima(NavigationField(ws, 0, avoid_set(ws, 0), ks[0])).dtype == float
    assert found > 0 or name == "M=4 seed 7"  # the judge saw minima to compare


def test_newton_refinement_matches_the_one_halving_at_a_time_search():
    """Newton from arbitrary free points (not candidates) rejects many full steps, so the
    batched shorter steps of the line search are exercised."""
    f = field(0, 2.0, 3)
    smp = _samples(WS)
    pts = smp.grid.reshape(-1, 2)[::37]
    pts = pts[_w_jac_batch(f, pts, jacobian=False)[2] > 0]
    halvings: list[int] = []
    rx, rconv = ref_newton(f, pts, halvings)
    x, conv = _newton_critical(f, pts)
    assert sum(halvings) > 50 and pts.shape[0] > 100
    assert same_bits(x, rx) and np.array_equal(conv, rconv)


#: k of these layouts (mascot generate's) as the direct per-call formula gives it, recorded.
K_BEFORE = {(6, 1): 10.0, (6, 2): 10.0, (6, 5): 8.0, (5, 3): 4.0, (8, 1): 12.0, (4, 7): 3.0}
K_BEFORE_SLOW = {(12, 2): 48.0}
# (30 regions: test_generate's test_default_draw_is_unchanged_by_the_new_option compares
# `generate(8, 30, 1)`, whose k = 96 is choose_k's, with the golden scenario file)


@pytest.mark.parametrize(("m", "seed"), list(K_BEFORE))
def test_choose_k_gives_the_k_it_gave_before(m, seed):
    assert choose_k(layout(m, seed)) == K_BEFORE[m, seed]


@pytest.mark.slow
@pytest.mark.parametrize(("m", "seed"), list(K_BEFORE_SLOW))
def test_choose_k_gives_the_k_it_gave_before_on_larger_layouts(m, seed):
    assert choose_k(layout(m, seed)) == K_BEFORE_SLOW[m, seed]
