"""Benchmark of the distributed runtime (not a timed test).

1. The case study (scenarios/paper_case_study.toml) in process (``simulate``) against the
   same run in lockstep over Zenoh (``mascot launch``: a world process and four agent
   processes on loopback): wall time of the whole launch (process start-up included) and of
   the world's loop alone, per control period.
2. Message latency on loopback between two processes over Zenoh: round trips of a protocol
   message (a formation request) as raw bytes, and with the runtime's validation (schema and
   team gates) on both ends; one-way latency is half the round trip.
3. The floor of a lockstep launch: the periods of a world and four agent processes that
   only exchange ticks and results over Zenoh, received as the nodes receive
   (:func:`bench_floor`): bytes of the payloads' sizes, then payloads made, sealed,
   unsealed and validated by the runtime's functions, then (where msgspec is installed)
   the same with msgspec's codec; and the wall time of a launch to ``--horizon 0.1`` (the
   start-up, the files, the verification). The start-up plus 2001 such periods is the
   least a lockstep launch of the case study can take with this transport (and this wire).

Usage::

    .venv/bin/python benchmarks/runtime_bench.py [--runs 3] [--messages 2000] [--floor-only]
        [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import queue
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CASE_STUDY = ROOT / "scenarios" / "paper_case_study.toml"
TEAM = "bench"


def _request_payload() -> bytes:
    from mascot.agent.messages import FormationRequest, Message
    from mascot.runtime.payloads import message_payload
    from mascot.runtime.wire import encode

    body = FormationRequest(
        task="F R3", offset=(0.3, 0.0), rho0=7.0, rho_inf=0.0001, rate=10.0, gain=2.0
    )
    return encode(
        message_payload(Message("4:17", "4", "3", "request", "F43#1", 0.74, "", body), seq=1)
    )


# ------------------------------------------------------------------ 1. whole runs


def bench_runs(runs: int) -> list[dict]:
    from mascot.scenario import load_scenario
    from mascot.sim.world import simulate

    sc = load_scenario(CASE_STUDY)
    periods = int(round(sc.horizon / sc.controller.dt)) + 1
    simulate(sc, horizon=1.0)  # warm-up (imports, Spot)
    walls = []
    for _ in range(runs):
        t0 = time.perf_counter()
        simulate(sc)
        walls.append(time.perf_counter() - t0)
    inproc = statistics.median(walls)
    rows = [
        {
            "run": "in process (simulate)",
            "processes": 1,
            "wall_s": inproc,
            "loop_s": inproc,
            "ms_per_period": 1e3 * inproc / periods,
            "vs_in_process": 1.0,
        }
    ]
    for label, extra in (
        ("lockstep over Zenoh", []),
        ("lockstep, 20 % drop", ["--drop-rate", "0.2"]),
    ):
        launch_walls, loops = [], []
        for _ in range(runs):
            with tempfile.TemporaryDirectory() as tmp:
                cmd = [
                    sys.executable,
                    "-m",
                    "mascot.runtime",
                    "launch",
                    str(CASE_STUDY),
                    "--out",
                    tmp,
                    "--no-figures",
                    "--team",
                    TEAM,
                    *extra,
                ]
                t0 = time.perf_counter()
                subprocess.run(
                    cmd,
                    check=True,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    timeout=600,
                )
                launch_walls.append(time.perf_counter() - t0)
                timing = json.loads((Path(tmp) / "summary.json").read_text())["runtime"]["timing"]
                loops.append(timing["loop_s"])
        loop = statistics.median(loops)
        rows.append(
            {
                "run": label,
                "processes": 1 + len(sc.agents),
                "wall_s": statistics.median(launch_walls),
                "loop_s": loop,
                "ms_per_period": 1e3 * loop / periods,
                "vs_in_process": loop / inproc,
            }
        )
    return rows


# --------------------------------------------------------------- 2. latency


def _echo(endpoint: str, validate: bool) -> None:
    """The far end: answer every ping on ``bench/pong`` (after validating it, if asked)."""
    from mascot.runtime.bus import Bus, BusConfig
    from mascot.runtime.keys import Keys
    from mascot.runtime.wire import MessageWire, decode

    keys = Keys(TEAM)
    bus = Bus(BusConfig(connect=(endpoint,)))
    done: queue.Queue = queue.Queue()
    q: queue.Queue = queue.Queue()
    bus.subscribe(keys.inbox("3", "4"), lambda k, p: q.put(p))
    bus.subscribe(f"{keys.prefix}/bench/stop", lambda k, p: done.put(1))
    bus.declare_token(keys.alive("3", "bench"))
    while done.empty():
        try:
            p = q.get(timeout=0.2)
        except queue.Empty:
            continue
        if validate:
            decode(MessageWire, p)
        bus.put(keys.inbox("4", "3"), p)
    bus.close()


def bench_latency(n: int) -> list[dict]:
    from mascot.runtime.bus import Bus, BusConfig
    from mascot.runtime.keys import Keys
    from mascot.runtime.launch import free_endpoint
    from mascot.runtime.wire import MessageWire, decode

    keys = Keys(TEAM)
    payload = _request_payload()
    rows = []
    for validate in (False, True):
        endpoint = free_endpoint()
        bus = Bus(BusConfig(listen=(endpoint,)))
        up: queue.Queue = queue.Queue()
        bus.watch_liveliness(keys.alive("3"), lambda k, alive, up=up: up.put(alive))
        q: queue.Queue = queue.Queue()
        bus.subscribe(keys.inbox("4", "3"), lambda k, p, q=q: q.put(p))
        echo = subprocess.Popen(
            [sys.executable, __file__, "--echo", endpoint] + (["--validate"] if validate else [])
        )
        try:
            assert up.get(timeout=60)
            time.sleep(0.3)
            rtt = []
            for i in range(n + 100):
                t0 = time.perf_counter()
                bus.put(keys.inbox("3", "4"), payload)
                p = q.get(timeout=10)
                if validate:
                    decode(MessageWire, p)
                if i >= 100:  # warm-up
                    rtt.append(time.perf_counter() - t0)
            bus.put(f"{keys.prefix}/bench/stop", b"")
            echo.wait(timeout=30)
        finally:
            if echo.poll() is None:
                echo.kill()
            bus.close()
        rtt.sort()
        one_way = [r / 2 for r in rtt]
        rows.append(
            {
                "message": "formation request, validated" if validate else "formation request, raw",
                "bytes": len(payload),
                "n": n,
                "median_us": 1e6 * one_way[n // 2],
                "p90_us": 1e6 * one_way[int(0.9 * n)],
                "p99_us": 1e6 * one_way[int(0.99 * n)],
            }
        )
    return rows


# ----------------------------------------------------------- 3. the transport's floor


def _floor_agent(endpoint: str, agent: str, wire: str) -> None:
    """One agent of the floor: answer each tick on ``agent/<id>/tick`` with a result on
    ``agent/<id>/out``, received as the agent node receives (a Zenoh callback handing the
    sample to the main thread through a queue). With ``wire == "pydantic"`` the tick is
    unsealed and validated and the result made and sealed with the runtime's functions, as
    a node must; with ``"msgspec"`` the same with msgspec's codec in place of the
    runtime's (``wire_bench.msgspec_models``); else both are bytes of a payload's size."""
    from mascot.runtime.auth import seal, unseal
    from mascot.runtime.bus import Bus, BusConfig
    from mascot.runtime.keys import Keys
    from mascot.runtime.wire import TickWire, decode, encode

    keys = Keys(TEAM)
    bus = Bus(BusConfig(connect=(endpoint,)))
    q: queue.Queue = queue.Queue()
    tick_key, out_key = keys.tick(agent), keys.out(agent)
    bus.subscribe(tick_key, lambda k, p: q.put(p))
    bus.declare_token(keys.alive(agent, "floor"))
    raw = b"r" * FLOOR_BYTES
    if wire == "msgspec":
        msgspec, models = _msgspec()
        tick_decoder = msgspec.json.Decoder(models["tick"])
        result_encoder = msgspec.json.Encoder()
    while (p := q.get()) != b"end":
        if wire == "pydantic":
            tick = decode(TickWire, unseal(FLOOR_SECRET, tick_key, p))
            result = {**FLOOR_RESULT, "k": tick.k, "agent": agent, "t": tick.t}
            bus.put(out_key, seal(FLOOR_SECRET, out_key, encode(result)))
        elif wire == "msgspec":
            tick = tick_decoder.decode(unseal(FLOOR_SECRET, tick_key, p))
            result = {**FLOOR_RESULT, "k": tick.k, "agent": agent, "t": tick.t}
            bus.put(out_key, seal(FLOOR_SECRET, out_key, result_encoder.encode(result)))
        else:
            bus.put(out_key, raw)
    bus.close()


def _msgspec() -> tuple[Any, dict[str, Any]]:
    """msgspec and the wire's Structs of ``wire_bench.msgspec_models`` (msgspec must be
    installed)."""
    import msgspec
    from wire_bench import msgspec_models

    models = msgspec_models()
    assert models is not None
    return msgspec, models


FLOOR_BYTES = 190
"""Bytes of a tick and of a result in the floor (the case study's are 150-250)."""

FLOOR_SECRET = b"0123456789abcdef0123456789abcdef"

FLOOR_TICK = {
    "run": "3c8732652a82",
    "position": [1.9143102988342062, 3.4159924142296423],
    "neighbors": {"2": [0.6962553013573474, 1.0198672235892725]},
    "inbox": [],
    "instance": "daad18883c35-111c59e77cd7e0b2545632fb34288ad1",
}
"""A tick of the case study (with ``k``, ``t``, ``acked`` and ``ticked`` added each period)."""

FLOOR_RESULT = {
    "control": {"kind": "velocity", "u": [-0.7136169829328819, -0.7005360816330384]},
    "outbox": [],
    "events": [],
    "mode": "nav",
    "goal": "R4",
}
"""A result of the case study (with ``k``, ``agent`` and ``t`` added)."""


def bench_floor(agents: int, periods: int, runs: int, wire: str = "none") -> dict:
    """The least a lockstep period costs with one process per agent over Zenoh: a world
    that puts one tick per agent and waits for every answer, agents that answer at once,
    each end receiving through a callback and a queue as the nodes do, and no step, no
    record. With ``wire`` ``"none"`` no payload is made, sealed, parsed or validated (the
    transport's floor); with ``"pydantic"`` every tick and result is, by the runtime's
    functions (the floor of a wire whose every payload is validated and sealed); with
    ``"msgspec"`` the same with msgspec's codec (needs msgspec). Median of ``runs`` runs.

    Parameters
    ----------
    agents
        Agent processes (the case study's 4).
    periods
        Periods per run (the case study's 2001).
    runs
        Runs (a fresh set of processes each).
    wire
        ``"none"``, ``"pydantic"`` or ``"msgspec"``: how the payloads are made and read.
    """
    from mascot.runtime.auth import seal, unseal
    from mascot.runtime.bus import Bus, BusConfig
    from mascot.runtime.keys import Keys
    from mascot.runtime.launch import free_endpoint
    from mascot.runtime.wire import ResultWire, decode, encode

    keys = Keys(TEAM)
    ids = [str(i + 1) for i in range(agents)]
    raw = b"t" * FLOOR_BYTES

    if wire == "msgspec":
        msgspec, models = _msgspec()
        result_decoder = msgspec.json.Decoder(models["result"])
        tick_encode = msgspec.json.Encoder().encode
    else:
        tick_encode = encode

    def tick(a: str, k: int) -> bytes:
        if wire == "none":
            return raw
        obj = {**FLOOR_TICK, "k": k, "t": k * 0.01, "acked": k - 1, "ticked": k - 1}
        return seal(FLOOR_SECRET, keys.tick(a), tick_encode(obj))

    def answer(key: str, payload: bytes) -> None:
        if wire == "pydantic":
            decode(ResultWire, unseal(FLOOR_SECRET, key, payload))
        elif wire == "msgspec":
            result_decoder.decode(unseal(FLOOR_SECRET, key, payload))

    per_period, world_cpu = [], []
    for _ in range(runs):
        endpoint = free_endpoint()
        bus = Bus(BusConfig(listen=(endpoint,)))
        up: set[str] = set()
        bus.watch_liveliness(keys.alive("*"), lambda k, alive, up=up: alive and up.add(k))
        q: queue.Queue = queue.Queue()
        bus.subscribe(keys.all_agents("out"), lambda k, p, q=q: q.put((k, p)))
        procs = [
            subprocess.Popen([sys.executable, __file__, "--floor-agent", endpoint, a, wire])
            for a in ids
        ]
        try:
            deadline = time.monotonic() + 60
            while len(up) < agents and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(0.3)
            for k in range(50):  # warm-up
                for a in ids:
                    bus.put(keys.tick(a), tick(a, k))
                for _ in ids:
                    answer(*q.get(timeout=10))
            c0, t0 = time.process_time(), time.perf_counter()
            for k in range(50, 50 + periods):
                for a in ids:
                    bus.put(keys.tick(a), tick(a, k))
                for _ in ids:
                    answer(*q.get(timeout=10))
            per_period.append((time.perf_counter() - t0) / periods)
            world_cpu.append((time.process_time() - c0) / periods)
            for a in ids:
                bus.put(keys.tick(a), b"end")
            for pr in procs:
                pr.wait(timeout=30)
        finally:
            for pr in procs:
                if pr.poll() is None:
                    pr.kill()
            bus.close()
    return {
        "agents": agents,
        "periods": periods,
        "wire": wire,
        "ms_per_period": 1e3 * statistics.median(per_period),
        "ms_per_period_min": 1e3 * min(per_period),
        "world_cpu_ms_per_period": 1e3 * statistics.median(world_cpu),
    }


def bench_startup(runs: int) -> float:
    """Median wall seconds of a lockstep launch of the case study to ``--horizon 0.1``
    (11 periods: the processes' start-up, the files and the verification)."""
    walls = []
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "mascot.runtime", "launch", str(CASE_STUDY)]
            cmd += ["--out", tmp, "--no-figures", "--team", TEAM, "--horizon", "0.1"]
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, timeout=600)
            walls.append(time.perf_counter() - t0)
    return statistics.median(walls)


# ------------------------------------------------------------------------- main


def machine() -> dict:
    from importlib.metadata import version

    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "eclipse-zenoh": version("eclipse-zenoh"),
        "date": time.strftime("%Y-%m-%d"),
    }


def _table(title: str, rows: list[dict], columns: list[tuple[str, str]]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    for _, head in columns:
        table.add_column(head, justify="right")
    for r in rows:
        table.add_row(
            *(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k]) for k, _ in columns)
        )
    Console().print(table)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--runs", type=int, default=3, help="runs per configuration (median)")
    p.add_argument("--messages", type=int, default=2000, help="round trips per latency case")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--echo", help=argparse.SUPPRESS)
    p.add_argument("--validate", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--floor-agent", nargs=3, help=argparse.SUPPRESS)
    p.add_argument(
        "--floor-only", action="store_true", help="only the transport's floor and the start-up"
    )
    args = p.parse_args()
    if args.echo:
        _echo(args.echo, args.validate)
        return 0
    if args.floor_agent:
        _floor_agent(*args.floor_agent)
        return 0
    runs = [] if args.floor_only else bench_runs(max(1, args.runs))
    lat = [] if args.floor_only else bench_latency(max(100, args.messages))
    floor = bench_floor(4, 2001, max(1, args.runs))
    wired = bench_floor(4, 2001, max(1, args.runs), wire="pydantic")
    try:
        import msgspec  # noqa: F401
    except ImportError:
        spec = None
    else:
        spec = bench_floor(4, 2001, max(1, args.runs), wire="msgspec")
    startup = bench_startup(max(1, args.runs))
    for f in (floor, wired, spec):
        if f is None:
            continue
        f["startup_s"] = startup
        f["launch_floor_s"] = startup + f["periods"] * f["ms_per_period"] / 1e3
    if args.json:
        out = {"machine": machine(), "runs": runs, "latency": lat, "floor": floor}
        out["floor_wire"] = wired
        out["floor_msgspec"] = spec
        print(json.dumps(out, indent=2))
        return 0
    m = machine()
    print(
        f"{m['date']}: Python {m['python']}, {m['machine']}, {m['cpus']} CPUs, "
        f"eclipse-zenoh {m['eclipse-zenoh']}"
    )
    if runs:
        _table(
            "case study, 20 s at dt = 0.01 s (2001 periods), median",
            runs,
            [
                ("run", "run"),
                ("processes", "processes"),
                ("wall_s", "wall s (all)"),
                ("loop_s", "world loop s"),
                ("ms_per_period", "ms / period"),
                ("vs_in_process", "x in process"),
            ],
        )
    for f, what in (
        (floor, "bytes only"),
        (wired, "payloads sealed and validated"),
        (spec, "the same with msgspec's codec"),
    ):
        if f is None:
            continue
        print(
            f"the floor ({what}): a lockstep period of 4 echo agents over Zenoh "
            f"{f['ms_per_period']:.3f} ms (min {f['ms_per_period_min']:.3f}; the world's "
            f"CPU {f['world_cpu_ms_per_period']:.3f} ms); with a launch to --horizon 0.1 "
            f"({startup:.2f} s) a lockstep launch of 2001 periods takes at least "
            f"{f['launch_floor_s']:.2f} s"
        )
    if not lat:
        return 0
    _table(
        "message latency on loopback, one way (half the round trip)",
        lat,
        [
            ("message", "message"),
            ("bytes", "bytes"),
            ("n", "n"),
            ("median_us", "median us"),
            ("p90_us", "p90 us"),
            ("p99_us", "p99 us"),
        ],
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
