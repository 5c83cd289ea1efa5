"""Field mode with real processes: ``mascot field`` on the case study end to end (every
request sent, confirmed and finished; the merged files hold every journaled sample and
``mascot record --merge`` rebuilds them), and one ``mascot robot`` that refuses a second
process of its id and that no payload of a peer stops."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mascot.field.journal import read_journal
from mascot.field.wire import FieldKeys
from mascot.run.write import atomic_write_text
from mascot.runtime.auth import SECRET_ENV, seal
from mascot.runtime.bus import Bus, BusConfig
from mascot.runtime.launch import free_endpoint

from .conftest import CASE_STUDY, FIELD_AHEAD, AheadRuns, missed_periods, start_ahead

pytestmark = pytest.mark.slow

SECRET = "field-test-secret-0123456789abcdef"
RUN_FILES = ("trajectory.csv", "events.jsonl", "formation.csv")


def _mascot(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mascot", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


@pytest.fixture(scope="module")
def field_case_study_run(tmp_path_factory):
    """The case study in field mode at a fifth of real time (a robot's 30 ms age bound is
    150 ms of wall time), started with the ROS 2 case studies by the first module fixture
    that reads one of them, after the lockstep tests (tests/conftest.py, ``AheadRuns``);
    the namespace run (test_field_netns.py) runs it at half real time, beside nothing."""
    start_ahead(tmp_path_factory, FIELD_AHEAD)
    out, returncode, text = FIELD_AHEAD.wait(timeout=900)["run"]
    return out, returncode, text


def test_the_case_study_runs_in_field_mode(field_case_study_run):
    out, returncode, text = field_case_study_run
    # verify judges the field run under its clock assumption (docs/verification.md,
    # "Field runs"): no violation, so the exit status is 0
    assert returncode == 0, text
    summary = json.loads((out / "summary.json").read_text())
    from mascot.verify import verify_run

    report = verify_run(out)
    assert report.ok, report.format_text()
    rt = summary["runtime"]
    assert rt["clock"] == "field" and rt["clock_sync"] == 0.0
    assert rt["age_bound"] == pytest.approx(0.03)
    assert all(r["ended"] for r in rt["robots"].values()), rt["robots"]
    assert all(not r["rejected_payloads"] for r in rt["robots"].values())
    assert len(summary["requests"]) == 6
    for r in summary["requests"]:
        assert r["sent_at"] is not None, r
        assert r["confirmed_at"] is not None, r
    # The robots' clocks and the network decide the order in which messages meet the
    # periods: at 8.5 s robot 1 asks 3 for S13 while 3 asks 1 for F31, and when 3 is
    # already executing F31's task it denies S13 (Section IV-C); the retry may then be
    # confirmed too late to finish within the 20 s horizon. Every other request finishes.
    finished = [r["name"] for r in summary["requests"] if r["finished_at"] is not None]
    assert set(finished) >= {"F43", "S31", "S12", "F31", "F24"}, summary["requests"]


def test_every_funnel_holds_in_field_mode(field_case_study_run):
    """max mu/rho < 1 for every formation of the case study, from formation.csv (Eq. (4):
    the true positions; Theorem S4 covers the aged poses the followers sensed)."""
    out, _, _ = field_case_study_run
    worst: dict[str, float] = {}
    for row in csv.DictReader((out / "formation.csv").open()):
        ratio = float(row["mu"]) / float(row["rho"])
        worst[row["request"]] = max(worst.get(row["request"], 0.0), ratio)
    assert set(worst) == {"F43", "F31", "F24"}, worst
    assert all(v < 1.0 for v in worst.values()), worst


def test_nothing_journaled_is_lost_and_the_merge_is_repeatable(field_case_study_run, tmp_path):
    out, _, _ = field_case_study_run
    journals = sorted((out / "journal").glob("robot-*.jsonl"))
    assert [j.name for j in journals] == [f"robot-{i}.jsonl" for i in "1234"]
    data = [read_journal(j) for j in journals]
    rows = (out / "trajectory.csv").read_text().splitlines()[1:]
    assert len(rows) == sum(len(d.entries) for d in data)
    events = (out / "events.jsonl").read_text().splitlines()
    assert len(events) == sum(len(e["events"]) for d in data for e in d.entries)
    # the recorder (a thread of mascot field, listening only) heard every line: its
    # copies equal the journals (on one host nothing is cut off)
    copies = sorted((out / "heard").glob("robot-*.jsonl"))
    assert [c.name for c in copies] == [j.name for j in journals]
    for c, d in zip(copies, data, strict=True):
        heard = read_journal(c)
        assert heard.head == d.head and heard.entries == d.entries and heard.end == d.end
    again = tmp_path / "again"
    p = _mascot(
        "record", str(CASE_STUDY), "--merge", *map(str, journals), "--out", str(again),
        "--no-figures",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    for name in RUN_FILES:
        assert (again / name).read_bytes() == (out / name).read_bytes(), name


def _robot(tmp_path: Path, name: str, *args: str) -> subprocess.Popen[bytes]:
    log = open(tmp_path / f"{name}.log", "wb")
    return subprocess.Popen(
        [sys.executable, "-m", "mascot", "robot", str(CASE_STUDY), "--team", "ft", *args],
        stdout=log,
        stderr=subprocess.STDOUT,
        env={**__import__("os").environ, SECRET_ENV: SECRET},
    )


def _start_when_ready(
    start_file: Path, journals: list[Path], procs: dict[Path, subprocess.Popen[bytes]]
) -> float:
    """Once every journal's head is written (its robot is connected and waits), write the
    start time, a second from now, to ``start_file`` (atomically) and return it; ``procs``
    are the robots by their logs."""
    deadline = time.monotonic() + 60
    while not all(j.exists() for j in journals):
        for log, p in procs.items():
            assert p.poll() is None, log.read_text()[-2000:]
        assert time.monotonic() < deadline, "the robots are not ready within 60 s"
        time.sleep(0.05)
    start = time.time() + 1.0
    atomic_write_text(start_file, f"{start!r}\n")
    return start


def test_one_process_per_id_and_nothing_a_peer_sends_stops_a_robot(tmp_path):
    endpoint = free_endpoint()
    start_file = tmp_path / "start"
    journal = tmp_path / "robot-1.jsonl"
    first = _robot(
        tmp_path, "first", "--id", "1", "--listen", endpoint, "--start-file", str(start_file),
        "--horizon", "8", "--journal", str(journal), "--run", "dup",
    )  # fmt: skip
    try:
        _start_when_ready(start_file, [journal], {tmp_path / "first.log": first})
        second = _robot(
            tmp_path, "second", "--id", "1", "--endpoint", endpoint, "--start-file",
            str(start_file), "--horizon", "3", "--run", "dup",
        )  # fmt: skip
        assert second.wait(timeout=60) == 2
        assert "already running" in (tmp_path / "second.log").read_text()
        keys = FieldKeys("ft")
        with Bus(BusConfig(connect=(endpoint,))) as bus:
            time.sleep(0.5)
            bad = [
                (keys.pose("2"), b"not json"),
                (keys.pose("2"), seal(SECRET.encode(), keys.pose("2"), b'{"agent": "3"}')),
                (keys.pose("2"), b'{"agent":"2","k":0,"t":0,"point":[0,0],"body":[0,0]}'),
                (
                    keys.message("1", "2"),
                    seal(SECRET.encode(), keys.message("1", "2"), b'{"message": {}}'),
                ),
                (keys.message("1", "4"), b"\xff" * 1000),
            ]
            until = time.monotonic() + 1.5
            while time.monotonic() < until and first.poll() is None:
                for key, payload in bad:
                    bus.put(key, payload)
                time.sleep(0.05)
        assert first.wait(timeout=60) == 0, (tmp_path / "first.log").read_text()
    finally:
        for p in (first,):
            if p.poll() is None:
                p.kill()
                p.wait()
    end = read_journal(journal).end
    assert end and sum(end["rejected_payloads"].values()) > 0


def test_a_robot_killed_mid_run_resumes_from_its_journal(tmp_path):
    ids = ["1", "2", "3", "4"]
    endpoints = [free_endpoint() for _ in ids]
    start_file = tmp_path / "start"
    journals = {a: tmp_path / f"robot-{a}.jsonl" for a in ids}

    def command(i: int) -> list[str]:
        a = ids[i]
        cmd = ["--id", a, "--listen", endpoints[i], "--start-file", str(start_file)]
        cmd += ["--run", "rs"]
        cmd += ["--pace", "0.5", "--horizon", "10", "--journal", str(journals[a])]
        for e in endpoints[:i]:
            cmd += ["--endpoint", e]
        return cmd

    procs = {a: _robot(tmp_path, a, *command(i)) for i, a in enumerate(ids)}
    # a passive recorder on the network (connected to robot 1 only: Zenoh's gossip finds
    # it the others); it hears robot 3 until the kill and again after the restart
    recorded = tmp_path / "recorded"
    rec_log = open(tmp_path / "recorder.log", "wb")
    recorder = subprocess.Popen(
        [sys.executable, "-m", "mascot", "record", str(CASE_STUDY), "--team", "ft",
         "--out", str(recorded), "--endpoint", endpoints[0], "--no-figures", "--idle", "20"],
        stdout=rec_log, stderr=subprocess.STDOUT,
        env={**__import__("os").environ, SECRET_ENV: SECRET},
    )  # fmt: skip
    try:
        logs = {tmp_path / f"{a}.log": p for a, p in procs.items()}
        start = _start_when_ready(start_file, list(journals.values()), logs)
        while time.time() < start + 6.0:  # robot clocks at 3 s (pace 0.5)
            assert all(p.poll() is None for p in procs.values())
            time.sleep(0.1)
        procs["3"].kill()  # SIGKILL: no end line, a torn last line perhaps
        procs["3"].wait()
        before = len(read_journal(journals["3"]).entries)
        time.sleep(1.0)
        procs["3"] = _robot(tmp_path, "3-again", *command(2))
        for a, p in procs.items():
            assert p.wait(timeout=120) == 0, (tmp_path / f"{a}.log").read_text()[-2000:]
        assert recorder.wait(timeout=60) == 0, (tmp_path / "recorder.log").read_text()[-2000:]
    finally:
        for p in (*procs.values(), recorder):
            if p.poll() is None:
                p.kill()
                p.wait()
    log = (tmp_path / "3-again.log").read_text()
    assert "rejoins run rs: replayed" in log
    data = read_journal(journals["3"])
    ks = [e["k"] for e in data.entries]
    assert ks == sorted(set(ks)) and len(ks) > before  # appended, never rewritten
    assert data.end and data.end["missed"] > 0  # the periods it was down, counted
    out = tmp_path / "run"
    p = _mascot(
        "record", str(CASE_STUDY), "--merge", *(str(journals[a]) for a in ids),
        "--out", str(out), "--horizon", "10", "--no-figures",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runtime"]["robots"]["3"]["ended"]
    # what the recorder heard is the robots' own record where it overlaps, and the
    # union of its copies and the journals is the record of the journals alone
    copies = [recorded / "heard" / f"robot-{a}.jsonl" for a in ids]
    for a, c in zip(ids, copies, strict=True):
        heard, kept = read_journal(c), read_journal(journals[a])
        held = {e["k"]: e for e in kept.entries}
        assert heard.entries and all(held[e["k"]] == e for e in heard.entries), a
    both = tmp_path / "both"
    p = _mascot(
        "record", str(CASE_STUDY), "--merge", *(str(journals[a]) for a in ids),
        *map(str, copies), "--out", str(both), "--horizon", "10", "--no-figures",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    for name in RUN_FILES:
        assert (both / name).read_bytes() == (out / name).read_bytes(), name


def test_a_robot_whose_run_is_over_says_so(tmp_path):
    p = _mascot(
        "robot", str(CASE_STUDY), "--id", "1", "--team", "over", "--start-at", "0",
        "--horizon", "0.01", "--listen", free_endpoint(), timeout=60,
    )  # fmt: skip
    assert p.returncode == 2, p.stderr
    assert "horizon of 0.01 s is over (check --start-at)" in p.stderr
    assert "Traceback" not in p.stderr


def test_a_run_ahead_that_missed_periods_is_tried_once_more(tmp_path):
    """tests/conftest.py's ``AheadRuns``: a run that fails with missed periods (here on
    purpose: the case study at 20 times real time, half a millisecond of wall time a period,
    which no robot keeps) is run once more, with a warning, and its second try is what
    the tests get; a run that fails without missing a period (a scenario with no robot)
    is not."""
    runs = AheadRuns(
        "no_fixture",
        {"fast": CASE_STUDY},
        ["--pace", "20", "--horizon", "2", "--no-figures"],
        settle=0.0,
    )
    (tmp_path / "fast").mkdir()
    runs.start(tmp_path / "fast")
    with pytest.warns(UserWarning, match=r"run 'fast' failed after its robots missed \d+"):
        done = runs.wait(timeout=120)
    assert runs.again == {"fast"}
    assert missed_periods(tmp_path / "fast" / "fast") > 0
    out, returncode, text = done["fast"]
    assert out == tmp_path / "fast" / "fast-again" and (out / "summary.json").exists()
    assert returncode != 0 and missed_periods(out) > 0, text  # tried once, not again

    bad = tmp_path / "bad.toml"
    bad.write_text("agents = []\n")
    runs = AheadRuns("no_fixture", {"bad": bad}, ["--no-figures"], settle=0.0)
    (tmp_path / "bad").mkdir()
    runs.start(tmp_path / "bad")
    done = runs.wait(timeout=120)
    assert runs.again == set()
    assert done["bad"][1] == 2, done["bad"][2]
