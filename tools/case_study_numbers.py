"""The numbers docs/case-study.md and docs/control.md quote, computed from a run of the case
study.

    python tools/case_study_numbers.py RUN_DIR --exclusive EXCL_RUN_DIR --check
    python tools/case_study_numbers.py RUN_DIR --exclusive EXCL_RUN_DIR --write

RUN_DIR is a run of scenarios/paper_case_study.toml, EXCL_RUN_DIR one of
scenarios/paper_case_study_exclusive.toml.

docs/case-study.md marks every number it takes from a run: inline as
``<!--n:KEY-->VALUE<!--/n-->`` and whole tables as ``<!--block:KEY-->`` ... ``<!--/block-->``.
This script recomputes each KEY from the run files alone (``summary.json``,
``events.jsonl``, ``trajectory.csv``, ``formation.csv``), with nothing but the standard
library, and either compares or substitutes. The test suite runs ``--check`` against a
fresh run, so a doc that quotes a number the code no longer produces fails.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "case-study.md"
#: Every document that marks numbers taken from a run of the case study.
DOCS = (DOC, ROOT / "docs" / "control.md")

#: Section V-B of the paper: (confirmed, finished) per contingent task.
PAPER_TIMELINE = {
    "F43": (0.1, 5.5),
    "S12": (0.6, 4.2),
    "S31": (0.6, 7.1),
    "S13": (5.5, 14.8),
    "F24": (7.7, 9.4),
    "F31": (14.8, 17.1),
}
#: Section V-B: "The system was simulated for 20s when the agents are at ..."
PAPER_POSITIONS_20S = {"1": (1.1, 3.2), "2": (2.7, 3.3), "3": (3.4, 0.9), "4": (2.7, 0.5)}

_INLINE = re.compile(r"<!--n:([a-z0-9_]+)-->(.*?)<!--/n-->", re.S)
_BLOCK = re.compile(r"<!--block:([a-z0-9_]+)-->\n(.*?)<!--/block-->", re.S)


def _s(t: float | None) -> str:
    return "-" if t is None else f"{t:.2f} s"


def _load(run_dir: Path) -> tuple[dict, list[dict], dict[str, list], list[dict]]:
    summary = json.loads((run_dir / "summary.json").read_text())
    events = [json.loads(x) for x in (run_dir / "events.jsonl").read_text().splitlines() if x]
    traj: dict[str, list] = defaultdict(list)
    with open(run_dir / "trajectory.csv", newline="") as f:
        for row in csv.DictReader(f):
            traj[row["agent"]].append((float(row["t"]), float(row["x"]), float(row["y"])))
    with open(run_dir / "formation.csv", newline="") as f:
        formation = list(csv.DictReader(f))
    return summary, events, traj, formation


def compute(run_dir: Path) -> dict[str, str]:
    """Every KEY of docs/case-study.md, as the text the doc should show."""
    summary, events, traj, formation = _load(run_dir)
    out: dict[str, str] = {}
    reqs = {r["name"]: r for r in summary["requests"]}

    # --- the timeline, in the order of confirmation
    rows = ["| task | paper confirmed | paper finished | here confirmed | here finished |"]
    rows.append("| --- | --- | --- | --- | --- |")
    order = sorted(reqs.values(), key=lambda r: (r["confirmed_at"] is None, r["confirmed_at"]))
    for r in order:
        pc, pf = PAPER_TIMELINE.get(r["name"], (None, None))
        rows.append(
            f"| {r['name']} | {_s(pc)} | {_s(pf)} | {_s(r['confirmed_at'])} "
            f"| {_s(r['finished_at'])} |"
        )
    out["timeline"] = "\n".join(rows) + "\n"
    groups: list[list[str]] = []
    last = None
    for r in order:
        if r["confirmed_at"] is None:
            continue
        if last is not None and r["confirmed_at"] - last <= 0.05:
            groups[-1].append(r["name"])
        else:
            groups.append([r["name"]])
        last = r["confirmed_at"]
    out["order"] = "; ".join(" and ".join(g) for g in groups)
    for name, r in reqs.items():
        out[f"{name.lower()}_sent"] = _s(r["sent_at"])
        out[f"{name.lower()}_confirmed"] = _s(r["confirmed_at"])
        out[f"{name.lower()}_finished"] = _s(r["finished_at"])

    # --- formation errors: max mu/rho per formation, from formation.csv
    worst: dict[str, float] = defaultdict(float)
    for row in formation:
        worst[row["request"]] = max(worst[row["request"]], float(row["mu"]) / float(row["rho"]))
    for name, w in worst.items():
        out[f"{name.lower()}_max_mu_over_rho"] = f"{w:.2f}"

    # --- denials of S13 and their times
    denied = [e for e in events if e["type"] == "request_denied" and e["request"] == "S13"]
    out["s13_denials"] = str(len(denied))
    out["s13_denied_at"] = ", ".join(f"{e['t']:.2f}" for e in denied) + " s"

    # --- R3 (G !R0) and pi0: the closest it gets, and during F43
    r0 = next(r for r in summary["scenario"]["regions"] if r["name"] == "R0")
    c, rad = r0["center"], r0["radius"]

    def clearance(agent: str, t0: float = -1.0, t1: float = math.inf) -> float:
        return min(
            math.dist((x, y), c) - rad for t, x, y in traj[agent] if t0 - 1e-9 <= t <= t1 + 1e-9
        )

    out["r3_r0_clearance"] = f"{clearance('3'):.2f} m"
    f43 = reqs["F43"]
    out["r3_r0_clearance_f43"] = f"{clearance('3', f43['confirmed_at'], f43['finished_at']):.2f} m"
    out["r2_r0_clearance"] = f"{clearance('2'):.2f} m"

    # --- safety filter: which formations it acted in (events)
    acted = sorted({e.get("request", "?") for e in events if e["type"] == "safety_override"})
    out["safety_override_in"] = ", ".join(acted) if acted else "none"

    # --- R1's plan just after it confirmed S31
    s31 = reqs["S31"]
    plans = [
        e
        for e in events
        if e["type"] == "plan_changed" and e["agent"] == "1" and e["t"] >= s31["confirmed_at"]
    ]
    if plans:
        p = plans[0]["plan"]
        out["r1_plan_after_s31"] = " ".join(p["prefix"]) + " (" + " ".join(p["suffix"]) + ")^w"

    # --- S12's finish and when R1 learns it
    done = [e for e in events if e["type"] == "done_received" and e.get("request") == "S12"]
    out["s12_learned"] = _s(done[0]["t"]) if done else "-"

    # --- positions at 20 s against the paper's
    rows = ["| agent | paper at 20 s | here at 20 s | distance |", "| --- | --- | --- | --- |"]
    for a, (px, py) in PAPER_POSITIONS_20S.items():
        t, x, y = traj[a][-1]
        rows.append(
            f"| R{a} | ({px:.1f}, {py:.1f}) | ({x:.2f}, {y:.2f}) | "
            f"{math.dist((x, y), (px, py)):.2f} m |"
        )
    out["positions_20s"] = "\n".join(rows) + "\n"
    return out


def substitute(text: str, numbers: dict[str, str]) -> tuple[str, list[str]]:
    """The doc with every marked number replaced; and the keys whose value changed."""
    stale: list[str] = []

    def inline(m: re.Match[str]) -> str:
        key = m.group(1)
        if key not in numbers:
            raise KeyError(f"docs/case-study.md marks {key!r}, which the run does not give")
        if m.group(2) != numbers[key]:
            stale.append(f"{key}: doc {m.group(2)!r}, run {numbers[key]!r}")
        return f"<!--n:{key}-->{numbers[key]}<!--/n-->"

    def block(m: re.Match[str]) -> str:
        key = m.group(1)
        if key not in numbers:
            raise KeyError(f"docs/case-study.md marks block {key!r}, which the run does not give")
        if m.group(2) != numbers[key]:
            stale.append(f"block {key}")
        return f"<!--block:{key}-->\n{numbers[key]}<!--/block-->"

    return _INLINE.sub(inline, _BLOCK.sub(block, text)), stale


def compute_exclusive(run_dir: Path) -> dict[str, str]:
    """The keys of the exclusive case study (``exclusive_*``)."""
    base = compute(run_dir)
    out = {"exclusive_order": base["order"], "exclusive_timeline": base["timeline"]}
    out["exclusive_f31_confirmed"] = base["f31_confirmed"]
    out["exclusive_f31_finished"] = base["f31_finished"]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path, help="a run of scenarios/paper_case_study.toml")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="exit 1 if the doc is stale")
    mode.add_argument("--write", action="store_true", help="rewrite the marked numbers")
    ap.add_argument(
        "--doc",
        type=Path,
        action="append",
        default=None,
        help="a document to check or rewrite (repeatable; default: docs/case-study.md and "
        "docs/control.md)",
    )
    ap.add_argument(
        "--exclusive",
        type=Path,
        default=None,
        help="a run of scenarios/paper_case_study_exclusive.toml (its section's numbers)",
    )
    args = ap.parse_args(argv)
    numbers = compute(args.run_dir)
    if args.exclusive is not None:
        numbers.update(compute_exclusive(args.exclusive))
    stale: list[str] = []
    for doc in args.doc or DOCS:
        new, doc_stale = substitute(doc.read_text(), numbers)
        if args.write:
            doc.write_text(new)
            print(f"{doc}: {len(doc_stale)} number(s) updated")
        stale += [f"{doc.name}: {line}" for line in doc_stale]
    if args.write:
        return 0
    for line in stale:
        print(f"stale: {line}")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
