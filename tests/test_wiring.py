"""The controller on the robot (docs/control.md section 9.9): the agent returns a velocity in
every mode, the world only integrates robot models, the follower never uses what it could
not sense, and the funnel is never lost to rounding."""

from __future__ import annotations

import copy
import csv
import json
import math

import pytest

from mascot.agent import Observation, StepResult, Velocity, agent_from_scenario
from mascot.agent.messages import FormationRequest, Message
from mascot.errors import ScenarioError
from mascot.scenario import parse_scenario
from mascot.sim.run import write_outputs
from mascot.sim.world import World, simulate
from mascot.verify import verify_run

from .conftest import two_agents

# Two agents 3 m apart, F12 with offset [0, 0], rho0 = 14, rate = 10, the default gain 2,
# no forbidden regions: a wide funnel that shrinks fast, the follower far from its place.
REPRO = two_agents(
    starts=((-1.5, 0.0), (1.5, 0.0)),
    tasks=("GF A", "GF A"),
    comm_radius=4.0,
    horizon=8.0,
    workspace={"center": [0.0, 0.0], "radius": 5.0},
    regions=[
        {"name": "A", "center": [-3.0, 0.0], "radius": 0.3},
        {"name": "B", "center": [3.0, 2.0], "radius": 0.3},
    ],
    requests=[
        {
            "name": "F12",
            "from": "1",
            "to": "2",
            "kind": "formation",
            "task": "F B",
            "offset": [0.0, 0.0],
            "rho0": 14.0,
            "rho_inf": 0.01,
            "rate": 10.0,
            "trigger": {"at": 0.0},
        }
    ],
    controller={"k": 4.0, "dt": 0.01},
)


def _ratios(path):
    with open(path / "formation.csv") as f:
        return [(float(r["mu"]) / float(r["rho"]), r) for r in csv.DictReader(f)]


def test_the_reproduction_keeps_its_funnel(tmp_path):
    res = simulate(parse_scenario(copy.deepcopy(REPRO)))
    summary = write_outputs(res, tmp_path, figures=False)
    types = [e["type"] for e in res.events]
    assert "request_confirmed" in types
    assert "funnel_restarted" not in types and "safety_override" not in types
    ratios = [r for r, _ in _ratios(tmp_path)]
    assert len(ratios) > 50 and max(ratios) < 1.0
    # one number in three places: summary.json, formation.csv and verify
    assert summary["max_normalised_error"]["1->2"] == pytest.approx(max(ratios), rel=1e-12)
    report = verify_run(tmp_path)
    assert report.ok, report
    funnel = [
        c.data["max_mu_over_rho"]
        for a in report.agents
        for c in a.checks
        if c.data.get("max_mu_over_rho") is not None
    ]
    assert funnel and funnel[0] == pytest.approx(max(ratios), rel=1e-9)


def test_every_control_is_a_velocity_and_the_world_holds_no_controller(tmp_path):
    sc = parse_scenario(copy.deepcopy(REPRO))
    w = World(sc)
    seen = []
    for _ in range(40):
        obs = {a.id: w.observe(a.id) for a in w.agents}
        results = {a.id: a.step(obs[a.id]) for a in w.agents}
        seen.extend(r.mode for r in results.values())
        assert all(isinstance(r.control, Velocity) for r in results.values())
        before = {a: tuple(p) for a, p in w.positions.items()}
        w.advance(results)
        for a, r in results.items():  # the world moves each robot by dt * u, nothing else
            assert w.positions[a][0] == pytest.approx(
                before[a][0] + sc.controller.dt * r.control.u[0]
            )
            assert w.positions[a][1] == pytest.approx(
                before[a][1] + sc.controller.dt * r.control.u[1]
            )
    assert "form" in seen


class Leader:
    """A stand-in leader: asks ``2`` for a formation, runs off at 4 m/s (beyond the bound
    the follower assumes) and, once out of range, turns to ``turn``."""

    def __init__(self, turn):
        self.id = "1"
        self.turn = turn
        self.gone = False
        self.sent = False

    def velocity(self, obs: Observation) -> tuple[float, float]:
        self.gone = self.gone or (self.sent and "2" not in obs.neighbors)
        return self.turn if self.gone else (4.0, 0.0)

    def step(self, obs: Observation) -> StepResult:
        out = ()
        if not self.sent:
            self.sent = True
            body = FormationRequest("F B", (0.3, 0.0), 4.0, 0.01, 2.0, 2.0)
            out = (Message("1:1", "1", "2", "request", "F12#1", obs.t, body=body),)
        return StepResult(Velocity(self.velocity(obs)), out, (), "nav", "B")


class Recorder:
    def __init__(self, agent):
        self.agent = agent
        self.id = agent.id
        self.log = []

    def step(self, obs: Observation) -> StepResult:
        res = self.agent.step(obs)
        self.log.append((obs.t, "1" in obs.neighbors, res.mode, res.control.u))
        return res


OUT = {
    **copy.deepcopy(REPRO),
    "comm_radius": 1.0,
    "agents": [
        {"id": "1", "start": [0.0, 0.0], "neighbors": ["2"], "task": "GF A"},
        {"id": "2", "start": [-0.3, 0.0], "neighbors": ["1"], "task": "GF A"},
    ],
    "requests": [
        {
            "name": "F12",
            "from": "1",
            "to": "2",
            "kind": "formation",
            "task": "F B",
            "offset": [0.3, 0.0],
            "rho0": 4.0,
            "rho_inf": 0.01,
            "rate": 2.0,
        }
    ],
    "controller": {"k": 4.0, "dt": 0.01, "follower_speed": 3.0},
}


def _run_out_of_range(turn):
    sc = parse_scenario(copy.deepcopy(OUT))
    follower = Recorder(agent_from_scenario(sc, "2"))
    w = World(sc, [Leader(turn), follower])
    for _ in range(220):
        w.step()
    return follower.log


def test_out_of_range_the_command_does_not_depend_on_where_the_leader_went():
    a = _run_out_of_range((4.0, 0.0))
    b = _run_out_of_range((4.0, -4.0))
    c = _run_out_of_range((5.0, 3.0))
    lost = [i for i, (_, sensed, mode, _) in enumerate(a) if mode == "form" and not sensed]
    assert lost, "the leader never left the range in formation mode"
    assert [x[1] for x in a] == [x[1] for x in b] == [x[1] for x in c]
    assert a == b == c  # the same commands, whatever the leader did beyond r
    # dead reckoning for 0.5 s, then holding still, until the protocol gives up
    t_lost = a[lost[0]][0]
    moving = [u for (t, s, m, u) in a if m == "form" and not s and t - t_lost < 0.45]
    still = [u for (t, s, m, u) in a if m == "form" and not s and t - t_lost > 0.55]
    assert any(math.hypot(*u) > 0 for u in moving)
    assert still and all(u == (0.0, 0.0) for u in still)
    assert a[-1][2] == "nav"  # given up after the formation timeout


def test_the_validator_rejects_a_formation_that_cannot_be_held():
    data = copy.deepcopy(REPRO)
    data["controller"]["follower_speed"] = 1.0
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(data, source="x.toml")
    msg = str(exc.value)
    assert "requests[0] (request F12)" in msg and "follower_speed" in msg
    assert "\n" not in msg


def test_the_validator_rejects_a_leader_change_too_large_for_the_funnel():
    data = copy.deepcopy(REPRO)
    data["requests"][0]["rho_inf"] = 1e-6
    with pytest.raises(ScenarioError, match=r"requests\[0\] \(request F12\).*leader"):
        parse_scenario(data, source="x.toml")


def test_summary_names_the_new_controller_fields(tmp_path):
    res = simulate(parse_scenario(copy.deepcopy(REPRO)), horizon=0.2)
    write_outputs(res, tmp_path, figures=False)
    ctl = json.loads((tmp_path / "summary.json").read_text())["scenario"]["controller"]
    assert ctl["leader_change"] == 0.5 and ctl["follower_speed"] is None


def test_verify_notes_a_follower_that_moved_while_its_leader_was_beyond_r(tmp_path):
    sc = parse_scenario(copy.deepcopy(OUT))
    w = World(sc, [Leader((4.0, 0.0)), agent_from_scenario(sc, "2")])
    for _ in range(220):
        w.step()
    write_outputs(w.result(2.2), tmp_path, figures=False)
    check = verify_run(tmp_path).agent("1").check("formation F12#1")
    assert check.data["moved_out_of_range"] > 0
    assert any(d.startswith("note: the follower moved in") for d in check.details)
    # a note, not a violation of its own
    assert not [v for v in check.violations if "range" in v.what]


def test_generate_makes_only_holdable_formations_some_toward_forbidden_followers(monkeypatch):
    import tomllib

    # neither the draws nor holdability depend on k, which generate computes last
    monkeypatch.setattr("mascot.generate.choose_k", lambda ws: 8.0)

    from mascot.generate import generate, to_toml
    from mascot.scenario import formation_unholdable

    toward = unicycles = 0
    for seed in (3, 7):
        data = generate(6, 20, seed, forbidden_followers=1.0, unicycles=0.5)
        sc = parse_scenario(tomllib.loads(to_toml(data)))  # valid: the validator agrees
        for r in sc.requests:
            if r.kind == "formation":
                assert formation_unholdable(sc, r) is None
                toward += "G !" in sc.agent(r.to).task
        unicycles += sum(a.robot.model == "unicycle" for a in sc.agents)
    assert toward > 0 and unicycles > 0
    # without the new options the scenario is what it was (robots drawn from their own stream)
    assert "robot" not in to_toml(generate(6, 20, 3))


def test_unicycle_start_facing_out_of_the_workspace_is_rejected():
    data = copy.deepcopy(REPRO)
    data["agents"][1]["start"] = [4.98, 0.0]
    data["agents"][1]["robot"] = {"model": "unicycle", "offset": 0.05}
    with pytest.raises(ScenarioError, match=r"agents\[1\]\.robot\.theta \(agent 2\).*outside"):
        parse_scenario(data, source="x.toml")


def test_the_leader_learns_the_followers_forbidden_regions_from_the_confirmation():
    from mascot.agent.messages import Confirmation

    data = copy.deepcopy(REPRO)
    data["agents"][1]["task"] = "GF A & G !B"
    data["requests"][0]["task"] = "F A"
    sc = parse_scenario(data)
    w = World(sc)
    for _ in range(5):
        w.step()
    leader = w.agents[0]
    assert leader.protocol.follower_forbidden == {"F12#1": ("B",)}
    assert Confirmation(("B",)) != Confirmation(())
