"""Following a plan (planning/cursor.py, the goal sequence of Eq. (22)), judged against the
plan's word unrolled by hand: ``prefix`` once, then ``suffix`` repeated."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from mascot.planning import Plan
from mascot.planning.cursor import PlanCursor

NAMES = st.sampled_from(["A", "B", "C"])


def _plan(prefix, suffix) -> Plan:
    return Plan(
        start_position=(0.0, 0.0),
        start_label=None,
        prefix=tuple(prefix),
        suffix=tuple(suffix),
        prefix_states=(0,) * len(prefix),
        suffix_states=(0,) * len(suffix),
        prefix_cost=0.0,
        suffix_cost=0.0,
        suffix_weight=1.0,
        cost=0.0,
    )


def _unrolled(prefix, suffix, n: int) -> list[str]:
    word = list(prefix)
    while len(word) < n:
        word += suffix
    return word[:n]


@settings(max_examples=60, deadline=None)
@given(st.lists(NAMES, max_size=4), st.lists(NAMES, min_size=1, max_size=4), st.integers(0, 20))
def test_the_cursor_walks_the_unrolled_word(prefix, suffix, steps):
    n = 2 * (len(prefix) + len(suffix))  # enough of the word to tell two lassos apart
    word = _unrolled(prefix, suffix, steps + n)
    cursor = PlanCursor(_plan(prefix, suffix))
    assert [cursor.goal_at(k) for k in range(len(word))] == word
    for k in range(steps):
        assert cursor.next_goal == word[k] and cursor.in_suffix == (k >= len(prefix))
        cursor = cursor.reached()
        assert cursor.index < len(prefix) + len(suffix)  # completed loops are folded
    assert cursor.next_goal == word[steps]
    left = cursor.remaining()  # the rest of the word, as a lasso with the plan's loop
    assert left["suffix"] == suffix
    assert _unrolled(left["prefix"], left["suffix"], n) == word[steps:]


def test_remaining_in_the_loop_starts_where_the_agent_is():
    cursor = PlanCursor(_plan(["A"], ["B", "C"]))
    assert cursor.remaining() == {"prefix": ["A"], "suffix": ["B", "C"]}
    cursor = cursor.reached().reached()  # A, B reached: C is next
    assert cursor.remaining() == {"prefix": ["C"], "suffix": ["B", "C"]}
    cursor = cursor.reached()  # one loop done: back at the loop's start
    assert cursor.remaining() == {"prefix": [], "suffix": ["B", "C"]} and cursor.in_suffix
