"""The Examples sections of the public functions run as doctests (as networkx's do): the
flat API (mascot.api) and the library modules whose Examples show their public names."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = (
    "mascot.api",
    "mascot.planning",
    "mascot.planning.cursor",
    "mascot.safe_input",
    "mascot.workspace",
)
"""Modules whose docstrings hold Examples; each must run at least one."""


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name):
    module = importlib.import_module(name)
    failed, attempted = doctest.testmod(module, optionflags=doctest.ELLIPSIS, verbose=False)
    assert attempted > 0, f"{name} has no Examples"
    assert failed == 0, f"{name}: {failed} of {attempted} examples failed (output above)"
