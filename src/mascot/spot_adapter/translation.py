"""LTL to Büchi automata (Section II-A): Spot's ``translate`` in place of the paper's
ltl2ba [20], returned as an :class:`~mascot.automaton.Automaton` successor table over the
one-hot letters, independent of the formulas translated before.
"""

from __future__ import annotations

import itertools
import re
from typing import Any

from ..automaton import Automaton
from ..errors import FormulaError
from . import cache
from ._spot import (
    _ap_names,
    _aut_vars,
    _parse,
    _successor_table,
    require_spot,
)

__all__ = ["translate"]

# ------------------------------------------------------------------ translation


_fresh_counter = itertools.count()


def _fresh_copy(text: str) -> tuple[Any, dict[str, str]]:
    """Parse ``text`` with every proposition renamed to a name never used before.

    Spot hash-conses formulas and orders the operands of ``&`` and ``|`` by creation
    order, so the automaton of a formula (and with it the optimal product run, which can
    depend on the automaton) would otherwise depend on every formula built earlier in
    the process. Fresh names make every subformula new, which reproduces what a fresh
    process builds. Returns the formula and the map from fresh names back.
    """
    spot = require_spot()
    f = _parse(text)
    props = _ap_names(f)
    if not props:
        return f, {}
    n = next(_fresh_counter)
    # Fresh names sort like the originals, and parsing creates them in textual order:
    # the two orders Spot's result depends on, as in a fresh process.
    fresh = {p: f"mascotap{n}x{i:04d}" for i, p in enumerate(props)}
    longest_first = "|".join(map(re.escape, sorted(props, key=len, reverse=True)))
    pattern = re.compile(rf'"({longest_first})"|(?<![\w"])({longest_first})(?![\w"])')
    g = spot.formula(pattern.sub(lambda m: fresh[m.group(1) or m.group(2)], text))
    if _ap_names(g) != sorted(fresh.values()):
        return f, {}  # unusual lexemes: translate as is
    return g, {v: k for k, v in fresh.items()}


def translate(text: str, *, deterministic: bool = False, level: str = "low") -> Automaton:
    """Translate an LTL formula to a state-based Büchi automaton table (Section II-A).

    Parameters
    ----------
    text
        LTL in Spot syntax.
    deterministic
        Ask Spot for a deterministic, complete automaton (always possible for the co-safe
        service and formation tasks; :class:`FormulaError` if Spot cannot).
    level
        Spot's optimisation level, ``"low"`` (fast, the default), ``"medium"`` or ``"high"``.
        The optimal plan's cost does not depend on it; only the automaton's size does.

    Returns
    -------
    Automaton
        ``delta`` compiled into a successor table indexed by (state, one-hot label). A
        translation made before is read from :mod:`.cache` without importing Spot.
    """
    hit = cache.get_automaton(text, deterministic, level)
    if hit is not None:
        return hit
    spot = require_spot()
    f, rename = _fresh_copy(text)
    opts = ["buchi", "sbacc", level]
    if deterministic:
        opts += ["deterministic", "complete"]
    # A fresh BDD dictionary per translation: Spot's result depends on the order of the BDD
    # variables, which a shared dictionary would make depend on everything translated
    # before. With a fresh one the automaton (hence the plan) depends on the formula only.
    aut = spot.translate(f, *opts, dict=spot.make_bdd_dict())
    if deterministic and not spot.is_deterministic(aut):
        raise FormulaError(f"Spot found no deterministic Büchi automaton for '{text}'")
    var = _aut_vars(aut, rename)
    props = tuple(var)
    accepting = frozenset(s for s in range(aut.num_states()) if aut.state_is_accepting(s))
    out = Automaton(
        formula=text,
        props=props,
        initial=(aut.get_init_state_number(),),
        accepting=accepting,
        succ=_successor_table(aut, props, var),
    )
    cache.put_automaton(out, deterministic, level)
    return out
