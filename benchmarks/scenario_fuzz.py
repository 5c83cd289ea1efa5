"""The long scenario fuzzer: mutations of the case study through the real command line.

Each text mutant (``tests/scenario_mutations.py``) is written to a file and given to
``mascot plan`` in a subprocess with a time bound; each data mutant is validated in
process. A result is one of: exit 0 (accepted), exit 2 with one line (rejected), a
traceback, another exit status, or a timeout. The first three bad outcomes and "exit 0
on a file the docs call invalid" are failures. A few accepted mutants are also simulated
with ``mascot run``. Prints a summary and writes ``benchmarks/results/scenario_fuzz.json``.

    .venv/bin/python benchmarks/scenario_fuzz.py [--examples 300] [--timeout 60] [--run 5]
"""

from __future__ import annotations

import argparse
import difflib
import json
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import Counter
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hypothesis import HealthCheck, given, settings  # noqa: E402
from tests.scenario_mutations import (  # noqa: E402
    CASE_TEXT,
    data_mutants,
    documented_invalid,
    text_mutants,
)

MASCOT = str(Path(sys.executable).parent / "mascot")


def _judge_text(text: str) -> str | None:
    try:
        return documented_invalid(tomllib.loads(text))
    except Exception:  # noqa: BLE001  (unparseable: the docs call it invalid)
        return "not TOML"


def _diff(text: str) -> str:
    """The mutation, as the changed lines of a unified diff against the case study."""
    lines = difflib.unified_diff(CASE_TEXT.splitlines(), text.splitlines(), lineterm="", n=0)
    return "\n".join(ln[:200] for ln in list(lines)[2:12])


def _one(cmd: list[str], timeout: float) -> tuple[str, float, str]:
    t0 = time.perf_counter()
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, errors="replace")
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - t0, ""
    dt = time.perf_counter() - t0
    err = res.stderr.strip()
    if "Traceback" in res.stderr:
        return "traceback", dt, err.splitlines()[-1] if err else ""
    if res.returncode == 0:
        return "exit 0", dt, ""
    if res.returncode == 2 and len(err.splitlines()) == 1:
        return "exit 2", dt, err
    return f"exit {res.returncode}", dt, err[-300:]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--examples", type=int, default=300, help="text mutants (and as many data)")
    ap.add_argument("--timeout", type=float, default=60.0, help="bound per command (s)")
    ap.add_argument("--run", type=int, default=5, help="accepted mutants to simulate")
    args = ap.parse_args(argv)

    texts: list[str] = []
    datas: list[dict[str, Any]] = []
    cfg = settings(
        max_examples=args.examples,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )

    def keep_text(text: str) -> None:
        texts.append(text)

    def keep_data(data: dict[str, Any]) -> None:
        datas.append(data)

    cfg(given(text_mutants())(keep_text))()
    cfg(given(data_mutants())(keep_data))()

    outcomes: Counter[str] = Counter()
    failures: list[dict[str, Any]] = []
    slowest = 0.0
    slowest_diff = ""
    accepted: list[Path] = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, text in enumerate(texts):
            path = Path(tmp) / f"m{i}.toml"
            path.write_text(text, encoding="utf-8", errors="surrogateescape")
            kind, dt, msg = _one([MASCOT, "plan", str(path)], args.timeout)
            if dt > slowest:
                slowest, slowest_diff = dt, f"{kind}: {_diff(text)}"
            why = _judge_text(text) if kind == "exit 0" else None
            if kind == "exit 0" and why is not None:
                kind = "exit 0 on invalid"
            outcomes[kind] += 1
            if kind == "exit 0":
                accepted.append(path)
            if kind not in ("exit 0", "exit 2"):
                failures.append({"kind": kind, "message": msg or why, "text": text[:2000]})
        runs: Counter[str] = Counter()
        for path in accepted[: args.run]:
            kind, dt, msg = _one(
                [MASCOT, "run", str(path), "--out", str(path.with_suffix("")), "--no-figures"],
                10 * args.timeout,
            )
            runs[kind] += 1
            if kind not in ("exit 0", "exit 1", "exit 2"):
                failures.append({"kind": f"run: {kind}", "message": msg, "text": path.read_text()})

    from mascot.errors import ScenarioError
    from mascot.scenario import parse_scenario

    data_out: Counter[str] = Counter()
    data_slowest = 0.0
    for d in datas:
        t0 = time.perf_counter()
        try:
            parse_scenario(d, source="fuzz")
            why = documented_invalid(d)
            kind = "accepted" if why is None else "accepted although invalid"
        except ScenarioError:
            kind = "rejected"
        except Exception as err:  # noqa: BLE001
            kind = f"raised {type(err).__name__}"
        data_slowest = max(data_slowest, time.perf_counter() - t0)
        data_out[kind] += 1
        if kind not in ("accepted", "rejected"):
            failures.append({"kind": kind, "data": repr(d)[:2000]})

    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    summary = {
        "text_mutants": len(texts),
        "text_outcomes": dict(outcomes),
        "text_slowest_s": round(slowest, 2),
        "text_slowest_mutation": slowest_diff,
        "child_peak_rss_mb": round(peak_mb, 1),
        "runs": dict(runs),
        "data_mutants": len(datas),
        "data_outcomes": dict(data_out),
        "data_slowest_s": round(data_slowest, 3),
        "failures": failures[:20],
    }
    out = ROOT / "benchmarks" / "results" / "scenario_fuzz.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps({k: v for k, v in summary.items() if k != "failures"}, indent=2))
    print(f"{len(failures)} failure(s); details in {out}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
