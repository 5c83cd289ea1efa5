"""Another import path of :mod:`mascot.epsilons`: the same two constants, the same objects.

The modules that import ``TIME_EPS`` / ``LENGTH_EPS`` from here get exactly
:data:`mascot.epsilons.TIME_EPS` and :data:`mascot.epsilons.LENGTH_EPS`; new code imports
:mod:`mascot.epsilons`, whose name says what the constants are (floating-point slack, not
the verifier's :class:`mascot.verify.Tolerances`).
"""

from __future__ import annotations

from .epsilons import LENGTH_EPS, TIME_EPS

__all__ = ["TIME_EPS", "LENGTH_EPS"]
