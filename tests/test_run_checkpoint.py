"""mascot.run.checkpoint: the world's checkpoint files are replaced as one set.

A writer process is killed (SIGKILL, no clean-up) at each point between two of its steps,
named by the ``between`` hook, not by timing; after each kill the run directory shows one
set's four files whole (the old or the new), or, before the first set, none: never a mix.
"""

from __future__ import annotations

import dataclasses
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from mascot.run import RunRecord, load_run, write_run
from mascot.run.checkpoint import CHECKPOINT_DIR, RUN_FILES, finish_set, has_sets, write_set
from mascot.run.directory import foreign_entries

from .verify_helpers import no_fsync  # noqa: F401 (autouse fixture)


def _prefix(run: RunRecord, t_end: float) -> RunRecord:
    """The part of ``run`` up to ``t_end``: every one of its four files differs from the
    whole run's."""
    trajectories = {}
    for a, tr in run.trajectories.items():
        keep = np.asarray(tr.t) <= t_end
        trajectories[a] = dataclasses.replace(
            tr,
            **{
                k: np.asarray(getattr(tr, k))[keep]
                for k in ("t", "x", "y", "mode", "goal", "theta")
                if getattr(tr, k, None) is not None
            },
        )
    formations = {}
    for n, ft in run.formations.items():
        keep = np.asarray(ft.t) <= t_end
        formations[n] = dataclasses.replace(
            ft, **{k: np.asarray(getattr(ft, k))[keep] for k in ("t", "mu", "rho", "h")}
        )
    return dataclasses.replace(
        run,
        trajectories=trajectories,
        events=tuple(e for e in run.events if e["t"] <= t_end),
        formations=formations,
        summary=run.summary.replace(horizon=t_end, runtime={"t_end": t_end}),
    )


@pytest.fixture(scope="module")
def sets(case_study_run: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Two different sets of the case study's files (``old``: its first 2 s, ``new``: its
    first 4 s, small enough to write dozens of times), each in a reference directory."""
    whole = load_run(case_study_run)
    base = tmp_path_factory.mktemp("sets")
    out = {"old": base / "old", "new": base / "new"}
    write_run(out["old"], _prefix(whole, 2.0))
    write_run(out["new"], _prefix(whole, 4.0))
    return out


def _bytes(d: Path) -> dict[str, bytes | None]:
    return {n: (d / n).read_bytes() if (d / n).exists() else None for n in RUN_FILES}


def _points(run: RunRecord, d: Path, step: str, before: RunRecord | None) -> list[str]:
    """The points the writer passes, from an uninterrupted run of it (after ``before``'s
    checkpoint, if any)."""
    seen: list[str] = []
    if before is not None:
        write_set(d, before)
    (finish_set if step == "finish" else write_set)(d, run, between=seen.append)
    return seen


def _kill_at(d: Path, run: RunRecord, step: str, point: str) -> None:
    """Run the writer in a child process that SIGKILLs itself at ``point``."""

    def hook(p: str) -> None:
        if p == point:
            os.kill(os.getpid(), signal.SIGKILL)

    pid = os.fork()
    if pid == 0:  # the child: write, and die at the point
        try:
            (finish_set if step == "finish" else write_set)(d, run, between=hook)
        finally:
            os._exit(0)
    _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL, point


@pytest.mark.parametrize("step", ["checkpoint", "finish"])
@pytest.mark.parametrize("first", [False, True], ids=["after a checkpoint", "first set"])
def test_a_kill_at_each_point_leaves_one_whole_set(
    step: str, first: bool, sets: dict[str, Path], tmp_path: Path
) -> None:
    old, new = _bytes(sets["old"]), _bytes(sets["new"])
    run_old, run_new = load_run(sets["old"]), load_run(sets["new"])
    points = _points(run_new, tmp_path / "dry", step, None if first else run_old)
    assert "swapped" in points and len(points) >= 3
    for k, point in enumerate(points):
        d = tmp_path / f"kill{k}"
        if not first:
            write_set(d, run_old)
        _kill_at(d, run_new, step, point)
        got = _bytes(d)
        before = {n: None for n in RUN_FILES} if first else old
        assert got in (before, new), (point, {n: v == new[n] for n, v in got.items()})
        if got == new:
            assert load_run(d).summary == run_new.summary
        # the next write after the kill completes, and a finished directory is plain
        finish_set(d, run_new)
        assert _bytes(d) == new
        assert not (d / CHECKPOINT_DIR).exists() and not has_sets(d)
        assert not any((d / n).is_symlink() for n in RUN_FILES)
        assert foreign_entries(d) == []


def test_checkpoints_are_links_through_one_entry(sets: dict[str, Path], tmp_path: Path) -> None:
    d = tmp_path / "run"
    write_set(d, load_run(sets["old"]))
    write_set(d, load_run(sets["new"]))
    assert has_sets(d)
    assert all(os.readlink(d / n) == f"{CHECKPOINT_DIR}/current/{n}" for n in RUN_FILES)
    assert [p.name for p in (d / CHECKPOINT_DIR).glob("set-*")] == ["set-2"]
    assert _bytes(d) == _bytes(sets["new"])
    assert foreign_entries(d) == []  # a run directory mascot wrote: --force may replace it
