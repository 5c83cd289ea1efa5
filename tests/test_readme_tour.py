"""The README's "A short tour" runs command by command as written, in a fresh directory."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT

pytestmark = pytest.mark.slow


def tour_commands(readme: Path = ROOT / "README.md") -> list[list[str]]:
    """The commands of the README's first code block under "## A short tour"."""
    text = readme.read_text(encoding="utf-8")
    section = text.split("## A short tour", 1)[1]
    block = section.split("```", 2)[1]
    commands = []
    for line in block.splitlines():
        line = line.split(" #", 1)[0].strip()
        if line:
            commands.append(shlex.split(line))
    return commands


def test_the_tour_is_found():
    cmds = tour_commands()
    assert len(cmds) >= 8
    assert all(c[0] == "mascot" for c in cmds)
    assert {c[1] for c in cmds} >= {"plan", "run", "verify", "figures", "generate", "launch"}


def test_the_readme_tour_runs_as_written(tmp_path):
    (tmp_path / "scenarios").mkdir()
    for f in (ROOT / "scenarios").glob("*.toml"):
        shutil.copyfile(f.resolve(), tmp_path / "scenarios" / f.name)
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    for cmd in tour_commands():
        res = subprocess.run(
            cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
        )
        assert res.returncode == 0, f"{shlex.join(cmd)}: {res.stderr[-2000:]}"
        assert "Traceback" not in res.stderr, shlex.join(cmd)
    assert (tmp_path / "run" / "summary.json").is_file()
    assert (tmp_path / "run" / "figures" / "snapshots.png").is_file()
    assert (tmp_path / "dist" / "summary.json").is_file()
    assert (tmp_path / "s.toml").is_file()
