"""A field robot's own journal: everything it sensed, did and sent, on its own disk.

One JSON object per line, line-flushed (it survives the death of the process, not of the
machine). The first line is the head: ``{"run", "agent", "field": 1, "dt", "max_age",
"clock_sync_bound", "pace", "horizon"}``. Then one line per period
(:meth:`~mascot.field.loop.RobotLoop.period`'s entry): ``k``, the observation the agent
stepped on (``obs``: its time, position, neighbours and the messages received), the pose
sample with the robot's own time stamp (``pose``), ``mode``, ``goal``, the command ``u``,
the period's ``events`` (the records of messages dropped as out of range among them), the
messages ``sent``, the ``ages`` of the neighbours' broadcasts it sensed (s, at the
period's time), the ``formation`` held (follower) and the ``plan`` when it changed. A
robot that ends its run writes a last line ``{"end": {...}}`` with its schedule's counts
(late and missed periods, the largest lateness) and its rejected payloads. A restarted
robot replays the ``obs`` of its run (as :mod:`mascot.runtime.journal` does) and appends;
a journal of another run is set aside as ``<journal>.<run>``, never truncated.
:func:`read_journal` reads one back for the merge (:mod:`mascot.field.merge`), bounded and
strict.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from ..agent import Observation
from ..errors import RunDirError
from ..runtime.journal import journal_line, replay_entries
from ..runtime.wire import encode_text
from ..safe_input import InputError, read_text

__all__ = [
    "FieldJournal",
    "JournalData",
    "read_journal",
    "union_journals",
    "head_error",
    "entry_error",
    "MAX_JOURNAL_BYTES",
    "journal_text",
    "log_payload",
]

log = logging.getLogger(__name__)

MAX_JOURNAL_BYTES = 2 * 1024**3
"""Largest journal read back (bytes)."""


def journal_text(entry: Mapping[str, Any]) -> str:
    """One journal line's JSON, without its newline: compact, no NaN, as
    :func:`mascot.runtime.wire.encode` writes a payload (:func:`~mascot.runtime.wire.encode_text`).

    Parameters
    ----------
    entry
        JSON data.
    """
    return encode_text(entry)


def log_payload(head: Mapping[str, Any], line: str) -> bytes:
    """The payload a robot publishes for recorders, ``{"head": head, "line": entry}``, from
    the entry's journal text ``line`` (:func:`journal_text`): the bytes
    :func:`mascot.runtime.wire.encode` gives that object (a JSON object's members are
    written in order with these separators), without encoding the entry a second time
    each period.

    Parameters
    ----------
    head
        The journal's head.
    line
        The entry's journal text.
    """
    return f'{{"head":{journal_text(head)},"line":{line}}}'.encode()


class FieldJournal:
    """Append-only journal of robot ``agent`` in one run.

    Parameters
    ----------
    path
        The journal file (created with its parent directories).
    agent
        The robot's agent id.
    """

    def __init__(self, path: str | Path, agent: str) -> None:
        self.path = Path(path)
        self.agent = agent
        self._fh: IO[str] | None = None

    def replay(self, run: str) -> Iterator[tuple[int, Observation, dict[str, Any]]]:
        """``(k, observation, entry)`` of every period journaled in run ``run``; nothing
        if the file is missing or of another run or robot; a torn last line ends it.

        Parameters
        ----------
        run
            The run's id.
        """
        yield from replay_entries(self.path, run, self.agent)

    def open(self, head: Mapping[str, Any], *, keep: bool) -> None:
        """Start writing: append to the replayed journal (``keep``) or begin a new one
        with ``head`` (its ``run`` and ``agent`` included).

        Parameters
        ----------
        head
            The head line.
        keep
            Append to the journal that was replayed.
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if keep:
            data = self.path.read_bytes()
            end = data.rfind(b"\n") + 1
            if end != len(data):
                with open(self.path, "r+b") as fh:
                    fh.truncate(end)
            self._fh = open(self.path, "a", encoding="utf-8")
            return
        if self.path.exists() and self.path.stat().st_size:
            old = None
            with open(self.path, encoding="utf-8", errors="replace") as fh:
                h = journal_line(fh.readline(4096))
                old = h.get("run") if h else None
            suffix = old if isinstance(old, str) and old.isalnum() else "prev"
            self.path.replace(self.path.with_name(f"{self.path.name}.{suffix}"))
        self._fh = open(self.path, "w", encoding="utf-8")
        self.append(dict(head))

    def append(self, entry: Mapping[str, Any]) -> None:
        """Write one line (flushed).

        Parameters
        ----------
        entry
            JSON data.
        """
        self.append_text(journal_text(entry))

    def append_text(self, line: str) -> None:
        """Write one line already encoded by :func:`journal_text` (flushed).

        Parameters
        ----------
        line
            The entry's JSON, without its newline.
        """
        if self._fh is not None:
            self._fh.write(line + "\n")
            self._fh.flush()

    def close(self) -> None:
        """Close the file."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None


@dataclass(frozen=True)
class JournalData:
    """A journal read back: its head, its period entries, and the end line (``{}`` when
    the robot did not end its run cleanly, e.g. it was killed)."""

    head: dict[str, Any]
    entries: list[dict[str, Any]]
    end: dict[str, Any]


def read_journal(path: str | Path) -> JournalData:
    """The head, the period entries and the end of a journal (a torn last line left out).

    Parameters
    ----------
    path
        The journal file.

    Raises
    ------
    RunDirError
        Unreadable, not a field journal, or a damaged line before the last.
    """
    p = Path(path)
    try:
        text = read_text(p, MAX_JOURNAL_BYTES)
    except InputError as err:
        raise RunDirError(f"{p}: {err.reason}") from None
    lines = text.split("\n")
    torn = lines.pop()  # "" when the file ends with a newline
    if torn:
        log.warning("journal %s: torn last line ignored", p)
    if not lines:
        raise RunDirError(f"{p}: empty journal")
    objs: list[dict[str, Any]] = []
    for n, line in enumerate(lines, start=1):
        obj = journal_line(line + "\n")
        if obj is None:
            raise RunDirError(f"{p}: line {n}: not a JSON object")
        objs.append(obj)
    head = objs[0]
    why = head_error(head)
    if why is not None:
        raise RunDirError(f"{p}: line 1: {why}")
    entries: list[dict[str, Any]] = []
    end: dict[str, Any] = {}
    for n, e in enumerate(objs[1:], start=2):
        if isinstance(e.get("end"), dict):
            end = e["end"]
            continue
        why = entry_error(e)
        if why is not None:
            raise RunDirError(f"{p}: line {n}: {why}")
        entries.append(e)
    return JournalData(head, entries, end)


def head_error(head: Mapping[str, Any]) -> str | None:
    """Why ``head`` is not the head line of a field journal (None: it is).

    Parameters
    ----------
    head
        A journal's first line, or the head a robot publishes with its lines.
    """
    if head.get("field") != 1 or not isinstance(head.get("agent"), str):
        return "not the head of a field journal"
    if not isinstance(head.get("run"), str):
        return "the head names no run"
    return None


def entry_error(entry: Mapping[str, Any]) -> str | None:
    """Why ``entry`` is neither a period entry nor an end line (None: it is one).

    Parameters
    ----------
    entry
        A journal line after the head.
    """
    if isinstance(entry.get("end"), dict):
        return None
    if not isinstance(entry.get("k"), int) or not isinstance(entry.get("pose"), dict):
        return "not a period entry (k, pose)"
    return None


def union_journals(journals: list[JournalData]) -> JournalData:
    """One robot's journal from several copies of it (its own journal, what a recorder
    heard of it): every period any copy holds, once.

    The copies come from one writer (a robot journals a period before it publishes it),
    so two copies of a period are equal; a period that differs between copies means
    they are not of one robot's run, an error.

    Parameters
    ----------
    journals
        Copies of one robot's journal of one run (at least one).

    Raises
    ------
    RunDirError
        Copies of different robots or runs, or two copies that disagree on a period.
    """
    first = journals[0]
    if len(journals) == 1:
        return first
    who = (first.head.get("agent"), first.head.get("run"))
    seen: dict[int, dict[str, Any]] = {}
    end: dict[str, Any] = {}
    for j in journals:
        if (j.head.get("agent"), j.head.get("run")) != who:
            raise RunDirError(
                f"journals of robot {who[0]} in run {who[1]} and of robot "
                f"{j.head.get('agent')} in run {j.head.get('run')} cannot be one journal"
            )
        for e in j.entries:
            k = int(e["k"])
            if k in seen and seen[k] != e:
                raise RunDirError(f"two journals of robot {who[0]} disagree at period {k}")
            seen[k] = e
        end = end or j.end
    return JournalData(first.head, [seen[k] for k in sorted(seen)], end)
