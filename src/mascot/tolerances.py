"""Named numerical tolerances, one place for every module.

Each constant says what it compares. A module that needs a tolerance imports it from here
instead of writing a bare literal, so that a reader can find every use of one meaning.
"""

from __future__ import annotations

__all__ = ["TIME_EPS", "LENGTH_EPS"]

#: Slack when comparing simulated times, which are multiples ``k * dt`` computed in floating
#: point (a dwell of ``delta_d`` has passed when ``t - since >= delta_d - TIME_EPS``), s.
TIME_EPS = 1e-9

#: Slack when comparing distances and radii in the workspace, m.
LENGTH_EPS = 1e-9
