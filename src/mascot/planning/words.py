"""Lasso words ``u v^omega`` of region labels, up to stuttering.

A plan is a lasso; two plans describe the same behaviour when their traces are the same
infinite word once consecutive repetitions are collapsed (staying in a region is not a new
visit, and the X-free LTL of Section II-A cannot tell them apart).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

__all__ = ["canonical_lasso", "same_word"]

T = TypeVar("T")


def canonical_lasso(prefix: Sequence[T], loop: Sequence[T]) -> tuple[tuple[T, ...], tuple[T, ...]]:
    """The shortest lasso of the destuttered word ``prefix loop^omega``.

    Collapses consecutive repetitions (also across the loop's wrap-around and the junction
    of prefix and loop), reduces the loop to its primitive period, and moves prefix letters
    into the loop where the word allows.

    Parameters
    ----------
    prefix
        The word's finite prefix.
    loop
        The part repeated forever; must not be empty.
    """
    if not loop:
        raise ValueError("the loop of a lasso must not be empty")
    cyc = [x for i, x in enumerate(loop) if i == 0 or x != loop[i - 1]]
    while len(cyc) > 1 and cyc[-1] == cyc[0]:
        cyc.pop()
    n = len(cyc)
    for p in range(1, n + 1):
        if n % p == 0 and cyc == cyc[:p] * (n // p):
            cyc = cyc[:p]
            break
    pre: list[T] = []
    for x in prefix:
        if not pre or pre[-1] != x:
            pre.append(x)
    while pre:
        if pre[-1] == cyc[0]:
            pre.pop()  # stutter at the junction
        elif pre[-1] == cyc[-1]:
            pre.pop()  # ... a (x ... a)^w = ... (a x ...)^w
            cyc = [cyc[-1], *cyc[:-1]]
        else:
            break
    return tuple(pre), tuple(cyc)


def same_word(a: tuple[Sequence[T], Sequence[T]], b: tuple[Sequence[T], Sequence[T]]) -> bool:
    """Whether two lassos ``(prefix, loop)`` describe the same word up to stuttering.

    Parameters
    ----------
    a
        One lasso ``(prefix, loop)``.
    b
        The other lasso ``(prefix, loop)``.
    """
    return canonical_lasso(*a) == canonical_lasso(*b)
