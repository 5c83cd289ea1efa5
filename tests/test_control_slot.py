"""The confirm check of a formation (mascot.control.slot, docs/control.md section 9.11): the
leader's Eq. (12) path replayed from what the request carries, and the follower's own flow
behind it; a confirmed formation never leaves its funnel, and a denied one is one whose
follower's safety filter would have had to override law (13)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mascot.control.flows import FormationFlow, SafetyOverride
from mascot.control.formation import FormationLaw
from mascot.control.sampled import SampledBounds
from mascot.control.slot import lead_path, replay_unholdable
from mascot.scenario import load_scenario
from mascot.workspace import Region, Workspace

CASE = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case_study.toml"
SC = load_scenario(CASE)
WS = SC.workspace_geometry()
CTL = SC.controller
DT = CTL.dt
BOUNDS = SampledBounds(DT, CTL.speed, math.inf, CTL.leader_change)

# The reproduction (objective = "optimal"): at t0 = 6.69 s R3 leads R1 (F31,
# offset (0.5, 0)); a service confirmed by R3 in the same period sent it to pi_2 first.
LEADER_AT = (2.2992962872706095, 1.5050078150499746)
FOLLOWER_AT = (1.4126026338722188, 1.9403489358484483)
F31 = FormationLaw("3", "1", (0.5, 0.0), 7.0, 1e-4, 4.0, CTL.formation_gain, 6.69)


def _path(ws: Workspace, goals: list[str], start: tuple[float, float], offset, **kw):
    return lead_path(
        ws,
        goals,
        start,
        8.0,
        speed=CTL.speed,
        slow_radius=CTL.slow_radius,
        dt=DT,
        leader_change=CTL.leader_change,
        margin=CTL.safety_margin,
        dwell=SC.dwell_time,
        offset=offset,
        **kw,
    )


def _flow(ws: Workspace) -> FormationFlow:
    return FormationFlow(ws, BOUNDS, safety_margin=CTL.safety_margin)


def test_the_reproduction_is_denied_and_the_plan_it_was_sent_with_confirmed() -> None:
    """Via pi_2 the slot (0.5 m left of the leader) meets the workspace boundary: denied
    with a reason naming the leg; straight to pi_4 and pi_5 (the plan the request was sent
    with) the funnel holds with the filter unused."""
    bad = _path(WS, ["R2", "R4", "R5"], LEADER_AT, F31.offset)
    why = replay_unholdable(bad, F31, _flow(WS), FOLLOWER_AT, ())
    assert why is not None and "on the leader's way to R2" in why and "safety filter" in why
    good = _path(WS, ["R4", "R5"], LEADER_AT, F31.offset)
    assert replay_unholdable(good, F31, _flow(WS), FOLLOWER_AT, ()) is None
    assert good[-1][1] == "R5" and WS.regions[WS.index("R5")].contains(good[-1][2])


def test_a_forbidden_region_on_the_slot_path_is_a_denial() -> None:
    """R3 (G !R0) behind a leader whose slot crosses pi_0 at once: the replay says why."""
    law = FormationLaw("4", "3", (0.0, 0.45), 7.0, 1e-4, 10.0, 2.0, 0.0)
    start = (2.0, 2.6)
    path = _path(WS, ["R5"], start, law.offset)
    slot = (start[0] - law.offset[0], start[1] - law.offset[1])
    why = replay_unholdable(path, law, _flow(WS), slot, (WS.index("R0"),))
    assert why is not None
    assert replay_unholdable(path, law, _flow(WS), slot, ()) is None


def _layout(rng: np.random.Generator) -> Workspace | None:
    radius = float(rng.uniform(2.0, 3.0))
    regions: list[Region] = []
    for _ in range(200):
        if len(regions) == int(rng.integers(3, 7)):
            break
        r = float(rng.uniform(0.15, 0.35))
        c = rng.uniform(-1, 1, 2) * (radius - r - 0.05)
        if math.hypot(*c) > radius - r - 0.05:
            continue
        if all(math.dist(c, g.center) > r + g.radius + 0.1 for g in regions):
            regions.append(Region(f"R{len(regions)}", (float(c[0]), float(c[1])), r))
    if len(regions) < 3:
        return None
    return Workspace((0.0, 0.0), radius, tuple(regions))


ROUTE_TOLERANCE = 0.1
"""How far (m) the judge's leader may stray from the replayed route for a denial to be
judged by it (seeds 1000-2999: the two routes within 0.023 m at the median, 0.047 m at
the 90th percentile, more than 0.1 m apart in 1 % of the cases)."""


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(seed=st.integers(0, 2**31 - 1))
def test_confirmed_formations_hold_and_denials_are_overrides(seed: int) -> None:
    """Random layouts, leader plans (1-3 goals), offsets (0.1-0.6 m), forbidden sets and
    initial errors. The judge moves the leader as it really starts: one period on its own
    leg (a random velocity within its speed), then Eq. (12) rate-limited from that
    velocity, and the follower by its own flow, recomputing mu/rho with Eq. (3)-(5)
    written out. Confirmed (the replay from t0 says None): mu/rho < 1 at every sample.
    Denied: the same run with the rule off has the follower's safety filter override law
    (13) (or the funnel lost), or its follower comes within the filter's margin plus
    how far the two routes are apart (and a step); where they are more than
    :data:`ROUTE_TOLERANCE` apart, the denial is not judged."""
    rng = np.random.default_rng(seed)
    ws = _layout(rng)
    if ws is None:
        return
    for _ in range(100):
        p = rng.uniform(-1, 1, 2) * ws.radius
        if math.hypot(*p) < ws.radius - 0.1 and min(ws.distances_from(p) - ws.radii) > 0.05:
            break
    else:
        return
    start = (float(p[0]), float(p[1]))
    n = len(ws.regions)
    goals: list[int] = []
    for _ in range(int(rng.integers(1, 4))):
        g = int(rng.integers(n))
        if not goals or goals[-1] != g:
            goals.append(g)
    ang, norm = rng.uniform(0, 2 * math.pi), rng.uniform(0.1, 0.6)
    off = (norm * math.cos(ang), norm * math.sin(ang))
    forbidden = tuple(i for i in range(n) if i not in goals and rng.random() < 0.4)
    err = rng.uniform(-0.05, 0.05, 2)
    fol = (start[0] - off[0] + float(err[0]), start[1] - off[1] + float(err[1]))
    if math.hypot(*fol) > ws.radius - 0.05 or any(
        math.dist(fol, ws.regions[i].center) < ws.radii[i] + 0.05 for i in forbidden
    ):
        return
    names = [ws.regions[g].name for g in goals]
    fnames = tuple(ws.regions[i].name for i in forbidden)
    law = FormationLaw("L", "F", off, 1.0, 1e-4, 3.0, 2.0, 0.0)
    kw = {"follower_forbidden": fnames, "max_time": 12.0}
    replayed = _path(ws, names, start, off, **kw)
    verdict = replay_unholdable(replayed, law, _flow(ws), fol, forbidden)

    # the judge: what happens (the leader's first period on its own leg)
    u0 = rng.uniform(-1, 1, 2)
    u0 = tuple(float(x) * CTL.speed / max(1.0, math.hypot(*u0)) for x in u0)
    second = (start[0] + DT * u0[0], start[1] + DT * u0[1])
    path = [(0.0, names[0], start)] + [
        (t + DT, g, q) for t, g, q in _path(ws, names, second, off, u_prev=u0, **kw)
    ]
    flow = _flow(ws)
    px, py = fol
    worst, overridden, clearance = 0.0, False, math.inf
    for t, _g, (lx, ly) in path:
        clearance = min(
            clearance,
            ws.radius - math.hypot(px, py),
            *(math.dist((px, py), ws.regions[i].center) - ws.radii[i] for i in forbidden),
        )
        e = (lx - px - off[0], ly - py - off[1])
        rho = (law.rho0 - law.rho_inf) * math.exp(-law.rate * t) + law.rho_inf
        worst = max(worst, (e[0] ** 2 + e[1] ** 2) / rho)
        vel, acts = flow.command(t, (px, py), law, "k", "r", (lx, ly), forbidden)
        overridden = overridden or any(isinstance(a, SafetyOverride) for a in acts)
        px, py = px + DT * vel.u[0], py + DT * vel.u[1]
    if verdict is None:
        assert worst < 1.0, (seed, worst)
        return
    # A denial predicts the filter's override on the leader's replayed route. Where the
    # judge's first period (a random velocity) sends the leader another way (round the
    # other side of a region, or into a chatter by a saddle of this random layout's field,
    # as with seed 2235: stuck 1.2 m from the replayed route), the denial says nothing of
    # it. On the same route, within `route` m, the prediction holds up to that much: where
    # the replay's follower just met the filter's margin, the judge's may just miss it
    # (seeds 2414 and 2815, the routes 4.5 and 2.2 cm apart); of seeds 1000-2999 no denied
    # follower stayed clear of it by more.
    route = max(math.dist(q, p[2]) for (_, _, q), p in zip(replayed, path, strict=False))
    if route > ROUTE_TOLERANCE:
        return
    near = clearance <= CTL.safety_margin + route + DT * CTL.speed
    assert overridden or worst >= 1.0 or near, (seed, verdict, clearance, route)
