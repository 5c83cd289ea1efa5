"""The README's "A short tour" runs command by command as written, in a fresh directory.

The tour's commands fall into chains: a command that reads what an earlier one wrote (its
``--out``) runs after it, in the same directory; a command that reads nothing an earlier
one wrote starts a chain of its own. Each chain is one test, so that a parallel run
(``make test``) spreads them over its workers; the launch chain runs with the other process
tests (tests/conftest.py).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT

Command = list[str]

NO_ANIMATION = """\
# The README tour's processes draw every figure but the animation: animating the case
# study three times (run, figures, launch) is most of the tour's time, and the animation
# has tests of its own (tests/test_viz.py). Imported by site at start-up (PYTHONPATH).
import importlib.abc
import importlib.machinery
import sys


class _NoAnimation(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name != "mascot.viz.render":
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        run = spec.loader.exec_module

        def exec_module(module):
            run(module)
            module.animate = lambda *args, **kwargs: []

        spec.loader.exec_module = exec_module
        return spec


sys.meta_path.insert(0, _NoAnimation())
"""
"""``sitecustomize.py`` of the tour's processes: ``mascot.viz.render`` without the
animation (``render_all`` writes every other figure as usual)."""

EXPECTED = {
    "run": ("summary.json", "figures/snapshots.png"),
    "dist": ("summary.json",),
    "field": ("summary.json", "heard/robot-1.jsonl", "journal/robot-1.jsonl"),
    "s.toml": (),
}
"""What the tour must leave behind: each ``--out`` and the files inside it."""


ACTIVATE = ["source", ".venv/bin/activate"]
"""The tour's first line: the shell finds ``mascot`` in ``.venv/bin`` after it."""


def tour_lines(readme: Path = ROOT / "README.md") -> list[Command]:
    """Every line of the README's first code block under "## A short tour"."""
    text = readme.read_text(encoding="utf-8")
    section = text.split("## A short tour", 1)[1]
    block = section.split("```", 2)[1]
    lines = []
    for line in block.splitlines():
        line = line.split(" #", 1)[0].strip()
        if line:
            lines.append(shlex.split(line))
    return lines


def tour_commands(readme: Path = ROOT / "README.md") -> list[Command]:
    """The tour's ``mascot`` commands (every line after the activation)."""
    return [line for line in tour_lines(readme) if line != ACTIVATE]


def _out(cmd: Command) -> str | None:
    return cmd[cmd.index("--out") + 1] if "--out" in cmd else None


def tour_chains(commands: list[Command]) -> list[list[Command]]:
    """``commands`` in chains, each in the tour's order: a command whose arguments name
    what an earlier command wrote (its ``--out``) joins that command's chain."""
    chains: list[list[Command]] = []
    writer: dict[str, list[Command]] = {}
    for cmd in commands:
        read = next((writer[a] for a in cmd[1:] if a in writer), None)
        chain = read if read is not None else []
        if read is None:
            chains.append(chain)
        chain.append(cmd)
        if (out := _out(cmd)) is not None:
            writer[out] = chain
    return chains


CHAINS = tour_chains(tour_commands())


def _chain_id(chain: list[Command]) -> str:
    return "-".join(part for c in chain for part in c[1:2])


def test_the_tour_is_found():
    assert tour_lines()[0] == ACTIVATE, "the tour must start by activating .venv"
    assert tour_lines().count(ACTIVATE) == 1
    cmds = tour_commands()
    assert len(cmds) >= 8
    assert all(c[0] == "mascot" for c in cmds)
    assert {c[1] for c in cmds} >= {"plan", "run", "verify", "figures", "generate", "launch"}


def test_the_chains_are_the_tour_in_its_order():
    cmds = tour_commands()
    assert sorted(map(shlex.join, (c for ch in CHAINS for c in ch))) == sorted(
        map(shlex.join, cmds)
    )
    for chain in CHAINS:
        positions = [cmds.index(c) for c in chain]
        assert positions == sorted(positions)
    by_first = {shlex.join(ch[0]): ch for ch in CHAINS}
    run = by_first["mascot run scenarios/paper_case_study.toml --out run"]
    assert [c[1] for c in run] == ["run", "verify", "figures"]
    gen = next(ch for ch in CHAINS if ch[0][1] == "generate")
    assert gen[1:] == [["mascot", "plan", "s.toml"]]
    # every output the tour must leave behind is written by some chain
    assert set(EXPECTED) <= {_out(c) for c in cmds}


def test_chains_of_a_made_up_tour():
    tour = [
        ["mascot", "run", "a.toml", "--out", "r"],
        ["mascot", "plan", "a.toml"],
        ["mascot", "verify", "r"],
        ["mascot", "generate", "--out", "g.toml"],
        ["mascot", "run", "g.toml", "--out", "r2"],
        ["mascot", "figures", "r2"],
    ]
    assert tour_chains(tour) == [[tour[0], tour[2]], [tour[1]], [tour[3], tour[4], tour[5]]]


def unactivated_env(root: Path) -> dict[str, str]:
    """The environment of a shell in which nothing is activated, at ``root``.

    The running environment's bin directory is left off ``PATH`` (and ``VIRTUAL_ENV``
    unset), so ``mascot`` is found only once the tour's first line activates ``.venv``:
    at ``root`` a link to the environment running the tests, as ``make`` made it.
    """
    bin_dir = Path(sys.executable).parent
    (root / ".venv").symlink_to(Path(sys.prefix), target_is_directory=True)
    env = {k: v for k, v in os.environ.items() if k != "VIRTUAL_ENV"}
    env["PATH"] = os.pathsep.join(
        p for p in os.environ["PATH"].split(os.pathsep) if p and Path(p) != bin_dir
    )
    return env


def test_mascot_is_found_only_after_the_activation(tmp_path):
    env = unactivated_env(tmp_path)
    assert shutil.which("mascot", path=env["PATH"]) is None
    found = subprocess.run(
        ["bash", "-c", f"{shlex.join(ACTIVATE)} && command -v mascot"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    assert Path(found.stdout.strip()).name == "mascot"


@pytest.mark.slow
@pytest.mark.parametrize("chain", CHAINS, ids=_chain_id)
def test_the_readme_tour_runs_as_written(tmp_path, chain):
    (tmp_path / "scenarios").mkdir()
    for f in (ROOT / "scenarios").glob("*.toml"):
        shutil.copyfile(f.resolve(), tmp_path / "scenarios" / f.name)
    site = tmp_path / ".site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(NO_ANIMATION)
    env = unactivated_env(tmp_path)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(site), os.environ.get("PYTHONPATH")) if p)
    for cmd in chain:
        script = f"{shlex.join(ACTIVATE)} && {shlex.join(cmd)}"
        res = subprocess.run(
            ["bash", "-c", script],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        # stdout too: a verdict's violations are printed there, warnings on stderr
        assert res.returncode == 0, f"{shlex.join(cmd)}: {res.stdout[-2000:]}\n{res.stderr[-2000:]}"
        assert "Traceback" not in res.stderr, shlex.join(cmd)
    assert not list(tmp_path.glob("*/figures/animation.*")), "the animation was drawn"
    for cmd in chain:
        out = _out(cmd)
        if out in EXPECTED:
            assert (tmp_path / out).exists(), out
            for name in EXPECTED[out]:
                assert (tmp_path / out / name).is_file(), f"{out}/{name}"


def test_the_readme_shows_what_mascot_plan_prints():
    """The README's `mascot plan` block is the command's output, planning times aside."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("`mascot plan` prints, for the case study", 1)[1].split("```", 2)[1]
    res = subprocess.run(
        [sys.executable, "-m", "mascot", "plan", "scenarios/paper_case_study.toml"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )

    def rows(s: str) -> list[str]:
        # the last column is the planning time, which varies with the machine
        return [re.sub(r" +\d+\.\d ms", " ms", line.rstrip()) for line in s.strip().splitlines()]

    printed = rows(res.stdout)
    assert rows(block) == printed[: len(rows(block))]
    assert any("tau_1 = R2 R5 R6 (R3 R6)^w" in line for line in printed)
