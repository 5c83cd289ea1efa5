"""Spot itself, for the modules of :mod:`mascot.spot_adapter`: importing it, parsing a
formula (one-line errors), naming propositions as atoms, and the BDDs of the one-hot
letters (Section III-A: at most one region at a time) over an automaton's variables.

The names here are the package's own: none is part of its public API, and no Spot object
leaves the package.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Mapping, Sequence
from types import ModuleType
from typing import Any, Literal

from ..errors import FormulaError, SpotUnavailableError
from . import cache

__all__ = ["SPOT_INSTALL_HINT", "Verdict", "require_spot"]


SPOT_INSTALL_HINT = (
    "mascot needs Spot's Python bindings ('import spot' failed). On x86-64 Linux "
    "'pip install spottl' provides them (mascot's install does this). On macOS and aarch64 "
    "Linux (Jetson, Raspberry Pi) install Spot from conda-forge into a conda environment, "
    "'conda create -n mascot -c conda-forge python=3.12 spot', then mascot into it with pip; "
    "where conda-forge has no build, build Spot from source (README, Requirements)."
)

Verdict = Literal["satisfied", "violated", "pending"]


@functools.cache
def require_spot() -> ModuleType:
    """Import Spot, or raise :class:`SpotUnavailableError` with installation advice."""
    try:
        import spot  # noqa: PLC0415
    except ImportError as err:  # pragma: no cover - exercised by a subprocess test
        raise SpotUnavailableError(f"{SPOT_INSTALL_HINT} ({err})") from err
    return spot


def _buddy() -> ModuleType:
    require_spot()
    import buddy  # noqa: PLC0415  (ships with Spot)

    return buddy


_CARET = re.compile(r"^\s*\^+\s*$")


def _one_line(message: str) -> str:
    """Spot's parse errors are multi-line with carets; keep the reasons on one line."""
    reasons: list[str] = []
    column = None
    for line in message.splitlines():
        if line.startswith(">>>") or not line.strip():
            continue
        if _CARET.match(line):
            if column is None:
                column = line.index("^") - 3
            continue
        if line.strip() not in reasons:
            reasons.append(line.strip())
    text = "; ".join(reasons) or message.strip()
    return f"{text} (column {column})" if column is not None else text


def _parse(text: str) -> Any:
    # A new formula object per call, never cached: spot.translate(f) replaces f in place
    # by its simplified form, so a shared object would read back rewritten.
    spot = require_spot()
    try:
        return spot.formula(text)
    except SyntaxError as err:
        raise FormulaError(f"Spot cannot parse '{text}': {_one_line(str(err))}") from None


def _ap_names(f: Any) -> list[str]:
    """The names of the atomic propositions of a Spot formula (unquoted), sorted."""
    spot = require_spot()
    return sorted(p.ap_name() for p in spot.atomic_prop_collect(f))


# ------------------------------------------------------------------ propositions


_TOKEN = re.compile(r'"[^"]*"|[A-Za-z_][A-Za-z0-9_]*')


@functools.cache
def _needs_quotes(name: str) -> bool:
    """True when Spot does not read the bare ``name`` as the proposition ``name``.

    ``Ftrue`` reads as ``F true``, ``FR2`` as ``F R2``, ``GR3`` as ``G R3``: Spot splits an
    identifier that starts with an operator letter when the rest is an atom. Spot's
    answer is kept in :mod:`.cache`.
    """
    hit = cache.get_fact("needs_quotes", name, bool)
    if hit is not None:
        return bool(hit)
    spot = require_spot()
    try:
        f = spot.formula(name)
        quoted = not (f.is_literal() and f._is(spot.op_ap) and f.ap_name() == name)
    except SyntaxError:
        quoted = True
    cache.put_fact("needs_quotes", name, quoted)
    return quoted


def _atom(name: str) -> str:
    """``name`` as Spot syntax for the proposition ``name`` (quoted only where needed)."""
    return f'"{name}"' if _needs_quotes(name) else name


# ------------------------------------------------------------------ one-hot letters


def _minterm(var: Mapping[str, int], on: str | None) -> Any:
    """The BDD of the one-hot letter "only ``on`` true" (``None``: none true) over ``var``.

    ``var`` maps proposition names to BDD variable numbers; a name outside ``var`` reads
    as "none true" (a region the formula does not mention).
    """
    buddy = _buddy()
    m = buddy.bddtrue
    for p, v in var.items():
        m = m & (buddy.bdd_ithvar(v) if p == on else buddy.bdd_nithvar(v))
    return m


def _aut_vars(aut: Any, rename: Mapping[str, str] | None = None) -> dict[str, int]:
    """Proposition name (after ``rename``) -> BDD variable of an automaton, in ``ap()`` order."""
    bdict = aut.get_dict()
    ren = rename or {}
    return {ren.get(p.ap_name(), p.ap_name()): bdict.varnum(p) for p in aut.ap()}


def _successor_table(aut: Any, props: Sequence[str], var: Mapping[str, int]) -> Any:
    """``succ[q][c]``: sorted successors of state ``q`` under column ``c`` of ``props``.

    Column 0 is "no proposition", column ``i + 1`` "only ``props[i]``" (the one-hot letters
    of Section III-A, :mod:`mascot.automaton`).
    """
    buddy = _buddy()
    minterms = [_minterm(var, None), *(_minterm(var, p) for p in props)]
    rows: list[list[set[int]]] = [[set() for _ in minterms] for _ in range(aut.num_states())]
    # A letter is a full minterm over the automaton's propositions, so it meets a guard
    # iff it implies it: one BuDDy call per (edge, letter), no BDD built. aut.edges() is
    # one pass over the edge store, several times cheaper than aut.out(s) per state.
    implies = buddy.bdd_implies
    for e in aut.edges():
        cond, row, dst = e.cond, rows[e.src], e.dst
        for col, m in enumerate(minterms):
            if implies(m, cond):
                row[col].add(dst)
    return tuple(tuple(tuple(sorted(t)) for t in row) for row in rows)


def _letter(label: str | None, props: Sequence[str]) -> str:
    """A one-hot letter as a Spot Boolean formula over ``props``."""
    if not props:
        return "1"
    return " & ".join(_atom(p) if p == label else f"!{_atom(p)}" for p in props)
