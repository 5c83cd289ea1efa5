"""From a run's :class:`~mascot.run.record.RunRecord` to the files of docs/outputs.md (and
its figures)."""

from __future__ import annotations

import logging
from pathlib import Path

from ..run.record import RunRecord
from ..run.summary import Summary
from ..run.write import write_run

__all__ = ["write_outputs"]

log = logging.getLogger(__name__)


def write_outputs(
    result: RunRecord, out_dir: str | Path, *, figures: bool = True, progress: bool = False
) -> Summary:
    """Write trajectory.csv, events.jsonl, formation.csv, summary.json (and figures/).

    Every file is written atomically (:mod:`mascot.run.write`), summary.json last, each
    once: the record already holds the whole summary (its ``runtime`` or ``verdict``
    included).

    Parameters
    ----------
    result
        The finished run (what :func:`~mascot.sim.world.simulate` returns).
    out_dir
        The run directory (created when missing).
    figures
        Also render the figures into ``out_dir/figures``.
    progress
        Show a progress bar on a terminal while the animation renders.

    Returns
    -------
    Summary
        The summary written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_run(out, result)
    if figures:
        from dataclasses import replace

        from ..viz import render_all

        render_all(replace(result, run_dir=out), out, progress=progress)
    return result.summary
