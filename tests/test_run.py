"""Run directories (docs/outputs.md): writers, reader, round trips and malformed input."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mascot.errors import RunDirError
from mascot.run import (
    EVENTS_FILE,
    FORMATION_FILE,
    SUMMARY_FILE,
    TRAJECTORY_FILE,
    AgentTrajectory,
    FormationTrace,
    RunRecord,
    atomic_write_bytes,
    atomic_write_text,
    load_run,
    write_events,
    write_formation,
    write_run,
    write_summary,
    write_trajectory,
)

from .synthetic_run import DT, FORMATIONS, HORIZON, build_synthetic_run

FILES = (SUMMARY_FILE, TRAJECTORY_FILE, EVENTS_FILE, FORMATION_FILE)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory, case_study):
    """(run directory, the data written) of the synthetic run, built once per module."""
    d = tmp_path_factory.mktemp("run")
    return d, build_synthetic_run(d, case_study.resolved())


@pytest.fixture
def bad_run(synthetic, tmp_path):
    """A fresh copy of the synthetic run, to be broken by a test."""
    d = tmp_path / "run"
    d.mkdir()
    for name in FILES:
        (d / name).write_bytes((synthetic[0] / name).read_bytes())
    return d


# ------------------------------------------------------------------------ atomic writes


def test_atomic_write_replaces_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "sub" / "a.txt"
    atomic_write_text(p, "one\n")
    atomic_write_bytes(p, b"two\n")
    assert p.read_bytes() == b"two\n"
    assert sorted(x.name for x in p.parent.iterdir()) == ["a.txt"]


def test_atomic_write_failure_keeps_the_old_file(tmp_path, monkeypatch):
    p = tmp_path / "a.txt"
    p.write_text("old\n")

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_text(p, "new\n")
    assert p.read_text() == "old\n"
    assert not (tmp_path / "a.txt.tmp").exists()


# ------------------------------------------------------------------------------ writers


def test_writers_format_exactly_the_documented_columns(tmp_path):
    write_trajectory(
        tmp_path / "t.csv",
        [
            (0, "1", 0.3, 0.5, "nav", "R2"),
            {
                "t": 0.01,
                "agent": "1",
                "x": np.float64(0.1) + 0.2,
                "y": 0.5,
                "mode": "form",
                "goal": None,
            },
            (0.02, "2", 1.0, 2.0, "nav", "R1", 0.5),
        ],
    )
    assert (tmp_path / "t.csv").read_text() == (
        "t,agent,x,y,mode,goal,theta\n"
        "0.000000,1,0.3,0.5,nav,R2,\n"
        "0.010000,1,0.30000000000000004,0.5,form,,\n"
        "0.020000,2,1.0,2.0,nav,R1,0.5\n"
    )
    write_formation(
        tmp_path / "f.csv",
        [
            (1.2345678, "2", "4", 0.25, 6.0, True, "F24"),
            (1.3, "2", "4", 7.0, 6.0, np.bool_(False), "F24"),
        ],
    )
    assert (tmp_path / "f.csv").read_text() == (
        "t,leader,follower,mu,rho,h,request\n"
        "1.234568,2,4,0.25,6.0,true,F24\n"
        "1.300000,2,4,7.0,6.0,false,F24\n"
    )
    write_events(
        tmp_path / "e.jsonl",
        [
            {
                "type": "request_sent",
                "peer": "2",
                "agent": "1",
                "t": np.float32(0.5),
                "msg_id": np.int64(3),
                "plan": {"prefix": np.array(["R1"]), "suffix": ("R2",)},
            },
        ],
    )
    assert (tmp_path / "e.jsonl").read_text() == (
        '{"t": 0.5, "type": "request_sent", "agent": "1", "peer": "2", "msg_id": 3, '
        '"plan": {"prefix": ["R1"], "suffix": ["R2"]}}\n'
    )
    write_events(tmp_path / "empty.jsonl", [])
    assert (tmp_path / "empty.jsonl").read_text() == ""
    write_formation(tmp_path / "none.csv", [])
    assert (tmp_path / "none.csv").read_text() == "t,leader,follower,mu,rho,h,request\n"


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda p: write_trajectory(p, [(0, "1", 0, 0, "walk", "")]), "row 0: mode 'walk'"),
        (lambda p: write_trajectory(p, [(0, "1", 0, 0, "nav")]), "row 0: expected 6 values"),
        (lambda p: write_trajectory(p, [(0, "1", math.nan, 0, "nav", "")]), "x = nan"),
        (lambda p: write_trajectory(p, [{"t": 0, "agent": "1"}]), "missing key 'x'"),
        (lambda p: write_formation(p, [(0, "2", "4", 1, 2, 1, "F")]), "h = 1 is not a bool"),
        (lambda p: write_events(p, [{"t": 0, "type": "x"}]), "missing key 'agent'"),
        (
            lambda p: write_events(p, [{"t": 0, "type": "x", "agent": "1", "d": math.inf}]),
            "Out of range float",
        ),
        (lambda p: write_summary(p, {"scenario": {}, "requests": []}), "missing key 'agents'"),
    ],
)
def test_writers_reject_bad_rows_and_write_nothing(tmp_path, call, message):
    p = tmp_path / "out.txt"
    with pytest.raises(ValueError, match=message):
        call(p)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------- round trips


def test_every_file_round_trips_byte_for_byte(synthetic, tmp_path):
    src, _ = synthetic
    run = load_run(src)
    written = write_run(tmp_path, run)
    assert sorted(p.name for p in written) == sorted(FILES)
    for name in FILES:
        assert (tmp_path / name).read_bytes() == (src / name).read_bytes(), name
    again = load_run(tmp_path)
    assert again.trajectory_rows() == run.trajectory_rows()
    assert again.formation_rows() == run.formation_rows()
    assert again.events == run.events and again.summary == run.summary


def test_run_record_fields(synthetic):
    d, data = synthetic
    run = load_run(d)
    assert isinstance(run, RunRecord) and run.run_dir == d
    assert run.summary.to_json() == json.loads(json.dumps(data["summary"]))
    assert run.agents == ("1", "2", "3", "4")
    assert run.scenario["name"] == "paper_case_study"
    assert [r["name"] for r in run.requests] == ["F43", "S12", "S31", "S13", "F24", "F31"]
    assert run.dt == DT and run.t_start == 0.0 and run.t_end == HORIZON
    n = int(round(HORIZON / DT)) + 1
    for a, tr in run.trajectories.items():
        assert isinstance(tr, AgentTrajectory) and tr.agent == a and len(tr) == n
        rows = [r for r in data["trajectory"] if r[1] == a]
        np.testing.assert_array_equal(tr.t, [round(r[0], 6) for r in rows])
        np.testing.assert_array_equal(tr.x, [r[2] for r in rows])
        np.testing.assert_array_equal(tr.y, [r[3] for r in rows])
        assert tr.mode.tolist() == [r[4] for r in rows]
        assert tr.goal.tolist() == [r[5] for r in rows]
        assert tr.t.dtype == float and tr.mode.dtype.kind == "U"
        assert tr.positions.shape == (n, 2)
        for arr in (tr.t, tr.x, tr.y, tr.mode, tr.goal):
            assert not arr.flags.writeable
    tr3 = run.trajectories["3"]
    assert tr3.index_at(4.2) == 84 and tr3.index_at(-1.0) == 0 and tr3.index_at(99) == n - 1
    assert tr3.position_at(4.2) == (tr3.x[84], tr3.y[84])
    assert set(tr3.mode[(tr3.t > 0.1) & (tr3.t < 5.5)]) == {"form"}
    assert run.events == tuple(data["events"])
    assert all(isinstance(e["t"], float) for e in run.events)
    assert len(run.events_of("region_enter")) > 4
    assert [e["request"] for e in run.events_of("service_done")] == ["S12", "S31"]
    assert list(run.formations) == ["F43", "F24"]
    for name, lead, fol, *_ in FORMATIONS:
        ft = run.formations[name]
        rows = [r for r in data["formation"] if r[6] == name]
        assert isinstance(ft, FormationTrace)
        assert (ft.request, ft.leader, ft.follower) == (name, lead, fol)
        np.testing.assert_array_equal(ft.t, [round(r[0], 6) for r in rows])
        np.testing.assert_array_equal(ft.mu, [r[3] for r in rows])
        np.testing.assert_array_equal(ft.rho, [r[4] for r in rows])
        assert ft.h.dtype == bool and ft.h.all()
    with pytest.raises(dataclasses.FrozenInstanceError):
        run.events = ()  # type: ignore[misc]
    with pytest.raises(ValueError):
        tr3.x[0] = 1.0


def test_extra_columns_and_keys_at_the_end_are_accepted(bad_run):
    p = bad_run / TRAJECTORY_FILE
    lines = p.read_text().splitlines()
    p.write_text("\n".join([lines[0] + ",battery"] + [x + ",0.9" for x in lines[1:]]) + "\n")
    run = load_run(bad_run)
    assert len(run.trajectories["1"]) == int(round(HORIZON / DT)) + 1


def test_the_record_type_comes_without_the_readers_and_writers():
    code = (
        "import sys, mascot.verify, mascot.export, mascot.runtime.wire; "
        "assert not {'mascot.run.read', 'mascot.run.write'} & set(sys.modules), sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_run_package_does_not_import_matplotlib():
    code = "import sys, mascot.run.read, mascot.run.write; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# ------------------------------------------------------------------------ bad input


def _edit_line(path: Path, line: int, new: str | None) -> None:
    lines = path.read_text().split("\n")
    if new is None:
        del lines[line - 1]
    else:
        lines[line - 1] = new
    path.write_text("\n".join(lines))


def _field(path: Path, line: int, col: int, value: str) -> None:
    fields = path.read_text().split("\n")[line - 1].split(",")
    fields[col] = value
    _edit_line(path, line, ",".join(fields))


def _set_summary(d: Path, **changes) -> None:
    summary = json.loads((d / SUMMARY_FILE).read_text())
    summary.update(changes)
    (d / SUMMARY_FILE).write_text(json.dumps(summary))


T, E, F, S = TRAJECTORY_FILE, EVENTS_FILE, FORMATION_FILE, SUMMARY_FILE
CASES = {
    "missing trajectory": (lambda d: (d / T).unlink(), T, "file not found"),
    "missing events": (lambda d: (d / E).unlink(), E, "file not found"),
    "missing formation": (lambda d: (d / F).unlink(), F, "file not found"),
    "missing summary": (lambda d: (d / S).unlink(), S, "file not found"),
    "empty trajectory": (
        lambda d: (d / T).write_text(""),
        T,
        "line 1: empty file, expected the header t,agent,x,y,mode,goal",
    ),
    "wrong header": (
        lambda d: _edit_line(d / T, 1, "t,agent,x,y,goal,mode"),
        T,
        "line 1: expected the header t,agent,x,y,mode,goal, got t,agent,x,y,goal,mode",
    ),
    "short header": (
        lambda d: _edit_line(d / F, 1, "t,leader,follower,mu,rho,h"),
        F,
        "line 1: expected the header t,leader,follower,mu,rho,h,request, "
        "got t,leader,follower,mu,rho,h",
    ),
    "wrong column count": (
        lambda d: _edit_line(d / T, 17, "0.150000,4,1.0,2.0,nav"),
        T,
        "line 17: expected 7 columns, got 5",
    ),
    "bad float": (
        lambda d: _field(d / T, 5, 2, "1.2.3"),
        T,
        "line 5: column x: '1.2.3' is not a number",
    ),
    "nan": (
        lambda d: _field(d / T, 6, 3, "nan"),
        T,
        "line 6: column y: 'nan' is not a finite number",
    ),
    "bad mode": (
        lambda d: _field(d / T, 9, 4, "follow"),
        T,
        "line 9: column mode: 'follow' is not one of nav, form",
    ),
    "unknown agent": (
        lambda d: _field(d / T, 4, 1, "7"),
        T,
        "line 4: agent '7' is not an agent of summary.json's scenario",
    ),
    "back in time": (
        lambda d: _field(d / T, 30, 0, "0.000000"),
        T,
        "line 30: t = 0.000000 goes back in time (rows are ordered by t)",
    ),
    "repeated sample": (
        lambda d: _field(d / T, 6, 0, "0.000000"),
        T,
        "line 6: agent 1: t = 0.000000 is not after its previous sample",
    ),
    "no rows": (lambda d: (d / T).write_text("t,agent,x,y,mode,goal\n"), T, "no data rows"),
    "bad JSON line": (
        lambda d: _edit_line(d / E, 3, '{"t": 0.0, "type": }'),
        E,
        "line 3: not valid JSON (Expecting value at column 20)",
    ),
    "event not an object": (
        lambda d: _edit_line(d / E, 2, "[1, 2]"),
        E,
        "line 2: expected a JSON object, got list",
    ),
    "event without agent": (
        lambda d: _edit_line(d / E, 4, '{"t": 0.0, "type": "x"}'),
        E,
        "line 4: missing key 'agent'",
    ),
    "event t a string": (
        lambda d: _edit_line(d / E, 4, '{"t": "0", "type": "x", "agent": "1"}'),
        E,
        "line 4: t: expected a finite number, got '0'",
    ),
    "event out of order": (
        lambda d: _edit_line(d / E, 1, '{"t": 9.0, "type": "agent_lost", "agent": "1"}'),
        E,
        "line 2: t = 0.0 is before the previous event's t = 9.0",
    ),
    "bad h": (
        lambda d: _field(d / F, 3, 5, "yes"),
        F,
        "line 3: column h: 'yes' is not true or false",
    ),
    "bad mu": (lambda d: _field(d / F, 2, 3, ""), F, "line 2: column mu: '' is not a number"),
    "swapped roles": (
        lambda d: _field(d / F, 4, 1, "3"),
        F,
        "line 4: request F43: leader 3, follower 3 differ from its earlier rows "
        "(leader 4, follower 3)",
    ),
    "summary not JSON": (
        lambda d: (d / S).write_text('{\n  "scenario": {,\n}'),
        S,
        "line 2: not valid JSON (Expecting property name enclosed in double quotes at column 16)",
    ),
    "summary a list": (lambda d: (d / S).write_text("[]"), S, "expected a JSON object, got list"),
    "summary without requests": (
        lambda d: (d / S).write_text('{"scenario": {}, "agents": []}'),
        S,
        "missing key 'requests'",
    ),
    "request time a string": (
        lambda d: (d / S).write_text(
            json.dumps(
                {
                    "scenario": {},
                    "agents": [],
                    "requests": [
                        {
                            "name": "S12",
                            "from": "1",
                            "to": "2",
                            "kind": "service",
                            "sent_at": "1.0",
                            "confirmed_at": None,
                            "finished_at": None,
                        }
                    ],
                }
            )
        ),
        S,
        "requests[0].sent_at: expected a number or null, got '1.0'",
    ),
    "request kind": (
        lambda d: (d / S).write_text(
            json.dumps(
                {
                    "scenario": {},
                    "agents": [],
                    "requests": [{"name": "X", "from": "1", "to": "2", "kind": "help"}],
                }
            )
        ),
        S,
        "requests[0].kind: expected 'service' or 'formation', got 'help'",
    ),
    "dt a string": (
        lambda d: _set_summary(d, dt="0.01"),
        S,
        "dt: expected a positive number or null, got '0.01'",
    ),
    "not UTF-8": (
        lambda d: (d / E).write_bytes(b'{"t": 0.0}\n\xff\n'),
        E,
        "line 2: not UTF-8 text (byte 11)",
    ),
    "an event number that overflows a float": (
        lambda d: _edit_line(d / E, 2, '{"t": 1e400, "type": "x", "agent": "1"}'),
        E,
        "line 2: not valid JSON (1e400 is not a finite number)",
    ),
    "NaN in summary.json": (
        lambda d: (d / S).write_text('{"dt": NaN}'),
        S,
        "not valid JSON (NaN is not a finite number)",
    ),
    "summary.json not JSON": (
        lambda d: (d / S).write_text('{\n"dt": }'),
        S,
        "line 2: not valid JSON (Expecting value at column 7)",
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_raises_one_line_naming_file_line_and_reason(bad_run, case):
    breaker, name, reason = CASES[case]
    breaker(bad_run)
    with pytest.raises(RunDirError) as info:
        load_run(bad_run)
    msg = str(info.value)
    assert msg == f"{bad_run / name}: {reason}"
    assert "\n" not in msg
    assert info.value.__cause__ is None and info.value.__suppress_context__


def test_missing_directory(tmp_path):
    with pytest.raises(RunDirError, match=r"nowhere: no such directory$"):
        load_run(tmp_path / "nowhere")
    (tmp_path / "file").write_text("")
    with pytest.raises(RunDirError, match=r"file: not a directory$"):
        load_run(tmp_path / "file")


def test_public_names_are_documented():
    import mascot.run as rf

    for name in rf.__all__:
        obj = getattr(rf, name)
        if callable(obj):
            assert obj.__doc__ and obj.__doc__.strip(), name


def test_trajectory_theta_round_trips_and_old_files_load(tmp_path):
    from mascot.run.read import _load_trajectory, _RunFile

    p = tmp_path / "t.csv"
    write_trajectory(
        p, [(0.0, "1", 0.0, 0.0, "nav", "R1", None), (0.0, "2", 1.0, 0.0, "nav", "R1", 1.25)]
    )
    tr = _load_trajectory(_RunFile(p), ("1", "2"))
    assert tr["1"].theta is None and tr["2"].theta.tolist() == [1.25]
    p.write_text("t,agent,x,y,mode,goal\n0.000000,1,0.3,0.5,nav,R2\n")
    old = _load_trajectory(_RunFile(p), ("1",))
    assert old["1"].theta is None and old["1"].x.tolist() == [0.3]
