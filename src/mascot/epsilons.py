"""Floating-point slack of the library's exact comparisons, one name per meaning.

Simulated times are multiples ``k * dt`` and distances are computed in floating point, so
comparisons that are exact in the paper (a dwell of ``delta_d`` has passed, a point is in a
closed disk) allow a rounding error. Each constant says what it compares; a module that
needs one imports it from here instead of writing a bare literal, so that a reader can find
every use of one meaning.

These are not the verifier's tolerances (:class:`mascot.verify.Tolerances`): those are the
slack a judgement of a recorded run allows (6-decimal log times, message latency, speed
caps), which the user may set.
"""

from __future__ import annotations

__all__ = ["TIME_EPS", "LENGTH_EPS"]

#: Slack when comparing simulated times, which are multiples ``k * dt`` computed in floating
#: point (a dwell of ``delta_d`` has passed when ``t - since >= delta_d - TIME_EPS``), s.
TIME_EPS = 1e-9

#: Slack when comparing distances and radii in the workspace, m.
LENGTH_EPS = 1e-9
