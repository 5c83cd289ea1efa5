"""Every public name of mascot.control is documented, numpy style, and cites the paper."""

from __future__ import annotations

import importlib
import inspect
import re

import pytest

import mascot.control as control

MODULES = [
    "navigation",
    "formation",
    "safety",
    "hybrid",
    "sampled",
    "leader",
    "robots",
]


@pytest.mark.parametrize("name", control.__all__)
def test_public_names_are_documented(name):
    obj = getattr(control, name)
    if not (inspect.isfunction(obj) or inspect.isclass(obj)):
        return
    doc = inspect.getdoc(obj)
    assert doc and len(doc) > 40, f"{name} lacks a docstring"
    if inspect.isfunction(obj):
        params = [p for p in inspect.signature(obj).parameters if p not in ("self",)]
        if len(params) > 2:
            assert "Parameters\n----------" in doc, f"{name}: no numpy-style Parameters section"


@pytest.mark.parametrize("mod", MODULES)
def test_modules_cite_the_paper_and_stay_small(mod):
    m = importlib.import_module(f"mascot.control.{mod}")
    assert re.search(r"Eq\. \(\d+\)|Figure 2|Section IV", m.__doc__ or "")
    assert "Public API" in (m.__doc__ or "")
    assert len(inspect.getsource(m).splitlines()) < 1000
    for name in m.__all__:
        assert name in control.__all__ or name.isupper() or name in ("HybridEvent",)


def test_library_uses_numpy_and_the_standard_library_only():
    allowed = {
        "numpy",
        "mascot",
        "__future__",
        "math",
        "enum",
        "dataclasses",
        "typing",
        "collections",
    }
    for mod in MODULES:
        src = inspect.getsource(importlib.import_module(f"mascot.control.{mod}"))
        for line in src.splitlines():
            mm = re.match(r"\s*(?:from|import)\s+([\w.]+)", line)
            if mm and not mm.group(1).startswith("."):
                assert mm.group(1).split(".")[0] in allowed, f"{mod}: {line.strip()}"


def _type_checking_block(module):
    import ast

    tree = ast.parse(inspect.getsource(module))
    return next(
        n
        for n in tree.body
        if isinstance(n, ast.If) and getattr(n.test, "id", "") == "TYPE_CHECKING"
    )


def _type_checking_aliases_reexport(module) -> bool:
    import ast

    return all(
        alias.asname == alias.name
        for node in _type_checking_block(module).body
        if isinstance(node, ast.ImportFrom)
        for alias in node.names
    )


def _type_checking_imports(module) -> dict[str, str]:
    """Name -> submodule of the ``from .x import ...`` lines under ``if TYPE_CHECKING:``
    of a package's ``__init__`` (what type checkers see of its lazy names)."""
    import ast

    block = _type_checking_block(module)
    return {
        alias.asname or alias.name: str(node.module)
        for node in block.body
        if isinstance(node, ast.ImportFrom) and node.level == 1
        for alias in node.names
    }


@pytest.mark.parametrize("package", ["mascot", "mascot.control", "mascot.sim", "mascot.runtime"])
def test_a_lazy_package_names_its_public_names_once(package):
    """A lazy package writes its names in its table ``_LAZY`` (and the root package its
    eager ones in ``_EAGER``), from which ``__all__`` and ``dir()`` follow; its
    ``TYPE_CHECKING`` imports, which type checkers read, say the same, in the ``X as X``
    form that re-exports ``X``."""
    m = importlib.import_module(package)
    eager = tuple(getattr(m, "_EAGER", ()))
    assert m.__all__ == [*eager, *m._LAZY]
    assert _type_checking_imports(m) == m._LAZY
    assert _type_checking_aliases_reexport(m)
    assert set(m.__all__) <= set(dir(m))
    for name in eager:
        assert name == "__version__" or name in vars(m), name  # imported eagerly
