"""Helpers of the distributed-runtime tests (test_runtime_processes, test_runtime_hostile):
``mascot launch`` in a subprocess that leaves nothing behind, watching the bus, and waits on
what a test waits for, each with a deadline."""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from mascot.runtime.bus import Bus, BusConfig
from mascot.runtime.keys import Keys
from mascot.runtime.launch import die_with_parent, free_endpoint

from .conftest import CASE_STUDY

PY = [sys.executable, "-m", "mascot.runtime"]
RUN_TIMEOUT = 150.0
"""Wall seconds any one distributed run may take (a few on an idle machine)."""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is gone for our purposes
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return True


class Launch:
    """``mascot launch`` in a subprocess, with its own endpoint and team."""

    def __init__(self, out: Path, *args: str, team: str = "t") -> None:
        self.out = out
        self.endpoint = free_endpoint()
        self.team = team
        cmd = [
            *PY,
            "launch",
            str(CASE_STUDY),
            "--out",
            str(out),
            "--no-figures",
            "--endpoint",
            self.endpoint,
            "--team",
            team,
            *args,
        ]
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, preexec_fn=die_with_parent
        )
        self.output = ""

    def pids(self) -> list[int]:
        data = json.loads((self.out / "logs" / "processes.json").read_text())
        return [data["world"], *data["agents"].values(), *(e["pid"] for e in data["exits"])]

    def wait(self, timeout: float = RUN_TIMEOUT) -> int:
        try:
            out, _ = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            pytest.fail(f"mascot launch did not finish within {timeout:.0f} s")
        self.output = out.decode(errors="replace")
        return self.proc.returncode

    def completed(self) -> int:
        """The status of a completed launch: 0, or 1 when the verdict of its run files lists
        violations (as ``mascot run``)."""
        from mascot.verify import verify_run

        return 0 if verify_run(self.out).ok else 1

    def kill(self) -> None:
        """Leave nothing behind, whatever happened."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        try:
            pids = self.pids()
        except (OSError, ValueError, KeyError):
            pids = []
        for pid in pids:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)

    def assert_nothing_left(self) -> None:
        deadline = time.monotonic() + 10
        while any(_alive(p) for p in self.pids()) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not [p for p in self.pids() if _alive(p)], "processes left behind"

    def log(self, name: str) -> str:
        return (self.out / "logs" / f"{name}.log").read_text()


def _watch(endpoint: str, key: str) -> tuple[Bus, queue.Queue]:
    bus = Bus(BusConfig(connect=(endpoint,)))
    q: queue.Queue = queue.Queue()
    bus.subscribe(key, lambda k, p: q.put((k, p)))
    return bus, q


def _wait_for(q: queue.Queue, model, pred, timeout: float = 60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            _, payload = q.get(timeout=0.5)
        except queue.Empty:
            continue
        data = json.loads(payload)
        data.pop("mac", None)  # sealed with the run's secret, which the test does not hold
        obj = model.model_validate(data)
        if pred(obj):
            return obj
    pytest.fail("condition not seen in time")


def _wait_for_tokens(bus: Bus, keys: Keys, ids: list[str], timeout: float = 30.0) -> None:
    """Until this session sees every agent's liveliness token. Zenoh peers do not route
    for each other: a publication reaches a process only once this session has connected
    to it (gossip does that, shortly after the session opens)."""
    seen: set[str] = set()
    bus.watch_liveliness(
        keys.alive("*"), lambda k, up: seen.add(keys.parse(k).agent or "") if up else None
    )
    deadline = time.monotonic() + timeout
    while not set(ids) <= seen:
        if time.monotonic() > deadline:
            pytest.fail(f"agents {ids} not seen in time")
        time.sleep(0.05)


SECRET = "0123456789abcdef0123456789abcdef"
"""The team's secret of the tests that act as an insider (a process holding it)."""


def _secret_file(tmp_path: Path) -> Path:
    f = tmp_path / "secret"
    f.write_text(SECRET + "\n")
    f.chmod(0o600)
    return f


def _wait_until(cond: Callable[[], bool], what: str, timeout: float = 30.0) -> None:
    """Until ``cond()`` holds, polled every 20 ms; fail naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(f"{what}: not seen within {timeout:.0f} s")
        time.sleep(0.02)
