"""Judging words against a formula: a lasso ``prefix (loop)^omega``, a finite prefix's
three-valued verdict, satisfiability on a transition system, and the regions a formula's
safety part forbids.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ._spot import (
    Verdict,
    _ap_names,
    _aut_vars,
    _buddy,
    _letter,
    _minterm,
    _parse,
    require_spot,
)

__all__ = ["accepts_lasso", "prefix_verdict", "satisfiable_on", "forbidden_by_safety"]

# ------------------------------------------------------------------ judging words


def accepts_lasso(formula: str, prefix: Sequence[str | None], loop: Sequence[str | None]) -> bool:
    """Whether the word ``prefix (loop)^omega`` of one-hot labels satisfies ``formula``.

    An independent judge for plans: it uses Spot's word automata (``spot.parse_word``) and a
    fresh high-effort translation, none of mascot's own automaton code. Labels are region
    names or ``None``; a name the formula does not mention reads as no proposition.

    Parameters
    ----------
    formula
        The task, an LTL formula in Spot syntax.
    prefix
        The finite prefix of the word, one region name (or ``None``) per position.
    loop
        The part repeated forever; must not be empty.
    """
    spot = require_spot()
    if not loop:
        raise ValueError("the loop of a lasso word must not be empty")
    f = _parse(formula)
    props = _ap_names(f)
    pre = "; ".join(_letter(x, props) for x in prefix)
    cyc = "; ".join(_letter(x, props) for x in loop)
    word = spot.parse_word((pre + "; " if pre else "") + f"cycle{{{cyc}}}")
    return bool(spot.translate(f).intersects(word.as_automaton()))


def prefix_verdict(formula: str, labels: Sequence[str | None]) -> Verdict:
    """Three-valued verdict of a finite trace (runtime verification of LTL).

    ``satisfied`` when every continuation of ``labels`` by one-hot letters satisfies the
    formula (a good prefix), ``violated`` when none does (a bad prefix), ``pending``
    otherwise. Labels are region names or ``None``.

    Parameters
    ----------
    formula
        The task, an LTL formula in Spot syntax.
    labels
        The finite trace, one region name (or ``None``) per position.
    """
    spot = require_spot()
    f = _parse(formula)
    props = _ap_names(f)
    bdict = spot.make_bdd_dict()
    word = spot.make_twa_graph(bdict)
    var = {p: word.register_ap(p) for p in props}
    any_letter = _minterm(var, None)
    for p in props:
        any_letter = any_letter | _minterm(var, p)
    n = len(labels)
    word.set_buchi()
    word.new_states(n + 1)
    word.set_init_state(0)
    for i, lab in enumerate(labels):
        word.new_edge(i, i + 1, _minterm(var, lab if lab in var else None))
    word.new_edge(n, n, any_letter, [0])
    pos = spot.translate(f, dict=bdict)
    neg = spot.translate(spot.formula_Not(f), dict=bdict)
    can_satisfy = pos.intersects(word)
    can_violate = neg.intersects(word)
    if not can_violate:
        return "satisfied"
    if not can_satisfy:
        return "violated"
    return "pending"


def _restricted_to_ts(
    formula: str, first: str | None, regions: Sequence[str], *, any_first: bool
) -> Any:
    """``formula`` restricted to the traces ``first r1 r2 ...`` of Definition 2's system."""
    spot = require_spot()
    f = _parse(formula)
    props = sorted(set(regions) | set(_ap_names(f)))
    one_region = " | ".join(f"({_letter(r, props)})" for r in regions) or "0"
    if any_first:
        start = " | ".join(f"({_letter(r, props)})" for r in [None, *regions])
    else:
        start = _letter(first, props)
    return spot.formula(f"({formula}) & ({start}) & X G({one_region})")


def satisfiable_on(
    formula: str, first: str | None, regions: Sequence[str], *, any_first: bool = False
) -> bool:
    """Whether some trace ``first r1 r2 ...`` with every ``r_k`` in ``regions`` satisfies it.

    These are exactly the traces of Definition 2's transition system (the start label,
    then one region at a time), so this is the feasibility of a task judged by Spot alone.

    Parameters
    ----------
    formula
        LTL in Spot syntax.
    first
        The label of the start position (a region name or ``None``).
    regions
        The region names.
    any_first
        Let the first letter be any region or none (``first`` is then ignored): the
        feasibility of a task whose start is not known, such as a service request's.
    """
    spot = require_spot()
    whole = _restricted_to_ts(formula, first, regions, any_first=any_first)
    return not spot.translate(whole).is_empty()


def forbidden_by_safety(
    task: str, first: str | None, regions: Sequence[str], *, any_first: bool = False
) -> tuple[str, ...]:
    """Regions ``R`` the task forbids for good: ``task & F R`` has no trace (Definition 2).

    A region is forbidden when the task implies ``G !R`` over the traces ``first r1 r2 ...``
    of the transition system (every ``r_k`` in ``regions``), the traces of
    :func:`satisfiable_on`; with ``any_first`` the first letter is any region or none
    (``first`` is then ignored). One translation serves every region: Spot translates the
    task restricted to those traces, and ``R`` can occur on a satisfying trace iff some
    edge reading ``R`` enters a useful state (one from which an accepting cycle is
    reachable). Returns ``()`` when the task itself has no such trace (then every region
    would qualify vacuously).

    Parameters
    ----------
    task
        The task, an LTL formula in Spot syntax.
    first
        The label of the first position of the traces (the start region, or ``None``).
    regions
        The region names the transition system can visit; the candidates for ``R``.
    any_first
        Let the first letter be any region or none, ignoring ``first``.
    """
    spot = require_spot()
    buddy = _buddy()
    whole = _restricted_to_ts(task, first, regions, any_first=any_first)
    aut = spot.translate(whole, dict=spot.make_bdd_dict())
    if aut.is_empty():
        return ()
    var = _aut_vars(aut)
    si = spot.scc_info(aut)
    init = aut.get_init_state_number()
    seen, stack = {init}, [init]
    while stack:
        q = stack.pop()
        for e in aut.out(q):
            if e.dst not in seen:
                seen.add(e.dst)
                stack.append(e.dst)
    edges = [e.cond for q in seen for e in aut.out(q) if si.is_useful_state(e.dst)]
    return tuple(
        r for r in regions if not any((c & _minterm(var, r)) != buddy.bddfalse for c in edges)
    )
