"""mascot.verify.consistency: the files against each other."""

from __future__ import annotations

from pathlib import Path

from mascot.verify import verify_run

from .verify_helpers import (
    ev,
    no_fsync,  # noqa: F401 (autouse fixture)
    tiny_run,
    tiny_speed_validated,  # noqa: F401 (autouse fixture)
)


def test_region_events_must_match_the_trajectory(tmp_path: Path) -> None:
    report = verify_run(tiny_run(tmp_path, [ev(0.3, "region_enter", "2", region="R1")]))
    (v,) = report.of("log inconsistency")
    assert v.agent == "2" and "region events" in v.detail
