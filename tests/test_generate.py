"""mascot generate: valid, reproducible scenarios; and the whole system on 20 of them."""

from __future__ import annotations

import tomllib

import pytest

from mascot.cli import main
from mascot.generate import generate, to_toml
from mascot.run import load_run
from mascot.scenario import load_scenario, parse_scenario
from mascot.sim.run import write_outputs
from mascot.sim.world import simulate
from mascot.verify import verify_run


def _gen(*args: str) -> list[str]:
    return ["generate", "--agents", "3", "--regions", "6", "--no-check", *args]


def test_same_seed_same_file(tmp_path, capsys):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    assert main(_gen("--seed", "7", "--out", str(a))) == 0
    assert main(_gen("--seed", "7", "--out", str(b))) == 0
    assert a.read_bytes() == b.read_bytes()
    c = tmp_path / "c.toml"
    main(_gen("--seed", "8", "--out", str(c)))
    assert c.read_bytes() != a.read_bytes()
    sc = load_scenario(a)
    assert len(sc.agents) == 3 and len(sc.regions) == 6


def test_structure():
    data = generate(6, 15, seed=3)
    sc = parse_scenario(tomllib.loads(to_toml(data)))
    ids = {a.id for a in sc.agents}
    # connected, symmetric neighbour graph
    seen, todo = set(), ["1"]
    while todo:
        a = todo.pop()
        if a in seen:
            continue
        seen.add(a)
        todo.extend(sc.agent(a).neighbors)
    assert seen == ids
    for r in sc.requests:
        assert r.to in sc.agent(r.from_).neighbors
    assert isinstance(sc.controller.k, float)


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--agents", "0", "argument --agents: 0 agents: between 1 and 64 are allowed"),
        ("--agents", "65", "argument --agents: 65 agents: between 1 and 64 are allowed"),
        ("--agents", "two", "argument --agents: 'two' is not a whole number"),
        ("--regions", "3", "argument --regions: 3 regions: between 4 and 200 are allowed"),
        ("--regions", "201", "argument --regions: 201 regions: between 4 and 200 are allowed"),
    ],
)
def test_a_bad_count_is_blamed_on_its_option(tmp_path, capsys, option, value, message):
    args = {"--agents": "2", "--regions": "5", "--seed": "1", "--out": str(tmp_path / "x")}
    args[option] = value
    with pytest.raises(SystemExit) as exc:
        main(["generate", *(part for item in args.items() for part in item)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1] == f"mascot generate: error: {message}"
    assert str(tmp_path / "x") not in err  # not the output file's fault
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(20))
def test_generated_scenarios_run_and_verify_clean(tmp_path, seed):
    sc = parse_scenario(tomllib.loads(to_toml(generate(3, 6, seed, horizon=40.0))))
    write_outputs(simulate(sc), tmp_path, figures=False)
    report = verify_run(tmp_path)
    assert report.ok, "\n".join(v.format_line() for v in report.violations)
    run = load_run(tmp_path)
    assert run.t_end == pytest.approx(40.0)


@pytest.mark.parametrize(
    "flag, value, reason",
    [
        ("--services", "1.5", "not a probability"),
        ("--formations", "x", "not a number"),
        ("--horizon", "soon", "neither 'auto' nor a number"),
        ("--horizon", "-3", "not a horizon"),
    ],
)
def test_bad_options_are_one_line(tmp_path, capsys, flag, value, reason):
    with pytest.raises(SystemExit) as e:
        main(_gen("--seed", "1", flag, value, "--out", str(tmp_path / "x.toml")))
    assert e.value.code == 2
    assert reason in capsys.readouterr().err


def test_forbidden_followers_option_draws_formations_to_constrained_followers(monkeypatch):
    # which requests are drawn does not depend on k, which generate computes last (the
    # rule for k is most of each call's time here; test_default_draw_is_unchanged_by_the_new_option
    # and the golden scenarios check k)
    monkeypatch.setattr("mascot.generate.choose_k", lambda ws: 8.0)

    def constrained(data):
        bad = {a["id"] for a in data["agents"] if "G !" in a["task"]}
        return [r for r in data["requests"] if r["kind"] == "formation" and r["to"] in bad]

    default = [constrained(generate(8, 20, s)) for s in range(6)]
    assert not any(default), "by default no formation goes to a follower with G !"
    # any() stops at the first seed that opens one (seed 1 today): the same six seeds
    opened = (constrained(generate(8, 20, s, forbidden_followers=1.0)) for s in range(6))
    assert any(opened)


def test_default_draw_is_unchanged_by_the_new_option():
    # forbidden_followers = 0 consumes no random numbers: the golden scenarios stay valid
    from pathlib import Path

    golden = Path(__file__).parent / "golden" / "scenarios" / "gen_s1.toml"
    assert to_toml(generate(8, 30, 1)) == golden.read_text()


@pytest.mark.slow
def test_screening_drops_requests_that_can_never_be_sent():
    from mascot.sim.generate_checked import screen

    data = generate(2, 6, 4, comm_radius=0.05)
    assert data["requests"], "the draw should ask for something"
    s = screen(data, horizon=20.0)
    assert s.clean
    assert s.data["requests"] == []
    assert set(s.dropped) == {r["name"] for r in data["requests"]}
    assert all("never sent" in why for why in s.dropped.values())


@pytest.mark.slow
@pytest.mark.parametrize(
    "agents, regions, seed, twice", [(3, 8, 1, True), (4, 12, 2, False)], ids=["3-8-1", "4-12-2"]
)
def test_checked_scenario_is_clean_when_simulated_again(tmp_path, agents, regions, seed, twice):
    """The independent judge: the written file, simulated afresh and verified from its files.

    ``twice``: the same command again writes the same bytes (the screening simulations are
    deterministic); checked on the small draw only, since each checked generation
    simulates its candidate (the large one's second run would add about 12 s).
    """
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    args = ["generate", "--agents", str(agents), "--regions", str(regions), "--seed", str(seed)]
    assert main([*args, "--out", str(a)]) == 0
    if twice:
        assert main([*args, "--out", str(b)]) == 0
        assert a.read_bytes() == b.read_bytes()
    sc = load_scenario(a)
    write_outputs(simulate(sc), tmp_path / "run", figures=False)
    report = verify_run(tmp_path / "run")
    assert report.ok, "\n".join(v.format_line() for v in report.violations)
    run = load_run(tmp_path / "run")
    for entry in run.requests:
        assert entry["finished_at"] is not None, entry
        assert entry["finished_at"] <= sc.horizon
    for key, worst in run.summary["max_normalised_error"].items():
        assert worst < 1.0, key
