"""Scenario rules: the cross-field checks of Sections III-A to III-C, which call Spot and
the controller.

:func:`check_rules` runs them on a scenario whose fields passed the schema, one function
per part of the file: :func:`_check_regions` (the valid workspace, checked once, where
the :class:`~mascot.workspace.Workspace` is made), :func:`_check_agents`,
:func:`_check_requests` and :func:`_check_timing`. Every problem is one
:class:`~mascot.errors.ScenarioError` line naming the file, the field (and the agent or
request) and the reason.

This module stands above :mod:`mascot.control`: :func:`formation_unholdable` hands the
request's plain numbers to :func:`mascot.control.sampled.formation_holdable`, and
``control`` never imports the scenario.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..automaton import NO_REGION, Automaton
from ..errors import FormulaError, ScenarioError, WorkspaceError
from ..workspace import Workspace
from .limits import MAX_AGENT_SAMPLES, MAX_SAMPLES
from .schema import RequestSpec, Scenario, TriggerAt

__all__ = ["check_rules", "formation_unholdable"]


def check_rules(sc: Scenario) -> Scenario:
    """Apply the cross-field rules to a scenario whose fields are valid.

    Parameters
    ----------
    sc
        The scenario as the schema validated it.

    Returns
    -------
    Scenario
        The scenario, with tasks whose region names Spot would misread quoted (see
        :func:`mascot.spot_adapter.quote_props`) and its workspace geometry kept.

    Raises
    ------
    ScenarioError
        One line naming the file, the field and the reason.
    """
    ws = _check_regions(sc)
    sc = _quote_tasks(sc, ws.names)
    _check_agents(sc, ws)
    _check_requests(sc, ws)
    _check_timing(sc)
    sc._geometry = ws
    return sc


def _check_regions(sc: Scenario) -> Workspace:
    """Regions: the valid workspace of Section III-A and [24], checked once, here.

    Unique names, every region strictly inside ``pi_B``, pairwise disjoint
    (:func:`mascot.workspace.validate_geometry`). Returns the
    :class:`~mascot.workspace.Workspace`, which the scenario keeps.
    """
    try:
        return sc.workspace_geometry()
    except WorkspaceError as err:
        raise ScenarioError(sc.source, err.field, err.reason) from None


def _quote_tasks(sc: Scenario, names: Sequence[str]) -> Scenario:
    """Quote region names that Spot would read as operators (``Ftrue``, ``FR2``) in tasks."""
    from .. import spot_adapter  # noqa: PLC0415

    agents = tuple(
        a.model_copy(update={"task": spot_adapter.quote_props(a.task, names)}) for a in sc.agents
    )
    requests = tuple(
        r.model_copy(update={"task": spot_adapter.quote_props(r.task, names)}) for r in sc.requests
    )
    if agents == sc.agents and requests == sc.requests:
        return sc
    out = sc.model_copy(update={"agents": agents, "requests": requests})
    out._geometry = sc._geometry
    return out


def _check_agents(sc: Scenario, ws: Workspace) -> None:
    """Agents: unique ids, starts inside ``pi_B``, neighbours exist, ``N_i`` symmetric
    (Section III-A), local tasks ``phi_i^1`` in LTL without X over region names (II-A)."""
    src = sc.source
    ids: dict[str, int] = {}
    for i, agent in enumerate(sc.agents):
        if agent.id in ids:
            raise ScenarioError(src, f"agents[{i}].id", f"duplicate agent id '{agent.id}'")
        ids[agent.id] = i
    for i, agent in enumerate(sc.agents):
        where, who = f"agents[{i}]", f" (agent {agent.id})"
        if not ws.inside(agent.start):
            raise ScenarioError(
                src, f"{where}.start{who}", f"{list(agent.start)} lies outside the workspace"
            )
        if agent.robot.model == "unicycle":
            rb = agent.robot
            q = (
                agent.start[0] + rb.offset * math.cos(rb.theta),
                agent.start[1] + rb.offset * math.sin(rb.theta),
            )
            if not ws.inside(q):
                raise ScenarioError(
                    src,
                    f"{where}.robot.theta{who}",
                    f"the control point {[round(q[0], 4), round(q[1], 4)]} ({rb.offset} m "
                    "ahead of the start) lies outside the workspace: turn the robot inwards",
                )
        for n in agent.neighbors:
            if n not in ids:
                raise ScenarioError(
                    src, f"{where}.neighbors{who}", f"neighbour '{n}' does not exist"
                )
            if n == agent.id:
                raise ScenarioError(
                    src, f"{where}.neighbors{who}", "an agent cannot be its own neighbour"
                )
            if agent.id not in sc.agents[ids[n]].neighbors:
                raise ScenarioError(
                    src,
                    f"{where}.neighbors{who}",
                    f"'{n}' is a neighbour of '{agent.id}' but '{agent.id}' is not a "
                    f"neighbour of '{n}' (the paper requires j in N_i iff i in N_j)",
                )
        _check_task(src, f"{where}.task{who}", agent.task, ws.names, request=False)


def _check_requests(sc: Scenario, ws: Workspace) -> None:
    """Requests (Section III-B), each by :func:`_check_request`, then rules across requests.

    A rule that needs more than one request's own fields, or a simulation of the leader's
    route (e.g. whether a formation can be held along it), belongs after the loop.
    """
    seen: dict[str, int] = {}
    for i, req in enumerate(sc.requests):
        _check_request(sc, ws, i, req, seen)


def _check_request(
    sc: Scenario, ws: Workspace, i: int, req: RequestSpec, seen: dict[str, int]
) -> None:
    """One request: a unique name, between neighbours, a satisfiable sc-LTL task, the
    fields of its kind (:func:`_check_formation`) and a trigger time within the horizon.
    ``seen`` maps the names of earlier requests to their index; this one is added."""
    src = sc.source
    where, who = f"requests[{i}]", f" (request {req.name})"
    if req.name in seen:
        raise ScenarioError(
            src, f"{where}.name{who}", f"duplicate request name (also requests[{seen[req.name]}])"
        )
    seen[req.name] = i
    ids = {a.id: a for a in sc.agents}
    for role, aid in (("from", req.from_), ("to", req.to)):
        if aid not in ids:
            raise ScenarioError(src, f"{where}.{role}{who}", f"agent '{aid}' does not exist")
    if req.from_ == req.to:
        raise ScenarioError(src, f"{where}.to{who}", "an agent cannot send a request to itself")
    if req.to not in ids[req.from_].neighbors:
        raise ScenarioError(
            src, f"{where}{who}", f"agents '{req.from_}' and '{req.to}' are not neighbours"
        )
    aut = _check_task(src, f"{where}.task{who}", req.task, ws.names, request=True)
    if req.kind == "formation":
        assert aut is not None
        _check_formation(sc, ws, req, aut, where, who)
    else:
        for key in ("offset", "rho0", "rho_inf", "rate", "gain"):
            if getattr(req, key) is not None:
                raise ScenarioError(
                    src, f"{where}.{key}{who}", "only a formation request takes this field"
                )
    if isinstance(req.trigger, TriggerAt) and req.trigger.at > sc.horizon:
        raise ScenarioError(
            src,
            f"{where}.trigger{who}",
            f"time {req.trigger.at} lies after the horizon {sc.horizon}",
        )


def _check_formation(
    sc: Scenario, ws: Workspace, req: RequestSpec, aut: Automaton, where: str, who: str
) -> None:
    """One formation request: the funnel of Eq. (5) and the offset of Eq. (3).

    Eq. (5) needs ``rho0 > rho_inf > 0`` and ``rate > 0``. The offset ``c_ij`` must be one a
    pair of positions can realise, where that is decidable from the file alone
    (docs/deviations.md, item 25): ``|c_ij| < r`` (the pair stays in range), and for every
    region the leader's formation task must enter on every trace, some leader position in
    it puts the follower's place ``p_from - c_ij`` inside ``pi_B``.
    """
    src = sc.source
    for key in ("offset", "rho0", "rho_inf", "rate"):
        if getattr(req, key) is None:
            raise ScenarioError(
                src, f"{where}.{key}{who}", "missing field (required for a formation)"
            )
    assert req.rho0 is not None and req.rho_inf is not None and req.offset is not None
    if req.rho_inf >= req.rho0:
        raise ScenarioError(
            src, f"{where}.rho_inf{who}", f"must be < rho0 = {req.rho0}, got {req.rho_inf}"
        )
    norm = math.hypot(*req.offset)
    if norm >= sc.comm_radius:
        raise ScenarioError(
            src,
            f"{where}.offset{who}",
            f"|offset| = {norm:.6g} >= comm_radius = {sc.comm_radius:g}: in formation the two "
            "agents would be out of communication range",
        )
    ox, oy = req.offset
    later = {aut.column(n) for n in ws.names}
    first = later | {NO_REGION}
    for prop in aut.props:
        # A region the leader must enter on every trace of its formation task (the task
        # and G !prop have no common trace) ...
        c = aut.column(prop)
        if aut.has_accepting_run(first - {c}, later - {c}):
            continue
        # ... where the follower's place p - offset must be inside pi_B for some p in it.
        reg = ws.regions[ws.index(prop)]
        gap = math.dist((reg.center[0] - ox, reg.center[1] - oy), ws.center)
        if gap >= ws.radius + reg.radius:
            raise ScenarioError(
                src,
                f"{where}.offset{who}",
                f"no position in region {prop}, which the formation task must reach, puts "
                f"the follower at p - offset inside the workspace",
            )
    # Sampled data (docs/control.md section 9): the follower's command must keep
    # mu/rho < 1 at every sample at this scenario's control period.
    why = formation_unholdable(sc, req)
    if why is not None:
        raise ScenarioError(
            src, f"{where}{who}", f"cannot be held at dt = {sc.controller.dt}: {why}"
        )


def _check_timing(sc: Scenario) -> None:
    """The control period, the horizon in periods (MAX_SAMPLES, MAX_AGENT_SAMPLES) and the
    follower's safety margin, which must leave room in ``pi_B``."""
    src, ctl = sc.source, sc.controller
    if ctl.dt > sc.dwell_time:
        raise ScenarioError(src, "controller.dt", f"must not exceed dwell_time = {sc.dwell_time}")
    samples = sc.horizon / ctl.dt
    if samples > MAX_SAMPLES:
        raise ScenarioError(
            src,
            "horizon",
            f"{sc.horizon:g} s is {samples:.6g} control periods of {ctl.dt:g} s: at most "
            f"{MAX_SAMPLES} are allowed",
        )
    if samples * len(sc.agents) > MAX_AGENT_SAMPLES:
        raise ScenarioError(
            src,
            "horizon",
            f"{len(sc.agents)} agents for {samples:.6g} control periods: at most "
            f"{MAX_AGENT_SAMPLES} agent-periods are allowed",
        )
    if ctl.safety_margin >= sc.workspace.radius:
        raise ScenarioError(
            src,
            "controller.safety_margin",
            f"must be < the workspace radius {sc.workspace.radius:g}, got {ctl.safety_margin:g}",
        )


def formation_unholdable(sc: Scenario, r: RequestSpec) -> str | None:
    """Why the follower of formation request ``r`` cannot hold its funnel at every sample
    of ``sc``'s period (``control.sampled.formation_holdable``), or ``None``.

    The leader's speed bound is ``controller.speed``, its change bound
    ``controller.leader_change``; the follower's speed limit is ``controller.follower_speed``
    and its robot's control-point speed limit, whichever is smaller.

    Parameters
    ----------
    sc
        The scenario (its controller and agents).
    r
        A formation request with its funnel fields set.
    """
    from ..control.sampled import formation_holdable  # noqa: PLC0415

    ctl = sc.controller
    v_f = ctl.follower_speed_limit(sc.agent(r.to).robot)
    off = r.offset or (0.0, 0.0)
    assert r.rho0 is not None and r.rho_inf is not None and r.rate is not None
    return formation_holdable(
        r.rho0,
        r.rho_inf,
        r.rate,
        r.gain if r.gain is not None else ctl.formation_gain,
        off,
        ctl.dt,
        ctl.speed,
        v_f,
        leader_change=ctl.leader_change,
        comm_radius=sc.comm_radius,
    )


def _check_task(
    src: str, field: str, task: str, regions: Sequence[str], *, request: bool
) -> Automaton | None:
    """An LTL task over region names without X (Section II-A); a request's is also co-safe
    (sc-LTL) and satisfiable on the workspace from some start (judged on its automaton,
    which is returned)."""
    from .. import spot_adapter  # noqa: PLC0415  (Spot only once the file is valid)

    try:
        spot_adapter.check_formula(task)
    except FormulaError as err:
        raise ScenarioError(src, field, str(err)) from None
    names = set(regions)
    for p in spot_adapter.formula_props(task):
        if p not in names:
            raise ScenarioError(src, field, f"proposition '{p}' names no region")
    if spot_adapter.uses_next(task):
        raise ScenarioError(
            src,
            field,
            f"'{task}' uses the next operator X, which the paper excludes (Section II-A)",
        )
    if not request:
        return None
    if not spot_adapter.is_cosafe(task):
        raise ScenarioError(
            src,
            field,
            f"'{task}' is not co-safe (sc-LTL): a request must be satisfiable in finite time",
        )
    aut = spot_adapter.translate(task)
    later = {aut.column(n) for n in regions}
    if not aut.has_accepting_run(later | {NO_REGION}, later):
        raise ScenarioError(
            src, field, f"'{task}' is unsatisfiable: no sequence of regions satisfies it"
        )
    return aut
