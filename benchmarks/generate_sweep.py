"""Generated scenarios across sizes: every request finished, verify clean, funnels held.

    python benchmarks/generate_sweep.py [--seeds 8] [--sizes 4x15,8x30,16x30,16x60]
        [--first-seed 1] [--json benchmarks/results/generate_sweep.json] [--resume]
        [--markdown] [--render]

For each size (N agents x M regions) and seed, ``mascot generate`` (screening by
simulation, horizon auto; :func:`mascot.sim.generate_checked.generate_checked`) writes a scenario;
the file is then simulated afresh and judged from its run files by ``mascot verify``,
independently of the screening. Prints one JSON row per scenario on stderr as it finishes,
then the table, the wall time per size and the total; the table goes into
docs/performance.md.

With ``--json`` the rows are written after every scenario (atomically), merged into the
rows the file already holds (keyed by N, M, seed), so that sizes can be run by separate
invocations into one file and an interrupted sweep loses at most the scenario it was on;
``--resume`` skips the scenarios the file already holds. ``--render`` runs nothing: it
prints the tables of the rows the file holds (with ``--markdown``, for the docs).

Columns: ``requests`` / ``finished`` in the fresh run, ``horizon`` chosen by the screening
(s), ``max_mu_over_rho`` the largest normalised formation error of the fresh run,
``violations`` reported by verify, ``candidates`` drawn (1 = the seed's own draw was
accepted; more = resampled), ``dropped`` requests removed by the screening of the accepted
candidate, ``simulations`` the screening ran for all candidates, ``generate_s`` the wall
time of the screening, ``check_s`` the fresh simulation plus verify.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from mascot.generate import to_toml
from mascot.run import atomic_write_text, load_run
from mascot.scenario import load_scenario
from mascot.sim.generate_checked import ScreeningError, generate_checked
from mascot.sim.run import write_outputs
from mascot.sim.world import simulate
from mascot.verify import verify_run

_CANDIDATE = re.compile(r"(\d+) requests kept, (\d+) dropped, (\d+) simulations")


def one(agents: int, regions: int, seed: int, tmp: Path) -> dict[str, Any]:
    """Generate, simulate afresh, verify; the figures of one row.

    Parameters
    ----------
    agents, regions, seed
        As for ``mascot generate``.
    tmp
        Directory for the scenario file and its run files.

    Returns
    -------
    dict
        The row; with an ``error`` key when the screening gave up or anything raised.
    """
    lines: list[str] = []
    t0 = time.perf_counter()
    row: dict[str, Any] = {"N": agents, "M": regions, "seed": seed}
    try:
        data = generate_checked(agents, regions, seed, progress=lines.append)
    except ScreeningError as e:
        row.update(error=str(e)[:300], candidates=len(lines))
        row["generate_s"] = round(time.perf_counter() - t0, 2)
        return row
    except Exception as e:  # noqa: BLE001 - a crash of the screening is a finding, not the end
        row.update(error=f"{type(e).__name__}: {e}"[:300], candidates=len(lines))
        row["generate_s"] = round(time.perf_counter() - t0, 2)
        return row
    t_gen = time.perf_counter() - t0
    sims = [_CANDIDATE.search(line) for line in lines]
    path = tmp / f"n{agents}_m{regions}_s{seed}.toml"
    atomic_write_text(path, to_toml(data))
    t1 = time.perf_counter()
    sc = load_scenario(path)
    out = tmp / path.stem
    write_outputs(simulate(sc), out, figures=False)
    report = verify_run(out)
    run = load_run(out)
    t_check = time.perf_counter() - t1
    finished = sum(e["finished_at"] is not None for e in run.requests)
    worst = max(run.summary["max_normalised_error"].values(), default=0.0)
    last = sims[-1] if sims else None
    row.update(
        requests=len(run.requests),
        finished=finished,
        horizon=sc.horizon,
        max_mu_over_rho=round(worst, 4),
        violations=len(report.violations),
        candidates=len(lines),
        dropped=int(last.group(2)) if last else None,
        simulations=sum(int(m.group(3)) for m in sims if m),
        generate_s=round(t_gen, 2),
        check_s=round(t_check, 2),
    )
    return row


def is_clean(row: dict[str, Any]) -> bool:
    """Every request finished, no violation, every funnel held (mu/rho < 1).

    Parameters
    ----------
    row
        A row of :func:`one`.
    """
    return (
        "error" not in row
        and row["violations"] == 0
        and row["finished"] == row["requests"]
        and row["max_mu_over_rho"] < 1.0
    )


def markdown(rows: list[dict[str, Any]], cols: list[str]) -> str:
    """The rows as a Markdown table (an error row shows its message under ``requests``).

    Parameters
    ----------
    rows
        Rows of :func:`one`.
    cols
        Column names, in order.
    """
    lines = ["| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]
    for r in rows:
        cells = [str(r.get(c, "")) for c in cols]
        if "error" in r:
            cells[3] = "error: " + r["error"].replace("|", "/")[:80]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def per_size(rows: list[dict[str, Any]], sizes: list[tuple[int, ...]]) -> str:
    """One Markdown line per size: scenarios, clean, requests, finished, dropped, resampled,
    horizons, the largest mu/rho and the time summed over the rows (screening + check).

    Parameters
    ----------
    rows
        Rows of :func:`one`.
    sizes
        The (N, M) pairs, in order.
    """
    lines = [
        "| N | M | scenarios | clean | requests | finished | dropped by the screening "
        "| resampled | horizon (s) | max mu/rho | time summed (s) |",
        "|" + " --- |" * 11,
    ]
    for n, m in sizes:
        mine = [r for r in rows if (r["N"], r["M"]) == (n, m)]
        ok = [r for r in mine if "error" not in r]
        if not mine:
            continue
        hs = [r["horizon"] for r in ok]
        t = sum(r.get("generate_s", 0.0) + r.get("check_s", 0.0) for r in mine)
        cells = [
            n,
            m,
            len(mine),
            sum(map(is_clean, mine)),
            sum(r["requests"] for r in ok),
            sum(r["finished"] for r in ok),
            sum(r.get("dropped") or 0 for r in ok),
            sum(r.get("candidates", 1) > 1 for r in mine),
            f"{min(hs):.0f}-{max(hs):.0f}" if hs else "",
            max((r["max_mu_over_rho"] for r in ok), default=""),
            f"{t:.0f}",
        ]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines)


def _key(row: dict[str, Any]) -> tuple[int, int, int]:
    return (int(row["N"]), int(row["M"]), int(row["seed"]))


def main(argv: list[str] | None = None) -> int:
    """Run the sweep (module docstring); exit 1 unless every row is clean.

    Parameters
    ----------
    argv
        Command-line arguments (default ``sys.argv[1:]``).
    """
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8, help="seeds per size (1..S)")
    ap.add_argument("--first-seed", type=int, default=1, help="first seed (default 1)")
    ap.add_argument("--sizes", default="4x15,8x30,16x30,16x60", help="NxM,NxM,...")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    ap.add_argument("--resume", action="store_true", help="skip rows the JSON already has")
    ap.add_argument(
        "--markdown", action="store_true", help="print the table as Markdown (for the docs)"
    )
    ap.add_argument(
        "--render", action="store_true", help="run nothing: the tables of the JSON's rows"
    )
    args = ap.parse_args(argv)
    sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes.split(",")]
    held: dict[tuple[int, int, int], dict[str, Any]] = {}
    if args.json is not None and args.json.exists():
        held = {_key(r): r for r in json.loads(args.json.read_text())}
    rows: list[dict[str, Any]] = []
    wall: dict[tuple[int, int], float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n, m in sizes:
            t0 = time.perf_counter()
            seeds = range(args.first_seed, args.first_seed + args.seeds)
            if args.render:
                seeds = range(0)
                rows += [r for k, r in sorted(held.items()) if k[:2] == (n, m)]
            for seed in seeds:
                if args.resume and (n, m, seed) in held:
                    rows.append(held[(n, m, seed)])
                    continue
                row = one(n, m, seed, Path(tmp))
                rows.append(row)
                print(json.dumps(row), file=sys.stderr, flush=True)
                if args.json is not None:
                    held[_key(row)] = row
                    merged = [held[k] for k in sorted(held)]
                    atomic_write_text(args.json, json.dumps(merged, indent=1) + "\n")
            wall[(n, m)] = time.perf_counter() - t0
    table = Table(title="generated scenarios, screened by simulation")
    cols = ["N", "M", "seed", "requests", "finished", "horizon", "max_mu_over_rho"]
    cols += ["violations", "candidates", "dropped", "simulations", "generate_s", "check_s"]
    for c in cols:
        table.add_column(c, justify="right")
    for r in rows:
        cells = [str(r.get(c, "")) for c in cols]
        if "error" in r:
            cells[3] = "error: " + r["error"][:60]
        table.add_row(*cells)
    if args.markdown:
        print(markdown(rows, cols))
    else:
        Console(width=160).print(table)
    if args.markdown:
        print()
        print(per_size(rows, sizes))
    for n, m in sizes:
        mine = [r for r in rows if (r["N"], r["M"]) == (n, m)]
        gen = sum(r.get("generate_s", 0.0) + r.get("check_s", 0.0) for r in mine)
        print(
            f"{n}x{m}: {sum(map(is_clean, mine))} of {len(mine)} clean; "
            f"wall {wall[(n, m)]:.0f} s this invocation, {gen:.0f} s summed over the rows"
        )
    clean = [r for r in rows if is_clean(r)]
    print(f"{len(clean)} of {len(rows)} scenarios clean: every request finished, funnels held")
    return 0 if len(clean) == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
