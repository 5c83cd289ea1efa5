"""Who may import whom (docs/ARCHITECTURE.md): the core never imports the shells.

The core is every module of ``mascot`` outside ``cli``, ``sim``, ``runtime``, ``viz``,
``bench``, ``campaign`` and the flat API (the package ``__init__``, ``api``, ``frames``);
it must not import ``mascot.cli``, ``mascot.sim``, ``mascot.runtime`` or ``mascot.viz`` (at
module level or inside a function). Imports are read with :mod:`ast`.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "mascot"
SHELLS = ("cli", "sim", "runtime", "viz", "bench", "campaign")
#: The flat library API (docs/library.md) is a facade over core and shells alike: the
#: package ``__init__`` (lazy names), ``api`` and ``frames`` sit on top, like the shells
#: (and ``python -m mascot`` is the command line).
FACADE = ("mascot", "mascot.__main__", "mascot.api", "mascot.frames")
FORBIDDEN = ("mascot.cli", "mascot.sim", "mascot.runtime", "mascot.viz")


def module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(path: Path) -> set[str]:
    """Absolute names of the modules ``path`` imports (relative imports resolved)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


def core_modules() -> list[Path]:
    return [
        p
        for p in sorted(SRC.rglob("*.py"))
        if module_name(p).split(".")[1:2] not in ([s] for s in SHELLS)
        and module_name(p) not in FACADE
    ]


def test_the_core_is_found():
    names = {module_name(p) for p in core_modules()}
    assert {"mascot.agent", "mascot.agent.protocol", "mascot.control.hybrid"} <= names
    assert not any(n.startswith(("mascot.sim", "mascot.runtime")) for n in names)


@pytest.mark.parametrize("path", core_modules(), ids=module_name)
def test_core_never_imports_a_shell(path):
    bad = sorted(
        m for m in imported(path) if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)
    )
    assert not bad, f"{module_name(path)} imports {bad}"


def test_the_checker_sees_relative_imports(tmp_path):
    pkg = SRC / "control" / "hybrid.py"
    assert "mascot.control.formation" in imported(pkg)
    assert "mascot.errors" in imported(pkg)
