"""The journal, the table and the report's statistics of ``mascot sweep`` (no simulation)."""

from __future__ import annotations

import math
from collections import deque

import pytest

from mascot.campaign import Case
from mascot.campaign.execute import Task, failed_row
from mascot.campaign.pool import MAX_STARTS, _retry
from mascot.campaign.report import axis_stats, quartiles, wilson
from mascot.campaign.schema import parse_campaign
from mascot.campaign.table import Journal, columns, csv_text, read_journal


def _record(case: str, **row):
    return {"row": {"case": case, **row}, "summary": None, "verdict": None}


def test_the_journal_keeps_whole_lines_and_ignores_one_cut_short(tmp_path):
    j = Journal(tmp_path / "rows.jsonl")
    j.add(_record("0000", status="ok"))
    j.add(_record("0001", status="ok"))
    j.close()
    with open(tmp_path / "rows.jsonl", "ab") as f:
        f.write(b'{"row": {"case": "0002"')  # the kill came mid-line
    assert sorted(read_journal(tmp_path / "rows.jsonl")) == ["0000", "0001"]
    assert read_journal(tmp_path / "none.jsonl") == {}


def test_csv_cells(tmp_path):
    rows = [{"case": "0000", "x": 0.1, "ok": True, "n": None, "s": 'a,"b"'}]
    text = csv_text(rows, ["case", "x", "ok", "n", "s"])
    assert text == 'case,x,ok,n,s\n0000,0.1,true,,"a,""b"""\n'
    assert columns(["r"])[:3] == ["case", "r", "scenario"]
    assert columns(["r"])[-2:] == ["wall_s", "attempts"]


def test_a_case_whose_worker_died_twice_is_lost():
    c = parse_campaign({"name": "x", "base": {"scenario": "s.toml"}})
    task = Task(c, Case("0003", {"r": 1.0}))
    pending: deque = deque()
    rows: list = []
    _retry(task, pending, {"0003": 1}, rows.append)
    assert list(pending) == [task] and not rows
    pending.clear()
    _retry(task, pending, {"0003": MAX_STARTS}, rows.append)
    assert not pending and rows[0]["row"]["status"] == "lost"
    assert rows[0]["row"]["attempts"] == MAX_STARTS and rows[0]["row"]["r"] == 1.0
    assert "its worker died 2 times" in rows[0]["row"]["error"]


def test_wilson_and_quartiles():
    low, high = wilson(8, 10)
    assert low == pytest.approx(0.4902, abs=1e-4) and high == pytest.approx(0.9433, abs=1e-4)
    assert wilson(0, 5)[0] == 0.0 and wilson(5, 5)[1] == 1.0
    assert all(math.isnan(v) for v in wilson(0, 0))
    assert quartiles([]) == (None, None, None)
    assert quartiles([2.0]) == (2.0, 2.0, 2.0)
    assert quartiles([1.0, 2.0, 3.0, 4.0, 5.0]) == (3.0, 2.0, 4.0)


def test_axis_stats_group_over_the_other_axes():
    def row(r, clean, fin, status="ok"):
        out = {"r": r, "clean": clean, "status": status, "finish_mean_s": fin}
        return out | {"mu_rho_max": None, "wall_s": 1.0}

    rows = [row(2.0, True, 3.0), row(1.0, False, 5.0), row(1.0, True, 4.0)]
    rows.append(failed_row(Case("0009", {"r": 2.0}), "error", "boom")["row"])
    stats = axis_stats(rows, "r")
    assert [s["value"] for s in stats] == [1.0, 2.0]  # numbers in order
    one, two = stats
    assert (one["cases"], one["ran"], one["clean"], one["rate"]) == (2, 2, 1, 0.5)
    assert (two["cases"], two["ran"], two["clean"], two["rate"]) == (2, 1, 1, 0.5)
    assert one["finish_median_s"] == 4.5 and two["mu_rho_median"] is None
