"""benchmarks/generate_sweep.py (docs/performance.md, "Generated scenarios"), small: a row is
clean only when every request finished, verify is clean and every funnel held; rows are
merged into the JSON as they finish and ``--resume`` does not run them again."""

from __future__ import annotations

import json

import pytest

from .conftest import ROOT, load_script

sweep = load_script(ROOT / "benchmarks" / "generate_sweep.py")

GOOD = {
    "N": 4,
    "M": 15,
    "seed": 1,
    "requests": 5,
    "finished": 5,
    "horizon": 25.0,
    "max_mu_over_rho": 0.9,
    "violations": 0,
}


@pytest.mark.parametrize(
    "change",
    [
        {"finished": 4},
        {"violations": 1},
        {"max_mu_over_rho": 1.0},
        {"error": "no clean scenario in 5 candidates"},
    ],
)
def test_a_row_is_clean_only_when_everything_held(change):
    assert sweep.is_clean(GOOD)
    assert not sweep.is_clean({**GOOD, **change})


def test_markdown_shows_the_error_of_a_row_that_gave_up():
    bad = {"N": 16, "M": 60, "seed": 3, "error": "no clean scenario | in 5 candidates"}
    text = sweep.markdown([GOOD, bad], ["N", "M", "seed", "requests", "finished"])
    lines = text.splitlines()
    assert len(lines) == 4
    assert lines[2] == "| 4 | 15 | 1 | 5 | 5 |"
    assert "error: no clean scenario / in 5 candidates" in lines[3]
    assert lines[3].count("|") == 6


@pytest.mark.slow
def test_sweep_rows_are_clean_merged_and_resumed(tmp_path, monkeypatch, capsys):
    out = tmp_path / "rows.json"
    out.write_text(json.dumps([{**GOOD, "N": 99}]))  # a row of another size is kept
    assert sweep.main(["--sizes", "3x8", "--seeds", "1", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert [(r["N"], r["M"], r["seed"]) for r in rows] == [(3, 8, 1), (99, 15, 1)]
    row = rows[0]
    assert sweep.is_clean(row), row
    assert row["candidates"] >= 1 and row["simulations"] >= 1 and row["horizon"] > 0

    def no_run(*args, **kwargs):
        raise AssertionError("--resume ran a row the JSON already has")

    monkeypatch.setattr(sweep, "one", no_run)
    capsys.readouterr()
    args = ["--sizes", "3x8", "--seeds", "1", "--json", str(out), "--resume", "--markdown"]
    assert sweep.main(args) == 0
    assert "| 3 | 8 | 1 |" in capsys.readouterr().out
    assert json.loads(out.read_text()) == rows


def test_render_runs_nothing_and_shows_every_held_row(tmp_path, monkeypatch, capsys):
    out = tmp_path / "rows.json"
    out.write_text(json.dumps([GOOD, {**GOOD, "seed": 12}]))

    def no_run(*args, **kwargs):
        raise AssertionError("--render ran a row")

    monkeypatch.setattr(sweep, "one", no_run)
    assert sweep.main(["--sizes", "4x15,8x30", "--json", str(out), "--render", "--markdown"]) == 0
    text = capsys.readouterr().out
    assert "| 4 | 15 | 1 | 5 |" in text and "| 4 | 15 | 12 | 5 |" in text
    assert "2 of 2 scenarios clean" in text
