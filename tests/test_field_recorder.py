"""The passive recorder: :class:`~mascot.field.recorder.Heard` judged line by line (pure),
and :class:`~mascot.field.recorder.Recorder` on a loopback Zenoh network, fed sealed
journal lines, duplicates, a gap and hostile payloads: its copies hold exactly the lines
that were good, each once, and nothing it is sent stops it."""

from __future__ import annotations

import threading
import time
from typing import Any

import pytest

from mascot.field.journal import read_journal
from mascot.field.recorder import Heard, Recorder, RecorderOptions
from mascot.field.wire import FieldKeys, LogWire
from mascot.runtime.auth import seal
from mascot.runtime.bus import Bus, BusConfig
from mascot.runtime.launch import free_endpoint
from mascot.runtime.wire import WireError, encode
from mascot.scenario import load_scenario

from .conftest import CASE_STUDY

SECRET = b"recorder-test-secret-0123456789abcdef"


@pytest.fixture(scope="module")
def case():
    return load_scenario(CASE_STUDY)


def head(agent: str, run: str = "r1") -> dict[str, Any]:
    return {"run": run, "agent": agent, "field": 1, "dt": 0.01, "max_age": 0.03}


def entry(k: int, x: float = 0.0) -> dict[str, Any]:
    return {"k": k, "pose": {"t": 0.01 * k, "point": [x, 0.0], "body": [x, 0.0]}, "mode": "n"}


def line(agent: str, ln: dict[str, Any] | None, run: str = "r1") -> LogWire:
    return LogWire(head=head(agent, run), line=ln)


# ------------------------------------------------------------------ Heard (pure)


def test_a_copy_begins_with_the_head_and_keeps_each_period_once(case):
    h = Heard(case)
    assert h.take("1", line("1", None)) == (head("1"), None)
    assert h.take("1", line("1", entry(0))) == (None, entry(0))
    assert h.take("1", line("1", entry(0))) == (None, None)  # a duplicate gains nothing
    assert h.take("1", line("1", entry(3))) == (None, entry(3))
    first, gained = h.take("2", line("2", entry(1)))  # joined late: head and line at once
    assert first == head("2") and gained == entry(1)
    assert h.gaps() == {"1": 2, "2": 0}
    assert not h.done
    for a in "1234":
        h.take(a, line(a, {"end": {"late": 0}}))
    assert h.done
    assert sorted(h.periods["1"]) == [0, 3] and h.periods["3"] == {}
    assert h.ends["3"] == {"late": 0}


@pytest.mark.parametrize(
    ("robot", "wire", "message"),
    [
        ("1", LogWire(head={"run": "r1", "agent": "1"}), "not the head of a field journal"),
        ("1", LogWire(head={**head("1"), "run": 7}), "the head names no run"),
        ("2", line("1", entry(0)), "journal of '1' on the key of '2'"),
        ("9", line("9", entry(0)), "not an agent of the scenario"),
        ("1", line("1", {"k": "zero", "pose": {}}), r"not a period entry \(k, pose\)"),
        ("1", line("1", entry(0), run="r2"), "of run 'r2', not of 'r1'"),
    ],
)
def test_a_bad_line_is_refused_with_its_reason(case, robot, wire, message):
    h = Heard(case, run="r1")
    with pytest.raises(WireError, match=message):
        h.take(robot, wire)
    assert h.heads == {}


def test_a_period_that_contradicts_the_copy_or_a_changed_head_is_refused(case):
    h = Heard(case)
    h.take("1", line("1", entry(0)))
    with pytest.raises(WireError, match="period 0 of '1' differs from the copy held"):
        h.take("1", line("1", entry(0, x=1.0)))
    with pytest.raises(WireError, match="head of '1' changed within run 'r1'"):
        h.take("1", LogWire(head={**head("1"), "max_age": 0.05}, line=entry(1)))
    assert sorted(h.periods["1"]) == [0]


def test_the_first_run_heard_is_the_one_recorded(case):
    h = Heard(case)
    h.take("1", line("1", entry(0), run="first"))
    with pytest.raises(WireError, match="not of 'first'"):
        h.take("2", line("2", entry(0), run="second"))


# ------------------------------------------------------- Recorder on loopback


def test_the_recorder_keeps_what_it_hears_and_nothing_stops_it(case, tmp_path):
    endpoint = free_endpoint()
    keys = FieldKeys("rt")
    rec = Recorder(
        case,
        RecorderOptions(
            team="rt",
            bus=BusConfig(listen=(endpoint,)),
            out=tmp_path,
            secret=SECRET,
            idle=1.0,
            wait=30.0,
        ),
    )
    stop, ready = threading.Event(), threading.Event()
    heard: list[Any] = []
    t = threading.Thread(target=lambda: heard.extend(rec.run(stop, ready)), daemon=True)
    t.start()
    assert ready.wait(10)

    def put(bus: Bus, agent: str, ln: dict[str, Any] | None) -> None:
        key = keys.log(agent)
        bus.put(key, seal(SECRET, key, encode({"head": head(agent), "line": ln})))

    with Bus(BusConfig(connect=(endpoint,))) as bus:
        time.sleep(0.5)
        for k in [0, 1, 1, 2, 5, 6]:  # a duplicate, and a gap (3, 4: cut off)
            put(bus, "1", entry(k))
        hostile = [
            (keys.log("1"), b"not json"),
            (keys.log("1"), encode({"head": head("1"), "line": entry(7)})),  # unsealed
            (keys.log("2"), seal(SECRET, keys.log("2"), encode({"head": head("1")}))),
            (keys.pose("1"), seal(SECRET, keys.pose("1"), b"{}")),
            (keys.log("1"), seal(SECRET, keys.log("1"), b'{"head": {}, "line": 1}')),
            (keys.log("1"), b"\xff" * 5000),
        ]
        for key, payload in hostile:
            bus.put(key, payload)
        for a in "1234":
            put(bus, a, {"end": {"late": 0}})
        t.join(20)
    assert not t.is_alive()
    assert rec.heard.done
    assert sum(rec.rejected.values()) >= 4
    copy = read_journal(tmp_path / "heard" / "robot-1.jsonl")
    assert [e["k"] for e in copy.entries] == [0, 1, 2, 5, 6]
    assert copy.head == head("1") and copy.end == {"late": 0}
    assert rec.heard.gaps()["1"] == 2
    assert len(heard) == 4


def test_a_recorder_that_hears_nothing_says_so(case, tmp_path):
    from mascot.errors import MascotError

    rec = Recorder(
        case,
        RecorderOptions(
            team="silent", bus=BusConfig(listen=(free_endpoint(),)), out=tmp_path, wait=0.3
        ),
    )
    with pytest.raises(MascotError, match="nothing heard from team silent within 0.3 s"):
        rec.run(threading.Event())
