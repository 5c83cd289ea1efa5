"""mascot.verify.formations (check 3): formations, Eq. (9)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mascot.verify import verify_run

from .verify_helpers import (
    DT,
    HOME,
    ev,
    kinds,
    no_fsync,  # noqa: F401 (autouse fixture)
    reply,
    req,
    summary_round,
    tiny_run,
    tiny_speed_validated,  # noqa: F401 (autouse fixture)
)


def _formation_run(tmp_path: Path, release: float, follower_dx: float = 0.0) -> Path:
    """Leader 2 asks 1 to hold (-0.3, 0); leader walks into R2 (its task F R2)."""

    def path(a: str, t: float) -> tuple[float, float]:
        if a == "2":
            return (3.2, 2.0) if t >= 0.5 else HOME["2"]
        if a == "1" and t >= 0.11:
            lx, ly = (3.2, 2.0) if t >= 0.5 else HOME["2"]
            return (lx - 0.3 - follower_dx, ly)
        return HOME[a]

    rows = []
    for k in range(11, int(round(release / DT)) + 1):
        t = round(k * DT, 6)
        lx, ly = path("2", t)
        fx, fy = path("1", t)
        mu = (lx - fx - 0.3) ** 2 + (ly - fy) ** 2
        rho = (6.0 - 1e-4) * math.exp(-20.0 * (t - 0.11)) + 1e-4
        rows.append((t, "2", "1", mu, rho, mu < rho, "F21"))
    events = [
        req(0.1, "2", "1", "formation", "F21"),
        reply(0.11, "1", "2", "formation", "F21"),
        ev(0.6, "region_enter", "2", region="R2"),
        ev(
            release, "formation_done", "2", peer="1", request="F21", round="F21#1", kind="formation"
        ),
        ev(release, "release_sent", "2", peer="1", request="F21", round="F21#1", kind="formation"),
        ev(round(release + DT, 6), "release_received", "1", peer="2", request="F21", round="F21#1"),
    ]
    rounds = [summary_round("F21", "2", "1", "formation", 0.1, 0.11, release)]

    def mode(a: str, t: float) -> str:  # the follower follows until it hears the release
        return "form" if a == "1" and 0.11 - 1e-9 <= t < release + DT - 1e-9 else "nav"

    return tiny_run(tmp_path, events, path=path, requests=rounds, formation_rows=rows, mode=mode)


def test_formation_clean(tmp_path: Path) -> None:
    report = verify_run(_formation_run(tmp_path, 0.6))
    assert report.ok, report.format_text()
    c = report.agent("2").check("formation F21#1")
    assert c.data["max_mu_over_rho"] == pytest.approx(0.0)
    assert c.data["met_at"] == pytest.approx(0.6)


def test_release_late(tmp_path: Path) -> None:
    report = verify_run(_formation_run(tmp_path, 0.8))
    assert kinds(report) == ["release late"]
    assert report.violations[0].amount == pytest.approx(0.2)


def test_follower_off_its_offset_the_whole_time(tmp_path: Path) -> None:
    """0.05 m off the offset: mu = 0.0025 exceeds rho(t) once the funnel has shrunk."""
    report = verify_run(_formation_run(tmp_path, 0.6, follower_dx=0.05))
    (v,) = report.of("formation error outside the funnel")
    rho_end = (6.0 - 1e-4) * math.exp(-20.0 * (0.6 - 0.11)) + 1e-4
    assert v.amount == pytest.approx(0.0025 / rho_end)  # worst at the release
    rho = lambda t: (6.0 - 1e-4) * math.exp(-20.0 * (t - 0.11)) + 1e-4  # noqa: E731
    first = next(k * DT for k in range(11, 61) if 0.0025 >= rho(k * DT))
    assert v.t == pytest.approx(first)
    assert report.of("log inconsistency") == []  # formation.csv was written consistently
    assert kinds(report) == ["formation error outside the funnel"]
