"""Who may import whom (docs/ARCHITECTURE.md, "Layers"): one order, the shells included.

:data:`LAYERS` lists mascot's parts bottom-up: the core first (the foundation, geometry
and automata, Spot, planning and control, the scenario, the agent, the run files, what
reads them), then the shells in their order (``viz`` < ``sim`` < ``runtime``, ``bench`` <
``campaign`` < ``cli``) and the facade on top (the flat API and the ``__main__`` entry
points). Three rules are checked, on imports read with :mod:`ast` (relative imports resolved):

* every module of ``src/mascot`` has a layer;
* no arrow from a lower layer to a higher one. Every import counts here: at module level,
  inside a function (a deferred import is still a dependency; it only moves its cost), and
  under ``TYPE_CHECKING`` (a type named in a signature is a dependency too);
* no circle between modules through module-level imports (those that run when a module
  is imported, so a circle among them is an import order that works by accident).
  Imports inside functions and under ``TYPE_CHECKING`` do not run at import time and are
  left out of this rule; the order above still holds for them.

Modules of one layer may import each other (the circle rule still applies). A part is
named by the first component under ``mascot`` (``control``), or by a longer dotted prefix
(``scenario.checks``) where a package's modules stand at different levels: the longest
name that matches a module decides its layer.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "mascot"

#: mascot's parts, bottom-up; a part may import only parts of its own layer or below.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("foundation", ("errors", "epsilons", "defaults", "safe_input", "_lazy", "data")),
    ("geometry and automata", ("workspace", "automaton")),
    ("Spot", ("spot_adapter",)),
    ("planning and control", ("planning", "control")),
    # the scenario's semantic checks call the controller: the scenario stands above it
    ("scenario", ("scenario",)),
    ("agent", ("agent",)),
    ("run files", ("run",)),
    ("readers and generators", ("verify", "export", "generate")),
    # shells: figures; the in-process world (it draws figures); the distributed runtime
    # (it reuses the world) and the benchmarks (they simulate); the command line
    ("shell: figures", ("viz",)),
    ("shell: simulator", ("sim",)),
    ("shell: runtime and benchmarks", ("runtime", "field", "bench")),
    # experiment campaigns: run many cases through the simulator, draw their report
    ("shell: campaigns", ("campaign",)),
    ("shell: command line", ("cli",)),
    # the flat library API over core and shells alike, and `python -m ...` entry points
    ("facade", ("api", "__main__", "*.__main__", "mascot")),
)

#: Arrows from a lower layer to a higher one that are known and being removed. Each
#: names the importing module, the imported module or package (its modules included) and
#: the issue that removes it.
KNOWN_UPWARD: dict[tuple[str, str], str] = {}

#: What every module may name in the root package ``mascot`` without an arrow to the
#: facade: its metadata (importing any module of mascot runs the root ``__init__`` first,
#: and its module-level body imports only the foundation; see
#: :func:`test_the_root_package_imports_only_the_foundation`).
ROOT_METADATA = frozenset({"__version__"})


def module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES: dict[str, Path] = {module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _resolve(name: str) -> str | None:
    """The module of mascot that ``name`` (a module, or a module's attribute) is in."""
    while name not in MODULES:
        if "." not in name:
            return None
        name = name.rsplit(".", 1)[0]
    return name


def _is_type_checking(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def imports(path: Path, *, module_level_only: bool = False) -> Iterator[tuple[str, str]]:
    """``(module, what)`` for each thing ``path`` imports from mascot: the module of mascot
    it lands in, and the imported name (relative imports resolved; ``from X import a``
    lands in ``X.a`` when that is a module, else in ``X``).

    Parameters
    ----------
    path
        A source file of mascot.
    module_level_only
        Only the imports that run when the module is imported: not those inside a
        function, nor those under ``if TYPE_CHECKING``.
    """
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]

    def walk(node: ast.AST) -> Iterator[ast.AST]:
        for child in ast.iter_child_nodes(node):
            deferred = isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if module_level_only and (deferred or _is_type_checking(child)):
                continue
            yield child
            yield from walk(child)

    for node in walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            for a in node.names:
                if (m := _resolve(a.name)) is not None:
                    yield m, a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for a in node.names:
                full = f"{mod}.{a.name}"
                if full in MODULES:
                    yield full, full
                elif (m := _resolve(mod)) is not None:
                    yield m, full


def layer_of(module: str) -> int:
    """The index in :data:`LAYERS` of ``module``'s part (the longest matching name).

    Raises
    ------
    KeyError
        No part of :data:`LAYERS` names it.
    """
    if module == "mascot":
        names = ["mascot"]
    elif module.endswith(".__main__"):
        names = ["__main__" if module == "mascot.__main__" else "*.__main__"]
    else:
        parts = module.split(".")[1:]
        names = [".".join(parts[:n]) for n in range(len(parts), 0, -1)]
    for name in names:
        for i, (_, parts_of_layer) in enumerate(LAYERS):
            if name in parts_of_layer:
                return i
    raise KeyError(module)


# ------------------------------------------------------------------------------ tests


def test_every_module_has_a_layer():
    missing = []
    for m in MODULES:
        try:
            layer_of(m)
        except KeyError:
            missing.append(m)
    assert not missing, f"add these to LAYERS: {missing}"


def test_layer_parts_are_named_once():
    names = [n for _, parts in LAYERS for n in parts]
    assert len(names) == len(set(names))


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_arrow_from_a_lower_layer_to_a_higher_one(module):
    mine = layer_of(module)
    bad = set()
    for target, what in imports(MODULES[module]):
        if target == "mascot" and what.rsplit(".", 1)[-1] in ROOT_METADATA:
            continue
        if layer_of(target) > mine and not _known_upward(module, target):
            bad.add(f"{target} ({LAYERS[layer_of(target)][0]})")
    assert not bad, f"{module} ({LAYERS[mine][0]}) imports from above: {sorted(bad)}"


def _known_upward(module: str, target: str) -> bool:
    return any(module == m and (target == t or target.startswith(t + ".")) for m, t in KNOWN_UPWARD)


def test_known_upward_arrows_still_exist():
    """An exception that no longer happens is deleted, so the table says what holds."""
    for (module, target), why in KNOWN_UPWARD.items():
        assert module in MODULES, f"{module} is gone: delete its entry ({why})"
        found = {t for t, _ in imports(MODULES[module])}
        assert any(t == target or t.startswith(target + ".") for t in found), (
            f"{module} no longer imports {target}: delete its entry ({why})"
        )


def _module_graph() -> dict[str, set[str]]:
    return {
        m: {t for t, _ in imports(p, module_level_only=True) if t != m} for m, p in MODULES.items()
    }


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_circle_between_modules():
    assert _circles(_module_graph()) == []


def test_the_circle_finder_finds_circles():
    assert _circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _circles({"a": {"b"}, "b": set()}) == []


def test_the_root_package_imports_only_the_foundation():
    """What every import of mascot runs first: the root ``__init__`` at module level (the
    foundation, and Spot's install hint when Spot is missing)."""
    found = {t for t, _ in imports(MODULES["mascot"], module_level_only=True)}
    allowed = {layer_of("mascot.errors"), layer_of("mascot.spot_adapter")}
    assert found and {layer_of(t) for t in found} <= allowed, found


def test_the_core_is_below_every_shell():
    shells = [i for i, (name, _) in enumerate(LAYERS) if name.startswith("shell")]
    core = [i for i, (name, _) in enumerate(LAYERS) if not name.startswith(("shell", "facade"))]
    assert max(core) < min(shells)
    assert layer_of("mascot.agent.protocol") in core and layer_of("mascot.cli.main") in shells
    assert layer_of("mascot.runtime.__main__") == len(LAYERS) - 1


def test_the_checker_sees_relative_imports():
    found = {t for t, _ in imports(SRC / "control" / "hybrid.py")}
    assert {"mascot.control.formation", "mascot.errors"} <= found
    checks = SRC / "scenario" / "checks.py"
    deferred = {t for t, _ in imports(checks)} - {
        t for t, _ in imports(checks, module_level_only=True)
    }
    assert "mascot.control.sampled" in deferred
