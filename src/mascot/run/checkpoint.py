"""Replacing a run directory's four files as one set, while the run is still going.

The distributed world writes the run files of the part that ran every few seconds (its
checkpoints, docs/runtime.md), so that a world killed outright leaves them. Each file is
written atomically, but four renames are four moments: a kill between two of them would
leave a trajectory one checkpoint ahead of its summary. Here the set changes with one
directory entry instead:

* each set is written whole, every file atomically, into a fresh directory
  ``DIR/.checkpoint/set-<n>/``;
* ``DIR/.checkpoint/current`` is a symbolic link to the set in force, replaced by one
  rename (``rename(2)`` replaces a directory entry atomically);
* the four names in ``DIR`` are symbolic links ``DIR/<file> -> .checkpoint/current/<file>``
  (made before the first set is swapped in: until then they lead nowhere, which a reader
  sees as missing files, never as a mixed set).

The final files (:func:`finish_set`) are swapped in the same way, then moved over the
links one by one (each name shows the final set's file throughout), and ``.checkpoint/``
is removed: a finished run directory holds the four regular files only.

``between`` hooks let a test stop the writer at each of these points
(tests/test_run_checkpoint.py kills a process there).
"""

from __future__ import annotations

import logging
import os
import shutil
from collections.abc import Callable
from pathlib import Path

from .record import EVENTS_FILE, FORMATION_FILE, SUMMARY_FILE, TRAJECTORY_FILE, RunRecord
from .write import fsync_dir, write_run

__all__ = ["CHECKPOINT_DIR", "RUN_FILES", "write_set", "finish_set", "has_sets"]

log = logging.getLogger(__name__)

CHECKPOINT_DIR = ".checkpoint"
"""The directory of the sets, inside the run directory."""
RUN_FILES = (TRAJECTORY_FILE, EVENTS_FILE, FORMATION_FILE, SUMMARY_FILE)
"""The four files a set holds."""
_CURRENT = "current"

Hook = Callable[[str], None]


def _noop(point: str) -> None:
    pass


def _symlink(target: str, at: Path) -> None:
    """Make ``at`` a symbolic link to ``target`` by one rename (replacing what is there)."""
    tmp = at.with_name(at.name + ".tmp")
    tmp.unlink(missing_ok=True)
    os.symlink(target, tmp)
    os.replace(tmp, at)


def _sets(ck: Path) -> list[Path]:
    return sorted(
        (p for p in ck.glob("set-*") if p.name[4:].isdecimal()), key=lambda p: int(p.name[4:])
    )


def has_sets(run_dir: str | os.PathLike[str]) -> bool:
    """Whether ``run_dir`` shows a set written by :func:`write_set` (its files are links).

    Parameters
    ----------
    run_dir
        The run directory.
    """
    return (Path(run_dir) / CHECKPOINT_DIR / _CURRENT).is_symlink()


def _stage(out: Path, run: RunRecord, between: Hook) -> tuple[Path, Path]:
    ck = out / CHECKPOINT_DIR
    ck.mkdir(parents=True, exist_ok=True)
    old = _sets(ck)
    stage = ck / f"set-{int(old[-1].name[4:]) + 1 if old else 1}"
    write_run(stage, run)
    fsync_dir(stage)
    between("set written")
    for name in RUN_FILES:
        link = out / name
        target = os.path.join(CHECKPOINT_DIR, _CURRENT, name)
        if not (link.is_symlink() and os.readlink(link) == target):
            _symlink(target, link)
            between(f"link {name}")
    _symlink(stage.name, ck / _CURRENT)
    fsync_dir(ck)
    fsync_dir(out)
    between("swapped")
    return ck, stage


def write_set(run_dir: str | os.PathLike[str], run: RunRecord, *, between: Hook = _noop) -> None:
    """Make ``run``'s four files the set ``run_dir`` shows, in one step (module docstring).

    Parameters
    ----------
    run_dir
        The run directory (created when missing).
    run
        The run so far.
    between
        Called with the name of each point between two steps (for tests).
    """
    ck, stage = _stage(Path(run_dir), run, between)
    for p in _sets(ck):
        if p != stage:
            shutil.rmtree(p, ignore_errors=True)
    between("old sets removed")


def finish_set(run_dir: str | os.PathLike[str], run: RunRecord, *, between: Hook = _noop) -> None:
    """Replace the sets by ``run``'s four files as regular files of ``run_dir``: swapped in
    as one set, then moved over the links, then ``.checkpoint/`` removed.

    Parameters
    ----------
    run_dir
        The run directory.
    run
        The finished (or stopped) run.
    between
        Called with the name of each point between two steps (for tests).
    """
    out = Path(run_dir)
    ck, stage = _stage(out, run, between)
    for name in RUN_FILES:
        os.replace(stage / name, out / name)
        between(f"moved {name}")
    fsync_dir(out)
    shutil.rmtree(ck, ignore_errors=True)
    between("sets removed")
