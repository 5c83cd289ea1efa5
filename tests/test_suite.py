"""The suite's own structure: test modules share code through conftest.py and helper
modules, never by importing another test module (which would collect its tests twice and
tie one module's edits to another's)."""

from __future__ import annotations

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def _imported_modules(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.rsplit(".", 1)[-1])
        elif isinstance(node, ast.Import):
            names.update(alias.name.rsplit(".", 1)[-1] for alias in node.names)
    return names


def test_no_test_module_imports_another():
    offenders = {
        path.relative_to(TESTS).as_posix(): sorted(
            m for m in _imported_modules(path) if m.startswith("test_")
        )
        for path in sorted(TESTS.rglob("test_*.py"))
    }
    assert {p: ms for p, ms in offenders.items() if ms} == {}


def test_the_xdist_groups_name_modules_that_exist():
    """A process module renamed without its group would spread its runs over the workers
    (paced robots beside a lockstep launch, and their listeners' ports beside its
    connections)."""
    from .conftest import PROCESS_MODULES, SHARED_FIXTURE_MODULES

    modules = {path.name for path in TESTS.glob("test_*.py")}
    named = {*PROCESS_MODULES, *SHARED_FIXTURE_MODULES}
    assert named - modules == set()
