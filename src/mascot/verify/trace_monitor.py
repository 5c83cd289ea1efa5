"""Three-valued monitors of LTL on finite one-hot traces (runtime verification).

The incremental form of :func:`mascot.spot_adapter.prefix_verdict`, with the finite-trace
semantics of Bauer, Leucker and Schallhart: a prefix is *violated* when no continuation
satisfies the formula, *satisfied* when none violates it, and *pending* otherwise. Spot
compiles the tables once (:func:`mascot.spot_adapter.one_hot_tables`); after that each
letter of a trace costs one table step, so a verdict after every letter costs one pass.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

from .. import spot_adapter as sa
from ..spot_adapter import OneHotTable, Verdict

__all__ = ["TraceMonitor", "trace_monitor"]


def _start(table: OneHotTable) -> frozenset[int]:
    return table.initial & table.useful


def _step(table: OneHotTable, states: frozenset[int], col: int) -> frozenset[int]:
    out: set[int] = set()
    for q in states:
        out.update(table.succ[q][col])
    return frozenset(out) & table.useful


def _verdict(pos: frozenset[int], neg: frozenset[int]) -> Verdict:
    return "satisfied" if not neg else "violated" if not pos else "pending"


@dataclass(frozen=True)
class TraceMonitor:
    """Three-valued monitor of an LTL formula on finite one-hot traces.

    Spot translates ``phi`` and ``!phi``, each restricted to one-hot letters (at most one
    region proposition true, Section III-A); a prefix is *violated* when no useful state
    of ``phi``'s automaton is reached (no continuation satisfies), *satisfied* when none
    of ``!phi``'s is, and *pending* otherwise. Build it with :func:`trace_monitor`.

    Attributes
    ----------
    formula
        The formula.
    props
        Its propositions; column ``i + 1`` is "only ``props[i]``", column 0 "none".
    pos, neg
        The tables of ``phi`` and ``!phi``.
    """

    formula: str
    props: tuple[str, ...]
    pos: OneHotTable
    neg: OneHotTable

    def column(self, label: str | None) -> int:
        """The column of a label (a region the formula does not mention reads as none).

        Parameters
        ----------
        label
            A region name, or ``None``.
        """
        try:
            return self.props.index(label) + 1 if label is not None else 0
        except ValueError:
            return 0

    def verdicts(self, labels: Sequence[str | None]) -> list[Verdict]:
        """The verdict after each prefix ``labels[:k + 1]``, ``k = 0 .. len(labels) - 1``.

        Parameters
        ----------
        labels
            The finite trace, one region name (or ``None``) per position.
        """
        p, n = _start(self.pos), _start(self.neg)
        out: list[Verdict] = []
        for lab in labels:
            c = self.column(lab)
            p, n = _step(self.pos, p, c), _step(self.neg, n, c)
            out.append(_verdict(p, n))
        return out

    def verdict(self, labels: Sequence[str | None]) -> Verdict:
        """The verdict of the whole finite trace (that of ``prefix_verdict``).

        Parameters
        ----------
        labels
            The finite trace, one region name (or ``None``) per position.
        """
        if not labels:
            return _verdict(_start(self.pos), _start(self.neg))
        return self.verdicts(labels)[-1]

    def first(self, labels: Sequence[str | None], verdict: Verdict, start: int = 0) -> int | None:
        """Smallest ``k >= start`` with ``labels[start:k + 1]`` judged ``verdict``, or ``None``.

        The segment starts afresh at ``start`` (the monitor reads ``labels[start]`` first).

        Parameters
        ----------
        labels
            The finite trace, one region name (or ``None``) per position.
        verdict
            The verdict looked for: ``satisfied``, ``violated`` or ``pending``.
        start
            The position the segment starts at.
        """
        p, n = _start(self.pos), _start(self.neg)
        for k in range(start, len(labels)):
            c = self.column(labels[k])
            p, n = _step(self.pos, p, c), _step(self.neg, n, c)
            v = _verdict(p, n)
            if v == verdict:
                return k
            if v != "pending":
                return None  # satisfied and violated are final
        return None


@functools.lru_cache(maxsize=512)
def trace_monitor(formula: str) -> TraceMonitor:
    """The :class:`TraceMonitor` of ``formula`` (cached per formula text).

    Parameters
    ----------
    formula
        LTL in Spot syntax.
    """
    props, pos, neg = sa.one_hot_tables(formula)
    return TraceMonitor(formula=formula, props=props, pos=pos, neg=neg)
