"""The ``mascot`` command line: the thin shell around the library.

One registry (:mod:`mascot.cli.registry`) lists every sub-command and the module that
implements it; a module is imported only when its command runs, so start-up stays small.
Bad input never produces a traceback: every :class:`~mascot.errors.MascotError` becomes one
line on standard error and exit status 2.
"""

from __future__ import annotations

from .main import build_parser, entry, main

__all__ = ["main", "entry", "build_parser"]
