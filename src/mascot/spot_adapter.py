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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Literal

from .automaton import Automaton
from .errors import FormulaError, SpotUnavailableError

__all__ = [
    "require_spot",
    "check_formula",
    "formula_props",
    "quote_props",
    "uses_next",
    "is_cosafe",
    "translate",
    "accepts_lasso",
    "prefix_verdict",
    "satisfiable_on",
    "top_conjuncts",
    "mp_class",
    "recurrence_body",
    "forbidden_by_safety",
    "one_hot_tables",
    "OneHotTable",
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
    identifier that starts with an operator letter when the rest is an atom.
    """
    spot = require_spot()
    try:
        f = spot.formula(name)
    except SyntaxError:
        return True
    return not (f.is_literal() and f._is(spot.op_ap) and f.ap_name() == name)


def _atom(name: str) -> str:
    """``name`` as Spot syntax for the proposition ``name`` (quoted only where needed)."""
    return f'"{name}"' if _needs_quotes(name) else name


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
    f = _parse(text)
    if not f.is_ltl_formula():
        raise FormulaError(f"'{text}' is not an LTL formula")


def formula_props(text: str) -> tuple[str, ...]:
    """The atomic propositions of ``text`` (their names, unquoted), sorted.

    Parameters
    ----------
    text
        An LTL formula in Spot syntax.
    """
    return tuple(_ap_names(_parse(text)))


def uses_next(text: str) -> bool:
    """True when the formula uses the next operator X, which the paper excludes (II-A).

    Parameters
    ----------
    text
        An LTL formula in Spot syntax.
    """
    spot = require_spot()
    found = False

    def visit(f: Any) -> bool:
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

    Parameters
    ----------
    text
        An LTL formula in Spot syntax.
    """
    spot = require_spot()
    return bool(spot.mp_class(_parse(text)) in ("G", "B"))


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
    spot = require_spot()
    return str(spot.mp_class(_parse(text)))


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
    succ: list[tuple[tuple[int, ...], ...]] = []
    for s in range(aut.num_states()):
        row: list[set[int]] = [set() for _ in minterms]
        for e in aut.out(s):
            for col, m in enumerate(minterms):
                if (m & e.cond) != buddy.bddfalse:
                    row[col].add(e.dst)
        succ.append(tuple(tuple(sorted(t)) for t in row))
    return tuple(succ)


def _letter(label: str | None, props: Sequence[str]) -> str:
    """A one-hot letter as a Spot Boolean formula over ``props``."""
    if not props:
        return "1"
    return " & ".join(_atom(p) if p == label else f"!{_atom(p)}" for p in props)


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
        ``delta`` compiled into a successor table indexed by (state, one-hot label).
    """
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
    return Automaton(
        formula=text,
        props=props,
        initial=(aut.get_init_state_number(),),
        accepting=accepting,
        succ=_successor_table(aut, props, var),
    )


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
