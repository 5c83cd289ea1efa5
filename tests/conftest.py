"""Shared fixtures."""

from __future__ import annotations

import atexit
import copy
import functools
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
import warnings
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]
CASE_STUDY = ROOT / "scenarios" / "paper_case_study.toml"
BENCH = ROOT / "benchmarks" / "data"  # copies of ../shared/bench (CI has no ../shared)

# Spot's answers are cached in the user's cache directory (mascot.spot_adapter.cache): the
# suite and the processes it starts use a cache of their own, never the user's.
_CACHE_HOME = tempfile.mkdtemp(prefix="mascot-test-cache-")
os.environ["XDG_CACHE_HOME"] = _CACHE_HOME
atexit.register(shutil.rmtree, _CACHE_HOME, ignore_errors=True)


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


def two_agents(
    *,
    starts: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.3, 0.0)),
    tasks: tuple[str, str] = ("GF A", "GF B"),
    **changes: object,
) -> dict:
    """The two-agent scenario as a scenario file's data, for the protocol, world, agent,
    wiring and API tests: agents ``"1"`` and ``"2"`` at ``starts``, each the other's
    neighbour, with ``tasks``, in a 4 m workspace with regions A at (-2, 0) and B at (2, 0),
    no requests, k = 4. A fresh copy each call; ``changes`` replace whole top-level fields
    (``requests``, ``horizon``, ``regions``, ``agents`` ...)."""
    data: dict = {
        "name": "two",
        "comm_radius": 1.0,
        "dwell_time": 0.1,
        "horizon": 10.0,
        "workspace": {"center": [0.0, 0.0], "radius": 4.0},
        "regions": [
            {"name": "A", "center": [-2.0, 0.0], "radius": 0.3},
            {"name": "B", "center": [2.0, 0.0], "radius": 0.3},
        ],
        "agents": [
            {"id": "1", "start": list(starts[0]), "neighbors": ["2"], "task": tasks[0]},
            {"id": "2", "start": list(starts[1]), "neighbors": ["1"], "task": tasks[1]},
        ],
        "requests": [],
        "controller": {"k": 4.0},
    }
    data.update(copy.deepcopy(changes))
    return data


def load_script(path: Path, name: str | None = None) -> ModuleType:
    """The Python file ``path`` (a script or an example, not a package module), executed
    as a module named ``name`` (default: its stem)."""
    spec = importlib.util.spec_from_file_location(name or path.stem, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@functools.cache
def golden_record() -> ModuleType:
    """``tests/golden/record.py``, loaded once per process."""
    return load_script(ROOT / "tests" / "golden" / "record.py")


@pytest.fixture(scope="session")
def case_study_launch_run(tmp_path_factory):
    """The case study under ``mascot launch --clock lockstep`` (a world and one process per
    agent over Zenoh), launched once per test session with the golden script's command:
    test_golden checks its bytes, test_runtime_processes its parity with the simulator and
    that no process outlived it. Both are process tests (one xdist worker), so it is
    launched once, not once per test."""
    out = tmp_path_factory.mktemp("case_study_launch") / "run"
    golden_record().run_case("case_study_launch", out, launch=True)
    return out


@pytest.fixture
def launches():
    """The launches (``runtime_helpers.Launch``) a test starts: each is killed at the end of
    the test, with every process it left behind."""
    started: list = []
    yield started
    for launch in started:
        launch.kill()


# ------------------------------------------------------------------- parallel runs (xdist)

PROCESS_GROUP = "processes"
"""The xdist group of the tests that start ``mascot launch``, world and agent processes or
Zenoh sessions: under ``pytest -n N --dist loadgroup`` (``make test``) they run on one
worker, one after the other, so that they never compete with each other for loopback
ports or for the CPU their time bounds assume; every other test is spread over the
workers.

Runs of the field runtime keep real-time schedules at a fraction of real time. At half
real time, beside a lockstep launch (five processes that take both cores) or another
paced run, they start periods late (gaps in their logs over the 30 ms age bound, a funnel
lost); in a group of their own beside the lockstep launches at nice 10 they mostly keep
their periods, but one of three fresh clones' CI runs so split saw every robot of the
field case study stall for about 0.1 s of wall time at once (8 missed periods, a gap in
the log, a funnel lost; docs/performance.md, "The test suite's wall time"). So every
process test runs on the process worker, beside at most one other test; :data:`AHEAD`'s
runs, at a fifth of real time (five times the slack of a run at real time), run beside
each other after the lockstep tests."""

PROCESS_MODULES = (
    "test_runtime_processes.py",
    "test_runtime_hostile.py",
    "test_field_processes.py",
    "test_field_recorder.py",
    "test_field_ros2_port.py",
    "test_field_ros2_processes.py",
    "test_field_netns.py",
)
"""Modules whose tests all belong to :data:`PROCESS_GROUP` (their unit tests are fast)."""


def process_group(item: pytest.Item) -> str | None:
    """The xdist group of ``item`` if it starts processes: :data:`PROCESS_GROUP` for every
    test of :data:`PROCESS_MODULES`, and elsewhere for every test whose name (with its parameters)
    says ``launch`` (test_golden's lockstep launch, test_examples' distributed launch,
    test_cli's launch, the README tour's launch) and the README tour's ``mascot field``;
    otherwise None."""
    if item.path.name in PROCESS_MODULES or "launch" in item.name or item.name.endswith("[field]"):
        return PROCESS_GROUP
    return None


FIELD_PROCESS_MODULES = tuple(m for m in PROCESS_MODULES if m.startswith("test_field_"))
"""The process modules of the field runtime, whose tests keep real-time schedules or time
what they hear (the paced runs, the ROS 2 port's watchdogs, the stand-in, the recorder)."""


def process_order(item: pytest.Item) -> int:
    """The rank of ``item`` in the run order (a stable sort: within a rank, the collection's
    order): 0 for every test but these; 1 for the tests that read :data:`AHEAD`'s runs,
    which the first of their module fixtures starts, all of them, after the lockstep tests
    (rank 0), so that the runs overlap each other and no launch; 2 for the other tests of
    :data:`FIELD_PROCESS_MODULES` and the README tour's ``mascot field``, which then run
    beside no other paced run."""
    if any(run.fixture in getattr(item, "fixturenames", ()) for run in AHEAD):
        return 1
    if item.path.name in FIELD_PROCESS_MODULES or item.name.endswith("[field]"):
        return 2
    return 0


# ------------------------------------------------------- runs started ahead of their tests

ROS2_SCENARIOS = {
    "case_study": CASE_STUDY,
    "unicycle": CASE_STUDY.with_name("paper_case_study_unicycle.toml"),
}
"""The case studies test_field_ros2_processes.py runs against ROS 2 robot stand-ins."""


SETTLE = 8.0
"""Seconds between one run ahead's robots being ready and the next run's start: the run's
start (its start file, about 1 s later) and its first seconds of robot time at a fifth of
real time, when the case studies' robots confirm their first formations."""


def missed_periods(out: Path) -> int:
    """The periods the robots of the field run in ``out`` counted as missed (their own
    schedules' counts in summary.json's ``runtime``; 0 if the run left no summary)."""
    try:
        runtime = json.loads((out / "summary.json").read_text())["runtime"]
        return int(runtime.get("missed_periods", 0))
    except (OSError, ValueError, KeyError, TypeError):
        return 0


class AheadRuns:
    """Runs of ``mascot field`` that a module fixture (:attr:`fixture`) reads, started in
    the background by the process worker when the first such fixture is set up.

    A paced run of the case study keeps a worker about 100 s of wall time at a fifth of
    real time, mostly asleep. So the first module fixture that reads a run of :data:`AHEAD`
    starts all of them (:func:`start_ahead`), and they run beside each other and the other
    worker's tests, after the lockstep tests (:func:`process_order`), not one after another.
    They do not start beside the lockstep tests: in a fresh clone on the machine at its
    slowest, runs started there had 65 late and 30 missed periods beside lockstep launches,
    gaps of up to 64 ms of robot time against the 30 ms age bound (docs/performance.md,
    "The test suite's wall time"). At a fifth of real time that bound is 150 ms of wall time.

    The runs start one after another, each :data:`SETTLE` s after the robots of the one
    before are ready (every journal's head written; :attr:`after` first). Started at once,
    a run's first periods met the other runs' start-up (some 27 interpreters importing on
    two cores), and a robot missed a period where it confirmed a formation (its
    feasibility replay, up to 10 ms of CPU in that period, docs/performance.md). Each run
    writes its console to a file, not to a pipe that no one reads while it runs.

    A run that fails after its robots' own schedules counted a missed period is run once
    more, after the other runs of its group ended, and the tests judge that run
    (:meth:`wait`). A missed period is the host not giving a robot its core: in a fresh
    clone's CI run, robot 3 of the unicycle team woke for period 698 after 698 and 699 had
    passed (period 700 then started 33.3 ms of robot time late, about 170 ms of wall time
    at a fifth of real time), in a period whose step takes 2.3 ms in process, and verify
    found a gap in its log and a late reply. That says nothing of the system. A failure
    with no missed period, or one that comes again, fails the test; the first try is
    reported as a warning.

    Parameters
    ----------
    fixture
        The name of the fixture that reads the runs.
    scenarios
        Each run's name and scenario file: ``mascot field SCENARIO OPTIONS --out DIR/NAME``.
    options
        The options of every run.
    after
        Runs whose robots must be ready before these start.
    settle
        Seconds between one run's robots being ready and the next run's start.
    """

    def __init__(
        self,
        fixture: str,
        scenarios: dict[str, Path],
        options: list[str],
        after: AheadRuns | None = None,
        settle: float = SETTLE,
    ) -> None:
        self.fixture = fixture
        self.scenarios = scenarios
        self.options = options
        self.after = after
        self.settle = settle
        self.wanted = False
        """Whether the session collected a test that reads the runs."""
        self.runs: dict[str, tuple[Path, subprocess.Popen[bytes], Path]] = {}
        self.done: dict[str, tuple[Path, int, str]] = {}
        self.again: set[str] = set()
        """The runs tried a second time (:meth:`wait`)."""
        self.ready = threading.Event()
        """Set once every run's robots are ready (or its start has ended otherwise)."""
        self._stop = threading.Event()
        self._starter: threading.Thread | None = None

    @property
    def started(self) -> bool:
        """Whether :meth:`start` was called."""
        return self._starter is not None

    def start(self, root: Path) -> None:
        """Start every run, one after another, writing under ``root`` (a no-op once
        started).

        Parameters
        ----------
        root
            An empty directory: each run's output directory and its console text.
        """
        if self._starter is None:
            self._starter = threading.Thread(target=self._start_all, args=(root,), daemon=True)
            self._starter.start()

    def _start_all(self, root: Path) -> None:
        try:
            if self.after is not None and self.after.started:
                self.after.ready.wait(timeout=120)
            for name, scenario in self.scenarios.items():
                if self._stop.is_set():
                    return
                out, text = root / name, root / f"{name}.txt"
                proc = self._launch(scenario, out, text)
                self.runs[name] = (out, proc, text)
                robots = len(tomllib.loads(scenario.read_text())["agents"])
                deadline = time.monotonic() + 120
                while (
                    len(list((out / "journal").glob("robot-*.jsonl"))) < robots
                    and proc.poll() is None
                    and time.monotonic() < deadline
                    and not self._stop.wait(0.1)
                ):
                    pass
                self._stop.wait(self.settle)  # its start and first requests, before the next
        finally:
            self.ready.set()

    def wait(self, timeout: float) -> dict[str, tuple[Path, int, str]]:
        """Each run's output directory, exit status and console text, once all ended; of
        a run that failed with missed periods, those of its second try (the class's
        docstring says why).

        Parameters
        ----------
        timeout
            Seconds to wait for each run; one still running then is killed.
        """
        try:
            assert self._starter is not None, "wait() before start()"
            self._starter.join()
            for name, (out, proc, text) in self.runs.items():
                if name not in self.done:
                    proc.wait(timeout=timeout)
                    self.done[name] = (out, proc.returncode, text.read_text(errors="replace"))
            # once every run has ended, so that a run tried again has no run of its own
            # group beside it
            for name, (out, returncode, console) in list(self.done.items()):
                if returncode != 0 and missed_periods(out) > 0 and name not in self.again:
                    self.again.add(name)
                    self.done[name] = self._again(name, out, console, timeout)
        finally:
            self.kill()
        return self.done

    def _launch(self, scenario: Path, out: Path, text: Path) -> subprocess.Popen[bytes]:
        """Start ``mascot field SCENARIO OPTIONS --out OUT`` in a session of its own, its
        console to ``text``."""
        with text.open("wb") as console:
            return subprocess.Popen(
                [sys.executable, "-m", "mascot", "field", str(scenario),
                 *self.options, "--out", str(out)],
                stdout=console, stderr=subprocess.STDOUT, start_new_session=True,
            )  # fmt: skip

    def _again(self, name: str, out: Path, console: str, timeout: float) -> tuple[Path, int, str]:
        """Run ``name`` once more after a try that failed with missed periods."""
        said = [line.strip() for line in console.splitlines() if "missed" in line][:1]
        warnings.warn(
            f"{self.fixture}: run {name!r} failed after its robots missed "
            f"{missed_periods(out)} period(s), the host not giving them their cores "
            f"({' '.join(said)}); run once more and judged on that run",
            stacklevel=2,
        )
        out2, text2 = out.with_name(f"{out.name}-again"), out.with_name(f"{name}-again.txt")
        proc = self._launch(self.scenarios[name], out2, text2)
        try:
            proc.wait(timeout=timeout)
        finally:
            _kill_session(proc)
        return out2, proc.returncode, text2.read_text(errors="replace")

    def kill(self) -> None:
        """Start no more runs; kill every run still going, with the processes it started."""
        self._stop.set()
        if self._starter is not None:
            self._starter.join()
        for _, proc, _ in self.runs.values():
            _kill_session(proc)


def _kill_session(proc: subprocess.Popen[bytes]) -> None:
    """Kill ``proc``, if it still runs, with every process of its session."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


ROS2_AHEAD = AheadRuns(
    "ros2_runs", ROS2_SCENARIOS, ["--port", "ros2", "--pace", "0.2", "--no-figures"]
)
"""test_field_ros2_processes.py's case studies against their stand-ins, at a fifth of real
time (four robots and four stand-ins each, both at once: about 0.55 of a core)."""

FIELD_AHEAD = AheadRuns(
    "field_case_study_run", {"run": CASE_STUDY}, ["--pace", "0.2", "--no-figures"], ROS2_AHEAD
)
"""test_field_processes.py's case study in field mode, at a fifth of real time."""

AHEAD = (ROS2_AHEAD, FIELD_AHEAD)


def pytest_collection_finish(session: pytest.Session) -> None:
    """Note which of :data:`AHEAD` a collected (and not deselected) test reads."""
    for run in AHEAD:
        run.wanted = any(run.fixture in getattr(i, "fixturenames", ()) for i in session.items)


def pytest_sessionfinish(session: pytest.Session) -> None:
    """Kill :data:`AHEAD`'s runs if no test waited for them (a run stopped early)."""
    for run in AHEAD:
        run.kill()


def start_ahead(tmp_path_factory: pytest.TempPathFactory, *needed: AheadRuns) -> None:
    """Start the runs of :data:`AHEAD` that are wanted or ``needed`` and not yet started,
    in :data:`AHEAD`'s order (each waits for its :attr:`AheadRuns.after`).

    Parameters
    ----------
    tmp_path_factory
        The session's factory of temporary directories.
    needed
        Runs to start even if no collected test was noted to read them.
    """
    for run in AHEAD:
        if (run.wanted or run in needed) and not run.started:
            run.start(tmp_path_factory.mktemp(run.fixture))


SHARED_FIXTURE_MODULES = ("test_verify_tamper.py", "test_packaging.py")
"""Modules whose tests stay together on one worker (an xdist group each), because their
expensive session or module fixture (the tampered runs' simulations, the wheel in a fresh
venv) would otherwise be built again on every worker that runs one of their tests."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Put the process tests into their xdist groups (:func:`process_group`), and each
    module of :data:`SHARED_FIXTURE_MODULES` into a group of its own (a no-op without
    ``--dist loadgroup``); order the process tests by :func:`process_order` (a stable
    sort: the order within each rank is the collection's)."""
    items.sort(key=process_order)
    for item in items:
        group = process_group(item)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
        elif item.path.name in SHARED_FIXTURE_MODULES:
            item.add_marker(pytest.mark.xdist_group(item.path.stem))


# ------------------------------------------------------------ the process tests' CPU share

BACKGROUND_NICE = 10
"""The nice value of a worker while it runs a test outside :data:`PROCESS_GROUP` (and of the
processes that test starts). The process tests' runs keep real-time schedules (the field
runtime at a fraction of real time; their verdicts count a robot's periods that started
late or were missed); beside them the other workers run every other test, some with
processes of their own (a sweep's pool, a Dask cluster, pip). At nice 10 against 0 the
scheduler gives those about a tenth of a contended core, so the robots keep their periods
(CI runs as root). Where the worker may not lower its nice value again (not root), it
stays as it is."""


def _may_renice() -> bool:
    return hasattr(os, "setpriority") and hasattr(os, "geteuid") and os.geteuid() == 0


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None):
    """Run each test (its set-up and tear-down too) at nice 0 if it is a process test, else
    at :data:`BACKGROUND_NICE`, under ``pytest -n`` as root (a no-op otherwise)."""
    if _may_renice() and os.environ.get("PYTEST_XDIST_WORKER"):
        nice = 0 if process_group(item) == PROCESS_GROUP else BACKGROUND_NICE
        try:
            os.setpriority(os.PRIO_PROCESS, 0, nice)
        except OSError:
            pass
    yield
