"""Imported last by the launcher's fork server (:mod:`mascot.runtime.forks`): there, collect
once and freeze every object the server's imports made (``gc.freeze``).

The fork server holds the runtime's imports (numpy's, pydantic's, Zenoh's and mascot's
objects) and every process forked from it inherits them. Frozen, they are in the
collector's permanent generation: no collection of the server or of a child walks them
again, so a child's collections stay small, and neither the server nor a child spends its
shutdown walking them (unfrozen, the server's shutdown takes 0.1-0.2 s after the launcher's
exit, holding the launcher's standard output all the while; docs/performance.md,
"Start-up"). This is what
:func:`mascot.cli.main.entry` does at the end of a command, done once before the first
fork. They are still freed as their modules are cleared.

Imported anywhere else (a test importing every module), it does nothing: the fork server
is the process whose command line runs :func:`multiprocessing.forkserver.main`.
"""

from __future__ import annotations

import gc
import sys

__all__ = ["in_fork_server"]


def in_fork_server(argv: list[str] | None = None) -> bool:
    """Whether this process is a :mod:`multiprocessing` fork server (or was forked from
    one): its interpreter's command line runs ``multiprocessing.forkserver.main``.

    Parameters
    ----------
    argv
        The interpreter's command line (default ``sys.orig_argv``).
    """
    args = sys.orig_argv if argv is None else argv
    return any("from multiprocessing.forkserver import main" in a for a in args)


if in_fork_server():
    gc.collect()
    gc.freeze()
