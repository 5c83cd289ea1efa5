"""Cost of one control step of one agent (mascot.control), for M = 7, 30 and 100 regions.

Layouts are generated as benchmarks/data/README.md describes (``random.Random(1000 + M)``,
radii U(0.1, 0.3), 0.05 m clearance, workspace radius 2.35 sqrt(max(M, 7) / 7)); the paper's
case study is measured too. Reported, per layout:

* ``nav``: one call of ``nav_velocity`` (Eq. (11) with the speed profile and the
  discrete-time guard), the whole cost of a control step in nav mode;
* ``field``: building a ``NavigationField`` (once per goal switch);
* ``form``: one call of ``integrate_follower`` over a 0.01 s period in steady state
  (``rho = rho_inf``), with the safety filter forbidding the 3 regions nearest to the follower
  (clear by 0.15 m, so the filter checks but does not act); ``form, no filter`` without the
  filter, ``form, all forbidden`` with every region forbidden (the filter's worst case);
* ``form, transient``: the same while the funnel shrinks (first second of a formation);
* ``command``: one call of ``follower_command`` (mascot.control.sampled, the law the
  follower runs itself) at the same steady state, with the leader's velocity predicted from
  its last sighting; ``command, 3 forbidden`` with a ready safety filter on the same 3
  regions; ``command, transient``: the first second of a formation under the sampled law,
  per period (what replaces ``form`` / ``form, transient`` once the agent runs the law);
* ``choose_k``: the one-off rule for ``k = "auto"`` and its result.

Times are medians over repeated batches, in microseconds (seconds for ``choose_k``).
Run: ``.venv/bin/python benchmarks/control_bench.py [--no-choose-k]``.

``--follower`` measures only the follower's period before and after the sampled-data law, on the
case study, interleaving the two in alternate batches and reporting the *minimum* batch
(the uncontended cost, robust when other processes share the machine) and the median:
``integrate_follower`` (tests/reference_integrate.py: (13) integrated over the period) against
``follower_command`` (the follower computes its held velocity), each in steady state and over
the first second of a formation, with the safety filter on the 3 nearest regions.
"""

from __future__ import annotations

import argparse
import math
import platform
import random
import statistics
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from mascot.control import (
    FollowerMemory,
    FormationLaw,
    NavigationField,
    SafetyFilter,
    SampledBounds,
    avoid_set,
    choose_k,
    follower_command,
    nav_velocity,
)
from mascot.scenario import load_scenario
from mascot.workspace import Region, Workspace

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
# the continuous-time reference of the follower's period lives with the tests
from tests.reference_integrate import integrate_follower  # noqa: E402

START = (0.3, 0.5)


def layout(m: int) -> Workspace:
    """The seeded benchmark layout with ``m`` regions (benchmarks/data/README.md)."""
    rng = random.Random(1000 + m)
    big_r = 2.35 * math.sqrt(max(m, 7) / 7)
    c = (2.0, 2.0)
    regions: list[Region] = []
    while len(regions) < m:
        r = round(rng.uniform(0.1, 0.3), 3)
        rad = (big_r - r) * math.sqrt(rng.random())
        ang = 2 * math.pi * rng.random()
        ctr = (round(c[0] + rad * math.cos(ang), 4), round(c[1] + rad * math.sin(ang), 4))
        if math.dist(ctr, c) + r >= big_r:
            continue
        if any(math.dist(ctr, o.center) < r + o.radius + 0.05 for o in regions):
            continue
        if math.dist(ctr, START) < r + 0.05:
            continue
        regions.append(Region(f"r{len(regions)}", ctr, r))
    return Workspace(c, big_r, tuple(regions))


def per_call(fn: Callable[[], object], n: int, repeats: int = 7) -> float:
    """Median seconds per call over ``repeats`` batches of ``n`` calls (after a warm-up)."""
    for _ in range(max(1, n // 10)):
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        out.append((time.perf_counter() - t0) / n)
    return statistics.median(out)


def free_points(ws: Workspace, n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    pts: list[np.ndarray] = []
    while len(pts) < n:
        q = np.array(ws.center) + rng.uniform(-ws.radius, ws.radius, 2)
        d = np.linalg.norm(ws.centers - q, axis=1) - ws.radii
        if float(np.min(d)) > 0.02 and ws.radius - math.dist(q, ws.center) > 0.02:
            pts.append(q)
    return pts


def measure(name: str, ws: Workspace, k: float | None, k_time: float | None) -> dict[str, str]:
    m = len(ws.regions)
    goal = m // 2
    kk = 8.0 if k is None else k
    fld = NavigationField(ws, goal, avoid_set(ws, goal, None), kk)
    pts = free_points(ws, 64, seed=m)
    it = iter(range(10**9))

    def nav() -> object:
        return nav_velocity(fld, pts[next(it) % len(pts)], 1.0, 0.3, dt=0.01)

    t_nav = per_call(nav, 2000)
    t_field = per_call(lambda: NavigationField(ws, goal, avoid_set(ws, goal, None), kk), 200)

    law = FormationLaw("i", "j", (0.3, 0.0), 7.0, 1e-4, 10.0, 2.0, 0.0)
    u = np.array([0.6, -0.8])

    # a leader position whose follower slot (and 1 m of straight path) is clear of every
    # region by 0.15 m: the filter evaluates its constraints without having to act
    def clear_path(q: np.ndarray) -> bool:
        for s in np.linspace(0.0, 1.0, 21):
            f_ = q - np.array(law.offset) + s * u
            d = np.linalg.norm(ws.centers - f_, axis=1) - ws.radii
            if float(np.min(d)) < 0.15 or ws.radius - math.dist(f_, ws.center) < 0.15:
                return False
        return True

    pl = next(q for q in free_points(ws, 4000, seed=m + 1) if clear_path(q))
    # the steady state of (13) at rho = rho_inf, reached by integrating 2 s
    e = np.zeros(2)
    for i in range(200):
        st = integrate_follower(
            law, 10.0 + 0.01 * i, 0.01, -np.array(law.offset) - e, np.zeros(2), u
        )
        e = -np.array(law.offset) - st.position + 0.01 * u
    pf = pl - np.array(law.offset) - e
    near = tuple(int(i) for i in np.argsort(np.linalg.norm(ws.centers - pf, axis=1))[:3])
    t_ss = 12.0

    def form(forb: tuple[int, ...]) -> Callable[[], object]:
        return lambda: integrate_follower(law, t_ss, 0.01, pf, pl, u, workspace=ws, forbidden=forb)

    t_form = per_call(form(near), 1000)
    t_form_all = per_call(form(tuple(range(m))), 300)
    t_form_free = per_call(lambda: integrate_follower(law, t_ss, 0.01, pf, pl, u), 1000)

    # transient: the first second of a formation, one period at a time (steps carried over)
    def transient() -> float:
        e0 = np.array([-0.7, 0.6])
        p_l, p_f, t, h, lw = pl.copy(), pl - np.array(law.offset) - e0, 0.0, None, law
        t0 = time.perf_counter()
        for _ in range(100):
            st = integrate_follower(
                lw, t, 0.01, p_f, p_l, u, workspace=ws, forbidden=near, h_init=h
            )
            p_l, p_f, t, h, lw = p_l + 0.01 * u, st.position, t + 0.01, st.h_next, st.law
        return (time.perf_counter() - t0) / 100

    t_tr = statistics.median(transient() for _ in range(7))

    # the sampled-data law the follower runs itself (mascot.control.sampled)
    bounds = SampledBounds(0.01, 1.0, math.inf, 0.5)
    seen = (float(pl[0] - 0.01 * u[0]), float(pl[1] - 0.01 * u[1]))
    mem = FollowerMemory(seen, t_ss - 0.01, None)
    filt = SafetyFilter(ws, near)
    t_cmd = per_call(lambda: follower_command(law, bounds, t_ss, pf, pl, mem), 2000)
    t_cmd_safe = per_call(
        lambda: follower_command(law, bounds, t_ss, pf, pl, mem, safety=filt), 2000
    )

    def transient_cmd() -> float:
        e0 = np.array([-0.7, 0.6])
        p_l, p_f, t, m = pl.copy(), pl - np.array(law.offset) - e0, 0.0, FollowerMemory()
        t0 = time.perf_counter()
        for _ in range(100):
            c = follower_command(law, bounds, t, p_f, p_l, m, safety=filt)
            p_l, p_f, t, m = p_l + 0.01 * u, p_f + 0.01 * np.array(c.velocity), t + 0.01, c.memory
        return (time.perf_counter() - t0) / 100

    t_cmd_tr = statistics.median(transient_cmd() for _ in range(7))
    us = 1e6
    return {
        "layout": name,
        "M": str(m),
        "nav": f"{t_nav * us:.1f}",
        "field": f"{t_field * us:.1f}",
        "form, no filter": f"{t_form_free * us:.1f}",
        "form": f"{t_form * us:.1f}",
        "form, all forbidden": f"{t_form_all * us:.1f}",
        "form, transient": f"{t_tr * us:.1f}",
        "command": f"{t_cmd * us:.1f}",
        "command, 3 forbidden": f"{t_cmd_safe * us:.1f}",
        "command, transient": f"{t_cmd_tr * us:.1f}",
        "choose_k": "-" if k_time is None else f"{k_time:.2f} s (k = {k:g})",
    }


def follower_comparison(ws: Workspace, batches: int = 41, n: int = 200) -> dict[str, str]:
    """Before/after of the follower's period (``--follower``), us per period."""
    law = FormationLaw("i", "j", (0.3, 0.0), 7.0, 1e-4, 10.0, 2.0, 0.0)
    u = np.array([0.6, -0.8])
    pl = np.array([2.9, 2.9])
    e_ss = np.zeros(2)
    for i in range(200):
        st = integrate_follower(
            law, 10.0 + 0.01 * i, 0.01, -np.array(law.offset) - e_ss, np.zeros(2), u
        )
        e_ss = -np.array(law.offset) - st.position + 0.01 * u
    pf = pl - np.array(law.offset) - e_ss
    near = tuple(int(i) for i in np.argsort(np.linalg.norm(ws.centers - pf, axis=1))[:3])
    filt = SafetyFilter(ws, near)
    bounds = SampledBounds(0.01, 1.0, math.inf, 0.5)
    mem = FollowerMemory((float(pl[0] - 0.01 * u[0]), float(pl[1] - 0.01 * u[1])), 11.99)

    def before() -> object:
        return integrate_follower(law, 12.0, 0.01, pf, pl, u, workspace=ws, forbidden=near)

    def after() -> object:
        return follower_command(law, bounds, 12.0, pf, pl, mem, safety=filt)

    def tr_before() -> object:
        p_l, p_f, t, h, lw = pl.copy(), pl - np.array(law.offset) - [-0.7, 0.6], 0.0, None, law
        for _ in range(100):
            r = integrate_follower(lw, t, 0.01, p_f, p_l, u, workspace=ws, forbidden=near, h_init=h)
            p_l, p_f, t, h, lw = p_l + 0.01 * u, r.position, t + 0.01, r.h_next, r.law
        return None

    def tr_after() -> object:
        p_l, p_f, t, m = pl.copy(), pl - np.array(law.offset) - [-0.7, 0.6], 0.0, FollowerMemory()
        for _ in range(100):
            c = follower_command(law, bounds, t, p_f, p_l, m, safety=filt)
            p_l, p_f, t, m = p_l + 0.01 * u, p_f + 0.01 * np.array(c.velocity), t + 0.01, c.memory
        return None

    cases = {
        "steady, before": (before, n, 1),
        "steady, after": (after, n, 1),
        "transient, before": (tr_before, max(1, n // 100), 100),
        "transient, after": (tr_after, max(1, n // 100), 100),
    }
    times: dict[str, list[float]] = {k: [] for k in cases}
    for fn, m, _ in cases.values():
        for _ in range(m):
            fn()
    for _ in range(batches):
        for key, (fn, m, per) in cases.items():
            t0 = time.perf_counter()
            for _ in range(m):
                fn()
            times[key].append((time.perf_counter() - t0) / (m * per))
    return {
        key: f"{min(v) * 1e6:.1f} (median {statistics.median(v) * 1e6:.1f})"
        for key, v in times.items()
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-choose-k", action="store_true", help="skip the one-off rule for k")
    ap.add_argument(
        "--follower", action="store_true", help="only the follower's period, before and after"
    )
    args = ap.parse_args(argv)
    if args.follower:
        ws = load_scenario(ROOT / "scenarios" / "paper_case_study.toml").workspace_geometry()
        res = follower_comparison(ws)
        con = Console(width=150)
        tab = Table(title="follower period, case study (us per period: min of batches)")
        for col in res:
            tab.add_column(col, justify="right")
        tab.add_row(*res.values())
        con.print(tab)
        un = platform.uname()
        con.print(f"{un.system} {un.release}, Python {platform.python_version()}")
        return 0
    cases: list[tuple[str, Workspace]] = [
        (
            "paper case study",
            load_scenario(ROOT / "scenarios" / "paper_case_study.toml").workspace_geometry(),
        ),
        ("generated", layout(7)),
        ("generated", layout(30)),
        ("generated", layout(100)),
    ]
    rows = []
    for name, ws in cases:
        k = k_time = None
        if not args.no_choose_k:
            t0 = time.perf_counter()
            k = choose_k(ws)
            k_time = time.perf_counter() - t0
        rows.append(measure(name, ws, k, k_time))
    table = Table(title="mascot.control: cost of one control step of one agent (us per call)")
    for col in rows[0]:
        table.add_column(col, justify="left" if col == "layout" else "right")
    for r in rows:
        table.add_row(*r.values())
    console = Console(width=220)
    console.print(table)
    u = platform.uname()
    console.print(
        f"{u.system} {u.release} {u.machine}, Python {platform.python_version()}, "
        f"numpy {np.__version__}, {datetime.now(UTC):%Y-%m-%d %H:%M} UTC"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
