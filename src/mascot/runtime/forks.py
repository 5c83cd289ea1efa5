"""The launcher's fork server: processes forked from one interpreter that imported the
runtime once, each in its own session, tied to the launcher by a lifeline.

This module imports only the standard library, so that ``mascot launch`` can start the
server (:meth:`ForkServer.start`) before it imports the rest of the runtime and loads the
scenario: the server's imports then run beside the launcher's instead of after them
(docs/performance.md, "Start-up"). :mod:`mascot.runtime.launch` supervises the children.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol

__all__ = [
    "FORKSERVER_PRELOAD",
    "FREEZE",
    "ChildMain",
    "Child",
    "ForkServer",
    "ForkedChild",
    "fork_server",
]


FORKSERVER_PRELOAD = ("mascot.runtime.world_node", "mascot.runtime.agent_node")
"""Modules the fork server imports once, so that every process forked from it has them
(with those of the entry point it is given)."""

FREEZE = "mascot.runtime._freeze"
"""The module the fork server imports last: it freezes what the imports before it made."""

ChildMain = Callable[[Sequence[str]], int]
"""The entry point a forked child runs: ``main(argv) -> exit status``, where ``argv`` is
what follows ``python -m mascot.runtime`` (``mascot.cli.main``; module-level, so that it
can be sent to the fork server)."""


class Child(Protocol):
    """What the launcher uses of a child process: :class:`subprocess.Popen`'s subset, which
    :class:`ForkedChild` also has."""

    @property
    def pid(self) -> int: ...

    def poll(self) -> int | None: ...

    def wait(self, timeout: float | None = None) -> int:
        """Wait for the exit status.

        Parameters
        ----------
        timeout
            Seconds to wait (None: without limit).
        """
        ...

    def kill(self) -> None: ...

    def send_signal(self, sig: int) -> None:
        """Send ``sig``.

        Parameters
        ----------
        sig
            The signal number.
        """
        ...


def _watch_lifeline(lifeline: Any) -> None:  # pragma: no cover - runs in the child
    """Block on the launcher's lifeline; at its end (the launcher is gone, however it died)
    stop this process with SIGTERM, as ``PR_SET_PDEATHSIG`` does for a started command."""
    try:
        lifeline.recv_bytes()
    except (EOFError, OSError):
        pass
    os.kill(os.getpid(), signal.SIGTERM)


def _child_main(  # pragma: no cover - runs in the child (its coverage is not measured)
    main: ChildMain, argv: list[str], log_path: str, env: dict[str, str], lifeline: Any
) -> None:
    """Body of a process forked from the fork server: ``main(ARGV)``, what
    ``python -m mascot.runtime ARGV`` runs, in its own session, its output appended to
    ``log_path``, stopped when the launcher's ``lifeline`` ends."""
    os.setsid()  # Ctrl-C reaches the launcher only; it stops the others
    fd = os.open(log_path, os.O_WRONLY | os.O_APPEND)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    for stream in (sys.stdout, sys.stderr):
        stream.reconfigure(line_buffering=True)  # type: ignore[union-attr]
    os.environ.update(env)
    sys.argv = ["mascot", *argv]
    threading.Thread(target=_watch_lifeline, args=(lifeline,), name="lifeline", daemon=True).start()
    sys.exit(main(argv))


class ForkServer:
    """The launcher's :mod:`multiprocessing` fork server, with :data:`FORKSERVER_PRELOAD`
    imported once, and the children's lifeline.

    Parameters
    ----------
    main
        What every child runs (:data:`ChildMain`).
    preload
        Further modules to import once in the fork server (the entry point's commands).

    The fork server, not the launcher, is the children's parent, so ``PR_SET_PDEATHSIG``
    cannot tie them to the launcher; and the fork server outlives the launcher while any
    child runs. Instead every child watches the read end of a pipe whose write end only the
    launcher holds: when the launcher is gone (exited, or killed by any signal) the child
    reads end-of-file and stops itself with SIGTERM (on macOS too, which has no
    ``PR_SET_PDEATHSIG``).
    """

    def __init__(self, main: ChildMain, preload: Sequence[str] = ()) -> None:
        self.main = main
        self.ctx = multiprocessing.get_context("forkserver")
        # the freeze last: after every import (mascot.runtime._freeze)
        modules = dict.fromkeys([main.__module__, *preload, *FORKSERVER_PRELOAD, FREEZE])
        self.ctx.set_forkserver_preload(list(modules))
        self._lifeline, self._held = self.ctx.Pipe(duplex=False)  # read end, write end

    def start_server(self) -> None:
        """Start the server process now (it imports its modules in the background); without
        this call it starts at the first :meth:`start`, which then waits for its imports."""
        from multiprocessing import forkserver

        forkserver.ensure_running()

    def start(self, argv: list[str], log_path: Path, env: dict[str, str]) -> ForkedChild:
        """Fork a child running ``python -m mascot.runtime ARGV``.

        Parameters
        ----------
        argv
            The arguments after ``python -m mascot.runtime``.
        log_path
            The file its standard output and error are appended to.
        env
            Variables added to its environment (the run's secret).
        """
        proc = self.ctx.Process(
            target=_child_main,
            args=(self.main, argv, str(log_path), env, self._lifeline),
            name=" ".join(argv[:1]),
        )
        proc.start()
        return ForkedChild(proc)


class ForkedChild:
    """A child forked from the :class:`ForkServer`, with the :class:`Child` methods.

    Parameters
    ----------
    proc
        Its started :class:`multiprocessing.Process`.
    """

    def __init__(self, proc: Any) -> None:
        self._proc = proc

    @property
    def pid(self) -> int:
        """The process id."""
        pid = self._proc.pid
        assert pid is not None
        return int(pid)

    def poll(self) -> int | None:
        """The exit status (negative: the signal that ended it), or None while it runs."""
        code = self._proc.exitcode
        return None if code is None else int(code)

    def wait(self, timeout: float | None = None) -> int:
        """Wait for the exit status, as :meth:`subprocess.Popen.wait` does.

        Parameters
        ----------
        timeout
            Seconds to wait (None: without limit).

        Raises
        ------
        subprocess.TimeoutExpired
            If it is still running after ``timeout``.
        """
        self._proc.join(timeout)
        code = self.poll()
        if code is None:
            raise subprocess.TimeoutExpired(self._proc.name, timeout or 0.0)
        return code

    def kill(self) -> None:
        """SIGKILL."""
        self.send_signal(signal.SIGKILL)

    def send_signal(self, sig: int) -> None:
        """Send ``sig``, unless it has already exited.

        Parameters
        ----------
        sig
            The signal number.
        """
        if self.poll() is None:
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass


def fork_server(main: ChildMain, preload: Sequence[str] = ()) -> ForkServer | None:
    """A :class:`ForkServer` running ``main``, or None where the platform has no fork server.

    Parameters
    ----------
    main
        What every child runs (:data:`ChildMain`).
    preload
        Further modules to import once in the fork server.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return None
    return ForkServer(main, preload)
