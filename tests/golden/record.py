"""Golden run files: the byte-level proof that a refactor changed no behaviour.

``python tests/golden/record.py --check`` runs every golden case and compares the
SHA-256 of ``trajectory.csv``, ``events.jsonl``, ``formation.csv`` and ``summary.json``
with ``tests/golden/hashes.json``; ``--update`` rewrites that file. Regenerate the hashes
only on purpose, when a change is meant to alter what a run records, and say so in the
commit message.

The cases are the paper's case study, ``scenarios/repeat_requests.toml`` and five
``mascot generate --agents 8 --regions 30 --seed 1..5`` scenarios (copied here, so that a
change to the generator does not move them), in process; and the case study under
``mascot launch --clock lockstep`` (``--with-launch``), which must give the same bytes.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
HASHES = HERE / "hashes.json"
FILES = ("trajectory.csv", "events.jsonl", "formation.csv", "summary.json")

CASES: dict[str, Path] = {
    "case_study": ROOT / "scenarios" / "paper_case_study.toml",
    "repeat_requests": ROOT / "scenarios" / "repeat_requests.toml",
    **{f"gen_s{s}": HERE / "scenarios" / f"gen_s{s}.toml" for s in range(1, 6)},
}
#: Distributed cases: (name, in-process case whose hashes they must equal).
LAUNCH_CASES = {"case_study_launch": "case_study"}

# Fields of summary.json that depend on the wall clock or the machine, not on behaviour.
TIMING_KEYS = ("runtime",)


def _digest(path: Path) -> str:
    data = path.read_bytes()
    if path.name == "summary.json":
        obj = json.loads(data)
        for key in TIMING_KEYS:
            obj.pop(key, None)
        data = json.dumps(obj, sort_keys=True).encode()
    return hashlib.sha256(data).hexdigest()


def digests(run_dir: Path) -> dict[str, str]:
    """SHA-256 of each recorded file of a run directory."""
    return {name: _digest(run_dir / name) for name in FILES}


def run_case(name: str, out: Path, *, launch: bool = False) -> dict[str, str]:
    """Simulate (or launch) one case into ``out`` and return its digests."""
    scenario = CASES[LAUNCH_CASES[name]] if launch else CASES[name]
    verb = "launch" if launch else "run"
    cmd = [str(Path(sys.executable).parent / "mascot"), verb, str(scenario), "--out", str(out)]
    cmd.append("--no-figures")
    if launch:
        cmd += ["--clock", "lockstep"]
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
    return digests(out)


def record(with_launch: bool) -> dict[str, dict[str, str]]:
    """Digests of every case (and the launch cases when asked)."""
    got: dict[str, dict[str, str]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in CASES:
            got[name] = run_case(name, Path(tmp) / name)
        if with_launch:
            for name in LAUNCH_CASES:
                got[name] = run_case(name, Path(tmp) / name, launch=True)
    return got


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="compare with hashes.json")
    mode.add_argument("--update", action="store_true", help="rewrite hashes.json")
    ap.add_argument("--with-launch", action="store_true", help="also the lockstep launch")
    args = ap.parse_args(argv)
    got = record(args.with_launch)
    if args.update:
        HASHES.write_text(json.dumps(got, indent=2, sort_keys=True) + "\n")
        print(f"wrote {HASHES}")
        return 0
    want = json.loads(HASHES.read_text())
    bad = [
        f"{case}/{f}"
        for case, files in got.items()
        for f, h in files.items()
        if want.get(case, {}).get(f) != h
    ]
    # A lockstep launch records the same run; its summary adds `runtime` (dropped from
    # the digest) and has no `verdict` (launch does not judge), so it has its own hash.
    for case, other in LAUNCH_CASES.items():
        for f in FILES[:3]:
            if case in got and got[case][f] != got[other][f]:
                bad.append(f"{case}/{f} differs from {other}")
    print("golden: " + ("identical" if not bad else "DIFFER: " + ", ".join(bad)))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
