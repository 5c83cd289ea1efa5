"""An installed wheel works outside the repository: ``mascot bench plan`` finds its
instances, ``mascot demo`` its case study (package data, :mod:`mascot.data`).

The wheel is built from this checkout and installed without dependencies into a fresh
virtual environment; that environment sees this one's third-party packages (numpy, Spot,
pydantic...) through a path file, but not this checkout's sources.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from .conftest import ROOT

pytestmark = pytest.mark.slow


def _run(cmd: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A fresh venv with the wheel of this checkout installed; returns its bin directory."""
    tmp = tmp_path_factory.mktemp("wheel")
    built = _run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "-w",
            str(tmp / "dist"),
            str(ROOT),
        ],
        cwd=tmp,
    )
    assert built.returncode == 0, built.stderr[-2000:]
    (wheel,) = (tmp / "dist").glob("mascot-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for packaged in (
        "mascot/data/paper_case_study.toml",
        "mascot/data/paper_timeline.toml",
        "mascot/data/bench/planning_instances.json",
        "mascot/data/bench/baseline.json",
        "mascot/cli/registry.py",
    ):
        assert packaged in names, packaged
    venv = tmp / "venv"
    assert _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=tmp).returncode == 0
    site = Path(sysconfig.get_path("purelib", vars={"base": str(venv), "platbase": str(venv)}))
    # third-party packages of this environment (a plain path line: its .pth files, among
    # them this checkout's editable install, are not read)
    (site / "deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    inst = _run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(venv / "bin" / "python"),
            "install",
            "--no-deps",
            "--no-index",
            str(wheel),
        ],
        cwd=tmp,
    )
    if inst.returncode != 0 and "--python" in inst.stderr:  # pip older than 22.3
        inst = _run(
            [
                sys.executable,
                "-m",
                "pip",
                "install",
                "--no-deps",
                "--no-index",
                "--target",
                str(site),
                str(wheel),
            ],
            cwd=tmp,
        )
    assert inst.returncode == 0, inst.stderr[-2000:]
    return venv / "bin"


def test_installed_wheel_imports_from_itself(installed, tmp_path):
    res = _run(
        [str(installed / "python"), "-c", "import mascot; print(mascot.__file__)"], cwd=tmp_path
    )
    assert res.returncode == 0, res.stderr
    assert str(ROOT) not in res.stdout and "site-packages" in res.stdout


def test_bench_plan_works_from_an_installed_wheel(installed, tmp_path):
    res = _run([str(installed / "mascot"), "bench", "plan", "--runs", "1", "--json"], cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    rows = json.loads(res.stdout)["instances"]
    assert len(rows) == 30
    assert {r["name"] for r in rows} >= {"paper_A1_M7", "scaleM_A4_M100"}


def test_version_and_plan_of_the_packaged_case_study(installed, tmp_path):
    res = _run([str(installed / "mascot"), "--version"], cwd=tmp_path)
    assert res.returncode == 0 and res.stdout.startswith("mascot ")
    prog = "from mascot import data; print(data.CASE_STUDY)"
    case = _run([str(installed / "python"), "-c", prog], cwd=tmp_path).stdout.strip()
    res = _run([str(installed / "mascot"), "plan", case, "--json"], cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert len(json.loads(res.stdout)["agents"]) == 4
