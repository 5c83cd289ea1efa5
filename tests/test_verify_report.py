"""mascot.verify.report and the package surface: values, JSON, docstrings."""

from __future__ import annotations

import inspect
import json
import math
from pathlib import Path

import pytest

import mascot.verify as verify_pkg
from mascot import spot_adapter as sa
from mascot.verify import Report, Tolerances, Violation
from mascot.verify.report import CheckResult

from .conftest import CASE_STUDY
from .verify_helpers import (
    HOME,
    no_fsync,  # noqa: F401 (autouse fixture)
    tiny_run,
    tiny_speed_validated,  # noqa: F401 (autouse fixture)
)


def test_values_validate() -> None:
    with pytest.raises(ValueError, match="not finite"):
        Violation("1", math.nan, "x", None, "")
    with pytest.raises(ValueError, match="status"):
        CheckResult("c", "pass", "s", violations=(Violation("1", 0.0, "x", None, ""),))
    with pytest.raises(ValueError, match="ok"):
        Report(ok=True, agents=(), violations=[Violation("1", 0.0, "x", 1.0, "")])
    with pytest.raises(ValueError, match="latency"):
        Tolerances(latency=-1.0)
    assert Tolerances().resolved(0.02).finish_slack == pytest.approx(0.020001)
    # latency: the next period, plus the radio's delay (and jitter) in whole periods
    assert Tolerances().resolved(0.01).latency == pytest.approx(0.01)
    assert Tolerances().resolved(0.01, 0.02).latency == pytest.approx(0.03)
    assert Tolerances().resolved(0.01, 0.025).latency == pytest.approx(0.04)
    assert Tolerances().resolved(0.01, 0.02, 0.3).latency == pytest.approx(0.33)


def test_json_of_a_failing_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tiny_run(tmp_path, [], path=lambda a, t: (2.0, 0.9) if a == "1" else HOME[a])
    assert verify_pkg.main_verify(run, as_json=True) == verify_pkg.EXIT_VIOLATED
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is False and data["status"] == "fail"
    (v,) = data["violations"]
    assert v["what"] == "trajectory does not start at the scenario's start"
    assert (v["agent"], v["amount"]) == ("1", pytest.approx(0.1))


def test_pending_exits_0_unless_strict(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tiny_run(tmp_path, [], tasks={"1": "F R1"})
    assert verify_pkg.main_verify(run, as_json=True) == verify_pkg.EXIT_OK
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is True and data["status"] == "pending"
    assert [p["what"] for p in data["pending"]] == ["co-safe obligation pending at the end"]
    assert verify_pkg.main_verify(run, as_json=False, strict=True) == verify_pkg.EXIT_VIOLATED
    assert "1 obligation(s) PENDING at the horizon" in capsys.readouterr().out


def test_every_public_function_is_documented() -> None:

    mods = [verify_pkg] + [
        getattr(verify_pkg, m)
        for m in (
            "consistency",
            "context",
            "formations",
            "kinematics",
            "local",
            "progress",
            "protocol",
            "report",
            "run",
            "services",
            "specification",
            "trace",
        )
    ]
    for mod in mods:
        assert mod.__doc__, mod.__name__
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                assert obj.__doc__ and obj.__doc__.strip(), f"{mod.__name__}.{name}"
    for name in (
        "top_conjuncts",
        "mp_class",
        "recurrence_body",
        "forbidden_by_safety",
    ):
        assert getattr(sa, name).__doc__, name
    assert CASE_STUDY.exists()


def test_cli_flags_scenario_and_strict(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``mascot verify RUN [--strict] [--scenario FILE]`` through the command line."""
    from mascot.cli import main

    run = tiny_run(tmp_path, [], tasks={"1": "F R1"})
    assert main(["verify", str(run)]) == verify_pkg.EXIT_OK
    assert main(["verify", str(run), "--strict"]) == verify_pkg.EXIT_VIOLATED
    assert main(["verify", str(run), "--scenario", str(tmp_path / "none.toml")]) == 2
    assert "none.toml" in capsys.readouterr().err
