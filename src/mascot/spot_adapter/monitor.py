"""A formula and its negation compiled to plain one-hot tables, from which
:mod:`mascot.verify.trace_monitor` builds its three-valued monitor.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ._spot import (
    _ap_names,
    _atom,
    _aut_vars,
    _parse,
    _successor_table,
    require_spot,
)

__all__ = ["OneHotTable", "one_hot_tables"]

# ------------------------------------------------------------------ monitor tables


@dataclass(frozen=True)
class OneHotTable:
    """An automaton compiled to one-hot columns, with its useful states (plain data).

    Attributes
    ----------
    initial
        The initial states.
    succ
        ``succ[q][c]``: the successors of ``q`` under column ``c``.
    useful
        States from which an accepting cycle is reachable.
    """

    initial: frozenset[int]
    succ: tuple[tuple[frozenset[int], ...], ...]
    useful: frozenset[int]


def _one_hot_constraint(props: Sequence[str]) -> str:
    pairs = [f"!({_atom(a)} & {_atom(b)})" for a, b in itertools.combinations(props, 2)]
    return f"G({' & '.join(pairs)})" if pairs else "1"


def _monitor_table(formula: Any, props: Sequence[str]) -> OneHotTable:
    spot = require_spot()
    aut = spot.translate(formula, "sbacc", dict=spot.make_bdd_dict())
    succ = _successor_table(aut, props, _aut_vars(aut))
    si = spot.scc_info(aut)
    useful = frozenset(s for s in range(aut.num_states()) if si.is_useful_state(s))
    return OneHotTable(
        frozenset({aut.get_init_state_number()}),
        tuple(tuple(frozenset(t) for t in row) for row in succ),
        useful,
    )


def one_hot_tables(formula: str) -> tuple[tuple[str, ...], OneHotTable, OneHotTable]:
    """The propositions of ``formula`` and the tables of ``phi`` and ``!phi`` on one-hot words.

    Each of ``phi`` and ``!phi`` is conjoined with "at most one proposition at a time"
    (Section III-A) and translated; the columns follow the returned propositions (column 0
    none, column ``i + 1`` only ``props[i]``). :mod:`mascot.verify.trace_monitor` builds
    its three-valued monitor from them.

    Parameters
    ----------
    formula
        The task ``phi``, an LTL formula in Spot syntax.
    """
    spot = require_spot()
    f = _parse(formula)
    props = tuple(_ap_names(f))
    one_hot = _one_hot_constraint(props)
    pos = _monitor_table(spot.formula(f"({f}) & {one_hot}"), props)
    neg = _monitor_table(spot.formula(f"!({f}) & {one_hot}"), props)
    return props, pos, neg
