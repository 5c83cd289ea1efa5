"""What a formula is made of and what class it is in (Section II-A): its propositions,
whether it is well formed, uses ``X``, is syntactically co-safe (sc-LTL), its top-level
conjuncts, its class in the Manna-Pnueli hierarchy and the body of a recurrence.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..errors import FormulaError
from . import cache
from ._spot import (
    _TOKEN,
    _ap_names,
    _needs_quotes,
    _parse,
    require_spot,
)

__all__ = [
    "check_formula",
    "formula_props",
    "quote_props",
    "uses_next",
    "is_cosafe",
    "top_conjuncts",
    "mp_class",
    "recurrence_body",
]


def quote_props(text: str, names: Sequence[str]) -> str:
    """``text`` with every bare occurrence of a name in ``names`` made to mean that name.

    A maximal identifier of ``text`` equal to one of ``names`` that Spot would read as
    something else (an operator applied to an atom, a constant) is wrapped in double
    quotes, Spot's syntax for an arbitrary proposition, so ``GF Ftrue`` over a region
    ``Ftrue`` becomes ``GF "Ftrue"`` (and not ``GF true``). Names Spot already reads as
    themselves are left alone, so ordinary formulas come back unchanged; already quoted
    parts are kept.

    Parameters
    ----------
    text
        LTL in Spot syntax.
    names
        The proposition (region) names.

    Returns
    -------
    str
        The formula text, equal to ``text`` unless a name needed quotes.
    """
    special = {n for n in names if _needs_quotes(n)}
    if not special:
        return text
    return _TOKEN.sub(lambda m: f'"{m.group(0)}"' if m.group(0) in special else m.group(0), text)


def check_formula(text: str) -> None:
    """Raise :class:`FormulaError` (with Spot's own message) unless ``text`` parses as LTL.

    Parameters
    ----------
    text
        An LTL formula in Spot syntax.
    """
    if cache.get_fact("ltl", text, bool):
        return
    f = _parse(text)
    if not f.is_ltl_formula():
        raise FormulaError(f"'{text}' is not an LTL formula")
    cache.put_fact("ltl", text, True)


def formula_props(text: str) -> tuple[str, ...]:
    """The atomic propositions of ``text`` (their names, unquoted), sorted.

    Parameters
    ----------
    text
        An LTL formula in Spot syntax.
    """
    hit = cache.get_fact("props", text, list)
    if hit is not None:
        return tuple(hit)
    props = _ap_names(_parse(text))
    cache.put_fact("props", text, props)
    return tuple(props)


def uses_next(text: str) -> bool:
    """True when the formula uses the next operator X, which the paper excludes (II-A).

    Parameters
    ----------
    text
        An LTL formula in Spot syntax.
    """
    hit = cache.get_fact("uses_next", text, bool)
    if hit is not None:
        return bool(hit)
    spot = require_spot()
    found = False

    def visit(f: Any) -> bool:
        nonlocal found
        if f._is(spot.op_X) or (hasattr(spot, "op_strong_X") and f._is(spot.op_strong_X)):
            found = True
            return True
        return False

    _parse(text).traverse(visit)
    cache.put_fact("uses_next", text, found)
    return found


def is_cosafe(text: str) -> bool:
    """True when ``text`` is a guarantee (co-safe) property: each model has a good prefix.

    Semantic check (Manna-Pnueli class 'guarantee' or 'bottom'), which contains the
    syntactic sc-LTL fragment of Section II-A.

    Parameters
    ----------
    text
        An LTL formula in Spot syntax.
    """
    return mp_class(text) in ("G", "B")


def top_conjuncts(text: str) -> tuple[str, ...]:
    """The top-level conjuncts of ``text`` in Spot syntax (``(text,)`` if it is no ``&``).

    E.g. ``GF R3 & F(R2 & F R5)`` gives ``("F(R2 & FR5)", "GFR3")``; every part parses
    back. Sorted by their text: Spot orders the operands of ``&`` by creation, which depends
    on everything parsed before in the process.

    Parameters
    ----------
    text
        An LTL formula in Spot syntax.
    """
    spot = require_spot()
    f = _parse(text)
    if f._is(spot.op_And):
        return tuple(sorted(str(c) for c in f))
    return (str(f),)


def mp_class(text: str) -> str:
    """Spot's Manna-Pnueli class of ``text``, as one letter.

    ``"B"`` (bottom: safety and guarantee), ``"S"`` (safety), ``"G"`` (guarantee, i.e.
    co-safe: every model has a good prefix), ``"O"`` (obligation), ``"R"`` (recurrence),
    ``"P"`` (persistence) or ``"T"`` (top: reactivity).

    Parameters
    ----------
    text
        An LTL formula in Spot syntax.
    """
    hit = cache.get_fact("mp_class", text, str)
    if hit in ("B", "S", "G", "O", "R", "P", "T"):
        return str(hit)
    spot = require_spot()
    letter = str(spot.mp_class(_parse(text)))
    cache.put_fact("mp_class", text, letter)
    return letter


def recurrence_body(text: str) -> str | None:
    """``psi`` when ``text`` is ``G F psi`` (a recurrence conjunct), else ``None``.

    Parameters
    ----------
    text
        An LTL formula in Spot syntax (one conjunct).
    """
    spot = require_spot()
    f = _parse(text)
    if f._is(spot.op_G) and f[0]._is(spot.op_F):
        return str(f[0][0])
    return None
