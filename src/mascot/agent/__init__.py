"""The agent of Figure 1, one module per part.

* :mod:`~mascot.agent.agent`: the composer, :class:`Agent`, and what crosses its boundary
  (:class:`Observation` in, :class:`StepResult` out, the :class:`Stepper` interface);
* :mod:`~mascot.agent.monitor`: the event monitor (Section IV-B);
* :mod:`~mascot.agent.protocol`, :mod:`~mascot.agent.messages`: communication, the
  confirm / deny / priority rules of Section IV-C and the messages they exchange;
* :mod:`~mascot.agent.events`: the records of events (b)-(d) and of the run;
* :mod:`~mascot.agent.period`: one control period's context and the actions the parts return;
* :mod:`~mascot.agent.transport`: the radio between agents, as an interface.

The planner and the hybrid controller, Figure 1's other two parts, are the packages
:mod:`mascot.planning` and :mod:`mascot.control`.
"""

from .agent import (
    Agent,
    AgentConfig,
    Event,
    FormationStatus,
    Observation,
    PlanStatus,
    Stepper,
    StepResult,
    Velocity,
    agent_config,
    agent_from_scenario,
    agents_from_scenario,
)

__all__ = [
    "Observation",
    "Velocity",
    "FormationStatus",
    "StepResult",
    "PlanStatus",
    "Stepper",
    "Event",
    "AgentConfig",
    "Agent",
    "agent_config",
    "agent_from_scenario",
    "agents_from_scenario",
]
