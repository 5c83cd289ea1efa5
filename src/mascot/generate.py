"""Random valid scenarios for benchmarks and whole-system property tests.

``generate(agents=N, regions=M, seed=S)`` draws, with ``random.Random(S)`` only:

* regions like the planning benchmark's generator (../shared/bench/README.md): radii
  ``U(0.1, 0.3)``, centres uniform in the disk, 0.05 clearance, and the workspace radius
  ``R = 2.35 sqrt(max(M, 7) / 7)`` so that the density stays that of the paper;
* agent starts in free space;
* a connected, symmetric neighbour graph: a ring, plus chords with probability
  ``min(0.2, 2 / N)`` (bounded degree: each agent talks to a few neighbours);
* feasible local tasks from a grammar of surveillance (``GF a & GF b``), sequencing
  (``F(a & F b)``, with a final ``GF`` so the robot keeps moving) and safety (``G !c``);
* service requests (``F a`` or ``F(a & F b)``) and formation requests between
  neighbours, each feasible with the local tasks of both sides; a formation goes to a
  follower whose task forbids regions only with probability ``forbidden_followers``
  (default 0), and then its leader's task avoids the follower's forbidden regions too; every
  formation satisfies the sampled-data condition of docs/control.md section 9
  (:func:`~mascot.control.sampled.formation_holdable`) at the scenario's period;
* robot models: each agent is a unicycle with probability ``unicycles`` (default 0; its
  own random stream, so the rest of the scenario does not change), else the paper's single
  integrator;
* the navigation exponent k of Eq. (10) by :func:`~mascot.control.k_rule.choose_k`.

Regions keep a 0.25 m gap (the benchmark's layouts keep 0.05): navigation functions need
room between obstacles, and k grows fast as gaps shrink.

The same arguments give the same text, byte for byte.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from typing import Any

from . import defaults
from .control.k_rule import choose_k
from .errors import InfeasibleTaskError
from .planning import plan_task
from .workspace import Region, Workspace

__all__ = ["generate", "to_toml"]


def _regions(rng: random.Random, m: int, radius: float, gap: float) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    while len(out) < m:
        r = round(rng.uniform(0.1, 0.3), 3)
        ang = rng.uniform(0.0, 2.0 * math.pi)
        rad = (radius - r) * math.sqrt(rng.random())
        c = (round(2.0 + rad * math.cos(ang), 4), round(2.0 + rad * math.sin(ang), 4))
        if math.dist(c, (2.0, 2.0)) + r >= radius - 0.05:
            continue
        if all(math.dist(c, o["center"]) > r + o["radius"] + gap for o in out):
            out.append({"name": f"R{len(out)}", "center": list(c), "radius": r})
    return out


def _free_point(
    rng: random.Random, ws: Workspace, taken: Sequence[tuple[float, float]]
) -> tuple[float, float]:
    for _ in range(10_000):
        ang = rng.uniform(0.0, 2.0 * math.pi)
        rad = (ws.radius - 0.2) * math.sqrt(rng.random())
        p = (round(2.0 + rad * math.cos(ang), 3), round(2.0 + rad * math.sin(ang), 3))
        clear = all(math.dist(p, r.center) > r.radius + 0.1 for r in ws.regions)
        if clear and all(math.dist(p, q) > 0.2 for q in taken):
            return p
    raise RuntimeError("no free start point found")  # pragma: no cover


def _task(rng: random.Random, names: Sequence[str]) -> tuple[str, set[str]]:
    """A local task and the regions its safety part forbids."""
    a, b, c = rng.sample(list(names), 3)
    kind = rng.choice(["surveil", "sequence", "surveil_safe", "sequence_safe"])
    if kind.startswith("surveil"):
        f = f"GF {a} & GF {b}"
    else:
        f = f"F({a} & F {b}) & GF {c}"
    if kind.endswith("safe"):
        bad = rng.choice([n for n in names if n not in (a, b, c)])
        return f + f" & G !{bad}", {bad}
    return f, set()


def generate(
    agents: int,
    regions: int,
    seed: int,
    *,
    horizon: float = 60.0,
    comm_radius: float | None = None,
    service_probability: float = 0.6,
    formation_probability: float = 0.3,
    forbidden_followers: float = 0.0,
    unicycles: float = 0.0,
    gap: float = 0.25,
) -> dict[str, Any]:
    """A random statically valid scenario as TOML-ready data (see the module docstring).

    Every task is feasible for the agents involved; whether every request also *happens*
    in a run is decided by simulation in :func:`mascot.sim.generate_checked.generate_checked`, which
    is what ``mascot generate`` calls.

    Parameters
    ----------
    agents
        Number of agents N (at least 1).
    regions
        Number of regions M (at least 4).
    seed
        Seed of the only random generator used.
    horizon
        Horizon written into the scenario (s).
    comm_radius
        Communication radius r (m); default 0.45 R, so that agents of a larger workspace
        still meet.
    service_probability
        Probability of a service request in each direction of each neighbour pair.
    formation_probability
        Probability of a formation request in each direction of each neighbour pair.
    forbidden_followers
        Probability that a formation may go towards a follower whose local task forbids a
        region (0: never, the default).
    unicycles
        Probability that an agent is a unicycle (offset 0.05 m, random heading).
    gap
        Clearance between regions (m).

    Returns
    -------
    dict
        The scenario, ready for :func:`to_toml`.
    """
    if agents < 1 or regions < 4:
        raise ValueError("need at least 1 agent and 4 regions")
    for option, value in (
        ("service_probability", service_probability),
        ("formation_probability", formation_probability),
        ("forbidden_followers", forbidden_followers),
        ("unicycles", unicycles),
    ):
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"{option} must be in [0, 1], got {value}")
    rng = random.Random(seed)
    radius = round(2.35 * math.sqrt(max(regions, 7) / 7.0), 4)
    regs = _regions(rng, regions, radius, gap)
    ws = Workspace(
        (2.0, 2.0), radius, tuple(Region(r["name"], tuple(r["center"]), r["radius"]) for r in regs)
    )
    names = ws.names
    ids = [str(i + 1) for i in range(agents)]
    edges: set[tuple[str, str]] = set()
    if agents > 1:
        for i in range(agents):
            j = (i + 1) % agents
            if i != j:
                lo, hi = sorted((ids[i], ids[j]), key=int)
                edges.add((lo, hi))
        # chords with probability min(0.2, 2 / N): about one more neighbour per agent on
        # average, whatever N, so that the work of an agent does not grow with the team
        p_chord = min(0.2, 2.0 / agents)
        for i in range(agents):
            for j in range(i + 2, agents):
                if rng.random() < p_chord:
                    edges.add((ids[i], ids[j]))
    r_comm = comm_radius if comm_radius is not None else round(0.45 * radius, 2)
    nbrs = {a: sorted({b for e in edges for b in e if a in e and b != a}, key=int) for a in ids}
    starts: list[tuple[float, float]] = []
    tasks: dict[str, str] = {}
    forbidden: dict[str, set[str]] = {}
    for a in ids:
        p = _free_point(rng, ws, starts)
        starts.append(p)
        for _ in range(100):
            f, bad = _task(rng, names)
            try:
                plan_task(ws, p, f, agent=a)
            except InfeasibleTaskError:
                continue
            tasks[a], forbidden[a] = f, bad
            break
    requests: list[dict[str, Any]] = []
    for u, v in sorted(edges, key=lambda e: (int(e[0]), int(e[1]))):
        for frm, to in ((u, v), (v, u)):
            if rng.random() < service_probability:
                ok = [n for n in names if n not in forbidden[to]]
                if rng.random() < 0.5:
                    task = f"F {rng.choice(ok)}"
                else:
                    x, y = rng.sample(ok, 2)
                    task = f"F({x} & F {y})"
                requests.append(
                    {"name": f"S{frm}_{to}", "from": frm, "to": to, "kind": "service", "task": task}
                )
            # By default a formation only towards a follower whose task forbids no region
            # (the option draws a number only when it is on, so that with it off a seed's
            # scenario does not depend on it); the leader's formation task then avoids
            # those regions too.
            allowed = not forbidden[to] or (
                forbidden_followers > 0 and rng.random() < forbidden_followers
            )
            if allowed and rng.random() < formation_probability:
                ok = [n for n in names if n not in forbidden[frm] and n not in forbidden[to]]
                ang = rng.uniform(0, 2 * math.pi)
                req = {
                    "name": f"F{frm}_{to}",
                    "from": frm,
                    "to": to,
                    "kind": "formation",
                    "task": f"F {rng.choice(ok) if ok else names[0]}",
                    "offset": [round(0.3 * math.cos(ang), 3), round(0.3 * math.sin(ang), 3)],
                    # the funnel starts just wide enough for a follower anywhere in
                    # range and narrows fast, so the follower keeps up with the leader
                    "rho0": round(1.2 * (r_comm + 0.3) ** 2, 3),
                    "rho_inf": 0.001,
                    "rate": round(rng.uniform(3.0, 6.0), 2),
                }
                if ok and _holdable(req, r_comm):
                    requests.append(req)
    robots = random.Random(f"robots-{seed}")
    agent_data = []
    for k, a in enumerate(ids):
        d: dict[str, Any] = {
            "id": a,
            "start": list(starts[k]),
            "neighbors": nbrs[a],
            "task": tasks[a],
        }
        if unicycles > 0 and robots.random() < unicycles:
            d["robot"] = {
                "model": "unicycle",
                "offset": 0.05,
                "theta": round(robots.uniform(-math.pi, math.pi), 3),
            }
        agent_data.append(d)
    return {
        "name": f"generated_n{agents}_m{regions}_s{seed}",
        "description": f"mascot generate --agents {agents} --regions {regions} --seed {seed}",
        "comm_radius": r_comm,
        "dwell_time": 0.1,
        "horizon": horizon,
        "workspace": {"center": [2.0, 2.0], "radius": radius},
        "regions": regs,
        "agents": agent_data,
        "requests": requests,
        # k of Eq. (10) by the rule of docs/control.md, computed once here: a run then
        # does not spend seconds sampling the workspace again
        "controller": {"k": float(choose_k(ws)), "speed": _SPEED, "dt": _DT},
        "planner": {"objective": "optimal"},
    }


# The generated controller (below): speed 1 m/s, dt 0.01 s, the default leader_change and
# no follower speed limit.
_SPEED, _DT = 1.0, 0.01


def _holdable(req: dict[str, Any], r_comm: float) -> bool:
    """The formation satisfies the sampled-data condition at the generated controller."""
    from .control.sampled import formation_holdable

    return (
        formation_holdable(
            req["rho0"],
            req["rho_inf"],
            req["rate"],
            defaults.FORMATION_GAIN,
            req["offset"],
            _DT,
            _SPEED,
            leader_change=defaults.LEADER_CHANGE,
            comm_radius=r_comm,
        )
        is None
    )


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(data: dict[str, Any]) -> str:
    """A scenario dict as TOML (scalars, then tables, then arrays of tables).

    Parameters
    ----------
    data
        A scenario as nested dicts and lists, as the TOML file would read.
    """
    lines = []
    tables = []
    arrays = []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays.append((k, v))
        elif isinstance(v, list) and not v:
            continue
        else:
            lines.append(f"{k} = {_value(v)}")
    for k, v in tables:
        lines += ["", f"[{k}]"] + [f"{kk} = {_value(vv)}" for kk, vv in v.items()]
    for k, items in arrays:
        for item in items:
            lines += ["", f"[[{k}]]"] + [f"{kk} = {_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"
