"""Run directories: checking where a run may be written, and staging it there whole.

A run directory holds the files of docs/outputs.md and nothing else
(:data:`RUN_DIR_ENTRIES`). :func:`staged_run_dir` writes a run next to its destination and
renames it into place when it is complete, so that ``DIR`` is always one whole run.
"""

from __future__ import annotations

import fnmatch
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NoReturn

from ..errors import RunDirError
from .record import EVENTS_FILE, FORMATION_FILE, SUMMARY_FILE, TRAJECTORY_FILE
from .write import fsync_dir

__all__ = [
    "RUN_DIR_ENTRIES",
    "RUN_SUBDIR_ENTRIES",
    "foreign_entries",
    "is_run_dir",
    "check_destination",
    "staged_run_dir",
]

PathLike = str | os.PathLike[str]

RUN_DIR_ENTRIES = frozenset(
    {
        TRAJECTORY_FILE,
        EVENTS_FILE,
        FORMATION_FILE,
        SUMMARY_FILE,
        "figures",
        "logs",
        "journal",
        "heard",
        ".checkpoint",
    }
)
"""The names a run directory may hold: the four files, ``figures/``, and the distributed
runtime's ``logs/``, ``journal/``, a recorder's ``heard/`` and ``.checkpoint/`` (the
world's checkpoint sets, :mod:`mascot.run.checkpoint`; ``NAME.tmp`` leftovers of an
interrupted write too)."""


RUN_SUBDIR_ENTRIES: dict[str, tuple[str, ...]] = {
    "figures": (
        "snapshots.png",
        "engagement.png",
        "formation_*.png",
        "animation.gif",
        "animation.mp4",
    ),
    "logs": ("*.log", "processes.json"),
    "journal": ("agent-*.jsonl", "robot-*.jsonl"),
    "heard": ("robot-*.jsonl",),
    ".checkpoint": ("set-*", "current"),
}
"""What mascot writes inside a run directory's sub-directories (:mod:`mascot.viz.render`'s
figures, the distributed runtime's logs and journals), as :mod:`fnmatch` patterns."""


def foreign_entries(path: PathLike) -> list[str]:
    """The entries of the directory ``path`` that mascot does not write into a run
    directory, as paths relative to it, sorted.

    Parameters
    ----------
    path
        A directory.

    Returns
    -------
    list of str
        Every top-level entry not in :data:`RUN_DIR_ENTRIES`, every entry of ``figures/``,
        ``logs/`` and ``journal/`` that matches none of :data:`RUN_SUBDIR_ENTRIES`, and a
        run entry of the wrong kind (a directory named like a file, or the converse);
        ``NAME.tmp`` leftovers of an interrupted write count as ``NAME``.
    """
    d = Path(path)
    out: list[str] = []
    for entry in d.iterdir():
        name = entry.name.removesuffix(".tmp")
        if name not in RUN_DIR_ENTRIES:
            out.append(entry.name)
        elif name in RUN_SUBDIR_ENTRIES:
            if entry.is_symlink() or not entry.is_dir():
                out.append(entry.name)
                continue
            patterns = RUN_SUBDIR_ENTRIES[name]
            for inner in entry.iterdir():
                base = inner.name.removesuffix(".tmp")
                is_set = name == ".checkpoint" and base.startswith("set-")  # a set: a directory
                if (inner.is_dir() and not inner.is_symlink() and not is_set) or not any(
                    fnmatch.fnmatchcase(base, p) for p in patterns
                ):
                    out.append(f"{entry.name}/{inner.name}")
        elif entry.is_dir() and not entry.is_symlink():
            out.append(entry.name)
    return sorted(out)


def is_run_dir(path: PathLike) -> bool:
    """Whether ``path`` is a directory that holds only what a run directory holds.

    Parameters
    ----------
    path
        A directory.

    Returns
    -------
    bool
        ``True`` for an empty directory or one with no :func:`foreign_entries`.
    """
    d = Path(path)
    return d.is_dir() and not foreign_entries(d)


def _fail(path: Path, reason: str) -> NoReturn:
    raise RunDirError(f"{path}: {reason}")


def check_destination(out: PathLike, *, force: bool = False) -> Path:
    """Check, before any work, that a run can be written to the directory ``out``.

    A destination is accepted when it does not exist (its parents are created), or is an
    empty directory, or a previous run directory (:func:`is_run_dir`); a directory that
    holds anything mascot did not write is refused, ``force`` or not, since replacing it
    would delete it. It must be on a file system where a directory can be made next to it
    (the run is staged there, see :func:`staged_run_dir`).

    Parameters
    ----------
    out
        The run directory asked for (``--out``).
    force
        ``--force``: replace a previous run, which is what happens without it too (the
        option stays for the scripts that give it); it never lets a foreign file be deleted.

    Returns
    -------
    Path
        ``out`` as an absolute path.

    Raises
    ------
    RunDirError
        One line naming ``out`` and the reason: an existing file, a directory holding what
        mascot did not write (the first three such entries named), the current directory
        (or one that contains it), or a place where nothing can be written.
    """
    dest = Path(os.path.abspath(out))
    here = Path.cwd()
    if dest == here or dest in here.parents:
        _fail(dest, "is the current directory or contains it; give a directory below it")
    try:
        if dest.exists() and not dest.is_dir():
            _fail(dest, "exists and is not a directory")
        foreign = foreign_entries(dest) if dest.is_dir() else []
        if foreign:
            shown = ", ".join(foreign[:3]) + (
                f" and {len(foreign) - 3} more" if foreign[3:] else ""
            )
            _fail(
                dest,
                f"is not a mascot run directory (it holds {shown}, which mascot did not "
                "write and never deletes); choose another --out",
            )
        dest.parent.mkdir(parents=True, exist_ok=True)
        probe = tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".check", dir=dest.parent)
        os.rmdir(probe)
    except OSError as err:
        _fail(dest, f"cannot write here ({err.strerror or err})")
    return dest


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def staged_run_dir(out: PathLike, *, force: bool = False) -> Iterator[Path]:
    """A fresh directory next to ``out`` to write a run into; renamed to ``out`` when the
    ``with`` block completes, so that ``out`` is always one whole run.

    The destination is checked first (:func:`check_destination`). The run is written into
    ``.NAME.XXXX.part`` in ``out``'s parent; when the block ends without an exception an
    existing ``out`` (a previous run: nothing else passes the check) is renamed aside and
    removed, and the staging directory renamed to ``out``. On an exception (or a kill) the
    staging directory is removed (or left as a hidden ``.part`` directory) and ``out`` is
    left as it was.

    Parameters
    ----------
    out
        The run directory to create or replace.
    force
        ``--force`` (see :func:`check_destination`: it replaces only a previous run).

    Yields
    ------
    Path
        The staging directory (write every file there).

    Raises
    ------
    RunDirError
        The destination cannot take a run (raised before the block runs).
    """
    dest = check_destination(out, force=force)
    stage = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".part", dir=dest.parent))
    try:
        os.chmod(stage, 0o777 & ~_umask())
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    old: Path | None = None
    if dest.is_dir() and not dest.is_symlink() and foreign_entries(dest):
        # something was put there while the run was written: keep both
        _fail(dest, f"gained files mascot did not write during the run; the run is in {stage}")
    if dest.exists() or dest.is_symlink():
        old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".old", dir=dest.parent))
        os.replace(dest, old / dest.name)
    os.replace(stage, dest)
    fsync_dir(dest.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
