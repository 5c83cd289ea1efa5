"""The common path in a few calls: build or load a scenario, plan, simulate, verify, draw.

These are the functions of the flat API (``mascot.build_scenario``, ``mascot.plan_scenario``,
``mascot.verify_run``, ...) that are more than a re-export; docs/library.md is the tour.
Everything that consumes a run takes a :data:`RunLike`: its
:class:`~mascot.run.record.RunRecord` (what :func:`~mascot.sim.world.simulate` returns, in
memory, no files written, or what :func:`~mascot.run.read.load_run` read), or the path of a
run directory.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

if TYPE_CHECKING:
    from .planning import Plan
    from .run.record import RunFrames, RunRecord
    from .scenario import Scenario
    from .verify import Report, Tolerances

__all__ = [
    "RunLike",
    "build_scenario",
    "check_scenario",
    "load_case_study",
    "plan_agent",
    "plan_scenario",
    "as_record",
    "to_record",
    "to_pandas",
    "verify_run",
    "render_all",
]

RunLike: TypeAlias = "RunRecord | str | os.PathLike[str]"
"""A run: its record (simulated, or read), or the path of its run directory."""

CASE_STUDY_RESOURCE = "paper_case_study.toml"
"""The case study's scenario file, shipped in ``mascot/data/``."""


# ---------------------------------------------------------------------------- scenarios


def _plain(value: Any) -> Any:
    """Pydantic models, tuples and mappings as the plain data a TOML file would give."""
    from pydantic import BaseModel

    if isinstance(value, BaseModel):
        return value.model_dump(by_alias=True, exclude_none=True)
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def build_scenario(*, source: str = "<code>", **fields: Any) -> Scenario:
    """A validated scenario from typed parts (or plain values), built in code.

    The same checks as a scenario file (docs/scenario-format.md): field types and ranges,
    then the cross-field rules of Sections III-A to III-C (disjoint regions inside the
    workspace, symmetric neighbour sets ``N_i``, LTL tasks over existing regions, co-safe
    requests between neighbours, the funnel ``rho0 > rho_inf > 0`` of Eq. (5)).

    Parameters
    ----------
    source
        Names the scenario in error messages (where a file would give its path).
    **fields
        The fields of :class:`~mascot.scenario.Scenario`: ``workspace``
        (:class:`~mascot.scenario.WorkspaceSpec`), ``regions``
        (:class:`~mascot.scenario.RegionSpec`), ``agents``
        (:class:`~mascot.scenario.AgentSpec`), ``comm_radius``, ``dwell_time``,
        ``horizon``, and optionally ``name``, ``description``, ``requests``
        (:class:`~mascot.scenario.RequestSpec`), ``controller``
        (:class:`~mascot.scenario.ControllerSpec`), ``planner``
        (:class:`~mascot.scenario.PlannerSpec`). Each part may also be a plain mapping
        with the keys of the file format.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        One line naming ``source``, the field (and the agent, region or request) and the
        reason, e.g. ``<code>: regions: regions A and B overlap``.

    Examples
    --------
    >>> from mascot import AgentSpec, RegionSpec, WorkspaceSpec, build_scenario
    >>> sc = build_scenario(
    ...     workspace=WorkspaceSpec(center=(0, 0), radius=3),
    ...     regions=[RegionSpec(name="A", center=(1, 0), radius=0.3),
    ...              RegionSpec(name="B", center=(-1, 0), radius=0.3)],
    ...     agents=[AgentSpec(id="1", start=(0, 1), neighbors=(), task="GF A & GF B")],
    ...     comm_radius=2, dwell_time=0.1, horizon=10)
    >>> sc.agents[0].task
    'GF A & GF B'
    """
    from .scenario import parse_scenario

    return parse_scenario({k: _plain(v) for k, v in fields.items()}, source=source)


def check_scenario(scenario: Scenario) -> Scenario:
    """Validate a scenario made or changed in code (e.g. with ``model_copy(update=...)``).

    Constructing the pydantic models checks each field alone; this also applies the
    cross-field rules of :func:`build_scenario`. Use it after ``model_copy``, which
    pydantic does not validate.

    Parameters
    ----------
    scenario
        The scenario to check; its ``source`` names it in error messages.

    Returns
    -------
    Scenario
        An equal, validated scenario.

    Raises
    ------
    ScenarioError
        One line naming the source, the field and the reason.

    Examples
    --------
    >>> import mascot
    >>> base = mascot.load_case_study()
    >>> wider = mascot.check_scenario(base.model_copy(update={"comm_radius": 3.0}))
    >>> wider.comm_radius
    3.0
    """
    from .scenario import parse_scenario

    return parse_scenario(_plain(scenario), source=scenario.source)


def load_case_study() -> Scenario:
    """The paper's case study (Section V), from the scenario file shipped with mascot.

    Returns
    -------
    Scenario
        The scenario of ``scenarios/paper_case_study.toml`` (docs/case-study.md).

    Examples
    --------
    >>> import mascot
    >>> sc = mascot.load_case_study()
    >>> [a.id for a in sc.agents], sc.horizon
    (['1', '2', '3', '4'], 20.0)
    """
    from .scenario import load_scenario

    ref = resources.files("mascot").joinpath("data", CASE_STUDY_RESOURCE)
    with resources.as_file(ref) as path:
        return load_scenario(path)


# ----------------------------------------------------------------------------- planning


def plan_agent(scenario: Scenario, agent: str) -> Plan:
    """The initial plan of one agent (Section IV-D1), as ``mascot plan`` prints it.

    Uses the scenario's ``planner.objective`` and ``planner.suffix_weight``; call
    :func:`~mascot.planning.plan_task` to choose them. docs/planning.md explains the two
    objectives: ``optimal`` (the library default) minimises ``cost(prefix) + w *
    cost(suffix)`` over all lassos, ``restricted`` lets the loop start only at an accepting
    state, as the paper's reference [26] does (the case study uses it).

    Parameters
    ----------
    scenario
        A validated scenario.
    agent
        The agent's id.

    Returns
    -------
    Plan
        ``plan.notation(f"tau_{agent}")`` prints it in the paper's notation.

    Raises
    ------
    KeyError
        No agent has this id.
    InfeasibleTaskError
        No accepting run exists for the agent's task on this workspace.

    Examples
    --------
    >>> import mascot
    >>> plan = mascot.plan_agent(mascot.load_case_study(), "1")
    >>> plan.notation("tau_1"), round(plan.cost, 2)
    ('tau_1 = R2 R5 R6 (R3 R6)^w', 17.64)
    """
    from .planning import plan_task

    spec = scenario.agent(agent)
    return plan_task(
        scenario.workspace_geometry(),
        spec.start,
        spec.task,
        **scenario.planner.options(),
        agent=spec.id,
    )


def plan_scenario(scenario: Scenario) -> dict[str, Plan]:
    """Every agent's initial plan (Section IV-D1), in scenario order (see :func:`plan_agent`).

    Parameters
    ----------
    scenario
        A validated scenario.

    Returns
    -------
    dict of str to Plan
        ``agent id -> Plan``.

    Raises
    ------
    InfeasibleTaskError
        An agent's task has no accepting run; ``err.agent`` names the agent.

    Examples
    --------
    >>> import mascot
    >>> plans = mascot.plan_scenario(mascot.load_case_study())
    >>> {agent: plan.suffix for agent, plan in plans.items()}
    {'1': ('R3', 'R6'), '2': ('R5', 'R2'), '3': ('R5',), '4': ('R3', 'R4')}
    """
    return {a.id: plan_agent(scenario, a.id) for a in scenario.agents}


# ---------------------------------------------------------------------------------- runs


def as_record(run: RunLike) -> RunRecord:
    """A run as the :class:`~mascot.run.record.RunRecord` that verify and viz read.

    Parameters
    ----------
    run
        A ``RunRecord`` (returned as it is: what ``simulate`` returns, or what ``load_run``
        read) or a run directory (read by :func:`~mascot.run.read.load_run`).

    Returns
    -------
    RunRecord

    Raises
    ------
    RunDirError
        A run directory that is missing or malformed (one line naming file and reason).
    TypeError
        ``run`` is neither.

    Examples
    --------
    >>> import mascot
    >>> sc = mascot.build_scenario(
    ...     workspace={"center": [0, 0], "radius": 3},
    ...     regions=[{"name": "A", "center": [1, 0], "radius": 0.3}],
    ...     agents=[{"id": "1", "start": [0, 1], "neighbors": [], "task": "GF A"}],
    ...     comm_radius=2, dwell_time=0.1, horizon=1)
    >>> record = mascot.as_record(mascot.simulate(sc))
    >>> record.t_end, record.dt, len(record.trajectories["1"])
    (1.0, 0.01, 101)
    """
    from .run.record import RunRecord

    if isinstance(run, RunRecord):
        return run
    if isinstance(run, str | os.PathLike):
        from .run.read import load_run

        return load_run(run)
    raise TypeError(f"expected a RunRecord or a run directory, got {type(run).__name__}")


def to_record(result: RunRecord, *, run_dir: str | os.PathLike[str] | None = None) -> RunRecord:
    """The record of a simulated run, without writing files: ``result`` itself (the world
    builds the record once, equal to what ``load_run`` reads back from its files), named
    ``run_dir`` in messages and reports when given.

    Parameters
    ----------
    result
        What :func:`~mascot.sim.world.simulate` returned.
    run_dir
        What the record calls its directory (nothing is read or written there).

    Returns
    -------
    RunRecord
    """
    if run_dir is None:
        return result
    from dataclasses import replace

    return replace(result, run_dir=Path(run_dir))


def to_pandas(run: RunLike) -> RunFrames:
    """A run's trajectories, events and formation errors as pandas DataFrames
    (:meth:`~mascot.run.record.RunRecord.to_pandas`).

    Parameters
    ----------
    run
        A ``RunRecord`` or a run directory.

    Returns
    -------
    RunFrames
        ``.trajectory``, ``.events`` and ``.formation``.

    Raises
    ------
    ImportError
        pandas is not installed (the message says how to install it).
    RunDirError
        A run directory that is missing or malformed.

    Examples
    --------
    >>> frames = mascot.to_pandas("out/run")                      # doctest: +SKIP
    >>> frames.trajectory.groupby("agent")["mode"].value_counts()  # doctest: +SKIP
    """
    from .run.record import _pandas

    _pandas()  # the hint, before a run directory is read
    return as_record(run).to_pandas()


def verify_run(run: RunLike, *, tolerances: Tolerances | None = None) -> Report:
    """Judge a run against every agent's specification, Eqs. (7)-(9) (docs/verification.md).

    Per agent: the local task ``phi_i^1`` on its region trace, every service it confirmed
    (Eq. (8)), every formation it led (Eq. (9), ``h_ij`` recomputed from the trajectories),
    the protocol of Section IV-C, and the agreement of the records with each other.

    Parameters
    ----------
    run
        The run: the ``RunRecord`` straight from :func:`~mascot.sim.world.simulate`
        (nothing is written) or read, or a run directory (``mascot verify DIR``).
    tolerances
        Slack of the comparisons; default :class:`~mascot.verify.Tolerances` (one log
        period).

    Returns
    -------
    Report
        ``report.ok`` when nothing is violated; ``report.format_text()`` is what ``mascot
        verify`` prints.

    Raises
    ------
    RunDirError
        A run directory that is missing or malformed.

    Examples
    --------
    >>> import mascot
    >>> sc = mascot.build_scenario(
    ...     workspace={"center": [0, 0], "radius": 3},
    ...     regions=[{"name": "A", "center": [1, 0], "radius": 0.3},
    ...              {"name": "B", "center": [-1, 0], "radius": 0.3}],
    ...     agents=[{"id": "1", "start": [0, 1], "neighbors": [], "task": "GF A & GF B"}],
    ...     comm_radius=2, dwell_time=0.1, horizon=4)
    >>> report = mascot.verify_run(mascot.simulate(sc))
    >>> report.ok, len(report.violations)
    (True, 0)
    """
    from .verify import verify_record

    return verify_record(as_record(run), tolerances=tolerances)


def render_all(run: RunLike, out_dir: str | os.PathLike[str], **options: Any) -> list[Path]:
    """Write every figure of a run into ``out_dir/figures/`` (what ``mascot figures`` does).

    Figure 3's snapshots, Figure 4's engagement chart and formation errors, and the
    animation (docs/figures.md). A run in memory is drawn from its record: no run file is
    written, only the figures.

    Parameters
    ----------
    run
        A ``RunRecord`` or a run directory.
    out_dir
        Where ``figures/`` is created.
    **options
        Passed to :func:`mascot.viz.render_all` (e.g. ``animation=False``, ``dpi=100``).

    Returns
    -------
    list of Path
        The files written.
    """
    from .viz import render_all as _render_all

    return _render_all(as_record(run), Path(out_dir), **options)
