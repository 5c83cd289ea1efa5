"""The one module that talks to Spot (mascot.spot_adapter): propositions, tables, verdicts.

Judges: Spot's own word automata (``accepts_lasso``, ``prefix_verdict``) and direct
enumeration of one-hot words, independent of the successor tables under test.
"""

from __future__ import annotations

import itertools

import pytest

from mascot import spot_adapter as sa
from mascot.errors import FormulaError

OPERATOR_LIKE = ["Ftrue", "FR2", "GR3", "Gfalse", "GFR3", "Xa", "X_1"]


@pytest.mark.parametrize("name", OPERATOR_LIKE)
def test_operator_like_names_are_quoted_and_mean_themselves(name):
    task = quote = sa.quote_props(f"GF {name} & G !R1", [name, "R1"])
    assert quote == f'GF "{name}" & G !R1'
    assert sa.formula_props(task) == tuple(sorted([name, "R1"]))


def test_ordinary_names_and_formulas_come_back_unchanged():
    for text in ["GF R1 & F(R2 & F R5)", "!R1 U R2", "F R_a1", 'F "R1"']:
        assert sa.quote_props(text, ["R1", "R2", "R5", "R_a1"]) == text


def test_quoting_only_touches_whole_identifiers_and_keeps_quoted_parts():
    text = 'GF Ftrue & F Ftrue2 & F "Ftrue"'
    assert sa.quote_props(text, ["Ftrue"]) == 'GF "Ftrue" & F Ftrue2 & F "Ftrue"'


def test_without_quotes_spot_misreads_the_name():
    """Why quoting is needed: bare, Spot reads GF Ftrue as GF true (no proposition)."""
    assert sa.formula_props("GF Ftrue") == ()
    assert sa.formula_props("F FR2") == ("R2",)


def test_a_quoted_name_changes_the_meaning_not_just_the_text():
    """GF "Ftrue" needs the region Ftrue visited infinitely often; GF Ftrue is true."""
    assert sa.accepts_lasso("GF Ftrue", [None], [None])  # GF true holds everywhere
    assert not sa.accepts_lasso('GF "Ftrue"', [None], [None])
    assert sa.accepts_lasso('GF "Ftrue"', [None], ["Ftrue", None])
    aut = sa.translate('GF "Ftrue" & GF R1')
    assert set(aut.props) == {"Ftrue", "R1"}


def test_names_spot_reads_as_themselves_need_no_quotes():
    for name in ["UR1", "WR1", "MR1", "RR1", "R1", "F1", "G0"]:
        assert sa.quote_props(f"F {name}", [name]) == f"F {name}"
        assert sa.formula_props(f"F {name}") == (name,)


def test_translate_table_matches_spot_on_every_short_lasso():
    """succ of the compiled table against Spot's word judge, for every lasso up to size 3."""
    props = ["R1", "R2", "R3"]
    letters = [None, *props]
    for f in ["F(R1 & F R2) & G !R3", "GF R1 & GF R2", "!R1 U R2"]:
        aut = sa.translate(f)
        for n_pre, n_loop in ((0, 1), (1, 1), (1, 2), (2, 1)):
            for word in itertools.product(letters, repeat=n_pre + n_loop):
                pre, loop = list(word[:n_pre]), list(word[n_pre:])
                assert _table_accepts(aut, pre, loop) == sa.accepts_lasso(f, pre, loop), (
                    f,
                    pre,
                    loop,
                )


def _table_accepts(aut, pre, loop) -> bool:
    """Büchi acceptance of pre loop^w on the table: an accepting state repeats in the loop."""
    states = set(aut.initial)
    for lab in pre:
        states = set(aut.step(states, aut.column(lab)))
    # product of states with loop positions; accept iff a reachable cycle through F exists
    nodes = {(q, 0) for q in states}
    edges: dict[tuple[int, int], set[tuple[int, int]]] = {}
    stack = list(nodes)
    while stack:
        q, i = stack.pop()
        nxt = {(t, (i + 1) % len(loop)) for t in aut.succ[q][aut.column(loop[i])]}
        edges[(q, i)] = nxt
        for n in nxt - nodes:
            nodes.add(n)
            stack.append(n)

    def reach(a, b) -> bool:
        seen, st = set(), [a]
        while st:
            x = st.pop()
            for y in edges.get(x, ()):
                if y == b:
                    return True
                if y not in seen:
                    seen.add(y)
                    st.append(y)
        return False

    return any(q in aut.accepting and reach((q, i), (q, i)) for q, i in nodes)


def test_satisfiable_on_from_any_start():
    regions = ["R1", "R2"]
    assert not sa.satisfiable_on("F R1 & G !R1", None, regions, any_first=True)
    assert not sa.satisfiable_on("false", None, regions, any_first=True)
    assert sa.satisfiable_on("F(R1 & F R2)", None, regions, any_first=True)
    # starting in R1 satisfies "R1" at once; from free space it cannot hold at position 0
    assert sa.satisfiable_on("R1", "R1", regions)
    assert not sa.satisfiable_on("R1", None, regions)
    assert sa.satisfiable_on("R1", None, regions, any_first=True)


def test_forbidden_by_safety_with_a_quoted_name():
    names = ["Ftrue", "R1"]
    assert sa.forbidden_by_safety('GF R1 & G !"Ftrue"', None, names) == ("Ftrue",)


def test_one_hot_tables_columns_follow_the_props():
    props, pos, neg = sa.one_hot_tables("F R2")
    assert props == ("R2",)
    for table in (pos, neg):
        assert all(len(row) == 2 for row in table.succ)
        assert table.initial


def test_parse_errors_are_one_line():
    with pytest.raises(FormulaError) as info:
        sa.check_formula("GF R1 & & R2")
    assert "\n" not in str(info.value) and "column" in str(info.value)
