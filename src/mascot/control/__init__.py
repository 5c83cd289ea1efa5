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
* :mod:`~mascot.control.sampled`: the follower's law as a robot runs it (sampled data,
  zero-order hold, own sensing) and the condition under which it holds the funnel;
* :mod:`~mascot.control.leader`: the formation leader's field at ``t_0^f``, Eq. (12);
* :mod:`~mascot.control.robots`: robot models (single integrator, unicycle through a
  look-ahead point);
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
from .leader import leader_field
from .navigation import NavigationField, avoid_set, nav_velocity
from .robots import (
    RobotStep,
    SingleIntegrator,
    Unicycle,
    displacement_inputs,
    inflate_regions,
    point_velocity,
    robot_model,
    saturate_inputs,
    unicycle_step,
    velocity_inputs,
)
from .safety import SafetyFilter, inflate_for_follower
from .sampled import (
    FollowerCommand,
    FollowerMemory,
    SampledBounds,
    follower_command,
    formation_holdable,
    limit_velocity_change,
    sensed_leader,
)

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
    "SampledBounds",
    "FollowerMemory",
    "FollowerCommand",
    "follower_command",
    "formation_holdable",
    "sensed_leader",
    "limit_velocity_change",
    "leader_field",
    "SingleIntegrator",
    "Unicycle",
    "RobotStep",
    "robot_model",
    "unicycle_step",
    "point_velocity",
    "velocity_inputs",
    "saturate_inputs",
    "displacement_inputs",
    "inflate_regions",
    "Mode",
    "HybridState",
    "GoalReached",
    "FormationConfirmed",
    "ReleaseReceived",
    "initial_state",
    "transition",
]
