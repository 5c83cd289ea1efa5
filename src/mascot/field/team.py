"""A whole field team on this machine (``mascot field``): one robot process per agent
with ``sim`` ports, the passive recorder, a fresh secret for the run, and the run files
merged from the robots' journals and the recorder's copies at the end.

:class:`FieldTeam` starts ``python -m mascot robot`` once per agent (each in its own
process group, and told to die with this process, as the lockstep launcher's children
are), each listening on a free local endpoint and connecting to the robots started before
it (a full mesh: every robot talks to every other directly, nothing relays; a ``tcp/``
endpoint each, and with ``pose_udp`` a ``udp/`` one too, as on a lossy network, so that
the pose broadcasts take UDP: see :func:`~mascot.field.node.pose_links`), and to the
recorder (:class:`~mascot.field.recorder.Recorder`, a thread of this process that only
listens; its copies go to ``<out>/heard/``). The robots
come up, declare themselves ready (their journal's head is written), and the team writes
the start file: the wall time at which every robot's clock reads 0, one second ahead. It
waits for every robot to end at the horizon (or stops them all, SIGTERM then SIGKILL,
when asked to stop or when one fails), then merges the journals with the recorder's
copies (:func:`~mascot.field.merge.merge_journals`: their union) and writes the run files
(:func:`~mascot.sim.run.write_outputs`). Logs go to ``<out>/logs/<id>.log``, journals to
``<out>/journal/robot-<id>.jsonl``; the start file is a temporary file of its own.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from ..errors import MascotError
from ..run.record import RunRecord
from ..run.write import atomic_write_text
from ..runtime.auth import SECRET_ENV, new_secret
from ..runtime.bus import BusConfig
from ..runtime.launch import die_with_parent, free_endpoint
from ..scenario import Scenario
from .journal import read_journal
from .merge import merge_journals
from .recorder import Recorder, RecorderOptions

__all__ = ["FieldOptions", "FieldTeam", "merge_files"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class FieldOptions:
    """How ``mascot field`` runs.

    Attributes
    ----------
    scenario_path
        The scenario file every robot loads.
    out
        The run directory.
    team
        The team namespace.
    pace
        The robots' clocks run this many times as fast as the wall clock.
    max_age
        The age bound of a neighbour's pose (s; None: 3 dt).
    horizon
        The horizon (s; None: the scenario's).
    start_timeout
        Wall seconds to wait for every robot to be ready.
    figures
        Draw figures after the run.
    secret
        The team's secret (None: a fresh one for this run).
    verbose
        Extra ``-v`` for the robots.
    port
        The robots' port: ``sim``, or ``ros2`` against a ROS 2 robot stand-in per robot
        (``mascot ros2-standin``, on a local endpoint of its own, odometry at the control
        rate).
    pose_udp
        Each robot also listens and connects on UDP, and its pose broadcasts take it (as
        on a lossy network, docs/runtime.md); False (the default): every link TCP, as the
        loopback loses nothing and a robot then starts without waiting for its UDP links.
    """

    scenario_path: Path
    out: Path
    team: str
    pace: float = 1.0
    max_age: float | None = None
    horizon: float | None = None
    start_timeout: float = 60.0
    figures: bool = True
    secret: bytes | None = field(default=None, repr=False)
    verbose: int = 0
    port: str = "sim"
    pose_udp: bool = False


class FieldTeam:
    """Runs every agent of ``scenario`` as a field robot here.

    Parameters
    ----------
    scenario
        The loaded scenario (``options.scenario_path``'s).
    options
        How to run.
    """

    def __init__(self, scenario: Scenario, options: FieldOptions) -> None:
        self.scenario = scenario
        self.options = options
        self.ids = [a.id for a in scenario.agents]
        self.run_id = uuid.uuid4().hex[:16]
        self.logs = options.out / "logs"
        self.journals = options.out / "journal"
        self._tmp = Path(tempfile.mkdtemp(prefix="mascot-field-"))
        self.start_file = self._tmp / "start"
        self._secret = options.secret.decode() if options.secret else new_secret()
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.standins: dict[str, subprocess.Popen[bytes]] = {}
        self._files: list[IO[bytes]] = []
        self.record: RunRecord | None = None
        self.recorder: Recorder | None = None

    def journal_of(self, aid: str) -> Path:
        """Robot ``aid``'s journal file.

        Parameters
        ----------
        aid
            The robot's agent id.
        """
        return self.journals / f"robot-{aid}.jsonl"

    def standin_command(self, aid: str, listen: str) -> list[str]:
        """The command line of robot ``aid``'s ROS 2 stand-in (``--port ros2``).

        Parameters
        ----------
        aid
            The robot's agent id.
        listen
            The endpoint its ROS 2 session listens on (the robot's port connects to it).
        """
        o = self.options
        cmd = [sys.executable, "-m", "mascot"] + ["-v"] * o.verbose
        cmd += ["ros2-standin", str(o.scenario_path), "--id", aid, "--ros-listen", listen]
        cmd += ["--pace", repr(o.pace), "--rate", repr(1.0 / self.scenario.controller.dt)]
        return cmd

    def robot_command(
        self, aid: str, listen: str | Sequence[str], connect: list[str], ros: str | None = None
    ) -> list[str]:
        """The command line of robot ``aid``'s process.

        Parameters
        ----------
        aid
            The robot's agent id.
        listen
            The endpoint(s) it listens on.
        connect
            The endpoints of the robots started before it.
        ros
            Its stand-in's endpoint (``--port ros2``).
        """
        o = self.options
        cmd = [sys.executable, "-m", "mascot"] + ["-v"] * o.verbose
        cmd += ["robot", str(o.scenario_path), "--id", aid, "--team", o.team]
        cmd += ["--run", self.run_id, "--start-file", str(self.start_file)]
        cmd += ["--journal", str(self.journal_of(aid)), "--port", o.port]
        for e in [listen] if isinstance(listen, str) else listen:
            cmd += ["--listen", e]
        cmd += ["--pace", repr(o.pace), "--start-timeout", repr(o.start_timeout)]
        if o.max_age is not None:
            cmd += ["--max-age", repr(o.max_age)]
        if o.horizon is not None:
            cmd += ["--horizon", repr(o.horizon)]
        for e in connect:
            cmd += ["--endpoint", e]
        if ros is not None:
            cmd += ["--ros-endpoint", ros]
        return cmd

    def _spawn(self, aid: str, cmd: list[str], kind: str = "robot") -> None:
        name = aid if kind == "robot" else f"{kind}-{aid}"
        fh = open(self.logs / f"{name}.log", "ab")
        self._files.append(fh)
        fh.write(f"--- {time.strftime('%H:%M:%S')} {' '.join(cmd)}\n".encode())
        fh.flush()
        env = dict(os.environ, PYTHONUNBUFFERED="1", **{SECRET_ENV: self._secret})
        procs = self.procs if kind == "robot" else self.standins
        procs[aid] = subprocess.Popen(
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=fh,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=die_with_parent if sys.platform.startswith("linux") else None,
            env=env,
        )
        log.info("started %s %s (pid %d)", kind, aid, procs[aid].pid)

    def run(self, stop: threading.Event) -> int:
        """Run the team; write the run files; return 0, or 3 if a robot failed.

        Parameters
        ----------
        stop
            Set to stop every robot early (the files of the part that ran are written).
        """
        self.logs.mkdir(parents=True, exist_ok=True)
        self.journals.mkdir(parents=True, exist_ok=True)
        # the recorder listens here; every robot connects to it as to its peers
        rec_listen = free_endpoint()
        recorder = Recorder(
            self.scenario,
            RecorderOptions(
                team=self.options.team,
                bus=BusConfig(listen=(rec_listen,)),
                out=self.options.out,
                secret=self._secret.encode("utf-8"),
                run=self.run_id,
                idle=max(10.0, 20 * self.scenario.controller.dt / self.options.pace),
                wait=self.options.start_timeout + 10.0,
            ),
        )
        rec_stop = threading.Event()
        rec_ready = threading.Event()
        rec_thread = threading.Thread(
            target=self._record, args=(recorder, rec_stop, rec_ready), daemon=True
        )
        rec_thread.start()
        rec_ready.wait(10.0)
        endpoints: list[str] = [rec_listen]
        status = 0
        try:
            for aid in self.ids:
                ros = None
                if self.options.port == "ros2":
                    ros = free_endpoint()
                    self._spawn(aid, self.standin_command(aid, ros), kind="standin")
                listen = [free_endpoint()]
                if self.options.pose_udp:
                    listen.append(free_endpoint(protocol="udp"))
                self._spawn(aid, self.robot_command(aid, listen, list(endpoints), ros))
                endpoints.extend(listen)
            if not self._wait_ready(stop):
                status = 3
            else:
                start = time.time() + 1.0
                atomic_write_text(self.start_file, f"{start!r}\n")
                log.info("field run %s starts at %.3f", self.run_id, start)
                status = self._supervise(stop)
        finally:
            self._stop_all()
            self._stop_all(self.standins)
            for fh in self._files:
                fh.close()
            self.start_file.unlink(missing_ok=True)
            self._tmp.rmdir()
            # the robots have ended: the recorder has their end lines, or has heard all
            # it will
            rec_thread.join(5.0)
            rec_stop.set()
            rec_thread.join(5.0)
        self.recorder = recorder
        journals = [self.journal_of(a) for a in self.ids if self.journal_of(a).exists()]
        if not journals:
            return status or 3
        journals += [recorder.copy_of(a) for a in self.ids if recorder.copy_of(a).exists()]
        self.record = merge_files(
            self.scenario,
            journals,
            horizon=self.options.horizon,
            runtime={"team": self.options.team, "pace": self.options.pace, "authenticated": True},
        )
        if self.record.trajectories and any(len(t) for t in self.record.trajectories.values()):
            from ..sim.run import write_outputs

            write_outputs(self.record, self.options.out, figures=self.options.figures)
        return status

    @staticmethod
    def _record(recorder: Recorder, stop: threading.Event, ready: threading.Event) -> None:
        try:
            recorder.run(stop, ready)
        except Exception:  # the robots' journals still make the run; say why it is alone
            log.exception("the recorder failed; the run is merged from the journals alone")
            ready.set()

    def _wait_ready(self, stop: threading.Event) -> bool:
        """Wait until every robot wrote its journal's head (False: one failed or timeout)."""
        deadline = time.monotonic() + self.options.start_timeout
        while not stop.is_set():
            if all(self.journal_of(a).exists() for a in self.ids):
                return True
            dead = [a for a, p in self.procs.items() if p.poll() is not None]
            if dead:
                log.error("robot %s exited before the start (see logs/%s.log)", dead[0], dead[0])
                return False
            if time.monotonic() > deadline:
                log.error("robots not ready within %g s", self.options.start_timeout)
                return False
            time.sleep(0.05)
        return False

    def _supervise(self, stop: threading.Event) -> int:
        while not stop.is_set():
            codes = {a: p.poll() for a, p in self.procs.items()}
            bad = [a for a, c in codes.items() if c not in (None, 0)]
            if bad:
                log.error("robot %s exited with status %s", bad[0], codes[bad[0]])
                return 3
            gone = [a for a, p in self.standins.items() if p.poll() is not None]
            if gone:
                log.error("the ROS 2 stand-in of robot %s exited", gone[0])
                return 3
            if all(c == 0 for c in codes.values()):
                return 0
            time.sleep(0.1)
        return 0

    def _stop_all(self, procs: dict[str, subprocess.Popen[bytes]] | None = None) -> None:
        live = [p for p in (self.procs if procs is None else procs).values() if p.poll() is None]
        for p in live:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except OSError:
                pass
        deadline = time.monotonic() + 5.0
        for p in live:
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except OSError:
                    pass
                p.wait()


def merge_files(
    scenario: Scenario,
    paths: list[Path],
    *,
    horizon: float | None = None,
    runtime: dict[str, Any] | None = None,
) -> RunRecord:
    """The run's record from the journal files ``paths`` (``mascot record --merge``).

    Parameters
    ----------
    scenario
        The scenario the robots ran.
    paths
        One journal per robot.
    horizon
        The horizon recorded (default: the scenario's).
    runtime
        More of summary.json's ``runtime`` part.

    Raises
    ------
    MascotError
        No journal given.
    """
    if not paths:
        raise MascotError("no journal to merge")
    return merge_journals(
        scenario, [read_journal(p) for p in paths], horizon=horizon, runtime=runtime
    )
