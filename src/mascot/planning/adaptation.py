"""Online plan adaptation for contingent tasks (Section IV-D2: Definitions 4-5, Cases I-III).

The agent's trace so far is summarised by :class:`Progress`: the states of the local
task's automaton and of every confirmed, unfinished contingent task (services it serves,
and its own formation task while it leads a formation), each *after* reading every label
of its trace. A task's trace starts at its receipt: the label of where the agent is then
(the region it is in, or none, like ``pi_0`` of Definition 2), then every region entered.

:func:`intersection` builds the request-prioritised, layered intersection automaton of
Definition 5 from that progress, so past progress is kept (Cases I and II), exploring
only the states reachable from it. Its layers are the tasks in the order received; it
moves from layer ``c`` to ``c + 1`` when task ``c`` is done and accepts only in the last
layer, where it is the local task's automaton again. The cheapest accepting cycle of the
local product is therefore computed once (:func:`~mascot.planning.search.cycle_costs`) and
every replan is a single search of the layered product ending in it.

A task is *done* when its (deterministic) automaton reaches a universal state: the trace
since receipt is then a good prefix of its sc-LTL formula (events (c) and (d) of Section
IV-B). Done tasks leave the intersection (Case III: a neighbour's new request after its
previous one finished is then simply the newest layer).

Worst case: ``|Q_s| * prod_c |Q_c| * (m + 1)`` automaton states times ``M`` regions;
only the reachable part is built (docs/planning.md).
"""

from __future__ import annotations

import functools
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from .. import defaults
from ..automaton import Automaton, can_reach
from ..errors import InfeasibleTaskError, ProtocolError
from ..workspace import Workspace
from .cursor import PlanCursor
from .fts import StartState, TransitionSystem
from .product import Product
from .search import CycleCosts, Objective, Plan, cycle_costs, plan_from_costs

__all__ = [
    "TaskKind",
    "ContingentTask",
    "Progress",
    "Finished",
    "intersection",
    "Planner",
    "task_automaton",
]

TaskKind = Literal["service", "formation"]
AT_POSITION = object()
"""Default of the ``here`` arguments: the region that contains the position."""
Here = str | None | object
_DONE = -1  # a component in a universal state: nothing can undo it (sc-LTL)


@functools.lru_cache(maxsize=256)
def task_automaton(formula: str) -> tuple[Automaton, frozenset[int]]:
    """Deterministic automaton of an sc-LTL task and its universal ("done") states."""
    from ..spot_adapter import translate

    aut = translate(formula, deterministic=True)
    return aut, aut.universal_states()


@functools.lru_cache(maxsize=256)
def _live_states(aut: Automaton, columns: tuple[int, ...]) -> tuple[bool, ...]:
    """States from which an accepting cycle is reachable reading region labels only."""
    from ..automaton import strongly_connected_components

    graph = aut.graph(set(columns))
    good: set[int] = set()
    for comp in strongly_connected_components(graph):
        cyclic = len(comp) > 1 or comp[0] in graph[comp[0]]
        if cyclic and any(q in aut.accepting for q in comp):
            good.update(comp)
    return can_reach(graph, good)


@functools.lru_cache(maxsize=256)
def _can_finish(formula: str, columns: tuple[int, ...]) -> tuple[bool, ...]:
    """States of a task's automaton from which a universal state is reachable."""
    aut, uni = task_automaton(formula)
    return can_reach(aut.graph(set(columns)), set(uni))


@dataclass(frozen=True)
class ContingentTask:
    """A confirmed, unfinished contingent task: one layer of Definition 5.

    ``state`` is the automaton state after reading the task's trace so far.
    """

    key: str
    name: str
    kind: TaskKind
    peer: str
    formula: str
    received: float
    state: int

    @property
    def automaton(self) -> Automaton:
        """The task's deterministic automaton."""
        return task_automaton(self.formula)[0]


@dataclass(frozen=True)
class Finished:
    """A contingent task whose trace since receipt became a good prefix at time ``t``."""

    key: str
    name: str
    kind: TaskKind
    peer: str
    t: float


@dataclass(frozen=True)
class Progress:
    """Automaton states reached by the agent's trace (what Cases I-III preserve)."""

    local: frozenset[int]
    tasks: tuple[ContingentTask, ...] = ()

    def read(
        self, local: Automaton, label: str | None, t: float
    ) -> tuple[Progress, list[Finished]]:
        """Read one label (a region entered): every component advances, Definition 5 (ii).

        Returns the new progress without the tasks that became done, and those tasks.

        Parameters
        ----------
        local
            The local task's automaton.
        label
            The region entered, or ``None``.
        t
            The time of the entry (s).
        """
        states = local.step(self.local, local.column(label))
        kept: list[ContingentTask] = []
        done: list[Finished] = []
        for task in self.tasks:
            aut, uni = task_automaton(task.formula)
            nxt = aut.succ[task.state][aut.column(label)]
            if not nxt:
                raise ProtocolError(f"task {task.name} can no longer be met (label {label})")
            q = nxt[0]
            if q in uni:
                done.append(Finished(task.key, task.name, task.kind, task.peer, t))
            else:
                kept.append(replace(task, state=q))
        return Progress(states, tuple(kept)), done


def intersection(local: Automaton, progress: Progress) -> tuple[Automaton, np.ndarray]:
    """The layered intersection automaton of Definition 5, from the current progress.

    States are ``(c, q_1, ..., q_m, q_s)``: layer ``c`` (0-based; ``m`` is the last layer,
    where only the local task remains), each task's state (``-1`` once done), and the local
    state. Initial states ``Q_0 = {(0, q_1,t, ..., q_m,t, q_s) : q_s in local progress}``
    (progress preserved, Cases I-II); a transition on label ``l`` moves every component by
    ``delta(., l)``, and from layer ``c`` to ``c + 1`` when task ``c`` is done at the source
    (Definition 5 (iii)); ``F`` = last layer and ``q_s in F_s``.

    Parameters
    ----------
    local
        The local task's automaton.
    progress
        The current progress: each contingent task's state and the local states.

    Returns
    -------
    (Automaton, exit_state)
        The automaton, already *past* its initial labels (its initial states are the
        progress itself, so plan from it with ``StartState(read=True)``), and the map from
        its states to the local automaton's states (``-1`` outside the last layer).
    """
    tasks = progress.tasks
    m = len(tasks)
    if m == 0:
        return local, np.arange(local.num_states, dtype=np.intp)
    comps = [task_automaton(t.formula) for t in tasks]
    props = tuple(sorted(set(local.props).union(*(a.props for a, _ in comps))))
    columns: list[str | None] = [None, *props]
    local_col = [local.column(p) for p in columns]
    comp_col = [[a.column(p) for p in columns] for a, _ in comps]
    index: dict[tuple[int, ...], int] = {}
    order: list[tuple[int, ...]] = []
    queue: deque[tuple[int, ...]] = deque()

    def intern(state: tuple[int, ...]) -> int:
        i = index.get(state)
        if i is None:
            i = index[state] = len(order)
            order.append(state)
            queue.append(state)
        return i

    # Each task's move on every label, done states collapsed: nxt[k][q][g] (None: dead).
    ncol = len(columns)
    nxt: list[dict[int, tuple[int | None, ...]]] = []
    for k, (aut, uni) in enumerate(comps):
        table: dict[int, tuple[int | None, ...]] = {}
        for q in range(aut.num_states):
            row_k = []
            for g in range(ncol):
                t = aut.succ[q][comp_col[k][g]]
                row_k.append(None if not t else (_DONE if t[0] in uni else t[0]))
            table[q] = tuple(row_k)
        nxt.append(table)
    # The task part of a move depends on (layer, task states) only, which many states share.
    moves: dict[tuple[int, ...], list[tuple[int, ...] | None]] = {}

    def task_moves(head: tuple[int, ...]) -> list[tuple[int, ...] | None]:
        out = moves.get(head)
        if out is None:
            layer, q_tasks = head[0], head[1:]
            # Definition 5 (iii): leave layer c once task c is done (at the source state).
            nxt_layer = layer + 1 if layer < m and q_tasks[layer] == _DONE else layer
            out = []
            for g in range(ncol):
                moved = [nxt_layer]
                for k, q in enumerate(q_tasks):
                    t = _DONE if q == _DONE else nxt[k][q][g]
                    if t is None:
                        break
                    moved.append(t)
                out.append(tuple(moved) if len(moved) == m + 1 else None)
            moves[head] = out
        return out

    start = tuple(t.state for t in tasks)
    initial = tuple(intern((0, *start, qs)) for qs in sorted(progress.local))
    succ: list[list[tuple[int, ...]]] = []
    while queue:
        state = queue.popleft()
        qs = state[-1]
        row: list[tuple[int, ...]] = []
        for g, head in enumerate(task_moves(state[:-1])):
            if head is None:
                row.append(())
            else:
                row.append(
                    tuple(sorted(intern((*head, q2)) for q2 in local.succ[qs][local_col[g]]))
                )
        succ.append(row)
    accepting = frozenset(i for i, s in enumerate(order) if s[0] == m and s[-1] in local.accepting)
    exit_state = np.array([s[-1] if s[0] == m else -1 for s in order], dtype=np.intp)
    names = " & ".join(t.name for t in tasks)
    aut = Automaton(
        formula=f"({local.formula}) with {names}",
        props=props,
        initial=initial,
        accepting=accepting,
        succ=tuple(tuple(r) for r in succ),
    )
    return aut, exit_state


@dataclass
class Planner:
    """The discrete planner module of Figure 1 for one agent.

    Holds the local task's product and its cycle costs (computed once), the progress of
    the trace, the current plan and a cursor on it. Every method is deterministic: time
    and position are arguments, never read from a clock.

    Parameters
    ----------
    agent
        The agent's id (for messages).
    workspace
        The regions.
    task
        The local task ``phi_i^1`` (LTL, Spot syntax).
    start
        ``p_i(0)``.
    """

    agent: str
    workspace: Workspace
    task: str
    start: tuple[float, float]
    suffix_weight: float = defaults.SUFFIX_WEIGHT
    objective: Objective = defaults.OBJECTIVE
    local: Automaton = field(init=False)
    product: Product = field(init=False)
    cycles: CycleCosts = field(init=False)
    progress: Progress = field(init=False)
    plan: Plan = field(init=False)
    cursor: PlanCursor = field(init=False)
    replans: int = field(default=0, init=False)
    _probe: tuple | None = field(default=None, init=False, repr=False)
    _forbidden: tuple | None = field(default=None, init=False, repr=False)
    _feasible: tuple | None = field(default=None, init=False, repr=False)
    _layers: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from ..spot_adapter import translate

        self.local = translate(self.task)
        self.product = Product(self.local, TransitionSystem(self.workspace))
        self.cycles = cycle_costs(
            self.product, suffix_weight=self.suffix_weight, objective=self.objective
        )
        label = self._label_at(self.start)
        first = self.local.step(self.local.initial, self.local.column(label))
        self.progress = Progress(first)
        self.plan = self._search(self.progress, self.start, label)
        self.cursor = PlanCursor(self.plan)
        self._skip_goals_already_in(label, 0.0)

    # ------------------------------------------------------------------ queries
    def next_goal(self) -> str:
        """The region the agent should head to now."""
        return self.cursor.next_goal

    def pending(self) -> tuple[ContingentTask, ...]:
        """Confirmed, unfinished contingent tasks in layer (receipt) order."""
        return self.progress.tasks

    def forbidden_regions(self) -> tuple[int, ...]:
        """Regions whose entry would make a tracked task unsatisfiable (indices).

        For the local task: no state reached by reading the region can still reach an
        accepting cycle (this covers every ``G !R``, and regions forbidden only from now on,
        e.g. anything but ``R5`` once ``FG R5`` has settled); for a pending task: it could no
        longer be finished. A formation follower's safety filter keeps out of them.
        """
        if self._forbidden is not None and self._forbidden[0] is self.progress:
            return self._forbidden[1]
        live = _live_states(self.local, tuple(int(c) for c in self.product.columns))
        out = []
        for idx, region in enumerate(self.workspace.regions):
            states = self.local.step(self.progress.local, self.local.column(region.name))
            bad = not any(live[q] for q in states)
            for task in self.progress.tasks:
                aut, _ = task_automaton(task.formula)
                nxt = aut.succ[task.state][aut.column(region.name)]
                cols = tuple(aut.column(r.name) for r in self.workspace.regions)
                bad = bad or not nxt or not _can_finish(task.formula, cols)[nxt[0]]
            if bad:
                out.append(idx)
        self._forbidden = (self.progress, tuple(out))
        return self._forbidden[1]

    def can_accept(self, formula: str, position: Sequence[float], here: Here = AT_POSITION) -> bool:
        """Whether an accepting run exists with this task added (extension of the paper:
        Section IV-D assumes every request is mutually feasible with the local task).

        ``here`` is the region the agent is in as far as its events go (entered and not
        left after the dwell time), or ``None``; by default the region containing
        ``position``. A task's trace starts with it.

        Parameters
        ----------
        formula
            The contingent task, an sc-LTL formula.
        position
            The agent's position ``p_i(t)`` (m).
        here
            The region the agent is in as far as its events go (entered and not left after the dwell
            time), or ``None``; by default (:data:`AT_POSITION`) the region containing ``position``.
        """
        # Feasibility does not depend on the position (the transition system is complete),
        # only on the label and the progress: a request retried while nothing changed is
        # answered from the cache.
        key = (formula, self._here(position, here), self.progress)
        if self._feasible is not None and self._feasible[0] == key:
            return self._feasible[1]
        try:
            self._with_task("probe", "probe", "service", "?", formula, 0.0, position, here)
            ok = True
        except InfeasibleTaskError:
            ok = False
        self._feasible = (key, ok)
        return ok

    def lead_goals(
        self, formula: str, position: Sequence[float], here: Here = AT_POSITION
    ) -> tuple[str, ...]:
        """The regions the plan would visit with ``formula`` added as a formation task now,
        in order, until that task is done (empty if it is met here or cannot be added):
        where a formation leader goes while it leads (docs/control.md section 9.11).

        Parameters
        ----------
        formula
            The formation task, an sc-LTL formula.
        position
            The agent's position ``p_i(t)`` (m).
        here
            As for :meth:`can_accept`.
        """
        key = "lead-probe"
        try:
            progress, done, plan = self._with_task(
                key, key, "formation", "?", formula, 0.0, position, here
            )
        except InfeasibleTaskError:
            return ()
        if done or plan is None:
            return ()
        goals: list[str] = []
        label = self._here(position, here)
        word = [*plan.prefix, *plan.suffix]
        for region in word:
            if region == label and not goals:
                continue  # reached at once (a stutter step, as the cursor skips it)
            goals.append(region)
            progress, fin = progress.read(self.local, region, 0.0)
            if any(f.key == key for f in fin):
                return tuple(goals)
        return tuple(goals)

    # ----------------------------------------------------------------- updates
    def on_region(self, region: str, t: float, position: Sequence[float]) -> list[Finished]:
        """The agent entered ``region`` (event (a) of Section IV-B, after the dwell time).

        Every automaton reads the label; tasks that became done are returned (events (c)
        and (d)) and removed. The plan is followed if the region was the next goal and
        nothing finished; otherwise the agent replans from ``position``.

        Parameters
        ----------
        region
            The region entered.
        t
            The time of the entry (s).
        position
            The agent's position ``p_i(t)`` (m).
        """
        planned = region == self.cursor.next_goal
        self.progress, done = self.progress.read(self.local, region, t)
        if not self.progress.local:
            raise InfeasibleTaskError(
                self.agent, self.task, f"entering {region} at t = {t:.3f} violated it"
            )
        if planned and not done:
            self.cursor = self.cursor.reached()
            self._skip_goals_already_in(region, t)
        else:
            self._replan(position, region, t)
        return done

    def add_task(
        self,
        key: str,
        name: str,
        kind: TaskKind,
        peer: str,
        formula: str,
        t: float,
        position: Sequence[float],
        here: Here = AT_POSITION,
    ) -> list[Finished]:
        """Incorporate a confirmed task as the newest layer (Cases I-III) and replan.

        Returns ``[Finished]`` when the task is already met where the agent is (it then
        never becomes a layer). Raises :class:`InfeasibleTaskError` when no accepting run
        exists with it; the planner is then unchanged.

        Parameters
        ----------
        key
            A key unique to the request round (the task's identity in the planner).
        name
            The request's name.
        kind
            ``service`` or ``formation``.
        peer
            The agent that sent the request.
        formula
            The contingent task, an sc-LTL formula.
        t
            The time of confirmation (s), when its trace starts.
        position
            The agent's position ``p_i(t)`` (m).
        here
            The region the agent is in as far as its events go (entered and not left after the dwell
            time), or ``None``; by default (:data:`AT_POSITION`) the region containing ``position``.
        """
        if any(task.key == key for task in self.progress.tasks):
            return []  # a duplicate: idempotent
        progress, done, plan = self._with_task(key, name, kind, peer, formula, t, position, here)
        if done:
            return done
        self.progress = progress
        self._adopt(plan, self._here(position, here), t)
        return []

    def drop_task(self, key: str, position: Sequence[float], here: Here = AT_POSITION) -> None:
        """Remove a task without finishing it (e.g. a formation that was abandoned).

        Parameters
        ----------
        key
            The task's key (as given to :meth:`add_task`).
        position
            The agent's position ``p_i(t)`` (m).
        here
            The region the agent is in as far as its events go (entered and not left after the dwell
            time), or ``None``; by default (:data:`AT_POSITION`) the region containing ``position``.
        """
        kept = tuple(task for task in self.progress.tasks if task.key != key)
        if len(kept) != len(self.progress.tasks):
            self.progress = Progress(self.progress.local, kept)
            self._replan(position, self._here(position, here))

    def replan(self, position: Sequence[float], here: Here = AT_POSITION) -> Plan:
        """Replan from ``position`` with the current progress (e.g. after a release).

        Parameters
        ----------
        position
            The agent's position ``p_i(t)`` (m).
        here
            The region the agent is in as far as its events go (entered and not left after the dwell
            time), or ``None``; by default (:data:`AT_POSITION`) the region containing ``position``.
        """
        self._replan(position, self._here(position, here))
        return self.plan

    # ---------------------------------------------------------------- internals
    def _with_task(self, key, name, kind, peer, formula, t, position, here):
        """Progress and plan with one more layer; the plan is ``None`` if met at once."""
        aut, uni = task_automaton(formula)
        label = self._here(position, here)
        first = aut.step(aut.initial, aut.column(label))
        if not first:
            raise InfeasibleTaskError(self.agent, formula, "no run from where the agent is")
        (q,) = first
        if q in uni:  # met where the agent is: finished at once
            return self.progress, [Finished(key, name, kind, peer, t)], None
        memo = (formula, tuple(position), label, self.progress)
        if self._probe is not None and self._probe[0] == memo:
            plan = self._probe[1]
        else:
            task = ContingentTask(key, name, kind, peer, formula, t, q)
            plan = self._search(
                Progress(self.progress.local, (*self.progress.tasks, task)), position, label
            )
            self._probe = (memo, plan)
        task = ContingentTask(key, name, kind, peer, formula, t, q)
        return Progress(self.progress.local, (*self.progress.tasks, task)), [], plan

    def _replan(self, position: Sequence[float], label: str | None, t: float = 0.0) -> None:
        self._adopt(self._search(self.progress, position, label), label, t)

    def _adopt(self, plan: Plan, label: str | None, t: float) -> None:
        self.plan = plan
        self.cursor = PlanCursor(plan)
        self.replans += 1
        self._probe = None
        self._skip_goals_already_in(label, t)

    def _skip_goals_already_in(self, region: str | None, t: float) -> None:
        # A goal equal to the region the agent is in is reached at once (a stutter step of
        # the product run): read its label again and move on, at most once around a loop.
        for _ in range(len(self.plan.prefix) + len(self.plan.suffix)):
            if region is None or self.cursor.next_goal != region or self._stays_forever():
                return
            # X-free tasks are stutter-invariant: reading a label twice finishes nothing.
            self.progress, _ = self.progress.read(self.local, region, t)
            self.cursor = self.cursor.reached()

    def _stays_forever(self) -> bool:
        return self.cursor.in_suffix and len(self.plan.suffix) == 1

    def _layered(self, progress: Progress) -> tuple[Automaton, np.ndarray, Product]:
        """The layered intersection of Definition 5 and its product for ``progress``, kept
        for the next call: a formation request resent while nothing changed probes the
        same layers (the automaton reads only the tasks' names, formulas and states)."""
        key = (progress.local, tuple((t.name, t.formula, t.state) for t in progress.tasks))
        if self._layers is not None and self._layers[0] == key:
            return self._layers[1]
        aut, exit_state = intersection(self.local, progress)
        exit_state.flags.writeable = False  # shared by the searches that reuse it
        product = self.product if aut is self.local else Product(aut, self.product.fts)
        self._layers = (key, (aut, exit_state, product))
        return aut, exit_state, product

    def _search(self, progress: Progress, position: Sequence[float], label: str | None) -> Plan:
        aut, exit_state, product = self._layered(progress)
        start = StartState(
            position=(float(position[0]), float(position[1])),
            label=label,
            states=frozenset(aut.initial) if aut is not self.local else progress.local,
            read=True,
        )
        return plan_from_costs(
            product,
            start,
            self.cycles,
            exit_state=None if aut is self.local else exit_state,
            agent=self.agent,
        )

    def _here(self, position: Sequence[float], here: Here) -> str | None:
        return self._label_at(position) if here is AT_POSITION else here  # type: ignore[return-value]

    def _label_at(self, position: Sequence[float]) -> str | None:
        i = self.workspace.region_at(position)
        return None if i is None else self.workspace.regions[i].name
