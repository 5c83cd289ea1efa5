"""The case study of Section V, checked from the written files alone."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mascot.run import load_run

SIX = {"F43", "S12", "S31", "S13", "F24", "F31"}
FORBIDDEN = {"2": ["R0"], "3": ["R0"]}  # G !R0 in the local tasks of R2 and R3


@pytest.fixture(scope="module")
def run(case_study_run):
    return load_run(case_study_run)


def test_every_contingent_task_is_sent_confirmed_and_finished_in_time(run):
    reqs = {r["name"]: r for r in run.summary["requests"]}
    assert set(reqs) == SIX
    horizon = run.summary["scenario"]["horizon"]
    for name, r in reqs.items():
        assert r["sent_at"] is not None, name
        assert r["sent_at"] <= r["confirmed_at"] <= r["finished_at"] <= horizon, name


def test_confirmation_order(run):
    """The paper's order is F43; S12 and S31; S13; F24; F31. Here F31 is confirmed at the
    same meeting of R1 and R3 as S13 (docs/case-study.md explains why), so the order is
    F43; S12 and S31; S13 and F31; F24."""
    order = sorted(run.summary["requests"], key=lambda r: r["confirmed_at"])
    names = [r["name"] for r in order]
    assert names[0] == "F43"
    assert set(names[1:3]) == {"S12", "S31"}
    assert set(names[3:5]) == {"S13", "F31"}
    assert names[5] == "F24"


def test_formation_error_stays_inside_the_funnel(run):
    """h_ij of Eq. (6) from confirmation to release, recomputed from the trajectories."""
    sc = run.scenario
    for req in run.summary["requests"]:
        if req["kind"] != "formation":
            continue
        spec = next(r for r in sc["requests"] if r["name"] == req["name"])
        lead, fol = run.trajectories[req["from"]], run.trajectories[req["to"]]
        t0, t1 = req["confirmed_at"], req["finished_at"]
        sel = (lead.t >= t0 + 1e-9) & (lead.t <= t1 + 1e-9)
        e = np.stack([lead.x[sel] - fol.x[sel], lead.y[sel] - fol.y[sel]], axis=1) - spec["offset"]
        mu = np.sum(e * e, axis=1)
        rho = (spec["rho0"] - spec["rho_inf"]) * np.exp(-spec["rate"] * (lead.t[sel] - t0)) + spec[
            "rho_inf"
        ]
        assert sel.sum() > 10
        assert np.all(mu < rho), (req["name"], float(np.max(mu / rho)))
        # and formation.csv agrees
        f = run.formations[req["name"]]
        assert np.all(f.h) and np.max(f.mu / f.rho) < 1.0


def test_no_agent_enters_a_forbidden_region_in_any_mode(run):
    regions = {r["name"]: r for r in run.scenario["regions"]}
    for agent, names in FORBIDDEN.items():
        tr = run.trajectories[agent]
        for n in names:
            c, r = regions[n]["center"], regions[n]["radius"]
            gap = np.hypot(tr.x - c[0], tr.y - c[1]) - r
            assert gap.min() > 0.0, (agent, n, float(gap.min()))
    # R3 follows R4 at 0.3 m for F43 and R1 ... the followers were in form mode
    assert any(set(tr.mode) == {"nav", "form"} for tr in run.trajectories.values())


def test_no_message_crosses_more_than_the_radius(run):
    r = run.scenario["comm_radius"]
    kinds = {"request_sent", "request_confirmed", "request_denied"}
    checked = 0
    for e in run.events:
        if e["type"] in kinds:
            a, b = run.trajectories[e["agent"]], run.trajectories[e["peer"]]
            pa, pb = a.position_at(e["t"]), b.position_at(e["t"])
            assert math.dist(pa, pb) <= r + 1e-9, e
            checked += 1
    assert checked >= 12


def test_initial_plans_are_recorded(run):
    plans = {a["id"]: a["initial_plan"] for a in run.summary["agents"]}
    assert plans["3"] == {"prefix": ["R4", "R3"], "suffix": ["R5"]}
