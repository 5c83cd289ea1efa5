"""The agent's journal: every observation it stepped on, so a restarted process rejoins
with the memory it had.

The agent is deterministic (docs/ARCHITECTURE.md): stepping a fresh
:class:`~mascot.agent.Agent` through the same observations rebuilds the same state:
plan and automaton progress, requests sent, confirmed and served, message ids, the
messages still to be acknowledged. So the runtime journals each observation (JSON Lines,
one flushed line per period, written *before* the step's result is published) and a
restarted process replays it before it answers its first tick.

The first line names the run (the world's run id). A journal of another run is never
truncated: it is set aside as ``<journal>.<run>`` (``.prev`` if its head is unreadable)
and a new one is begun.
Writes are line-flushed, not fsynced: they survive the death of the process (the case
the journal is for), not of the machine.
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from ..agent import Observation
from ..safe_input import parse_json
from .payloads import observation_dict, observation_from_dict

__all__ = ["Journal", "journal_line", "replay_entries"]

log = logging.getLogger(__name__)


def replay_entries(
    path: Path, run: str, agent: str
) -> Iterator[tuple[int, Observation, dict[str, Any]]]:
    """``(k, observation, entry)`` of every period journaled in ``path`` for run
    ``run`` of ``agent``, in order (end lines skipped); nothing if the file is missing or of
    another run or agent. A torn last line (the process died while writing it) or a
    damaged one ends the replay: a damaged file must not stop the process that replays it.

    Parameters
    ----------
    path
        The journal file.
    run
        The run's id.
    agent
        The agent (or robot) whose journal it must be.
    """
    if not path.exists():
        return
    with open(path, encoding="utf-8", errors="replace") as fh:
        head = journal_line(fh.readline())
        if head is None or head.get("run") != run or head.get("agent") != agent:
            log.info("journal %s is of another run; starting fresh", path)
            return
        for n, line in enumerate(fh, start=2):
            entry = journal_line(line)
            if entry is None:
                log.warning("journal %s: torn last line ignored", path)
                return
            if "end" in entry:
                continue
            try:
                k, obs = int(entry["k"]), observation_from_dict(entry["obs"])
            except Exception as err:  # a damaged file must not stop the process
                log.warning(
                    "journal %s: line %d unreadable (%s); replay ends there",
                    path,
                    n,
                    f"{type(err).__name__}: {str(err)[:200]}",
                )
                return
            yield k, obs, entry


class Journal:
    """Append-only observation log of one agent in one run.

    Parameters
    ----------
    path
        The journal file (created with its parent directories).
    agent
        The agent id (checked on replay).
    """

    def __init__(self, path: str | Path, agent: str) -> None:
        self.path = Path(path)
        self.agent = agent
        self._fh: IO[str] | None = None

    def replay(self, run: str) -> Iterator[tuple[int, Observation]]:
        """The journaled ``(k, observation)`` of run ``run``, in order; nothing if the file
        is missing, of another run or agent. A torn last line (the process died while
        writing it) ends the replay.

        Parameters
        ----------
        run
            The run's id.
        """
        for k, obs, _ in replay_entries(self.path, run, self.agent):
            yield k, obs

    def open(self, run: str, *, keep: bool) -> None:
        """Start writing: append to the replayed journal (``keep``) or start a new one.

        Parameters
        ----------
        run
            The run's id.
        keep
            Append to the journal that was replayed instead of starting afresh.
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if keep:
            self._truncate_torn_tail()
            self._fh = open(self.path, "a", encoding="utf-8")
        else:
            self._set_aside()
            self._fh = open(self.path, "x", encoding="utf-8")
            self._write({"run": run, "agent": self.agent})

    def _set_aside(self) -> None:
        """Move an existing journal (of another run) out of the way, never truncating it."""
        if not self.path.exists() or self.path.stat().st_size == 0:
            self.path.unlink(missing_ok=True)
            return
        try:
            with open(self.path, encoding="utf-8", errors="replace") as fh:
                head = journal_line(fh.readline(4096))
        except OSError:
            head = None
        old = head.get("run") if head else None
        suffix = old if isinstance(old, str) and _RUN.match(old) else "prev"
        aside = self.path.with_name(f"{self.path.name}.{suffix}")
        self.path.replace(aside)
        log.warning("journal %s is of another run; set aside as %s", self.path, aside.name)

    def append(self, k: int, obs: Observation) -> None:
        """Journal the observation of period ``k`` (before its result is published).

        Parameters
        ----------
        k
            The period's number.
        obs
            The world's observation of that period.
        """
        if self._fh is not None:
            self._write({"k": k, "obs": observation_dict(obs)})

    def close(self) -> None:
        """Close the file."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def _write(self, obj: dict[str, Any]) -> None:
        assert self._fh is not None
        self._fh.write(_ENCODER.encode(obj) + "\n")
        self._fh.flush()

    def _truncate_torn_tail(self) -> None:
        data = self.path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end != len(data):
            with open(self.path, "r+b") as fh:
                fh.truncate(end)


_ENCODER = json.JSONEncoder(separators=(",", ":"))
"""The journal's encoder, built once (the text of ``json.dumps`` with these separators)."""

_RUN = re.compile(r"^[A-Za-z0-9_\-]{1,64}$")


def journal_line(line: str) -> dict[str, Any] | None:
    """The JSON object of one journal line, or ``None`` for a torn line (no newline: the
    process died writing it), a line that is not strict JSON, or one that is no object.

    Parameters
    ----------
    line
        One line, with its newline.
    """
    if not line.endswith("\n"):
        return None
    try:
        obj = parse_json(line)
    except (ValueError, RecursionError):
        return None
    return obj if isinstance(obj, dict) else None
