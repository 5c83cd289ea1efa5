"""A property-based fuzzer of scenario files: mutations of the case study.

Whatever the mutation, reading it gives a :class:`~mascot.scenario.Scenario` or one
:class:`~mascot.errors.ScenarioError` line (exit status 2 from the command line), never
another exception; a file the documentation calls invalid is never accepted; an accepted
one plans or fails with a :class:`~mascot.errors.MascotError`. The longer run is
``benchmarks/scenario_fuzz.py`` (subprocesses, time bounds, ``mascot run``).
"""

from __future__ import annotations

import tomllib

import pytest
from hypothesis import HealthCheck, given, settings

from mascot.errors import MascotError, ScenarioError
from mascot.planning import plan_task
from mascot.scenario import Scenario, load_scenario, parse_scenario

from .scenario_mutations import CASE_DATA, data_mutants, documented_invalid, text_mutants

FUZZ = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def _plan_all(sc: Scenario) -> None:
    ws = sc.workspace_geometry()
    for a in sc.agents:
        try:
            plan_task(ws, a.start, a.task, agent=a.id)
        except MascotError:
            pass  # an infeasible local task is a reported error, not a crash


def test_the_case_study_is_valid_for_the_judge_too():
    assert documented_invalid(CASE_DATA) is None
    parse_scenario(CASE_DATA)


@pytest.mark.slow
@FUZZ
@given(data_mutants())
def test_data_mutants_are_accepted_or_rejected_in_one_line(data):
    try:
        sc = parse_scenario(data, source="fuzz.toml")
    except ScenarioError as err:
        assert "\n" not in str(err) and str(err).startswith("fuzz.toml: ")
        return
    why = documented_invalid(data)
    assert why is None, f"accepted although the docs call it invalid: {why}"
    _plan_all(sc)


@pytest.mark.slow
@FUZZ
@given(text_mutants())
def test_text_mutants_are_accepted_or_rejected_in_one_line(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "s.toml"
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    try:
        sc = load_scenario(path)
    except ScenarioError as err:
        assert "\n" not in str(err) and str(err).startswith(f"{path}: ")
        return
    why = documented_invalid(tomllib.loads(text))
    assert why is None, f"accepted although the docs call it invalid: {why}"
    _plan_all(sc)
