"""Continuous control (Section IV-A) and the hybrid controller (Section IV-E).

One module per concept; the public names are re-exported here:

* :mod:`~mascot.control.navigation`: navigation functions, Eq. (10)-(12), the law (11),
  Lemma 1;
* :mod:`~mascot.control.k_rule`: the rule for ``k = "auto"`` (spurious minima of Eq. (10));
* :mod:`~mascot.control.formation`: prescribed-performance formation control,
  Eq. (3)-(6), (13), (14);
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

from .._lazy import load_lazy

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing
if TYPE_CHECKING:  # what the lazy names below are, for type checkers and IDEs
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
    from .k_rule import K_LADDER, choose_k, spurious_minima
    from .leader import leader_field
    from .navigation import NavigationField, avoid_set, nav_command, nav_velocity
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

# name -> submodule that defines it; imported by __getattr__ on first access, so that
# importing one submodule (e.g. the scenario validator's mascot.control.sampled) does not
# load every controller and the rule for k.
_LAZY: dict[str, str] = {
    "FormationLaw": "formation",
    "follower_velocity": "formation",
    "formation_error": "formation",
    "normalized_error": "formation",
    "performance": "formation",
    "performance_rate": "formation",
    "proposition_h": "formation",
    "transformed_error": "formation",
    "FormationConfirmed": "hybrid",
    "GoalReached": "hybrid",
    "HybridState": "hybrid",
    "Mode": "hybrid",
    "ReleaseReceived": "hybrid",
    "initial_state": "hybrid",
    "transition": "hybrid",
    "K_LADDER": "k_rule",
    "choose_k": "k_rule",
    "spurious_minima": "k_rule",
    "leader_field": "leader",
    "NavigationField": "navigation",
    "avoid_set": "navigation",
    "nav_velocity": "navigation",
    "nav_command": "navigation",
    "RobotStep": "robots",
    "SingleIntegrator": "robots",
    "Unicycle": "robots",
    "displacement_inputs": "robots",
    "inflate_regions": "robots",
    "point_velocity": "robots",
    "robot_model": "robots",
    "saturate_inputs": "robots",
    "unicycle_step": "robots",
    "velocity_inputs": "robots",
    "SafetyFilter": "safety",
    "inflate_for_follower": "safety",
    "FollowerCommand": "sampled",
    "FollowerMemory": "sampled",
    "SampledBounds": "sampled",
    "follower_command": "sampled",
    "formation_holdable": "sampled",
    "limit_velocity_change": "sampled",
    "sensed_leader": "sampled",
}

__all__ = [
    "NavigationField",
    "avoid_set",
    "nav_velocity",
    "nav_command",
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


def __getattr__(name: str) -> object:
    """Import a public name on first access (PEP 562)."""
    return load_lazy(__name__, _LAZY, globals(), name)


def __dir__() -> list[str]:
    """The public names, loaded or not."""
    return sorted(set(globals()) | set(__all__))
