"""The one module that talks to Spot (LTL parsing and LTL-to-Büchi translation).

No Spot object leaves this module: formulas come in as strings, automata go out as
:class:`mascot.automaton.Automaton` tables, and verdicts as plain Python values.

References: Section II-A of the paper (LTL, Büchi automata, sc-LTL); Spot's ``translate``
replaces the ltl2ba translation [20] the paper used.
"""

from __future__ import annotations

import functools
import itertools
import re
from collections.abc import Sequence
from types import ModuleType
from typing import Literal

from .automaton import Automaton
from .errors import FormulaError, SpotUnavailableError

__all__ = [
    "require_spot",
    "check_formula",
    "formula_props",
    "uses_next",
    "is_cosafe",
    "translate",
    "accepts_lasso",
    "prefix_verdict",
    "satisfiable_on",
    "SPOT_INSTALL_HINT",
]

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


def _parse(text: str):  # type: ignore[no-untyped-def]
    # A new formula object per call, never cached: spot.translate(f) replaces f in place
    # by its simplified form, so a shared object would read back rewritten.
    spot = require_spot()
    try:
        return spot.formula(text)
    except SyntaxError as err:
        raise FormulaError(f"Spot cannot parse '{text}': {_one_line(str(err))}") from None


def check_formula(text: str) -> None:
    """Raise :class:`FormulaError` (with Spot's own message) unless ``text`` parses as LTL."""
    f = _parse(text)
    if not f.is_ltl_formula():
        raise FormulaError(f"'{text}' is not an LTL formula")


def formula_props(text: str) -> tuple[str, ...]:
    """The atomic propositions of ``text``, sorted."""
    spot = require_spot()
    return tuple(sorted(str(p) for p in spot.atomic_prop_collect(_parse(text))))


def uses_next(text: str) -> bool:
    """True when the formula uses the next operator X, which the paper excludes (II-A)."""
    spot = require_spot()
    found = False

    def visit(f) -> bool:  # type: ignore[no-untyped-def]
        nonlocal found
        if f._is(spot.op_X) or (hasattr(spot, "op_strong_X") and f._is(spot.op_strong_X)):
            found = True
            return True
        return False

    _parse(text).traverse(visit)
    return found


def is_cosafe(text: str) -> bool:
    """True when ``text`` is a guarantee (co-safe) property: each model has a good prefix.

    Semantic check (Manna-Pnueli class 'guarantee' or 'bottom'), which contains the
    syntactic sc-LTL fragment of Section II-A.
    """
    spot = require_spot()
    return spot.mp_class(_parse(text)) in ("G", "B")


_fresh_counter = itertools.count()


def _fresh_copy(text: str):  # type: ignore[no-untyped-def]
    """Parse ``text`` with every proposition renamed to a name never used before.

    Spot hash-conses formulas and orders the operands of ``&`` and ``|`` by creation
    order, so the automaton of a formula (and with it the optimal product run, which can
    depend on the automaton) would otherwise depend on every formula built earlier in
    the process. Fresh names make every subformula new, which reproduces what a fresh
    process builds. Returns the formula and the map from fresh names back.
    """
    spot = require_spot()
    f = _parse(text)
    props = sorted(str(p) for p in spot.atomic_prop_collect(f))
    if not props:
        return f, {}
    n = next(_fresh_counter)
    # Fresh names sort like the originals, and parsing creates them in textual order:
    # the two orders Spot's result depends on, as in a fresh process.
    fresh = {p: f"mascotap{n}x{i:04d}" for i, p in enumerate(props)}
    longest_first = sorted(props, key=len, reverse=True)
    pattern = re.compile(r"(?<![\w\"])(" + "|".join(map(re.escape, longest_first)) + r")(?![\w\"])")
    g = spot.formula(pattern.sub(lambda m: fresh[m.group(1)], text))
    if sorted(str(p) for p in spot.atomic_prop_collect(g)) != sorted(fresh.values()):
        return f, {}  # unusual lexemes (quoted names): translate as is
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
        ``delta`` compiled into a successor table indexed by (state, one-hot label).
    """
    spot = require_spot()
    buddy = _buddy()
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
    props = tuple(rename.get(str(p), str(p)) for p in aut.ap())
    bdict = aut.get_dict()
    var = [bdict.varnum(p) for p in aut.ap()]
    # Minterm of each column: "none of the props", then "exactly props[i]".
    minterms = []
    for col in range(len(props) + 1):
        m = buddy.bddtrue
        for i, v in enumerate(var):
            m = m & (buddy.bdd_ithvar(v) if col == i + 1 else buddy.bdd_nithvar(v))
        minterms.append(m)
    succ: list[tuple[tuple[int, ...], ...]] = []
    for s in range(aut.num_states()):
        row: list[list[int]] = [[] for _ in minterms]
        for e in aut.out(s):
            for col, m in enumerate(minterms):
                if (m & e.cond) != buddy.bddfalse and e.dst not in row[col]:
                    row[col].append(e.dst)
        succ.append(tuple(tuple(sorted(t)) for t in row))
    accepting = frozenset(s for s in range(aut.num_states()) if aut.state_is_accepting(s))
    return Automaton(
        formula=text,
        props=props,
        initial=(aut.get_init_state_number(),),
        accepting=accepting,
        succ=tuple(succ),
    )


def _letter(label: str | None, props: Sequence[str]) -> str:
    """A one-hot letter as a Spot Boolean formula over ``props``."""
    if not props:
        return "1"
    return " & ".join(p if p == label else f"!{p}" for p in props)


def accepts_lasso(formula: str, prefix: Sequence[str | None], loop: Sequence[str | None]) -> bool:
    """Whether the word ``prefix (loop)^omega`` of one-hot labels satisfies ``formula``.

    An independent judge for plans: it uses Spot's word automata (``spot.parse_word``) and a
    fresh high-effort translation, none of mascot's own automaton code. Labels are region
    names or ``None``; a name the formula does not mention reads as no proposition.
    """
    spot = require_spot()
    if not loop:
        raise ValueError("the loop of a lasso word must not be empty")
    f = _parse(formula)
    props = sorted(str(p) for p in spot.atomic_prop_collect(f))
    pre = "; ".join(_letter(x, props) for x in prefix)
    cyc = "; ".join(_letter(x, props) for x in loop)
    word = spot.parse_word((pre + "; " if pre else "") + f"cycle{{{cyc}}}")
    return bool(spot.translate(f).intersects(word.as_automaton()))


def prefix_verdict(formula: str, labels: Sequence[str | None]) -> Verdict:
    """Three-valued verdict of a finite trace (runtime verification of LTL).

    ``satisfied`` when every continuation of ``labels`` by one-hot letters satisfies the
    formula (a good prefix), ``violated`` when none does (a bad prefix), ``pending``
    otherwise. Labels are region names or ``None``.
    """
    spot = require_spot()
    buddy = _buddy()
    f = _parse(formula)
    props = sorted(str(p) for p in spot.atomic_prop_collect(f))
    bdict = spot.make_bdd_dict()
    word = spot.make_twa_graph(bdict)
    var = {p: word.register_ap(p) for p in props}

    def letter(label: str | None):  # type: ignore[no-untyped-def]
        m = buddy.bddtrue
        for p, v in var.items():
            m = m & (buddy.bdd_ithvar(v) if p == label else buddy.bdd_nithvar(v))
        return m

    any_letter = letter(None)
    for p in props:
        any_letter = any_letter | letter(p)
    n = len(labels)
    word.set_buchi()
    word.new_states(n + 1)
    word.set_init_state(0)
    for i, lab in enumerate(labels):
        word.new_edge(i, i + 1, letter(lab if lab in var else None))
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


def satisfiable_on(formula: str, first: str | None, regions: Sequence[str]) -> bool:
    """Whether some trace ``first r1 r2 ...`` with every ``r_k`` in ``regions`` satisfies it.

    These are exactly the traces of Definition 2's transition system (the start label,
    then one region at a time), so this is the feasibility of a task judged by Spot alone.
    """
    spot = require_spot()
    f = _parse(formula)
    props = sorted(set(regions) | {str(p) for p in spot.atomic_prop_collect(f)})
    one_region = " | ".join(f"({_letter(r, props)})" for r in regions) or "0"
    whole = f"({formula}) & ({_letter(first, props)}) & X G({one_region})"
    return not spot.translate(whole).is_empty()


# ------------------------------------------------------------------ run verification
# Helpers of mascot.verify (trajectory-level verification of a run, issue 6). Appended
# here because this is the one module that imports Spot; they return plain data.

from dataclasses import dataclass  # noqa: E402

__all__ += [
    "top_conjuncts",
    "mp_class",
    "recurrence_body",
    "forbidden_by_safety",
    "TraceMonitor",
    "trace_monitor",
]


def _unshared(text: str):  # type: ignore[no-untyped-def]
    """A parse of ``text`` of its own (errors as :func:`_parse`, which never shares one)."""
    return _parse(text)


def top_conjuncts(text: str) -> tuple[str, ...]:
    """The top-level conjuncts of ``text`` in Spot syntax (``(text,)`` if it is no ``&``).

    E.g. ``GF R3 & F(R2 & F R5)`` gives ``("F(R2 & FR5)", "GFR3")``; every part parses
    back. Sorted by their text: Spot orders the operands of ``&`` by creation, which depends
    on everything parsed before in the process.
    """
    spot = require_spot()
    f = _unshared(text)
    if f._is(spot.op_And):
        return tuple(sorted(str(c) for c in f))
    return (str(f),)


def mp_class(text: str) -> str:
    """Spot's Manna-Pnueli class of ``text``, as one letter.

    ``"B"`` (bottom: safety and guarantee), ``"S"`` (safety), ``"G"`` (guarantee, i.e.
    co-safe: every model has a good prefix), ``"O"`` (obligation), ``"R"`` (recurrence),
    ``"P"`` (persistence) or ``"T"`` (top: reactivity).
    """
    spot = require_spot()
    return str(spot.mp_class(_unshared(text)))


def recurrence_body(text: str) -> str | None:
    """``psi`` when ``text`` is ``G F psi`` (a recurrence conjunct), else ``None``."""
    spot = require_spot()
    f = _unshared(text)
    if f._is(spot.op_G) and f[0]._is(spot.op_F):
        return str(f[0][0])
    return None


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
    """
    spot = require_spot()
    buddy = _buddy()
    f = _unshared(task)
    props = sorted(set(regions) | {str(p) for p in spot.atomic_prop_collect(f)})
    one_region = " | ".join(f"({_letter(r, props)})" for r in regions) or "0"
    if any_first:
        start = " | ".join(f"({_letter(r, props)})" for r in [None, *regions])
    else:
        start = _letter(first, props)
    whole = spot.formula(f"({task}) & ({start}) & X G({one_region})")
    aut = spot.translate(whole, dict=spot.make_bdd_dict())
    if aut.is_empty():
        return ()
    bdict = aut.get_dict()
    var = {str(p): bdict.varnum(p) for p in aut.ap()}

    def minterm(region: str):  # type: ignore[no-untyped-def]
        m = buddy.bddtrue
        for p, v in var.items():
            m = m & (buddy.bdd_ithvar(v) if p == region else buddy.bdd_nithvar(v))
        return m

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
    return tuple(r for r in regions if not any((c & minterm(r)) != buddy.bddfalse for c in edges))


@dataclass(frozen=True)
class _Table:
    """A Spot automaton compiled to one-hot columns, with its useful states."""

    initial: frozenset[int]
    succ: tuple[tuple[frozenset[int], ...], ...]
    useful: frozenset[int]

    def start(self) -> frozenset[int]:
        return self.initial & self.useful

    def step(self, states: frozenset[int], col: int) -> frozenset[int]:
        out: set[int] = set()
        for q in states:
            out.update(self.succ[q][col])
        return frozenset(out) & self.useful


@dataclass(frozen=True)
class TraceMonitor:
    """Three-valued monitor of an LTL formula on finite one-hot traces.

    The incremental form of :func:`prefix_verdict` (runtime verification of LTL, the
    finite-trace semantics of Bauer, Leucker and Schallhart): Spot translates ``phi`` and
    ``!phi``, each restricted to one-hot letters (at most one region proposition true,
    Section III-A); a prefix is *violated* when no useful state of ``phi``'s automaton is
    reached (no continuation satisfies), *satisfied* when none of ``!phi``'s is, and
    *pending* otherwise. Each letter costs one table step, so a verdict after every
    letter of a trace costs one pass. Build it with :func:`trace_monitor`.

    Attributes
    ----------
    formula
        The formula.
    props
        Its propositions; column ``i + 1`` is "only ``props[i]``", column 0 "none".
    """

    formula: str
    props: tuple[str, ...]
    pos: _Table
    neg: _Table

    def column(self, label: str | None) -> int:
        """The column of a label (a region the formula does not mention reads as none)."""
        try:
            return self.props.index(label) + 1 if label is not None else 0
        except ValueError:
            return 0

    def verdicts(self, labels: Sequence[str | None]) -> list[Verdict]:
        """The verdict after each prefix ``labels[:k + 1]``, ``k = 0 .. len(labels) - 1``."""
        p, n = self.pos.start(), self.neg.start()
        out: list[Verdict] = []
        for lab in labels:
            c = self.column(lab)
            p, n = self.pos.step(p, c), self.neg.step(n, c)
            out.append("satisfied" if not n else "violated" if not p else "pending")
        return out

    def verdict(self, labels: Sequence[str | None]) -> Verdict:
        """The verdict of the whole finite trace (that of :func:`prefix_verdict`)."""
        if not labels:
            p, n = self.pos.start(), self.neg.start()
            return "satisfied" if not n else "violated" if not p else "pending"
        return self.verdicts(labels)[-1]

    def first(self, labels: Sequence[str | None], verdict: Verdict, start: int = 0) -> int | None:
        """Smallest ``k >= start`` with ``labels[start:k + 1]`` judged ``verdict``, or ``None``.

        The segment starts afresh at ``start`` (the monitor reads ``labels[start]`` first).
        """
        p, n = self.pos.start(), self.neg.start()
        for k in range(start, len(labels)):
            c = self.column(labels[k])
            p, n = self.pos.step(p, c), self.neg.step(n, c)
            v: Verdict = "satisfied" if not n else "violated" if not p else "pending"
            if v == verdict:
                return k
            if v != "pending":
                return None  # satisfied and violated are final
        return None


def _one_hot_constraint(props: Sequence[str]) -> str:
    pairs = [f"!({a} & {b})" for a, b in itertools.combinations(props, 2)]
    return f"G({' & '.join(pairs)})" if pairs else "1"


def _table(formula, props: Sequence[str]) -> _Table:  # type: ignore[no-untyped-def]
    spot = require_spot()
    buddy = _buddy()
    aut = spot.translate(formula, "sbacc", dict=spot.make_bdd_dict())
    bdict = aut.get_dict()
    var = {str(p): bdict.varnum(p) for p in aut.ap()}
    minterms = []
    for col in range(len(props) + 1):
        m = buddy.bddtrue
        for p, v in var.items():
            on = col > 0 and props[col - 1] == p
            m = m & (buddy.bdd_ithvar(v) if on else buddy.bdd_nithvar(v))
        minterms.append(m)
    succ = []
    for s in range(aut.num_states()):
        row: list[set[int]] = [set() for _ in minterms]
        for e in aut.out(s):
            for col, m in enumerate(minterms):
                if (m & e.cond) != buddy.bddfalse:
                    row[col].add(e.dst)
        succ.append(tuple(frozenset(r) for r in row))
    si = spot.scc_info(aut)
    useful = frozenset(s for s in range(aut.num_states()) if si.is_useful_state(s))
    return _Table(frozenset({aut.get_init_state_number()}), tuple(succ), useful)


@functools.lru_cache(maxsize=512)
def trace_monitor(formula: str) -> TraceMonitor:
    """The :class:`TraceMonitor` of ``formula`` (cached per formula text)."""
    spot = require_spot()
    f = _unshared(formula)
    props = tuple(sorted(str(p) for p in spot.atomic_prop_collect(f)))
    one_hot = _one_hot_constraint(props)
    pos = _table(spot.formula(f"({f}) & {one_hot}"), props)
    neg = _table(spot.formula(f"!({f}) & {one_hot}"), props)
    return TraceMonitor(formula=formula, props=props, pos=pos, neg=neg)
