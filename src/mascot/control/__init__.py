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
* :mod:`~mascot.control.pose_age`: that condition when the leader is sensed through a
  broadcast up to an age bound old (field mode);
* :mod:`~mascot.control.leader`: the formation leader's field at ``t_0^f``, Eq. (12);
* :mod:`~mascot.control.robots`: robot models (single integrator, unicycle through a
  look-ahead point);
* :mod:`~mascot.control.hybrid`: the mode automaton of Figure 2;
* :mod:`~mascot.control.flows`: the flows of its two modes, as objects.

See docs/control.md for the design.
"""

from __future__ import annotations

from .._lazy import load_lazy

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing
if TYPE_CHECKING:  # what the lazy names below are, for type checkers and IDEs
    from .flows import FormationFlow as FormationFlow
    from .flows import FunnelRestarted as FunnelRestarted
    from .flows import Lead as Lead
    from .flows import LeaderUnsensed as LeaderUnsensed
    from .flows import NavigationFlow as NavigationFlow
    from .flows import SafetyOverride as SafetyOverride
    from .flows import Velocity as Velocity
    from .formation import FormationLaw as FormationLaw
    from .formation import follower_velocity as follower_velocity
    from .formation import formation_error as formation_error
    from .formation import normalized_error as normalized_error
    from .formation import performance as performance
    from .formation import performance_rate as performance_rate
    from .formation import proposition_h as proposition_h
    from .formation import transformed_error as transformed_error
    from .hybrid import FormationConfirmed as FormationConfirmed
    from .hybrid import GoalReached as GoalReached
    from .hybrid import HybridState as HybridState
    from .hybrid import Mode as Mode
    from .hybrid import ReleaseReceived as ReleaseReceived
    from .hybrid import initial_state as initial_state
    from .hybrid import transition as transition
    from .k_rule import K_LADDER as K_LADDER
    from .k_rule import choose_k as choose_k
    from .k_rule import spurious_minima as spurious_minima
    from .leader import (
        leader_field as leader_field,
    )
    from .navigation import NavigationField as NavigationField
    from .navigation import avoid_set as avoid_set
    from .navigation import check_law_parameters as check_law_parameters
    from .navigation import law11 as law11
    from .navigation import nav_command as nav_command
    from .navigation import nav_velocity as nav_velocity
    from .pose_age import formation_holdable_aged as formation_holdable_aged
    from .pose_age import largest_pose_age as largest_pose_age
    from .pose_age import prediction_error_bound as prediction_error_bound
    from .robots import RobotStep as RobotStep
    from .robots import SingleIntegrator as SingleIntegrator
    from .robots import Unicycle as Unicycle
    from .robots import displacement_inputs as displacement_inputs
    from .robots import inflate_regions as inflate_regions
    from .robots import point_velocity as point_velocity
    from .robots import robot_model as robot_model
    from .robots import saturate_inputs as saturate_inputs
    from .robots import unicycle_step as unicycle_step
    from .robots import velocity_inputs as velocity_inputs
    from .safety import SafetyFilter as SafetyFilter
    from .safety import inflate_for_follower as inflate_for_follower
    from .sampled import FollowerCommand as FollowerCommand
    from .sampled import FollowerMemory as FollowerMemory
    from .sampled import SampledBounds as SampledBounds
    from .sampled import follower_command as follower_command
    from .sampled import formation_holdable as formation_holdable
    from .sampled import limit_velocity_change as limit_velocity_change
    from .sampled import sensed_leader as sensed_leader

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
    "Velocity": "flows",
    "Lead": "flows",
    "NavigationFlow": "flows",
    "FormationFlow": "flows",
    "FunnelRestarted": "flows",
    "SafetyOverride": "flows",
    "LeaderUnsensed": "flows",
    "K_LADDER": "k_rule",
    "choose_k": "k_rule",
    "spurious_minima": "k_rule",
    "leader_field": "leader",
    "NavigationField": "navigation",
    "avoid_set": "navigation",
    "nav_velocity": "navigation",
    "nav_command": "navigation",
    "check_law_parameters": "navigation",
    "law11": "navigation",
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
    "formation_holdable_aged": "pose_age",
    "largest_pose_age": "pose_age",
    "prediction_error_bound": "pose_age",
}

# the public names are the table's; type checkers read the TYPE_CHECKING imports (their
# "X as X" form re-exports X), which tests/test_control_docs.py checks against the table
if not TYPE_CHECKING:
    __all__ = list(_LAZY)


def __getattr__(name: str) -> object:
    """Import a public name on first access (PEP 562)."""
    return load_lazy(__name__, _LAZY, globals(), name)


def __dir__() -> list[str]:
    """The public names, loaded or not."""
    return sorted(set(globals()) | set(_LAZY))
