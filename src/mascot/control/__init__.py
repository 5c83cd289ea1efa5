"""Continuous control (Section IV-A) and the hybrid controller (Section IV-E).

One module per concept; the public names are re-exported here:

* :mod:`~mascot.control.navigation`: navigation functions, Eq. (10)-(12), the law (11),
  Lemma 1;
* :mod:`~mascot.control.k_rule`: the rule for ``k = "auto"`` (spurious minima of Eq. (10));
* :mod:`~mascot.control.formation`: prescribed-performance formation control,
  Eq. (3)-(6), (13), (14);
* :mod:`~mascot.control.integrate`: the follower's closed loop over one control period,
  keeping ``mu_hat < 1`` in the numerics (Lemma 2);
* :mod:`~mascot.control.safety`: beyond the paper, the follower keeps its own ``G !R``;
* :mod:`~mascot.control.hybrid`: the mode automaton of Figure 2.

See docs/control.md for the design.
"""

from __future__ import annotations

from .formation import (
    FormationLaw,
    follower_velocity,
    formation_error,
    normalized_error,
    performance,
    performance_rate,
    proposition_h,
    transformed_error,
)
from .hybrid import (
    FormationConfirmed,
    GoalReached,
    HybridState,
    Mode,
    ReleaseReceived,
    initial_state,
    transition,
)
from .integrate import FollowerStep, integrate_follower
from .k_rule import K_LADDER, choose_k, spurious_minima
from .navigation import NavigationField, avoid_set, nav_velocity
from .safety import SafetyFilter, inflate_for_follower

__all__ = [
    "NavigationField",
    "avoid_set",
    "nav_velocity",
    "choose_k",
    "spurious_minima",
    "K_LADDER",
    "FormationLaw",
    "performance",
    "performance_rate",
    "formation_error",
    "normalized_error",
    "transformed_error",
    "proposition_h",
    "follower_velocity",
    "integrate_follower",
    "FollowerStep",
    "SafetyFilter",
    "inflate_for_follower",
    "Mode",
    "HybridState",
    "GoalReached",
    "FormationConfirmed",
    "ReleaseReceived",
    "initial_state",
    "transition",
]
