"""The runtime's wire: what one lockstep period's payloads cost to encode, seal, unseal,
parse and validate, with the pydantic models of mascot.runtime.wire, and the same with
msgspec where it is installed (docs/performance.md, "The wire").

The payloads are those of the case study in lockstep: the world's tick of every agent and
every agent's result, made by the runtime's own functions from a run of the in-process
world, and the formation requests of the run. For each kind the script times, per payload
and in CPU time (min of ``--repeat`` rounds):

* ``pydantic``: ``encode`` (json.dumps), ``seal`` (HMAC-SHA256), ``unseal`` and
  ``decode`` (strict JSON parse + the pydantic model), as the nodes do;
* ``msgspec`` (optional): ``msgspec.json.encode`` and a ``msgspec.json.decode`` into
  Structs with the same field constraints for the tick and the message (the result's
  events and bodies left as plain objects, so its figure is a lower bound).

    python benchmarks/wire_bench.py [--repeat 7] [--json FILE]

msgspec is not a dependency of mascot; with ``PYTHONPATH`` pointing at an installed copy
the msgspec rows are printed too.
"""

import argparse
import json
import platform
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "scenarios" / "paper_case_study.toml"
SECRET = b"0123456789abcdef0123456789abcdef"


def payloads(horizon: float = 20.0) -> dict[str, list[dict[str, Any]]]:
    """The tick, result and message payloads of the case study over ``horizon``."""
    from mascot.runtime.payloads import message_payload, result_payload
    from mascot.scenario import load_scenario
    from mascot.sim.world import World

    sc = load_scenario(CASE)
    world = World(sc)
    out: dict[str, list[dict[str, Any]]] = {"tick": [], "result": [], "message": []}
    steps = int(round(horizon / world.dt))
    seq = 0
    for _ in range(steps):
        results = {}
        for agent in world.agents:
            obs = world.observe(agent.id)
            seqs = list(range(seq + 1, seq + 1 + len(obs.inbox)))
            seq += len(obs.inbox)
            out["tick"].append(
                {
                    "run": "bench",
                    "k": world.k,
                    "t": obs.t,
                    "position": list(obs.position),
                    "neighbors": {b: list(q) for b, q in obs.neighbors.items()},
                    "inbox": seqs,
                    "acked": world.k - 1,
                    "ticked": world.k - 1,
                    "instance": f"{agent.id}-abc123",
                }
            )
            res = agent.step(obs)
            results[agent.id] = res
            out["result"].append(result_payload(world.k, agent.id, obs.t, res))
            out["message"] += [message_payload(m, seq=1) for m in res.outbox]
        world.advance(results)
    return out


def _cpu_per_call(fn: Callable[[Any], Any], items: list[Any], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        for x in items:
            fn(x)
        best = min(best, (time.process_time() - t0) / len(items))
    return best * 1e6


def pydantic_rows(data: dict[str, list[dict[str, Any]]], repeat: int) -> list[dict[str, Any]]:
    """Per-payload microseconds of the runtime's own path."""
    from mascot.runtime.auth import seal, unseal
    from mascot.runtime.wire import MessageWire, ResultWire, TickWire, decode, encode

    models = {"tick": TickWire, "result": ResultWire, "message": MessageWire}
    rows = []
    for kind, items in data.items():
        model = models[kind]
        raw = [encode(x) for x in items]
        sealed = [seal(SECRET, "k", r) for r in raw]
        rows.append(
            {
                "payload": kind,
                "library": "pydantic",
                "count": len(items),
                "bytes": sum(map(len, raw)) / len(raw),
                "encode_us": _cpu_per_call(encode, items, repeat),
                "seal_us": _cpu_per_call(lambda r: seal(SECRET, "k", r), raw, repeat),
                "unseal_us": _cpu_per_call(lambda s: unseal(SECRET, "k", s), sealed, repeat),
                "decode_us": _cpu_per_call(lambda r, m=model: decode(m, r), raw, repeat),
            }
        )
    return rows


def msgspec_models() -> dict[str, Any] | None:
    """msgspec Structs of the tick, the result and the message with the wire's field
    constraints (the result's events and bodies left unvalidated, so decoding into them is
    a lower bound of the wire's cost), or None when msgspec is not installed."""
    try:
        import msgspec
    except ImportError:
        return None
    from typing import Annotated, Literal

    Finite = float  # msgspec refuses NaN / inf in strict JSON decoding
    Id = Annotated[str, msgspec.Meta(pattern=r"^[A-Za-z0-9_.\-]{1,64}$")]
    Point = tuple[Finite, Finite]
    Time = Annotated[float, msgspec.Meta(ge=0)]
    Nat = Annotated[int, msgspec.Meta(ge=0)]

    class Tick(msgspec.Struct, forbid_unknown_fields=True, frozen=True):
        run: Annotated[str, msgspec.Meta(max_length=64)]
        k: Nat
        t: Time
        position: Point
        neighbors: Annotated[dict[Id, Point], msgspec.Meta(max_length=1024)]
        body: Point | None = None
        points: dict[Id, Point] | None = None
        inbox: list[Nat] | None = None
        acked: Annotated[int, msgspec.Meta(ge=-1)] = -1
        ticked: Annotated[int, msgspec.Meta(ge=-1)] = -1
        instance: Id | None = None

    class Msg(msgspec.Struct, forbid_unknown_fields=True, frozen=True):
        msg_id: Annotated[str, msgspec.Meta(pattern=r"^[A-Za-z0-9_.\-]{1,64}:[0-9]{1,18}$")]
        sender: Id
        receiver: Id
        type: Literal["request", "confirm", "deny", "done", "release", "ack"]
        key: Annotated[str, msgspec.Meta(pattern=r"^[^\s#]{1,100}#[0-9]{1,9}$")]
        t: Time
        ref: Annotated[str, msgspec.Meta(max_length=90)] = ""
        body: dict[str, Any] = {}
        seq: Nat | None = None

    class Velocity(msgspec.Struct, forbid_unknown_fields=True, frozen=True):
        u: Point
        kind: Literal["velocity"] = "velocity"

    class Result(msgspec.Struct, forbid_unknown_fields=True, frozen=True):
        k: Nat
        agent: Id
        t: Time
        control: Velocity
        mode: Literal["nav", "form"]
        formation: dict[str, Any] | None = None
        outbox: list[Msg] = []
        events: list[dict[str, Any]] = []
        goal: str | None = None
        plan: dict[str, Any] | None = None
        replans: Nat | None = None

    return {"tick": Tick, "result": Result, "message": Msg}


def msgspec_rows(data: dict[str, list[dict[str, Any]]], repeat: int) -> list[dict[str, Any]]:
    """The same payloads with msgspec (``[]`` when it is not installed)."""
    types = msgspec_models()
    if types is None:
        return []
    import msgspec

    enc = msgspec.json.Encoder()
    rows = []
    for kind, items in data.items():
        dec = msgspec.json.Decoder(types[kind])
        raw = [enc.encode(x) for x in items]
        rows.append(
            {
                "payload": kind,
                "library": "msgspec",
                "count": len(items),
                "bytes": sum(map(len, raw)) / len(raw),
                "encode_us": _cpu_per_call(enc.encode, items, repeat),
                "seal_us": None,
                "unseal_us": None,
                "decode_us": _cpu_per_call(dec.decode, raw, repeat),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    """Print the table (and write ``--json``)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--horizon", type=float, default=20.0)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    data = payloads(args.horizon)
    rows = pydantic_rows(data, args.repeat) + msgspec_rows(data, args.repeat)
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    print(f"# wire payloads, {platform.machine()} {platform.python_version()}, {stamp}")
    print("| payload | library | count | bytes | encode us | seal us | unseal us | decode us |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")

    def f(v: float | None) -> str:
        return "-" if v is None else f"{v:.1f}"

    for r in rows:
        print(
            f"| {r['payload']} | {r['library']} | {r['count']} | {r['bytes']:.0f} | "
            f"{f(r['encode_us'])} | {f(r['seal_us'])} | {f(r['unseal_us'])} | {f(r['decode_us'])} |"
        )
    if args.json:
        args.json.write_text(json.dumps({"date": stamp, "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
