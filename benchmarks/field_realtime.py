"""Benchmark of field mode in real time (not a timed test): the case study as four robot
processes and the recorder on this machine (``mascot field``, pace 1 unless told), and
what the robots' own journals say of their schedule and their network.

Reported per run, from the journals alone (each robot's own time stamps):

* late and missed periods (the schedule's counts, the journals' end lines);
* period lateness: how long after its scheduled time ``k dt`` a period read its pose
  (the pose's time stamp minus ``k dt``; p50 / p99 / max);
* period jitter: how far the spacing of a robot's successive periods is from ``dt``
  (``|t_k - t_{k-1} - dt|``; p50 / p99 / max);
* pose age at the follower: the age of the leader's broadcast a follower used, in every
  period it held a formation (the journal's ``ages``; p50 / p99 / max);
* message latency: a message's receipt (the receiver's period that took it in, by its
  pose's time stamp) minus its send (the sender's period that sent it, by its pose's
  time stamp; one host, one clock), p50 / p99 / max.

Usage::

    .venv/bin/python benchmarks/field_realtime.py [--runs 1] [--pace 1] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASE_STUDY = ROOT / "scenarios" / "paper_case_study.toml"


def _q(xs: list[float]) -> tuple[float, float, float]:
    if not xs:
        return (float("nan"),) * 3
    a = np.asarray(xs, float)
    return float(np.percentile(a, 50)), float(np.percentile(a, 99)), float(a.max())


def journal_stats(run: Path, dt: float) -> dict[str, object]:
    """The schedule and network figures of a field run, from its robots' journals.

    Parameters
    ----------
    run
        The run directory (its ``journal/robot-*.jsonl``).
    dt
        The control period (s).
    """
    from mascot.field.journal import read_journal

    journals = {
        j.head["agent"]: j
        for j in (read_journal(p) for p in sorted((run / "journal").glob("robot-*.jsonl")))
    }
    late = sum(int(j.end.get("late", 0)) for j in journals.values())
    missed = sum(int(j.end.get("missed", 0)) for j in journals.values())
    lateness: list[float] = []
    jitter: list[float] = []
    ages: list[float] = []
    sent_at: dict[tuple[str, int], float] = {}
    for aid, j in journals.items():
        ts = [float(e["pose"]["t"]) for e in j.entries]
        ks = [int(e["k"]) for e in j.entries]
        lateness += [t - k * dt for t, k in zip(ts, ks, strict=True)]
        jitter += [abs(ts[i] - ts[i - 1] - dt * (ks[i] - ks[i - 1])) for i in range(1, len(ts))]
        for e in j.entries:
            f = e.get("formation")
            if f is not None and f["leader"] in e.get("ages", {}):
                ages.append(float(e["ages"][f["leader"]]))
            sent_at[(aid, int(e["k"]))] = float(e["pose"]["t"])
    latency: list[float] = []
    for j in journals.values():
        for e in j.entries:
            for m in e["obs"].get("inbox", ()):
                k_s = int(round(float(m["t"]) / dt))
                t_s = sent_at.get((str(m["sender"]), k_s))
                if t_s is not None:
                    latency.append(float(e["pose"]["t"]) - t_s)
    return {
        "robots": len(journals),
        "periods": sum(len(j.entries) for j in journals.values()),
        "late": late,
        "missed": missed,
        "lateness_ms": [1e3 * v for v in _q(lateness)],
        "jitter_ms": [1e3 * v for v in _q(jitter)],
        "pose_age_ms": [1e3 * v for v in _q(ages)],
        "latency_ms": [1e3 * v for v in _q(latency)],
        "messages": len(latency),
    }


def bench(runs: int, pace: float, dt: float) -> list[dict[str, object]]:
    rows = []
    for i in range(runs):
        with tempfile.TemporaryDirectory() as d:
            out = Path(d) / "run"
            t0 = time.perf_counter()
            p = subprocess.run(
                [sys.executable, "-m", "mascot", "-q", "field", str(CASE_STUDY), "--out",
                 str(out), "--pace", repr(pace), "--no-figures"],
                capture_output=True, text=True, check=False,
            )  # fmt: skip
            wall = time.perf_counter() - t0
            if not (out / "journal").is_dir():
                raise SystemExit(f"mascot field failed (status {p.returncode}): {p.stderr[-500:]}")
            row = journal_stats(out, dt)
            summary = json.loads((out / "summary.json").read_text())
            row.update(
                run=i + 1,
                pace=pace,
                wall_s=wall,
                status=p.returncode,
                finished=sum(r["finished_at"] is not None for r in summary["requests"]),
                requests=len(summary["requests"]),
            )
            rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--pace", type=float, default=1.0)
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = ap.parse_args()
    from mascot.scenario import load_scenario

    dt = load_scenario(CASE_STUDY).controller.dt
    rows = bench(args.runs, args.pace, dt)
    machine = (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, load {os.getloadavg()[0]:.1f}, "
        f"{time.strftime('%Y-%m-%d')}"
    )
    if args.json:
        print(json.dumps({"machine": machine, "dt": dt, "rows": rows}, indent=1))
        return
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"field mode, case study, dt = {dt:g} s ({machine})")
    for c in ("run", "pace", "wall s", "late", "missed", "lateness p50/p99/max ms",
              "jitter p50/p99/max ms", "pose age at follower p50/p99/max ms",
              "message latency p50/p99/max ms", "finished", "verify"):  # fmt: skip
        t.add_column(c, overflow="fold")

    def trio(v: object) -> str:
        a, b, c = v  # type: ignore[misc]
        return f"{a:.2f} / {b:.2f} / {c:.2f}"

    for r in rows:
        t.add_row(
            str(r["run"]), f"{r['pace']:g}", f"{r['wall_s']:.1f}", str(r["late"]),
            str(r["missed"]), trio(r["lateness_ms"]), trio(r["jitter_ms"]),
            trio(r["pose_age_ms"]), trio(r["latency_ms"]),
            f"{r['finished']}/{r['requests']}", "OK" if r["status"] == 0 else f"exit {r['status']}",
        )  # fmt: skip
    Console(width=200).print(t)


if __name__ == "__main__":
    main()
