"""mascot plan's output off a terminal without rich (mascot.cli.plain): the same bytes as
rich's Console, for every table and line it renders itself."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rich.console import Console

from mascot.cli.plain import PlainConsole, PlainTable, plain_width, wrap_line
from mascot.cli.plan import initial_plans, print_plans
from mascot.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))

WORDS = st.sampled_from(
    ["a", "tau_1", "=", "R2", "(R3", "R6)^w", "objective", "restricted:", "the", "x" * 17, "ms"]
)
SPACES = st.sampled_from(["", " ", "  "])
TEXT = st.lists(st.tuples(WORDS, SPACES), max_size=30).map(lambda ws: "".join(a + b for a, b in ws))
CELL = st.lists(WORDS, max_size=4).map(" ".join)


def rich_text(obj: object, width: int) -> str:
    buf = io.StringIO()
    Console(file=buf, width=width).print(obj)
    return buf.getvalue()


@settings(max_examples=400, deadline=None)
@given(text=TEXT, width=st.integers(20, 120))
def test_a_line_is_wrapped_as_rich_wraps_it(text, width):
    got = wrap_line(text, width)
    if got is not None:
        assert got == rich_text(text, width)


@settings(max_examples=300, deadline=None)
@given(
    title=CELL,
    columns=st.lists(st.tuples(CELL, st.sampled_from(["left", "right"])), min_size=1, max_size=5),
    data=st.data(),
    width=st.integers(20, 120),
)
def test_a_table_is_drawn_as_rich_draws_it(title, columns, data, width):
    rows = data.draw(st.lists(st.tuples(*[CELL] * len(columns)), max_size=5))
    table = PlainTable(title, columns, rows)
    got = table.render(width)
    if got is not None:
        assert got == rich_text(table.rich(), width)


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda p: p.stem)
@pytest.mark.parametrize("width", [40, 80, 200])
def test_plan_output_is_richs_byte_for_byte(scenario, width, capsys):
    """Every shipped scenario's plan table and lines, as rich prints them at the width;
    what the plain console cannot render (too wide a table) goes to rich itself."""
    sc = load_scenario(scenario)
    plans = initial_plans(sc)
    buf = io.StringIO()
    print_plans(sc, plans, Console(file=buf, width=width))
    print_plans(sc, plans, PlainConsole(width))
    assert capsys.readouterr().out == buf.getvalue()


def test_the_width_is_richs_and_control_codes_mean_rich(monkeypatch):
    class Pipe(io.StringIO):
        encoding = "utf-8"

    for var in ("FORCE_COLOR", "TTY_COMPATIBLE", "TTY_INTERACTIVE", "JUPYTER_COLUMNS"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("COLUMNS", "97")
    assert plain_width(Pipe()) == 97 == Console(file=Pipe()).width
    monkeypatch.setenv("FORCE_COLOR", "1")
    assert plain_width(Pipe()) is None  # rich would write colour codes: let rich write

    class Latin(Pipe):
        encoding = "latin-1"

    monkeypatch.delenv("FORCE_COLOR")
    assert plain_width(Latin()) is None  # rich would draw ASCII boxes


def test_quiet_prints_nothing_and_the_rest_goes_to_rich(capsys):
    PlainConsole(80, quiet=True).print("hello")
    assert capsys.readouterr().out == ""
    PlainConsole(80).print("[bold]markup[/bold] is rich's")
    assert capsys.readouterr().out == "markup is rich's\n"


def test_a_closed_pipe_ends_the_command_as_rich_does(tmp_path):
    """A reader that went away: exit status 1 and nothing on standard error, as rich's
    console does (its on_broken_pipe)."""
    import subprocess
    import sys

    prog = (
        "import os, sys\n"
        "r, w = os.pipe(); os.close(r); os.dup2(w, 1)\n"
        "from mascot.cli.plain import PlainConsole\n"
        "PlainConsole(80).print('hello')\n"
    )
    out = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True)
    assert (out.returncode, out.stderr) == (1, "")
