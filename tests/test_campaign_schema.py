"""Campaign files (docs/campaigns.md): every bad input is one line naming the file, the
field and the reason (exit 2); the axes expand into the documented cases."""

from __future__ import annotations

import json

import pytest

from mascot.campaign import Case, expand, load_campaign, parse_campaign, row_of
from mascot.campaign.cases import case_data, fingerprint, set_path
from mascot.campaign.schema import CampaignError
from mascot.cli import main

from .conftest import ROOT

PATROL = (ROOT / "scenarios" / "patrol.toml").as_posix()
FILE_BASE = f'name = "x"\n[base]\nscenario = "{PATROL}"\n'
GEN_BASE = 'name = "x"\n[base.generate]\nagents = 3\nregions = 5\n'

BAD = [
    ('name = "x"', "bad.toml: base: missing field"),
    ('name = = "x"', "bad.toml: TOML syntax error"),
    ('name = "x"\nbogus = 1\n' + GEN_BASE[11:], "bad.toml: bogus: unknown field"),
    ('name = "x"\n[base]\nscenario = "nope.toml"', "bad.toml: base.scenario: nope.toml:"),
    (
        FILE_BASE + "generate = { agents = 2, regions = 5 }",
        "bad.toml: base: give exactly one of scenario (a file) and [base.generate]",
    ),
    (
        FILE_BASE + "[grid]\ncomm_radius = [1.0, -2.0]",
        "bad.toml: grid.comm_radius[1]: -2.0: comm_radius: must be > 0, got -2.0",
    ),
    (
        FILE_BASE + '[grid]\n"controller.gain" = [1.0]',
        "bad.toml: grid.controller.gain: 1.0: controller.gain: unknown field",
    ),
    (
        FILE_BASE + '[grid]\n"planner.objective" = ["optimal", "best"]',
        "bad.toml: grid.planner.objective[1]: 'best': planner.objective:",
    ),
    (
        FILE_BASE + "[grid]\nseed = [1, 2]",
        "bad.toml: grid.seed: a generator argument: the base is a scenario file",
    ),
    (
        "repetitions = 2\n" + FILE_BASE,
        "bad.toml: repetitions: a scenario file runs the same",
    ),
    (
        FILE_BASE + '[grid]\n"agents[7].start" = [[1, 1]]',
        "bad.toml: grid.agents[7].start: agents[7]: no such element in the base scenario",
    ),
    (
        'name = "x"\n[base.generate]\nagents = 0\nregions = 5',
        "bad.toml: base.generate.agents: must be >= 1, got 0",
    ),
    (GEN_BASE + "services = 1.5", "bad.toml: base.generate.services: must be <= 1, got 1.5"),
    (
        GEN_BASE + 'horizon = "auto"',
        'bad.toml: base.generate: horizon "auto" needs check = true',
    ),
    (GEN_BASE + "[grid]\nseed = { start = 1 }", "bad.toml: grid.seed.count: missing field"),
    (
        GEN_BASE + "[grid]\nseed = { start = 1, count = 0 }",
        "bad.toml: grid.seed.count: must be >= 1, got 0",
    ),
    (GEN_BASE + "[grid]\nseed = []", "bad.toml: grid.seed: no values"),
    (
        GEN_BASE + "[grid]\ncomm_radius = 3",
        "bad.toml: grid.comm_radius: must be an array of values or { start, count, step }",
    ),
    (
        GEN_BASE + "[grid]\ncomm_radius = [1.0, nan]",
        "bad.toml: grid.comm_radius[1]: must be a finite number, got nan",
    ),
    (
        GEN_BASE + "[grid]\ncomm_radius = [1.0, { a = 1 }]",
        "bad.toml: grid.comm_radius[1]: must be a number, a string, true/false or an array",
    ),
    (
        GEN_BASE + '[grid]\n"bad path" = [1]',
        "bad.toml: grid.bad path: not a dotted path such as controller.speed",
    ),
    (GEN_BASE + "[grid]\nname = ['a']", "bad.toml: grid.name: the case names the scenario"),
    (
        GEN_BASE + "[zip]\nseed = [1, 2]\nagents = [1, 2, 3]",
        "bad.toml: zip.agents: 3 values, but zip.seed has 2: zipped axes have one length",
    ),
    (
        GEN_BASE + "[grid]\nseed = [1]\n[zip]\nseed = [2]",
        "bad.toml: zip.seed: the axis is also in [grid]",
    ),
    (
        "repetitions = 2\n" + GEN_BASE + "[grid]\nseed = [1, 2]",
        "bad.toml: repetitions: seed is already an axis",
    ),
    (
        GEN_BASE
        + "[grid]\nseed = { start = 1, count = 1000 }\nagents = { start = 1, count = 1000 }",
        "bad.toml: 1000000 cases: at most 100000 are allowed",
    ),
    ("case_timeout = 0\n" + GEN_BASE, "bad.toml: case_timeout: must be > 0, got 0"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m.split(": ", 2)[1] for _, m in BAD])
def test_a_bad_campaign_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, text, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.toml").write_text(text + "\n")
    assert main(["sweep", "bad.toml", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mascot: error: {message}"), err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_a_missing_or_unreadable_file(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "none.toml"), "--dry-run"]) == 2
    assert "none.toml: " in capsys.readouterr().err
    assert main(["sweep", str(tmp_path), "--dry-run"]) == 2
    assert "is a directory, not a file" in capsys.readouterr().err


def test_running_needs_out_and_report_needs_a_sweep(tmp_path, capsys):
    (tmp_path / "c.toml").write_text(FILE_BASE)
    assert main(["sweep", str(tmp_path / "c.toml")]) == 2
    assert "--out DIR is required" in capsys.readouterr().err
    assert main(["sweep"]) == 2
    assert "give a CAMPAIGN file, or --report DIR" in capsys.readouterr().err
    assert main(["sweep", "--report", str(tmp_path)]) == 2
    assert "campaign.json: no sweep here" in capsys.readouterr().err


def _campaign(text: str, tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(text)
    return load_campaign(path)


def test_grid_zip_and_repetitions_expand_in_order(tmp_path):
    c = _campaign(
        "repetitions = 2\n"
        + GEN_BASE
        + "[grid]\ncomm_radius = [1.0, 2.0]\n"
        + '[zip]\n"controller.speed" = [0.5, 0.8]\n"controller.formation_gain" = [1, 2]\n',
        tmp_path,
    )
    cases = expand(c)
    assert [k.id for k in cases] == [f"{i:04d}" for i in range(8)]
    assert cases[0].params == {
        "comm_radius": 1.0,
        "controller.speed": 0.5,
        "controller.formation_gain": 1,
        "seed": 1,
    }
    assert [k.params["seed"] for k in cases[:2]] == [1, 2]
    assert [k.params["controller.speed"] for k in cases[:4]] == [0.5, 0.5, 0.8, 0.8]
    assert [k.params["comm_radius"] for k in cases] == [1.0] * 4 + [2.0] * 4


def test_a_range_and_an_array_valued_axis(tmp_path):
    c = _campaign(
        FILE_BASE
        + "[grid]\ncomm_radius = { start = 0.5, count = 3, step = 0.25 }\n"
        + '"agents[0].start" = [[1.2, 1.0], [1.0, 1.2]]\n',
        tmp_path,
    )
    cases = expand(c)
    assert [k.params["comm_radius"] for k in cases[::2]] == [0.5, 0.75, 1.0]
    data = case_data(c, cases[1].params, {"agents": [{"id": "1", "start": [0, 0]}]})
    assert data["agents"][0]["start"] == [1.0, 1.2]


def test_set_path_creates_missing_tables_and_names_a_bad_part():
    data: dict = {"agents": [{"id": "1"}], "comm_radius": 1.0}
    set_path(data, "controller.formation_gain", 3.0)
    set_path(data, "agents[0].start", [1, 2])
    assert data["controller"] == {"formation_gain": 3.0}
    assert data["agents"][0]["start"] == [1, 2]
    with pytest.raises(KeyError, match="comm_radius is not a table"):
        set_path(data, "comm_radius.x", 1)
    with pytest.raises(KeyError, match=r"agents\[3\]: no such element"):
        set_path(data, "agents[3].start", 1)


def test_the_fingerprint_follows_what_decides_the_rows(tmp_path):
    a = parse_campaign({"name": "x", "base": {"scenario": PATROL}, "grid": {"horizon": [2.0]}})
    b = parse_campaign({"name": "x", "base": {"scenario": PATROL}, "grid": {"horizon": [3.0]}})
    same = parse_campaign(
        {"name": "x", "base": {"scenario": PATROL}, "grid": {"horizon": [2.0]}, "case_timeout": 9}
    )
    assert fingerprint(a) != fingerprint(b)
    assert fingerprint(a) == fingerprint(same)  # a timeout decides no row that ran


def test_campaign_error_is_a_mascot_error():
    err = CampaignError("c.toml", "grid.x", "bad")
    assert str(err) == "c.toml: grid.x: bad"
    assert str(CampaignError("c.toml", "", "bad")) == "c.toml: bad"


def test_row_of_counts_rounds_times_and_funnels():
    summary = {
        "requests": [
            {"round": "S#1", "sent_at": 1.0, "confirmed_at": 1.01, "finished_at": 3.5},
            {"round": "F#1", "sent_at": 2.0, "confirmed_at": 2.01, "finished_at": None},
            {"round": None, "sent_at": None, "confirmed_at": None, "finished_at": None},
        ],
        "max_normalised_error": {"2->1": 0.4, "1->2": 0.25},
    }

    class Sc:
        name = "s"
        agents = ("1", "2")

    row = row_of(summary, {"violations": 0, "pending": 1, "status": "pending"}, Sc())
    assert row["requests"] == 3 and row["sent"] == 2 and row["confirmed"] == 2
    assert row["finished"] == 1 and row["finish_mean_s"] == 2.5 == row["finish_max_s"]
    assert json.loads(row["finish_s"]) == {"S#1": 2.5}
    assert row["mu_rho_max"] == 0.4 and list(json.loads(row["mu_rho"])) == ["1->2", "2->1"]
    assert row["clean"] is False and row["verdict"] == "pending" and row["status"] == "ok"


def test_the_shipped_campaigns_load(capsys):
    for path in sorted((ROOT / "campaigns").glob("*.toml")):
        c = load_campaign(path)
        assert expand(c), path
    assert isinstance(expand(load_campaign(ROOT / "campaigns" / "patrol_radio.toml"))[0], Case)
