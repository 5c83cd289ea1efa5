"""Field runs (issue 21 item 5): robots sampled on their own clocks, judged under a stated
clock assumption (mascot.verify.field). Built synthetically from the case study's run:
each robot's samples shifted by its own sub-period offset and thinned (every third period
missed), positions interpolated on the original path, as a field recorder would merge
them; summary.json's runtime says ``clock: field`` with its clock and age bounds. The
local slacks (each robot's own where its sample gaps are) are pinned on verify_helpers'
three-robot run made a field run (:func:`tiny_field_run`)."""

from __future__ import annotations

import csv
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mascot.errors import RunDirError
from mascot.run import SUMMARY_FILE, TRAJECTORY_FILE, write_trajectory
from mascot.verify import field as vfield
from mascot.verify import verify_run
from mascot.verify.field import MAX_CLOCK_SYNC

from .verify_helpers import DT as TINY_DT
from .verify_helpers import HOME, T_END, ev, tiny_run
from .verify_helpers import no_fsync as no_fsync  # autouse fixture
from .verify_helpers import tiny_speed_validated as tiny_speed_validated  # autouse fixture

DT = 0.01
OFFSETS = {"1": 0.002, "2": 0.004, "3": 0.006, "4": 0.008}  # each robot's clock phase (s)
RUNTIME = {"clock": "field", "clock_sync": 0.001, "age_bound": 3 * DT}


def make_field_run(src: Path, dst: Path, runtime: dict | None = None) -> Path:
    """A field run from a lockstep one (see the module docstring)."""
    run = shutil.copytree(src, dst)
    with (run / TRAJECTORY_FILE).open(newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    col = {c: k for k, c in enumerate(head)}
    per: dict[str, list[list[str]]] = {}
    for r in body:
        per.setdefault(r[col["agent"]], []).append(r)
    out: list[tuple[float, int, list[str]]] = []
    order = {a: k for k, a in enumerate(per)}
    for agent, rs in per.items():
        t = np.array([float(r[col["t"]]) for r in rs])
        x = np.array([float(r[col["x"]]) for r in rs])
        y = np.array([float(r[col["y"]]) for r in rs])
        o = OFFSETS[agent]
        for k, r in enumerate(rs):
            if k % 3 == 2 and 0 < k < len(rs) - 1:
                continue  # a missed period (thinned)
            tk = t[k] + (o if k > 0 else 0.0)
            new = list(r)
            new[col["t"]] = f"{tk:.6f}"
            new[col["x"]] = repr(float(np.interp(tk, t, x)))
            new[col["y"]] = repr(float(np.interp(tk, t, y)))
            out.append((tk, order[agent], new))
    out.sort(key=lambda e: (e[0], e[1]))
    with (run / TRAJECTORY_FILE).open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(head)
        w.writerows(r for _, _, r in out)
    summary = json.loads((run / SUMMARY_FILE).read_text())
    summary["runtime"] = dict(RUNTIME if runtime is None else runtime)
    (run / SUMMARY_FILE).write_text(json.dumps(summary))
    return run


@pytest.fixture
def field_run(case_study_run: Path, tmp_path: Path) -> Path:
    return make_field_run(case_study_run, tmp_path / "field")


def test_a_field_run_verifies_clean_under_its_clock_assumption(field_run: Path) -> None:
    report = verify_run(field_run)
    assert report.ok, [v.format_line() for v in report.violations]
    assert report.tolerances["field_clock_sync"] == 0.001
    claims = next(c for c in report.run_checks if c.name == "claims")
    assert any("clocks within 0.001 s" in d for d in claims.details)


def test_the_same_files_fail_under_the_lockstep_tolerances(
    case_study_run: Path, tmp_path: Path
) -> None:
    """Without ``clock: field`` the shifted, thinned samples are judged on the grid."""
    run = make_field_run(case_study_run, tmp_path / "f", runtime={"clock": "lockstep"})
    assert not verify_run(run).ok


def test_a_field_run_must_state_its_clock_bound(case_study_run: Path, tmp_path: Path) -> None:
    run = make_field_run(case_study_run, tmp_path / "f", runtime={"clock": "field"})
    with pytest.raises(RunDirError, match=r"runtime\.clock_sync"):
        verify_run(run)
    loose = {"clock": "field", "clock_sync": 1.0}
    run = make_field_run(case_study_run, tmp_path / "g", runtime=loose)
    with pytest.raises(RunDirError, match="too far apart"):
        verify_run(run)


def test_a_send_beyond_r_is_still_found_in_a_field_run(field_run: Path) -> None:
    """A robot that jumps 1 m away of its peer just before it sends: out of range."""
    events = [json.loads(line) for line in (field_run / "events.jsonl").read_text().splitlines()]
    sent = next(e for e in events if e["type"] == "request_sent")
    with (field_run / TRAJECTORY_FILE).open(newline="") as f:
        rows = list(csv.reader(f))
    k_t, k_a, k_x = rows[0].index("t"), rows[0].index("agent"), rows[0].index("x")
    for r in rows[1:]:
        if r[k_a] == sent["agent"] and abs(float(r[k_t]) - sent["t"]) < 0.05:
            r[k_x] = repr(float(r[k_x]) + 3.0)
    with (field_run / TRAJECTORY_FILE).open("w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows)
    report = verify_run(field_run)
    assert report.of("message beyond the communication radius") or any(
        "beyond" in v.what or "r =" in v.detail for v in report.violations
    )


def test_a_formation_leaving_its_funnel_is_still_found(field_run: Path) -> None:
    """The follower of F43 displaced 1 m for 0.2 s: outside the funnel even with the slack."""
    summary = json.loads((field_run / SUMMARY_FILE).read_text())
    f43 = next(q for q in summary["requests"] if q["name"] == "F43")
    t0 = f43["confirmed_at"] + 1.0
    with (field_run / TRAJECTORY_FILE).open(newline="") as f:
        rows = list(csv.reader(f))
    k_t, k_a, k_y = rows[0].index("t"), rows[0].index("agent"), rows[0].index("y")
    for r in rows[1:]:
        if r[k_a] == f43["to"] and t0 <= float(r[k_t]) <= t0 + 0.2:
            r[k_y] = repr(float(r[k_y]) + 1.0)
    with (field_run / TRAJECTORY_FILE).open("w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows)
    report = verify_run(field_run)
    assert report.of("formation error outside the funnel")


# ------------------------------------------------------------- local slacks (verify.field)

TINY_SYNC = 0.001
PHASES = {"1": 0.0, "2": 0.003, "3": 0.006}  # each tiny robot's clock phase (s)


def tiny_field_run(
    tmp_path: Path,
    events: list[dict],
    path: Callable[[str, float], tuple[float, float]],
    missing: Callable[[str, float], bool],
    *,
    phase: Callable[[str, int], float] = lambda a, k: PHASES[a],
    tasks: dict[str, str] | None = None,
    robots: dict | None = None,
) -> Path:
    """verify_helpers' three-robot run as a field run: each robot sampled every period at
    its own phase (``phase(agent, k)``, default :data:`PHASES`), except where
    ``missing(agent, t)`` (its missed periods), at the positions ``path`` gives; the
    scenario's speed cap is 1 m/s (the tiny runs' 1000 m/s would give every robot metres
    of slack), the age bound 0.35 s (so that a 0.3 s gap is no coverage finding of its
    own); ``robots`` is summary.json's ``runtime.robots``."""
    run = tiny_run(tmp_path, events, path=path, tasks=tasks)
    rows = []
    for k in range(int(round(T_END / TINY_DT)) + 1):
        for a in ("1", "2", "3"):
            inner = 0 < k < round(T_END / TINY_DT)
            t = round(k * TINY_DT + (phase(a, k) if inner else 0.0), 6)
            if inner and missing(a, t):
                continue
            x, y = path(a, t)
            rows.append((t, a, x, y, "nav", ""))
    rows.sort(key=lambda r: (r[0], r[1]))
    write_trajectory(run / TRAJECTORY_FILE, rows)
    summary = json.loads((run / SUMMARY_FILE).read_text())
    summary["scenario"]["controller"]["speed"] = 1.0
    summary["runtime"] = {"clock": "field", "clock_sync": TINY_SYNC, "age_bound": 0.35}
    if robots is not None:
        summary["runtime"]["robots"] = robots
    (run / SUMMARY_FILE).write_text(json.dumps(summary))
    return run


def _done(t: float, sender: str, to: str) -> dict:
    return ev(t, "service_done", sender, peer=to, request=f"S{to}{sender}", kind="service")


def test_one_robots_long_gap_no_longer_hides_a_send_beyond_r_by_others(tmp_path: Path) -> None:
    """Robot 1 misses 0.3 s of periods (its slack there is 0.16 m, twice that the old
    run-wide distance slack); robot 2 sends to robot 3 from 1.1 m, 0.1 m beyond r = 1:
    beyond both robots' own slack (about 0.006 m each), so it is a finding."""
    home = {"1": (2.0, 3.0), "2": (1.5, 1.0), "3": (2.6, 1.0)}  # 2 and 3: 1.1 m apart
    run = tiny_field_run(
        tmp_path,
        [_done(0.7, "2", "3")],
        path=lambda a, t: home[a],
        missing=lambda a, t: a == "1" and 0.2 < t < 0.5,
    )
    report = verify_run(run)
    assert report.tolerances["field_position_slack"] == pytest.approx(1.05 * (0.001 + 0.15))
    beyond = report.of("message beyond the communication radius")
    assert [(v.agent, v.t) for v in beyond] == [("2", 0.7)]
    assert beyond[0].amount == pytest.approx(0.1)


def test_a_send_at_the_limit_across_the_senders_long_gap_passes(tmp_path: Path) -> None:
    """Robot 2 misses 0.3 s of periods while it swings in to r = 1 of robot 3 (at 1 m/s)
    and back, and sends at its closest: the chord of its gap puts it 0.15 m beyond r at
    the send, within its own slack there (0.16 m), so the send is no finding. The same
    logged send with robot 2's long gap earlier, not around it, is found: the slack is the
    gap's where it is, not the robot's worst."""

    def path(a: str, t: float) -> tuple[float, float]:
        if a == "2":  # 1.15 m from robot 3 up to 0.4 s and from 0.7 s, 1.0 m at 0.55 s
            return (1.6 - min(abs(t - 0.55), 0.15), 1.0)
        return {"1": (2.0, 3.0), "3": (2.6, 1.0)}[a]

    run = tiny_field_run(
        tmp_path,
        [_done(0.55, "2", "3")],
        path=path,
        missing=lambda a, t: a == "2" and 0.4 < t < 0.7,
    )
    report = verify_run(run)
    assert not report.of("message beyond the communication radius")
    assert not [v for v in report.violations if v.agent == "2" and "speed" in v.what]
    run = tiny_field_run(
        tmp_path / "earlier",
        [_done(0.55, "2", "3")],
        path=lambda a, t: (1.45, 1.0) if a == "2" else path(a, t),
        missing=lambda a, t: a == "2" and 0.1 < t < 0.4,
    )
    beyond = verify_run(run).of("message beyond the communication radius")
    assert [(v.agent, v.t) for v in beyond] == [("2", 0.55)]
    assert beyond[0].amount == pytest.approx(0.15)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**31 - 1),
    sync=st.floats(0.0, MAX_CLOCK_SYNC),
    keep=st.floats(0.05, 1.0),
)
def test_the_local_slack_bounds_the_true_position(seed: int, sync: float, keep: float) -> None:
    """A robot moving at most ``v`` along any path, sampled at random times: at any time
    ``t`` (inside its samples or beyond them) its position at every time of another
    clock within ``clock_sync`` of ``t`` is within ``v (clock_sync + g(t) / 2)`` of the
    interpolated one, ``g(t)`` the local gap; and no local gap exceeds the largest gap
    inside the samples."""
    rng = np.random.default_rng(seed)
    v, h = 1.0, 1e-3
    fine = np.arange(0.0, 2.0 + h / 2, h)
    heading = np.cumsum(rng.normal(0.0, 0.5, fine.size))
    step = v * h * rng.uniform(0.0, 1.0, fine.size)
    pos = np.cumsum(np.column_stack((np.cos(heading), np.sin(heading))) * step[:, None], axis=0)
    inner = np.nonzero((fine > 0.3) & (fine < 1.7))[0]
    picked = np.sort(rng.choice(inner, size=max(2, int(keep * inner.size / 20)), replace=False))
    ts, ps = fine[picked], pos[picked]
    t = fine[(fine > 0.25) & (fine < 1.75)][::7]
    g = vfield.local_gaps(ts, t)
    assert isinstance(g, np.ndarray) and g.shape == t.shape
    inside = (t >= ts[0]) & (t <= ts[-1])
    assert np.all(g[inside] <= np.diff(ts).max() + 1e-12)
    bound = v * (sync + g / 2.0)
    est = np.column_stack((np.interp(t, ts, ps[:, 0]), np.interp(t, ts, ps[:, 1])))
    k = np.searchsorted(fine, t)
    for shift in range(-int(sync / h), int(sync / h) + 1):
        true = pos[k + shift]
        assert np.all(np.hypot(*(true - est).T) <= bound + 1e-9)


def test_local_gaps_at_samples_and_beyond_the_ends() -> None:
    ts = np.array([0.0, 0.01, 0.31, 0.32])
    assert vfield.local_gaps(ts, 0.005) == pytest.approx(0.01)
    assert vfield.local_gaps(ts, 0.2) == pytest.approx(0.3)
    assert vfield.local_gaps(ts, 0.01) == pytest.approx(0.3)  # the larger neighbour
    assert vfield.local_gaps(ts, 0.32) == pytest.approx(0.01)
    assert vfield.local_gaps(ts, 0.42) == pytest.approx(0.01 + 0.2)  # held 0.1 s beyond
    assert vfield.local_gaps(ts, -0.05) == pytest.approx(0.01 + 0.1)
    assert vfield.local_gaps(ts[:1], np.array([0.0, 1.0])).tolist() == [0.0, 0.0]


def test_pair_slack_is_the_two_robots_own_at_the_time(tmp_path: Path) -> None:
    """``RunContext.pair_slack``: ``s_a(t) + s_b(t)`` in a field run, scalar or array; 0 in
    a lockstep run."""
    from mascot.run.read import load_run
    from mascot.verify.context import RunContext

    home = {"1": (2.0, 3.0), "2": (1.5, 1.0), "3": (2.6, 1.0)}
    run = tiny_field_run(
        tmp_path,
        [],
        path=lambda a, t: home[a],
        missing=lambda a, t: a == "1" and 0.2 < t < 0.5,
    )
    ctx = RunContext.of(load_run(run))
    v = 1.05  # the navigation cap 1 m/s, with the speed tolerance
    wide, narrow = v * (TINY_SYNC + 0.15), v * (TINY_SYNC + 0.005)
    assert ctx.pair_slack("1", "2", 0.35) == pytest.approx(wide + narrow)
    assert ctx.pair_slack("2", "3", 0.35) == pytest.approx(2 * narrow)
    got = ctx.pair_slack("1", "3", np.array([0.1, 0.35, 0.8]))
    assert isinstance(got, np.ndarray)
    assert got == pytest.approx([2 * narrow, wide + narrow, 2 * narrow])
    assert ctx.field is not None and ctx.field.position_slack == pytest.approx(wide)
    assert ctx.time_slack("1") == pytest.approx(0.3 + TINY_SYNC)
    assert ctx.time_slack("2") == pytest.approx(0.013 + TINY_SYNC)  # its first gap: 0 to 0.013 s
    lockstep = RunContext.of(load_run(tiny_run(tmp_path / "lockstep", [])))
    assert lockstep.pair_slack("1", "2", 0.35) == 0.0
    assert lockstep.pair_slack("1", "2", np.array([0.1, 0.2])).tolist() == [0.0, 0.0]
    assert lockstep.finish_slack("1") == lockstep.tol.slack


# ------------------------------------------- events at period times, samples at their stamps


def _entering_r0(a: str, t: float) -> tuple[float, float]:
    """Robot 1 walks up into R0 (centre (2, 2), r = 0.3) at 1 m/s, inside from t = 0.7 s;
    the others stand."""
    return (2.0, 1.0 + t) if a == "1" else {"2": (2.3, 1.0), "3": (1.7, 1.0)}[a]


def _late_read(a: str, k: int) -> float:
    """Robot 1's pose read 3 ms into its periods, but 1.5 ms into periods 1 and 80."""
    return (0.0015 if k in (1, 80) else 0.003) if a == "1" else PHASES[a]


@pytest.mark.parametrize("offset", [None, 0.003])
def test_an_event_at_its_period_time_is_judged_with_the_robots_stamp_offset(
    tmp_path: Path, offset: float | None
) -> None:
    """A field robot's agent steps at the period times k dt and stamps its events with
    them; its pose samples carry the port's stamps, here 3 ms later (1.5 ms in periods 1
    and 80). Robot 1's first sample inside R0 is period 70's (0.703 s); its agent's dwell
    rule (0.1 s, on period times) logs the entry at period 80, 0.80 s; on the stamps that
    sample is 0.0985 s after the first inside, so the trajectory enters at the next one,
    0.813 s: 13 ms off the event, beyond its largest sample gap (11.5 ms) and the clock
    bound (1 ms). With the stamp offset the merge states (``max_stamp_offset_s``), the
    event is within ``g + o + clock_sync`` of its sample; without it, it is a log
    inconsistency."""
    robots = None if offset is None else {"1": {"max_stamp_offset_s": offset}}
    run = tiny_field_run(
        tmp_path,
        [ev(0.8, "region_enter", "1", region="R0")],
        path=_entering_r0,
        missing=lambda a, t: False,
        phase=_late_read,
        tasks={"1": "G !R1"},
        robots=robots,
    )
    report = verify_run(run)
    found = report.of("log inconsistency")
    if offset is None:
        assert [(v.agent, v.t) for v in found] == [("1", 0.8)]
        assert found[0].amount == pytest.approx(0.013)
    else:
        assert found == []
    assert [v for v in report.violations if v.what != "log inconsistency"] == []


@pytest.mark.parametrize(
    ("key", "value", "why"),
    [
        ("max_stamp_offset_s", -0.001, "expected a finite number >= 0 (s), got -0.001"),
        ("max_stamp_offset_s", "0.001", "expected a finite number >= 0 (s), got '0.001'"),
        ("max_stamp_offset_s", 0.5, "0.5 s is more than the age bound 0.35 s"),
        ("max_pose_correction_m", -0.001, "expected a finite number >= 0 (m), got -0.001"),
        ("max_pose_correction_m", "0.001", "expected a finite number >= 0 (m), got '0.001'"),
    ],
)
def test_a_bad_robot_figure_is_one_line_naming_the_robot(
    tmp_path: Path, key: str, value: object, why: str
) -> None:
    """A robot's stamp offset or pose correction that verify cannot use."""
    run = tiny_field_run(
        tmp_path,
        [],
        path=_entering_r0,
        missing=lambda a, t: False,
        tasks={"1": "G !R1"},
        robots={"2": {key: value}},
    )
    with pytest.raises(RunDirError) as err:
        verify_run(run)
    msg = str(err.value)
    assert "\n" not in msg
    assert f"summary.json: runtime.robots.2.{key}: " in msg
    assert why in msg


def test_mascot_field_lists_the_violations_it_exits_1_for(tmp_path: Path, capsys) -> None:
    """``mascot field``'s closing lines say which violations its verdict found (the count
    alone left a failed CI run with nothing to read), as ``mascot launch`` does."""
    from mascot.cli.field import _report

    home = {"1": (2.0, 3.0), "2": (1.5, 1.0), "3": (2.6, 1.0)}  # 2 and 3: 1.1 m apart
    run = tiny_field_run(
        tmp_path, [_done(0.7, "2", "3")], path=lambda a, t: home[a], missing=lambda a, t: False
    )
    assert _report(run, 0, 1.0, quiet=False) == 1
    out = capsys.readouterr().out
    flat = " ".join(out.split())
    assert "violation(s); files in" in flat  # the summary line
    assert "violation(s): agent " in flat
    assert "agent 2 t = 0.700 s message beyond the communication radius" in flat


# ------------------------------------------------- a port's pose corrections (the ros2 port)


def _jumping(a: str, t: float) -> tuple[float, float]:
    """Robot 1 walks down at 1 m/s (into no region), its pose read at 0.5 s 3 mm ahead (a
    sample that corrected the port's carried pose); the others stand."""
    if a != "1":
        return HOME[a]
    return (2.0, 1.0 - t - (0.003 if abs(t - 0.5) < 1e-9 else 0.0))


@pytest.mark.parametrize(("correction", "flagged"), [(None, True), (0.002, True), (0.003, False)])
def test_a_step_may_be_the_ports_largest_pose_correction_longer(
    tmp_path: Path, correction: float | None, flagged: bool
) -> None:
    """The step into the 3 mm jump is 13 mm in 10 ms: 1.3 m/s against the cap of 1 m/s
    (1.05 with the tolerance). With ``max_pose_correction_m`` = 3 mm it is within
    ``(cap dt + c) / dt``; with 2 mm, or none stated, it is a finding."""
    robots = None if correction is None else {"1": {"max_pose_correction_m": correction}}
    run = tiny_field_run(
        tmp_path,
        [],
        path=_jumping,
        missing=lambda a, t: False,
        tasks={"1": "G !R1"},
        robots=robots,
    )
    report = verify_run(run)
    found = report.of("speed above the robot's cap")
    if flagged:
        assert [(v.agent, v.t) for v in found] == [("1", 0.49)]
        assert found[0].amount == pytest.approx(1.3)
        assert ("pose correction 0.002 m" in found[0].detail) == (correction is not None)
    else:
        assert found == []
        summary = report.agent("1").check("trajectory").summary
        assert "pose correction, 0.003 m, longer" in summary
    others = [v for v in report.violations if v.what != "speed above the robot's cap"]
    assert others == []


def test_a_pose_correction_is_allowed_for_up_to_what_a_prediction_can_be_off(
    tmp_path: Path,
) -> None:
    """Two poses carried from samples younger than the age bound (0.35 s) are at most
    ``4 v age_bound`` = 1.47 m apart: a robot that states 2 m (a stall its robot's watchdog
    stopped it in, say) is allowed 1.47 m, and a step beyond that is still a finding."""
    far = lambda a, t: (2.0, 1.0 - (1.6 if t >= 0.5 else 0.0)) if a == "1" else HOME[a]  # noqa: E731
    run = tiny_field_run(
        tmp_path,
        [],
        path=far,
        missing=lambda a, t: False,
        tasks={"1": "G !R1"},
        robots={"1": {"max_pose_correction_m": 2.0}},
    )
    report = verify_run(run)
    assert "pose correction, 1.47 m, longer" in report.agent("1").check("trajectory").summary
    found = report.of("speed above the robot's cap")
    assert [(v.agent, v.t) for v in found] == [("1", 0.49)]
