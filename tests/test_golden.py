"""The run files are byte-identical to the recorded golden hashes (tests/golden/record.py).

A change that is meant to alter what runs record regenerates the hashes on purpose:
``python tests/golden/record.py --update --with-launch``.
"""

from __future__ import annotations

import json

import pytest

from .conftest import golden_record

record = golden_record()

WANT = json.loads(record.HASHES.read_text())
# The suite runs the quick cases and one generated scenario; `record.py --check` runs all.
SUITE = ("case_study", "repeat_requests", "gen_s1")


@pytest.mark.slow
@pytest.mark.parametrize("case", SUITE)
def test_in_process_run_is_byte_identical(case, tmp_path):
    assert record.run_case(case, tmp_path / case) == WANT[case]


@pytest.mark.slow
def test_lockstep_launch_is_byte_identical(case_study_launch_run):
    summary = json.loads((case_study_launch_run / "summary.json").read_text())
    runtime = summary["runtime"]  # a distributed run, completed, in lockstep
    assert runtime["clock"] == "lockstep" and runtime["completed"] and not runtime["agents_lost"]
    got = record.digests(case_study_launch_run)
    assert got == WANT["case_study_launch"]
    other = WANT[record.LAUNCH_CASES["case_study_launch"]]
    assert {f: got[f] for f in record.FILES[:3]} == {f: other[f] for f in record.FILES[:3]}
