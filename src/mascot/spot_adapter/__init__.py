"""The one package that talks to Spot (LTL parsing and LTL-to-Büchi translation).

No Spot object leaves this package: formulas come in as strings, automata go out as
:class:`mascot.automaton.Automaton` tables, and verdicts as plain Python values.

References: Section II-A of the paper (LTL, Büchi automata, sc-LTL); Spot's ``translate``
replaces the ltl2ba translation [20] the paper used.

Modules, one job each: :mod:`._spot` (importing Spot, parsing, the one-hot letters'
BDDs), :mod:`.formulas` (propositions and classes of formulas), :mod:`.translation`
(LTL to automata), :mod:`.words` (judging words), :mod:`.monitor` (one-hot tables for
the trace monitor). Their public names are re-exported here.
"""

from ._spot import SPOT_INSTALL_HINT, Verdict, require_spot
from .formulas import (
    check_formula,
    formula_props,
    is_cosafe,
    mp_class,
    quote_props,
    recurrence_body,
    top_conjuncts,
    uses_next,
)
from .monitor import OneHotTable, one_hot_tables
from .translation import translate
from .words import accepts_lasso, forbidden_by_safety, prefix_verdict, satisfiable_on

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
    "Verdict",
]
