"""docs/case-study.md and docs/control.md quote only numbers that a fresh run of the case
study produces."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import case_study_numbers  # noqa: E402


def _numbers(run, exclusive):
    numbers = case_study_numbers.compute(run)
    numbers.update(case_study_numbers.compute_exclusive(exclusive))
    return numbers


@pytest.mark.parametrize("doc", case_study_numbers.DOCS, ids=lambda p: p.name)
def test_case_study_doc_numbers_match_a_fresh_run(case_study_run, case_study_exclusive_run, doc):
    numbers = _numbers(case_study_run, case_study_exclusive_run)
    _, stale = case_study_numbers.substitute(doc.read_text(), numbers)
    assert not stale, (
        f"{doc.name} is stale; run `python tools/case_study_numbers.py RUN --write`: "
        + "; ".join(stale)
    )


def test_every_marked_key_is_computed(case_study_run, case_study_exclusive_run):
    numbers = _numbers(case_study_run, case_study_exclusive_run)
    text = "".join(doc.read_text() for doc in case_study_numbers.DOCS)
    keys = case_study_numbers._INLINE.findall(text) + case_study_numbers._BLOCK.findall(text)
    assert keys, "the doc marks no numbers"
    assert {k for k, _ in keys} <= set(numbers)


def test_a_wrong_number_is_caught(case_study_run):
    numbers = case_study_numbers.compute(case_study_run)
    doc = "R4 asks at <!--n:f43_sent-->9.99 s<!--/n-->."
    _, stale = case_study_numbers.substitute(doc, numbers)
    assert stale and "f43_sent" in stale[0]
