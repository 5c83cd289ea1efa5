"""``mascot launch``: a world process and one process per agent on this machine.

The launcher only supervises: it starts ``mascot world`` (listening on the endpoint) and
one ``mascot agent`` per scenario agent (connecting to it), each in its own session with
its output in ``OUT/logs/<name>.log``, and writes ``OUT/logs/processes.json`` (the process
ids, for operators and tests). It waits for the world to finish, then ends the agents.

* Where the platform has it (Linux, macOS) and the caller gives the command line's entry
  point (``child_main``, :class:`Launcher`), the processes are forked from a
  :mod:`multiprocessing` fork server that has imported the runtime once
  (:mod:`mascot.runtime.forks`: its ``FORKSERVER_PRELOAD`` and the caller's modules),
  instead of each starting a fresh interpreter that imports it again: each is still its
  own process, in its own session, running exactly what ``python -m mascot.runtime
  world|agent ...`` runs (the command written at the top of its log), but starts without
  the 0.6 s of imports (docs/performance.md, "Start-up"). Otherwise they are started
  with that command. This library never imports the command line: :mod:`mascot.cli.launch`
  passes its entry point in.

* SIGINT / SIGTERM (Ctrl-C): the world is asked to stop (SIGINT), writes the files of the
  part that ran and exits; then the agents are ended (SIGTERM, SIGKILL after a grace
  period). A second Ctrl-C does not interrupt the world while it writes.
* An agent process that dies is restarted after ``respawn`` seconds when that is set; it
  rejoins from its journal (``OUT/journal/agent-<id>.jsonl``).
* Every child gets SIGTERM if the launcher itself dies, so no process is left behind: a
  forked child when the launcher's lifeline pipe ends
  (:class:`~mascot.runtime.forks.ForkServer`), a started command on Linux by
  ``PR_SET_PDEATHSIG``.
* Every run gets a fresh secret (:mod:`mascot.runtime.auth`), handed to the children in
  their environment: every payload of the run is authenticated.

Exit status (docs/runtime.md): the world's (0 completed, 2 bad input, 130 interrupted), 2
when an agent failed on its input, and :data:`WORLD_DIED` (3) when the world died without
finishing (its last checkpoint is the run's files).
"""

from __future__ import annotations

import json
import logging
import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from ..errors import MascotError
from ..run.record import EVENTS_FILE, FORMATION_FILE, SUMMARY_FILE, TRAJECTORY_FILE
from ..run.write import atomic_write_text
from ..scenario import Scenario
from .auth import SECRET_ENV, new_secret
from .forks import Child, ChildMain, ForkServer, fork_server
from .options import RunOptions

__all__ = ["LaunchOptions", "Launcher", "free_endpoint", "die_with_parent", "check_endpoint"]

log = logging.getLogger(__name__)

GRACE = 5.0
"""Seconds an agent gets between SIGTERM and SIGKILL."""
WORLD_STOP_GRACE = 120.0
"""Seconds the world gets to write its files after SIGINT."""
WORLD_DIED = 3
"""Exit status of ``mascot launch`` when the world process died without finishing (killed
by a signal, or an internal error): the run files are the world's last checkpoint."""


_RUNTIME_MODULE = ("-m", "mascot.runtime")

_forkserver = fork_server  # the launcher's, replaceable (tests run without a fork server)


POLL = 0.01
"""Seconds between the launcher's looks at its children (an exit is noticed within it)."""


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


EPHEMERAL_RANGE_FILE = Path("/proc/sys/net/ipv4/ip_local_port_range")
"""Linux's range of the ports it gives outgoing connections (and ``bind`` to port 0)."""

_LISTEN_BAND = 12_000
"""How many ports below the ephemeral range :func:`free_endpoint` picks from."""

_pick = random.SystemRandom()  # never the global generator a test or a seed may set
_handed: set[int] = set()  # the ports this process has handed out


def _listener_band(text: str | None) -> range | None:
    """The ports just below the ephemeral range ``text`` states (``"low high"``), at least
    1024; None when the range leaves fewer than 1000 of them, or cannot be read."""
    try:
        low = int((text or "").split()[0])
    except (IndexError, ValueError):
        return None
    start = max(1024, low - _LISTEN_BAND)
    return range(start, low) if low - start >= 1000 else None


def free_endpoint(host: str = "127.0.0.1", protocol: str = "tcp") -> str:
    """A ``tcp/`` (or ``udp/``) endpoint on a port that is free now, below the kernel's
    ephemeral range where it has one.

    The caller binds the port later (a robot or world process started with it). An
    ephemeral port would be free for anyone in between: any outgoing connection on the
    host may be given it as its local port, and the listener then cannot bind. A port
    below the range is given to no connection (Linux hands out only the range of
    ``/proc/sys/net/ipv4/ip_local_port_range``), so only another listener could take it:
    it is drawn at random from the 12 000 below the range, tried, and never handed out
    twice by one process. Where the range cannot be read, or leaves too few ports below
    it, the kernel picks (port 0).

    Parameters
    ----------
    host
        The address to bind.
    protocol
        ``tcp`` or ``udp``.
    """
    kind = {"tcp": socket.SOCK_STREAM, "udp": socket.SOCK_DGRAM}[protocol]
    try:
        band = _listener_band(EPHEMERAL_RANGE_FILE.read_text())
    except OSError:
        band = None
    for port in (_pick.choice(band) for _ in range(64)) if band else ():
        if port in _handed:
            continue
        with socket.socket(socket.AF_INET, kind) as s:
            try:
                s.bind((host, port))
            except OSError:  # a listener has it
                continue
        _handed.add(port)
        return f"{protocol}/{host}:{port}"
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind((host, 0))
        port = s.getsockname()[1]
    return f"{protocol}/{host}:{port}"


def die_with_parent() -> None:  # pragma: no cover - runs in the child
    """``preexec_fn`` of a child process: on Linux it gets SIGTERM when its parent dies."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except Exception:
        pass


@dataclass(frozen=True, kw_only=True)
class LaunchOptions(RunOptions):
    """Arguments of ``mascot launch`` (see :mod:`mascot.cli.launch`): the fields shared
    with ``mascot world`` (:class:`~mascot.runtime.options.RunOptions`, passed on to the
    world) and the launcher's own.

    Attributes
    ----------
    scenario_path, out, team, endpoint
        The scenario file, the run directory, the team namespace, and the endpoint the
        world listens on and the agents connect to.
    respawn
        Seconds after which an agent process that died is restarted (None: never).
    zenoh_config
        Zenoh configuration file passed to every process.
    verbose
        Log level of the children (number of ``-v``).
    secret
        The team's secret handed to every process (None: a fresh one for this run).
    """

    scenario_path: Path
    out: Path
    team: str
    endpoint: str
    respawn: float | None = None
    zenoh_config: Path | None = None
    verbose: int = 1
    secret: bytes | None = field(default=None, repr=False)


class Launcher:
    """Starts, supervises and stops the processes of one run.

    Parameters
    ----------
    scenario
        The run's scenario (the file at ``options.scenario_path``).
    options
        The launcher's options.
    child_main
        The command line's entry point (:data:`ChildMain`): given, and where the platform
        has a fork server, every process is forked from one that runs it; None, every
        process is started as the command ``python -m mascot.runtime ...``.
    child_preload
        Modules the fork server imports once besides
        :data:`~mascot.runtime.forks.FORKSERVER_PRELOAD`.
    forks
        A fork server made (and perhaps started) by the caller, used instead of one made
        from ``child_main`` and ``child_preload``.
    """

    def __init__(
        self,
        scenario: Scenario,
        options: LaunchOptions,
        *,
        child_main: ChildMain | None = None,
        child_preload: Sequence[str] = (),
        forks: ForkServer | None = None,
    ) -> None:
        self.scenario = scenario
        self.o = options
        self.ids = [a.id for a in scenario.agents]
        self.logs = options.out / "logs"
        self.journals = options.out / "journal"
        self.world: Child | None = None
        self.agents: dict[str, Child] = {}
        self.exits: list[dict[str, Any]] = []
        self._files: list[IO[bytes]] = []
        # one per run unless given, to the children in their environment (not argv)
        self._secret = options.secret.decode() if options.secret else new_secret()
        self._forks = forks
        if forks is None and child_main is not None:
            self._forks = _forkserver(child_main, child_preload)

    # ------------------------------------------------------------ commands
    def _base(self) -> list[str]:
        cmd = [sys.executable, *_RUNTIME_MODULE]
        if self.o.verbose:
            cmd.append("-" + "v" * self.o.verbose)
        return cmd

    def _common(self) -> list[str]:
        cmd = ["--team", self.o.team]
        if self.o.zenoh_config is not None:
            cmd += ["--zenoh-config", str(self.o.zenoh_config)]
        return cmd

    def world_command(self) -> list[str]:
        """The world's command line."""
        o = self.o
        cmd = self._base() + [
            "world",
            str(o.scenario_path),
            "--out",
            str(o.out),
            "--listen",
            o.endpoint,
        ]
        cmd += self._common()
        cmd += RunOptions(**o.run_fields()).to_argv()
        return cmd

    def agent_command(self, aid: str) -> list[str]:
        """Agent ``aid``'s command line.

        Parameters
        ----------
        aid
            The agent id.
        """
        o = self.o
        cmd = self._base() + ["agent", str(o.scenario_path), "--id", aid, "--endpoint", o.endpoint]
        cmd += self._common() + ["--journal", str(self.journals / f"agent-{aid}.jsonl")]
        return cmd

    def _spawn(self, name: str, cmd: list[str]) -> Child:
        path = self.logs / f"{name}.log"
        fh = open(path, "ab")
        self._files.append(fh)
        fh.write(f"--- {time.strftime('%H:%M:%S')} {' '.join(cmd)}\n".encode())
        fh.flush()
        extra = {"PYTHONUNBUFFERED": "1", SECRET_ENV: self._secret}
        if self._forks is not None:
            argv = cmd[1 + len(_RUNTIME_MODULE) :]  # what follows `python -m mascot.runtime`
            child: Child = self._forks.start(argv, path, extra)
            log.info("started %s (pid %d)", name, child.pid)
            return child
        env = dict(os.environ, **extra)
        proc = subprocess.Popen(
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=fh,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # Ctrl-C reaches the launcher only; it stops the others
            preexec_fn=die_with_parent if sys.platform.startswith("linux") else None,
            env=env,
        )
        log.info("started %s (pid %d)", name, proc.pid)
        return proc

    def _write_pids(self) -> None:
        data = {
            "team": self.o.team,
            "endpoint": self.o.endpoint,
            "world": self.world.pid if self.world else None,
            "agents": {a: p.pid for a, p in self.agents.items()},
            "exits": self.exits,
        }
        atomic_write_text(self.logs / "processes.json", json.dumps(data, indent=2) + "\n")

    # ----------------------------------------------------------------- run
    def run(self, stop: threading.Event) -> int:
        """Run to the end (or until ``stop``); return the world's exit status.

        Parameters
        ----------
        stop
            Set (e.g. by a signal handler) to stop every process early.
        """
        o = self.o
        o.out.mkdir(parents=True, exist_ok=True)
        self.logs.mkdir(exist_ok=True)
        for name in (
            TRAJECTORY_FILE,
            EVENTS_FILE,
            FORMATION_FILE,
            SUMMARY_FILE,
        ):
            (o.out / name).unlink(missing_ok=True)  # never mistake an old run for this one
        self.journals.mkdir(exist_ok=True)
        for j in self.journals.glob("agent-*.jsonl*"):  # journals and journals set aside
            j.unlink()
        try:
            self.world = self._spawn("world", self.world_command())
            for aid in self.ids:
                self.agents[aid] = self._spawn(f"agent-{aid}", self.agent_command(aid))
            self._write_pids()
            return self._supervise(stop)
        finally:
            self._stop_agents()
            if self.world is not None and self.world.poll() is None:
                self.world.kill()
                self.world.wait()
            self._write_pids()
            for fh in self._files:
                fh.close()

    def _supervise(self, stop: threading.Event) -> int:
        assert self.world is not None
        stopping_since: float | None = None
        respawn_at: dict[str, float] = {}
        seen: set[int] = set()
        failed: str | None = None
        while True:
            rc = self.world.poll()
            if rc is not None:
                if failed is not None:
                    return 2
                if rc < 0:
                    log.error(
                        "the world was killed (%s); the run files are its last checkpoint; see %s",
                        _signal_name(-rc),
                        self.logs / "world.log",
                    )
                    return WORLD_DIED
                if rc not in (0, 2, 130):
                    log.error(
                        "the world exited with status %d; see %s", rc, self.logs / "world.log"
                    )
                    return WORLD_DIED
                return rc
            now = time.monotonic()
            if stop.is_set() and stopping_since is None:
                log.warning("stopping: the world writes the files of the part that ran")
                stopping_since = now
                self.world.send_signal(signal.SIGINT)
            if stopping_since is not None and now - stopping_since > WORLD_STOP_GRACE:
                log.error("the world did not stop within %.0f s; killed", WORLD_STOP_GRACE)
                self.world.kill()
            for aid, proc in self.agents.items():
                code = proc.poll()
                if code is None or proc.pid in seen:
                    continue
                seen.add(proc.pid)
                self.exits.append(
                    {"agent": aid, "pid": proc.pid, "status": code, "wall": time.time()}
                )
                level = logging.INFO if code == 0 else logging.WARNING
                log.log(level, "agent %s (pid %d) exited with status %d", aid, proc.pid, code)
                if code == 2 and failed is None:
                    # bad input or configuration: restarting will not help; end the run
                    failed = aid
                    log.error("agent %s failed: %s", aid, self._last_line(f"agent-{aid}"))
                    stop.set()
                    continue
                if self.o.respawn is not None and stopping_since is None:
                    respawn_at[aid] = now + self.o.respawn
                self._write_pids()
            for aid, due in list(respawn_at.items()):
                if now >= due and stopping_since is None:
                    log.warning("restarting agent %s", aid)
                    self.agents[aid] = self._spawn(f"agent-{aid}", self.agent_command(aid))
                    del respawn_at[aid]
                    self._write_pids()
            time.sleep(POLL)

    def _last_line(self, name: str) -> str:
        try:
            lines = (self.logs / f"{name}.log").read_text(errors="replace").strip().splitlines()
        except OSError:
            return "(no log)"
        return lines[-1] if lines else "(empty log)"

    def _stop_agents(self) -> None:
        live = [p for p in self.agents.values() if p.poll() is None]
        deadline = time.monotonic() + 2.0
        while live and time.monotonic() < deadline:  # they end by themselves on the status
            time.sleep(POLL)
            live = [p for p in live if p.poll() is None]
        for p in live:
            p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + GRACE
        for p in live:
            try:
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("agent process %d did not stop; killed", p.pid)
                p.kill()
                p.wait()


def check_endpoint(endpoint: str) -> str:
    """``endpoint`` if it looks like a Zenoh locator (``proto/address``).

    Parameters
    ----------
    endpoint
        The locator given on the command line, e.g. ``tcp/127.0.0.1:7447``.
    """
    proto, sep, addr = endpoint.partition("/")
    if not sep or not proto or not addr:
        raise MascotError(
            f"--endpoint {endpoint!r} is not a Zenoh endpoint such as tcp/127.0.0.1:7447"
        )
    return endpoint
