"""The Spot adapter and the compiled successor tables."""

from __future__ import annotations

import pytest

from mascot import spot_adapter
from mascot.automaton import NO_REGION
from mascot.errors import FormulaError


def test_table_columns_are_one_hot_labels():
    aut = spot_adapter.translate("F(r1 & F r2)", deterministic=True)
    assert aut.is_deterministic()
    assert set(aut.props) == {"r1", "r2"}
    (q0,) = aut.initial
    # reading r2 first does not help; r1 then r2 reaches the done state
    after_r1 = aut.step({q0}, aut.column("r1"))
    done = aut.step(after_r1, aut.column("r2"))
    assert done <= aut.universal_states()
    assert not (after_r1 & aut.universal_states())
    assert aut.column("elsewhere") == NO_REGION


def test_universal_states_of_sc_ltl():
    for f in ["F r1", "F(r1 & F r2)", "r1 U r2", "F r1 | F r2"]:
        aut = spot_adapter.translate(f, deterministic=True)
        uni = aut.universal_states()
        assert uni and uni <= aut.accepting
        for q in uni:  # universal: every letter stays universal
            for c in range(aut.num_columns):
                assert set(aut.succ[q][c]) <= uni


def test_translation_does_not_depend_on_history():
    a = spot_adapter.translate("GF r1 & GF r2 & GF r3 & GF r4")
    spot_adapter.translate("GF r4 & GF r3")  # creates r4 and r3 first in Spot's tables
    b = spot_adapter.translate("GF r1 & GF r2 & GF r3 & GF r4")
    assert a.succ == b.succ and a.props == b.props and a.accepting == b.accepting


def test_prefix_verdict_three_valued():
    assert spot_adapter.prefix_verdict("F(r1 & F r2)", ["r1", None, "r2"]) == "satisfied"
    f = "F(r1 & F r2) & G !r0"
    assert spot_adapter.prefix_verdict(f, ["r1", None, "r2"]) == "pending"  # G !r0 never done
    assert spot_adapter.prefix_verdict(f, ["r1"]) == "pending"
    assert spot_adapter.prefix_verdict(f, ["r1", "r0"]) == "violated"
    assert spot_adapter.prefix_verdict("GF r1", ["r1"]) == "pending"


def test_parse_error_is_one_line_with_spots_reason():
    with pytest.raises(FormulaError) as err:
        spot_adapter.check_formula("F(r1 &")
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith("Spot cannot parse 'F(r1 &': syntax error")


def test_cosafe_and_next_detection():
    assert spot_adapter.is_cosafe("F(r1 & F r2)")
    assert spot_adapter.is_cosafe("r1 U r2")
    assert not spot_adapter.is_cosafe("GF r1")
    assert spot_adapter.uses_next("F(r1 & X r2)")
    assert not spot_adapter.uses_next("G(r1 -> F r2)")


def test_has_accepting_run_agrees_with_spot_on_the_transition_system():
    """The automaton's own emptiness check against Spot's translation of the task restricted
    to the traces of Definition 2 (satisfiable_on with any start), an independent judge."""
    from mascot import spot_adapter as sa

    regions = ["R1", "R2", "R3"]
    for f in [
        "F R1",
        "F R1 & G !R1",
        "false",
        "F(R1 & F R2) & G !R3",
        "R1 U R2",
        "!R1 U (R1 & !R1)",
        "F R1 & F R2 & F R3 & G !R2",
        "true",
        "F(R4)",
    ]:
        aut = sa.translate(f)
        later = {aut.column(n) for n in regions}
        mine = aut.has_accepting_run(later | {NO_REGION}, later)
        assert mine == sa.satisfiable_on(f, None, regions, any_first=True), f
    # a region the task must reach: without it, no accepted trace
    aut = sa.translate("F(R1 & F R2)")
    c = aut.column("R1")
    later = {aut.column(n) for n in regions}
    assert not aut.has_accepting_run((later | {NO_REGION}) - {c}, later - {c})
    c3 = aut.column("R3")
    assert aut.has_accepting_run((later | {NO_REGION}) - {c3}, later - {c3})
