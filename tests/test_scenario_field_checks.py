"""The load check of a field run (docs/control.md 9.12; docs/runtime.md, "Field mode"):
every formation's funnel with leader poses up to the age bound the run uses."""

from __future__ import annotations

import pytest

from mascot.cli import main
from mascot.errors import ScenarioError
from mascot.scenario import load_scenario
from mascot.scenario.field_checks import (
    field_age_bound,
    formation_unholdable_aged,
    largest_field_age,
)

from .conftest import CASE_STUDY


@pytest.fixture(scope="module")
def case_study():
    return load_scenario(CASE_STUDY)


def test_the_case_study_takes_poses_up_to_11_8_ms(case_study, caplog):
    """With leader_change = 0.5 m/s a period and 1 cm funnels, a pose more than one period
    old leaves the funnel little room: the largest age every formation takes is 11.8 ms.
    The default 3 dt is used, with a warning naming each formation and its largest age."""
    forms = [r for r in case_study.requests if r.kind == "formation"]
    assert {r.name for r in forms} == {"F24", "F31", "F43"}
    for r in forms:
        age = largest_field_age(case_study, r, 0.03)
        assert age == pytest.approx(0.011829, abs=1e-6)
        assert formation_unholdable_aged(case_study, r, age) is None
        assert formation_unholdable_aged(case_study, r, 0.03) is not None
    with caplog.at_level("WARNING", logger="mascot.scenario.field_checks"):
        assert field_age_bound(case_study, None, 0.03) == 0.03
    lines = [rec.getMessage() for rec in caplog.records]
    assert len(lines) == 3 and all("up to 0.01183 s old" in x for x in lines), lines
    assert any("(request F43)" in x and "the default 0.03 s" in x for x in lines)
    # a default it takes raises no warning; a bound given is kept when it holds
    caplog.clear()
    assert field_age_bound(case_study, None, 0.005) == 0.005
    assert field_age_bound(case_study, 0.0118, 0.03) == 0.0118
    assert not caplog.records


def test_a_bound_a_formation_cannot_take_is_one_line_naming_it(case_study):
    with pytest.raises(ScenarioError) as exc:
        field_age_bound(case_study, 0.03, 0.03)
    text = str(exc.value)
    assert "\n" not in text
    assert text.startswith(f"{case_study.source}: requests[")
    assert "(request F24)" in text
    assert "with --max-age 0.03: the funnel can be lost" in text
    assert "mu/rho" in text and "the largest age bound it allows is 0.01183 s" in text


@pytest.mark.parametrize("command", ["robot", "field"])
def test_mascot_robot_and_field_refuse_it_with_exit_status_2(command, tmp_path, capsys):
    extra = ["--id", "1"] if command == "robot" else ["--out", str(tmp_path / "run")]
    assert main([command, str(CASE_STUDY), *extra, "--max-age", "0.03"]) == 2
    err = capsys.readouterr().err
    assert "(request F24): cannot be held at dt = 0.01 with --max-age 0.03: " in err
    assert "Traceback" not in err
    assert not (tmp_path / "run").exists()
