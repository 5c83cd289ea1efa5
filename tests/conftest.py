"""Shared fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CASE_STUDY = ROOT / "scenarios" / "paper_case_study.toml"
BENCH = ROOT / "benchmarks" / "data"  # copies of ../shared/bench (CI has no ../shared)


@pytest.fixture(scope="session")
def case_study():
    """The validated case-study scenario."""
    from mascot.scenario import load_scenario

    return load_scenario(CASE_STUDY)


@pytest.fixture(scope="session")
def case_study_run(tmp_path_factory, case_study):
    """The case study, simulated once per test session, written to a run directory."""
    from mascot.sim.run import write_outputs
    from mascot.sim.world import simulate

    out = tmp_path_factory.mktemp("case_study")
    write_outputs(simulate(case_study), out, figures=False)
    return out


@pytest.fixture(scope="session")
def case_study_exclusive_run(tmp_path_factory):
    """scenarios/paper_case_study_exclusive.toml, simulated once per test session."""
    from mascot.scenario import load_scenario
    from mascot.sim.run import write_outputs
    from mascot.sim.world import simulate

    out = tmp_path_factory.mktemp("case_study_exclusive")
    sc = load_scenario(ROOT / "scenarios" / "paper_case_study_exclusive.toml")
    write_outputs(simulate(sc), out, figures=False)
    return out
