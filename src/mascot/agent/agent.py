"""The hybrid agent of Figure 1: communication, event monitor, discrete planner and hybrid
controller, as one deterministic object.

Each control period the agent is given an :class:`Observation` (the time, its position,
the positions of the neighbours within the communication radius, and the messages that
reached it) and returns a :class:`StepResult` (its control, the messages it sends and the
events it records). It reads no clock, socket or global, so the in-process simulator and
the distributed runtime run the very same object.

Inside, :class:`Agent` composes the four modules of Figure 1: the event monitor
(:class:`~mascot.agent.monitor.EventMonitor`), the protocol of Section IV-C
(:class:`~mascot.agent.protocol.Protocol`, whose transitions return actions), the planner
(:class:`~mascot.planning.adaptation.Planner`) and the hybrid controller: the Figure 2
automaton of :mod:`mascot.control.hybrid` (one frozen :class:`HybridState`, changed only
by :func:`~mascot.control.hybrid.transition`) with the flow of each mode
(:class:`~mascot.control.flows.NavigationFlow`, :class:`~mascot.control.flows.FormationFlow`).
Every part returns actions, which :meth:`Agent._do` carries out in order: it is the one
place a period's messages are sent and its events logged.

Public API
----------
Observation, Velocity, FormationStatus, StepResult, PlanStatus, Stepper, Event, AgentConfig,
Agent, agent_config, agent_from_scenario, agents_from_scenario
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from functools import partial
from typing import Any, TypeVar
from typing import Protocol as TypingProtocol

from .. import defaults
from ..control.flows import (
    FlowAction,
    FormationFlow,
    FunnelRestarted,
    Lead,
    LeaderUnsensed,
    NavigationFlow,
    SafetyOverride,
    Velocity,
)
from ..control.formation import FormationLaw
from ..control.hybrid import (
    FormationConfirmed,
    GoalReached,
    HybridState,
    Mode,
    ReleaseReceived,
    initial_state,
    transition,
)
from ..control.robots import inflate_regions
from ..control.sampled import SampledBounds
from ..control.slot import lead_path, replay_unholdable
from ..errors import InfeasibleTaskError
from ..planning.adaptation import Planner
from ..scenario import ControllerSpec, PlannerSpec, RequestSpec, RobotSpec, Scenario
from ..workspace import Workspace
from .events import Event
from .messages import FormationRequest, Message, RoundKey, formation_law
from .monitor import EventMonitor
from .period import (
    Action,
    AddTask,
    DropTask,
    Log,
    Period,
    Send,
    StartFollowing,
    StopFollowing,
)
from .protocol import Engagement, Protocol, Timing, reply_order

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

log = logging.getLogger(__name__)

T = TypeVar("T")


# ----------------------------------------------------------------------- interface


@dataclass(frozen=True, slots=True)
class Observation:
    """What the world lets an agent observe in one control period."""

    t: float
    position: tuple[float, float]
    """The agent's control point (its body for a single integrator)."""
    neighbors: Mapping[str, tuple[float, float]]
    """Body positions of the agent's neighbours within the communication radius (Section
    III-A); a neighbour beyond ``r`` is not in it."""
    inbox: tuple[Message, ...] = ()
    body: tuple[float, float] | None = None
    """The body position ``(x, y)`` when it differs from ``position`` (a unicycle); regions
    refer to it."""
    points: Mapping[str, tuple[float, float]] | None = None
    """The control points of the neighbours in ``neighbors`` whose control point is not
    their body (unicycles: a relative pose sensor); ``None`` when there are none."""


@dataclass(frozen=True, slots=True)
class FormationStatus:
    """Formation mode, for the record only: the formation the follower holds (the world
    logs its ``mu`` and ``rho`` to formation.csv from the true positions).

    Attributes
    ----------
    law
        The confirmed formation (the request's own funnel, from the confirmation).
    request
        The request's name.
    """

    law: FormationLaw
    request: str = ""


@dataclass(frozen=True, slots=True)
class PlanStatus:
    """The agent's plan as it reports it: what is still to be reached, and how often it
    replanned (``summary.json``'s ``final_plan`` and ``replans``)."""

    prefix: tuple[str, ...]
    suffix: tuple[str, ...]
    replans: int

    def remaining(self) -> dict[str, list[str]]:
        """``{"prefix": [...], "suffix": [...]}`` (Eq. (21))."""
        return {"prefix": list(self.prefix), "suffix": list(self.suffix)}


@dataclass(frozen=True, slots=True)
class StepResult:
    """What the agent does in one period.

    Attributes
    ----------
    control
        The hybrid controller's output: the velocity to hold over the period.
    outbox, events
        Messages sent and events recorded.
    mode, goal
        The Figure 2 mode (``nav`` / ``form``) and, in ``nav``, the goal region.
    plan
        The plan after the period (``None`` when not reported).
    formation
        In ``form``: the formation followed (for the record), else ``None``.
    """

    control: Velocity
    outbox: tuple[Message, ...]
    events: tuple[Event, ...]
    mode: str
    goal: str | None
    plan: PlanStatus | None = None
    formation: FormationStatus | None = None


class Stepper(TypingProtocol):
    """What a world steps: an id and one control period (an :class:`Agent`, or a stand-in
    in a test)."""

    id: str

    def step(self, obs: Observation) -> StepResult:
        """One control period.

        Parameters
        ----------
        obs
            What the agent observes.
        """
        ...


@dataclass(frozen=True)
class AgentConfig:
    """Everything one agent needs from the scenario."""

    id: str
    start: tuple[float, float]
    neighbors: tuple[str, ...]
    task: str
    workspace: Workspace
    requests: tuple[RequestSpec, ...]
    dwell: float
    controller: ControllerSpec
    planner: PlannerSpec
    k: float
    formation_timeout: float = defaults.FORMATION_TIMEOUT
    """Seconds without a partner's state before a formation is abandoned."""
    robot: RobotSpec = RobotSpec()
    """The agent's robot model (the controllers steer its control point)."""
    comm_radius: float = math.inf
    """``r`` (the follower's sampled law uses it only through the observation)."""
    retry_after_denial: float = defaults.RETRY_AFTER_DENIAL
    """Seconds before a denied request is sent again while the two stay in range (at a
    later meeting it is sent again at once); never less than the dwell time."""
    remeet_after: float = defaults.REMEET_AFTER
    """Seconds out of range after which coming back in range is "a later meeting" (trigger
    ``repeat``); it keeps a pair hovering at the radius from re-sending every period."""
    engagement: Engagement = defaults.ENGAGEMENT
    """How Section IV-C is read: ``literal`` or ``exclusive`` (see ``Protocol``)."""


def agent_config(
    scenario: Scenario, agent_id: str, *, workspace: Workspace | None = None, k: float | None = None
) -> AgentConfig:
    """The :class:`AgentConfig` of agent ``agent_id`` of ``scenario``.

    Parameters
    ----------
    scenario
        The validated scenario.
    agent_id
        One of its agents.
    workspace, k
        The workspace geometry and the navigation parameter ``k`` (Eq. (10)), when the
        caller has them already (computed from the scenario otherwise).

    Raises
    ------
    KeyError
        If the scenario has no agent ``agent_id``.
    """
    spec = scenario.agent(agent_id)
    ws = workspace if workspace is not None else scenario.workspace_geometry()
    ctl = scenario.controller
    if k is None:
        k = ctl.k_for(ws)
    return AgentConfig(
        id=spec.id,
        start=(float(spec.start[0]), float(spec.start[1])),
        neighbors=tuple(spec.neighbors),
        task=spec.task,
        workspace=ws,
        requests=tuple(r for r in scenario.requests if r.from_ == spec.id),
        dwell=scenario.dwell_time,
        controller=ctl,
        planner=scenario.planner,
        k=k,
        engagement=scenario.engagement,
        robot=spec.robot,
        comm_radius=scenario.comm_radius,
    )


def agent_from_scenario(scenario: Scenario, agent_id: str) -> Agent:
    """The :class:`Agent` ``agent_id`` of ``scenario`` (only it is built and planned).

    Parameters
    ----------
    scenario
        The validated scenario.
    agent_id
        One of its agents.

    Raises
    ------
    KeyError
        If the scenario has no agent ``agent_id``.
    """
    return Agent(agent_config(scenario, agent_id))


def agents_from_scenario(scenario: Scenario) -> list[Agent]:
    """One :class:`Agent` per scenario agent, in scenario order.

    Parameters
    ----------
    scenario
        The validated scenario.
    """
    ws = scenario.workspace_geometry()
    k = scenario.controller.k_for(ws)
    return [Agent(agent_config(scenario, a.id, workspace=ws, k=k)) for a in scenario.agents]


# --------------------------------------------------------------------------- agent


class Agent:
    """One robot of Figure 1. Build it with :func:`agent_from_scenario`.

    Parameters
    ----------
    config
        The agent's part of the scenario.
    """

    def __init__(self, config: AgentConfig) -> None:
        self.cfg = config
        self.id = config.id
        ws = config.workspace
        self.planner = Planner(
            config.id,
            ws,
            config.task,
            config.start,
            **config.planner.options(),
        )
        self.monitor = EventMonitor(ws, config.dwell, config.start)
        self.protocol = Protocol(
            config.id,
            config.requests,
            Timing(
                dwell=config.dwell,
                formation_timeout=config.formation_timeout,
                retry_after_denial=config.retry_after_denial,
                remeet_after=config.remeet_after,
            ),
            formation_gain=config.controller.formation_gain,
            engagement=config.engagement,
            body_margin=config.robot.body_margin(),
        )
        self.hybrid: HybridState = initial_state(ws.index(self.planner.next_goal()))
        """The Figure 2 automaton's state (changed only by :func:`transition`)."""
        self._plan_seen: object = None
        self._status: PlanStatus | None = None
        self._status_of: object = None
        self._last_seen: dict[str, float] = {}
        self._started = False
        self.nav_workspace = inflate_regions(ws, config.robot.body_margin())
        """The regions the control point keeps to: grown by the body margin (unicycle)."""
        ctl = config.controller
        self.navigation = NavigationFlow(
            self.nav_workspace,
            config.k,
            speed=ctl.speed,
            slow_radius=ctl.slow_radius,
            dt=ctl.dt,
            leader_change=ctl.leader_change,
            safety_margin=ctl.safety_margin,
        )
        """The flow of ``q_nav`` (Eq. (11)-(12))."""
        self.formation = FormationFlow(
            self.nav_workspace,
            SampledBounds(
                ctl.dt,
                ctl.speed,
                ctl.follower_speed_limit(self.cfg.robot),
                ctl.leader_change,
            ),
            safety_margin=ctl.safety_margin,
            follower_safety=ctl.follower_safety,
        )
        """The flow of ``q_form`` (law (13), sampled)."""
        self._u_prev: tuple[float, float] | None = None
        self._now: tuple[Observation, tuple[float, float], tuple[float, float]] | None = None
        """The period being stepped: its observation, control point and body position."""
        self._period_queries = (
            self._feasible,
            self._forbidden_names,
            self._lead_goals,
            self._period_formation_check,
        )
        """What a :class:`Period` asks the agent (its ``feasible``, ``forbidden``,
        ``lead_goals`` and ``formation_check``), bound once: they read :attr:`_now`."""

    @property
    def mode(self) -> str:
        """The Figure 2 mode, ``nav`` or ``form``."""
        return self.hybrid.mode._value_  # (the enum's ``value``, without its descriptor)

    # -------------------------------------------------------------------- step
    def step(self, obs: Observation) -> StepResult:
        """One control period: monitor, communicate, adapt the plan, control.

        Parameters
        ----------
        obs
            What the agent observes in this period.
        """
        point = (float(obs.position[0]), float(obs.position[1]))
        body = obs.body if obs.body is not None else obs.position
        pos = (float(body[0]), float(body[1]))
        # the period reads bodies (regions, ranges, logged distances); the flows steer the
        # control point (point, and the neighbours' control points)
        self._now = (obs, point, pos)
        ctx = Period(self.id, obs.t, pos, obs.neighbors, *self._period_queries)
        if not self._started:
            self._started = True
            self._do(ctx, [ctx.event("plan_initial", plan=self.planner.cursor.remaining())])
            self._plan_seen = self.planner.plan

        # (a) event monitor: region crossings; the planner reads every region entered
        for rev in self.monitor.observe(obs.t, pos):
            self._do(ctx, [ctx.event(f"region_{rev.kind}", region=rev.region)])
            if rev.kind == "enter":
                done = self._plan(ctx, partial(self.planner.on_region, rev.region, obs.t, pos))
                self._do(ctx, self.protocol.finished(done or [], ctx))

        # (b) communication: replies and finishes first, then requests in priority order
        for msg in reply_order(obs.inbox) if obs.inbox else ():
            if msg.receiver != self.id:
                log.warning("agent %s: ignored message %s to %s", self.id, msg.msg_id, msg.receiver)
                continue
            self._do(ctx, self.protocol.receive(msg, ctx, self.hybrid))
        # (most periods have nothing to carry out)
        acts = self.protocol.check_partners(ctx, self.hybrid, self._last_seen)
        if acts:
            self._do(ctx, acts)
        acts = self.protocol.send_requests(ctx, self.hybrid)
        if acts:
            self._do(ctx, acts)
        acts = self.protocol.resend_unacked(ctx)
        if acts:
            self._do(ctx, acts)

        # (c) planner: a changed plan is recorded
        if self.planner.plan is not self._plan_seen:
            self._plan_seen = self.planner.plan
            self._do(ctx, [ctx.event("plan_changed", plan=self.planner.cursor.remaining())])

        # (d) hybrid controller
        control, goal, status = self._control(ctx, point, obs.points or {})
        self._u_prev = control.u
        return StepResult(
            control,
            tuple(ctx.outbox),
            tuple(ctx.events),
            self.mode,
            goal,
            self._plan_status(),
            status,
        )

    # ------------------------------------------------ the period's queries
    def _period_now(self) -> tuple[Observation, tuple[float, float], tuple[float, float]]:
        assert self._now is not None, "asked outside a period"
        return self._now

    def _feasible(self, task: str) -> bool:
        pos = self._period_now()[2]
        return self.planner.can_accept(task, pos, self.monitor.current)

    def _forbidden_names(self) -> tuple[str, ...]:
        regions = self.cfg.workspace.regions
        return tuple(regions[i].name for i in self.planner.forbidden_regions())

    def _lead_goals(self, task: str) -> tuple[str, ...]:
        pos = self._period_now()[2]
        return self.planner.lead_goals(task, pos, self.monitor.current)

    def _period_formation_check(self, sender: str, body: FormationRequest) -> str | None:
        obs, point, _ = self._period_now()
        return self._formation_check(sender, body, obs.t, point, obs.points or {}, obs.neighbors)

    # ------------------------------------------------------------- actions
    def _do(self, ctx: Period, actions: Sequence[Action | FlowAction]) -> None:
        """Carry out actions in order: the protocol's, the flows' and the agent's own. It is
        the one place a period's messages are sent and its events logged."""
        for act in actions:
            match act:
                case Send(msg):
                    ctx.outbox.append(msg)
                case Log(event):
                    ctx.events.append(event)
                case FunnelRestarted() | SafetyOverride() | LeaderUnsensed():
                    self._do(ctx, [ctx.event(act.type, **asdict(act))])
                case AddTask():
                    where = (ctx.t, ctx.position, self.monitor.current)
                    add = partial(self.planner.add_task, act.key, act.name, act.kind, act.peer)
                    done = self._plan(ctx, partial(add, act.task, *where))
                    self._do(ctx, self.protocol.finished(done or [], ctx))
                case DropTask(key):
                    drop = partial(self.planner.drop_task, key, ctx.position, self.monitor.current)
                    self._plan(ctx, drop)
                case StartFollowing(key, law, request):
                    self._switch(
                        ctx, FormationConfirmed(law, key), request=request, peer=law.leader
                    )
                case StopFollowing():
                    self._switch(ctx, ReleaseReceived())
                    self._plan(
                        ctx, partial(self.planner.replan, ctx.position, self.monitor.current)
                    )
                    self.navigation.new_leg()

    def _switch(
        self, ctx: Period, event: FormationConfirmed | ReleaseReceived, **data: Any
    ) -> None:
        """Take the Figure 2 edge of ``event`` and record the new mode."""
        self.hybrid = transition(self.hybrid, event)
        self._do(ctx, [ctx.event("mode_changed", mode=self.mode, **data)])

    def _plan(self, ctx: Period, fn: Callable[[], T]) -> T | None:
        """Run a planner update; a violated or infeasible task is recorded, not raised."""
        try:
            return fn()
        except InfeasibleTaskError as err:
            log.warning("agent %s at t=%.3f: %s", self.id, ctx.t, err)
            self._do(ctx, [ctx.event("task_violated", reason=str(err))])
            return None

    def _plan_status(self) -> PlanStatus:
        cur, replans = self.planner.cursor, self.planner.replans
        st = self._status
        if st is None or self._status_of is not cur or st.replans != replans:
            rem = cur.remaining()
            st = self._status = PlanStatus(tuple(rem["prefix"]), tuple(rem["suffix"]), replans)
            self._status_of = cur
        return st

    # --------------------------------------------------------------- control
    def _control(
        self,
        ctx: Period,
        point: tuple[float, float],
        points: Mapping[str, tuple[float, float]],
    ) -> tuple[Velocity, str | None, FormationStatus | None]:
        """The flow of the current Figure 2 mode at the robot's control point (``points``:
        the neighbours' control points that are not their bodies); what the flow signals is
        carried out (logged) like every other action."""
        match self.hybrid.mode:
            case Mode.FORM:
                law, key = self.hybrid.law, self.hybrid.key or ""
                assert law is not None
                request = RoundKey.parse(key).request if key else ""
                leader = points.get(law.leader, ctx.neighbors.get(law.leader))
                forbidden = self.planner.forbidden_regions()
                u, acts = self.formation.command(ctx.t, point, law, key, request, leader, forbidden)
                self._do(ctx, acts)
                return u, None, FormationStatus(law, request)
            case Mode.NAV:
                near = ctx.neighbors
                self.formation.sight(
                    ctx.t, {n: points.get(n, q) for n, q in near.items()} if points else near
                )
                goal = self.planner.next_goal()
                g = self.nav_workspace.index(goal)
                if self.hybrid.goal != g:
                    self.hybrid = transition(self.hybrid, GoalReached(g))
                u, acts = self.navigation.command(
                    point,
                    g,
                    self._lead(),
                    self._u_prev,
                    keep_change=self.protocol.releasing(ctx),
                )
                if acts:
                    self._do(ctx, acts)
                return u, goal, None

    def _formation_check(
        self,
        sender: str,
        body: FormationRequest,
        t0: float,
        point: tuple[float, float],
        points: Mapping[str, tuple[float, float]],
        neighbors: Mapping[str, tuple[float, float]],
    ) -> str | None:
        """Why this agent, at control point ``point``, cannot hold the funnel behind
        ``sender`` along the path ``body`` describes (docs/control.md section 9.11), or
        ``None``: the leader's Eq. (12) path to its goals is replayed from where it is
        sensed, and this agent's own formation flow (with its safety filter) behind it."""
        start = points.get(sender, neighbors.get(sender))
        if start is None or not body.goals:
            return None  # out of range (denied by Eq. (5)'s check) or nothing to replay
        ctl = self.cfg.controller
        forbidden = self.planner.forbidden_regions()
        names = tuple(self.cfg.workspace.regions[i].name for i in forbidden)
        try:
            path = lead_path(
                inflate_regions(self.cfg.workspace, body.leader_margin),
                body.goals,
                start,
                self.cfg.k,
                speed=ctl.speed,
                slow_radius=ctl.slow_radius,
                dt=ctl.dt,
                leader_change=ctl.leader_change,
                margin=ctl.safety_margin,
                dwell=self.cfg.dwell,
                follower_forbidden=names,
                offset=body.offset,
            )
        except ValueError as err:
            return f"the leader's path cannot be replayed: {err}"
        flow = FormationFlow(
            self.nav_workspace,
            self.formation.bounds,
            safety_margin=ctl.safety_margin,
            follower_safety=ctl.follower_safety,
        )
        law = formation_law(sender, self.id, body, t0)
        return replay_unholdable(path, law, flow, point, forbidden)

    def _lead(self) -> Lead | None:
        """The formation this agent leads (the first key if several), as its request and
        the follower's confirmation describe it; ``None`` when it leads none."""
        if not self.protocol.leading:
            return None
        key = min(self.protocol.leading)
        name = RoundKey.parse(key).request
        spec = next((r for r in self.cfg.requests if r.name == name), None)
        off = spec.offset if spec is not None and spec.offset is not None else (0.0, 0.0)
        return Lead(key, off, self.protocol.follower_forbidden.get(key, ()))
