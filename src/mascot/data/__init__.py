"""Files shipped inside the package (package data), found with :mod:`importlib.resources`.

They are found the same way from a source checkout, an editable install and an installed
wheel:

* ``paper_case_study.toml`` -- the paper's case study (Section V), the scenario of
  ``mascot demo`` (``scenarios/paper_case_study.toml`` in the repository links to it);
* ``paper_timeline.toml`` -- the request timeline reported in Section V-B;
* ``bench/planning_instances.json`` and ``bench/baseline.json`` -- the planning benchmark's
  instances and the P_MAS_TG baseline (``benchmarks/data/`` links to them; their schema is
  in ``benchmarks/data/README.md``).
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = [
    "CASE_STUDY",
    "PAPER_TIMELINE_FILE",
    "BENCH_INSTANCES",
    "BENCH_BASELINE",
    "path",
    "paper_timeline",
]


def path(name: str) -> Path:
    """The file system path of the packaged file ``name`` (``/``-separated, e.g.
    ``"bench/baseline.json"``).

    Parameters
    ----------
    name
        The file's name relative to this package.

    Returns
    -------
    Path
        Its path (setuptools installs package data as plain files, never zipped).
    """
    return Path(str(files(__name__).joinpath(*name.split("/"))))


CASE_STUDY = path("paper_case_study.toml")
"""The paper's case study (Section V)."""

PAPER_TIMELINE_FILE = path("paper_timeline.toml")
"""The request timeline of Section V-B."""

BENCH_INSTANCES = path("bench/planning_instances.json")
"""The planning benchmark's instances (``mascot bench plan``)."""

BENCH_BASELINE = path("bench/baseline.json")
"""P_MAS_TG's timings and optimal costs on the same instances."""


def paper_timeline() -> dict[str, tuple[float, float]]:
    """The paper's request timeline: ``request -> (confirmed, finished)`` in seconds.

    Returns
    -------
    dict
        One entry per request of the case study, from Section V-B.
    """
    import tomllib

    data = tomllib.loads(PAPER_TIMELINE_FILE.read_text(encoding="utf-8"))
    return {
        name: (float(r["confirmed"]), float(r["finished"])) for name, r in data["requests"].items()
    }
