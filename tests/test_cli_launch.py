"""mascot.cli.launch: the exit status of ``mascot launch`` follows the verdict, as
``mascot run``'s does (docs/runtime.md, "Exit statuses").

The launcher is replaced by one that leaves a given run's files in ``--out`` and returns
the world's status, so that the statuses are judged without starting processes (the real
launches are tests/test_runtime_processes.py).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from mascot.cli.main import main
from mascot.run import EVENTS_FILE

from .conftest import CASE_STUDY


def _fake_launcher(monkeypatch: pytest.MonkeyPatch, run_dir: Path | None, status: int) -> None:
    import mascot.runtime.launch as launch

    class FakeLauncher:
        def __init__(self, scenario: Any, opts: Any, **kw: Any) -> None:
            self.out = Path(opts.out)

        def run(self, stop: Any) -> int:
            self.out.mkdir(parents=True, exist_ok=True)
            if run_dir is not None:
                for p in run_dir.iterdir():
                    if p.is_file():
                        shutil.copy(p, self.out / p.name)
            return status

    monkeypatch.setattr(launch, "Launcher", FakeLauncher)


def _violated(src: Path, dst: Path) -> Path:
    """A copy of ``src`` whose events record an agent's task violated (a finding)."""
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("figures"))
    with (dst / EVENTS_FILE).open("a") as fh:
        fh.write(json.dumps({"t": 20.0, "type": "task_violated", "agent": "1", "reason": "x"}))
        fh.write("\n")
    return dst


@pytest.mark.parametrize(
    ("violated", "world", "expected"),
    [(False, 0, 0), (True, 0, 1), (True, 130, 130), (True, 3, 3)],
    ids=["clean", "violations", "interrupted", "world died"],
)
def test_launch_exits_1_when_the_verdict_has_violations(
    violated: bool,
    world: int,
    expected: int,
    case_study_run: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    src = _violated(case_study_run, tmp_path / "src") if violated else case_study_run
    _fake_launcher(monkeypatch, src, world)
    out = tmp_path / "out"
    assert main(["launch", str(CASE_STUDY), "--out", str(out)]) == expected
    if world == 0:
        text = capsys.readouterr().out
        assert ("verify: no violation" in text) != violated, text


def test_launch_json_and_status(
    case_study_run: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    _fake_launcher(monkeypatch, _violated(case_study_run, tmp_path / "src"), 0)
    assert main(["launch", str(CASE_STUDY), "--out", str(tmp_path / "out"), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["status"] == 0 and report["verdict"]["ok"] is False
    assert report["exit_status"] == 1  # what the command exits with


def test_launch_without_files_keeps_the_world_status(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _fake_launcher(monkeypatch, None, 0)
    assert main(["launch", str(CASE_STUDY), "--out", str(tmp_path / "out")]) == 0
