"""The hub of tests/test_field_netns.py: a delaying TCP and UDP relay, and random packet
loss in its network namespace.

Run inside the hub namespace (``ip netns exec HUB python tests/netns_relay.py ...``), it
listens on ``--map LISTEN=TARGET`` pairs (``10.0.2.1:7447=10.0.2.2:7447``: a robot's
endpoint as the others see it, and the robot's own address behind it) and forwards every
connection made to LISTEN to TARGET, both directions, each chunk read held for a delay
drawn uniformly from ``[delay - jitter, delay + jitter]`` and never before the chunk read
before it (order is kept, as on one link). It is the delay a kernel without ``netem``
cannot give (this one has none). With ``--udp`` it forwards UDP on the same pairs too: a
datagram to LISTEN from a new source opens a flow (a socket of the relay's, connected to
TARGET, the source's replies to come back from LISTEN), each datagram held as a chunk is,
order kept within a flow; a datagram the relay cannot send on (the link down) is lost,
as on a wire.

``--drop-one-in N`` also installs, before serving, an nftables rule in this namespace that
drops each IPv4 packet the hub receives (its ``input`` hook: whatever any robot sends into
the hub) with probability ``1/N``, so that every path robot -> relay -> robot loses that
share of its packets in each direction: the equivalent of ``nft add rule ip mascot_loss
in numgen random mod N == 0 drop``, written straight to the kernel over netlink
(``nf_tables`` is in the kernel; the ``nft`` program need not be installed). TCP
retransmits what is dropped.

Once serving it writes ``ready`` to ``--ready FILE``; on SIGTERM it writes its counts
(connections, chunks, bytes, the largest delay given; UDP flows, datagrams, bytes and
those lost at the relay) to ``--stats FILE`` as JSON and exits. Standard library only: it
starts in a fraction of a second.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import signal
import socket
import struct
import sys
from pathlib import Path

# ------------------------------------------------------------------ nftables over netlink

NETLINK_NETFILTER = 12
NFNL_SUBSYS_NFTABLES = 10
NFNL_MSG_BATCH_BEGIN, NFNL_MSG_BATCH_END = 0x10, 0x11
NFT_MSG_NEWTABLE, NFT_MSG_NEWCHAIN, NFT_MSG_NEWRULE = 0, 3, 6
NLM_F_REQUEST, NLM_F_ACK, NLM_F_EXCL, NLM_F_CREATE, NLM_F_APPEND = 1, 4, 0x200, 0x400, 0x800
NLA_F_NESTED = 0x8000
NFPROTO_IPV4 = 2
NF_INET_LOCAL_IN = 1
NF_DROP = 0
NFT_REG_VERDICT, NFT_REG_1 = 0, 1
NFT_NG_RANDOM = 1
NFT_CMP_EQ = 0
TABLE = "mascot_loss"


def _attr(kind: int, data: bytes) -> bytes:
    """One netlink attribute, padded to 4 bytes."""
    head = struct.pack("=HH", 4 + len(data), kind)
    return head + data + b"\0" * (-len(data) % 4)


def _nest(kind: int, *attrs: bytes) -> bytes:
    return _attr(kind | NLA_F_NESTED, b"".join(attrs))


def _str(kind: int, s: str) -> bytes:
    return _attr(kind, s.encode() + b"\0")


def _be32(kind: int, v: int) -> bytes:
    return _attr(kind, struct.pack(">I", v))


def _msg(kind: int, flags: int, seq: int, payload: bytes, res_id: int = 0) -> bytes:
    body = struct.pack("=BBH", NFPROTO_IPV4 if res_id == 0 else 0, 0, socket.htons(res_id))
    body += payload
    return struct.pack("=IHHII", 16 + len(body), kind, flags, seq, 0) + body


def _expr(name: str, *data: bytes) -> bytes:
    # NFTA_LIST_ELEM (1) { NFTA_EXPR_NAME (1), NFTA_EXPR_DATA (2) }
    return _nest(1, _str(1, name), _nest(2, *data))


def install_loss(one_in: int) -> None:
    """Drop each IPv4 packet this namespace receives with probability ``1 / one_in``
    (table ``ip mascot_loss``, chain ``in`` on the input hook).

    Raises
    ------
    OSError
        The kernel refused a message of the batch (its error number).
    """
    nft = NFNL_SUBSYS_NFTABLES << 8
    msgs = [_msg(NFNL_MSG_BATCH_BEGIN, NLM_F_REQUEST, 1, b"", res_id=NFNL_SUBSYS_NFTABLES)]
    seq = 2
    # NFTA_TABLE_NAME (1)
    msgs.append(
        _msg(nft | NFT_MSG_NEWTABLE, NLM_F_REQUEST | NLM_F_ACK | NLM_F_CREATE, seq, _str(1, TABLE))
    )
    for chain, hook in (("in", NF_INET_LOCAL_IN),):
        seq += 1
        # NFTA_CHAIN_TABLE (1), NAME (3), HOOK (4) {HOOKNUM (1), PRIORITY (2)}, TYPE (7)
        chain_attrs = _str(1, TABLE) + _str(3, chain)
        chain_attrs += _nest(4, _be32(1, hook), _be32(2, 0)) + _str(7, "filter")
        msgs.append(
            _msg(nft | NFT_MSG_NEWCHAIN, NLM_F_REQUEST | NLM_F_ACK | NLM_F_CREATE, seq, chain_attrs)
        )
        seq += 1
        exprs = _nest(
            4,  # NFTA_RULE_EXPRESSIONS
            # numgen random mod one_in -> reg 1 (DREG 1, MODULUS 2, TYPE 3)
            _expr("numgen", _be32(1, NFT_REG_1), _be32(2, one_in), _be32(3, NFT_NG_RANDOM)),
            # reg 1 == 0 (SREG 1, OP 2, DATA 3 {VALUE 1}); zero is zero in either byte order
            _expr(
                "cmp",
                _be32(1, NFT_REG_1),
                _be32(2, NFT_CMP_EQ),
                _nest(3, _attr(1, struct.pack("=I", 0))),
            ),
            _expr("counter"),
            # verdict drop (DREG 1, DATA 2 {VERDICT 2 {CODE 1}})
            _expr(
                "immediate",
                _be32(1, NFT_REG_VERDICT),
                _nest(2, _nest(2, _be32(1, NF_DROP))),
            ),
        )
        rule = _str(1, TABLE) + _str(2, chain) + exprs
        msgs.append(
            _msg(
                nft | NFT_MSG_NEWRULE,
                NLM_F_REQUEST | NLM_F_ACK | NLM_F_CREATE | NLM_F_APPEND,
                seq,
                rule,
            )
        )
    msgs.append(_msg(NFNL_MSG_BATCH_END, NLM_F_REQUEST, seq + 1, b"", res_id=NFNL_SUBSYS_NFTABLES))
    with socket.socket(socket.AF_NETLINK, socket.SOCK_RAW, NETLINK_NETFILTER) as s:
        s.bind((0, 0))
        s.settimeout(2.0)
        s.sendall(b"".join(msgs))
        acks = 0
        while acks < seq - 1:  # one ack per message between BEGIN and END
            data = s.recv(65536)
            off = 0
            while off + 16 <= len(data):
                length, kind = struct.unpack_from("=IH", data, off)
                if kind == 2:  # NLMSG_ERROR: an int error code (0: an ack)
                    (err,) = struct.unpack_from("=i", data, off + 16)
                    if err:
                        raise OSError(-err, f"nf_tables refused the loss rule: {os.strerror(-err)}")
                    acks += 1
                off += max(16, (length + 3) & ~3)


# ------------------------------------------------------------------------ the relay


class Relay:
    """TCP proxies, each chunk held ``delay ± jitter`` seconds, order kept."""

    def __init__(self, delay: float, jitter: float, seed: int) -> None:
        self.delay, self.jitter = delay, jitter
        self.rng = random.Random(seed)
        self.stats = {"connections": 0, "refused": 0, "chunks": 0, "bytes": 0, "max_delay": 0.0}
        self.stats |= {
            "udp_flows": 0,
            "udp_datagrams": 0,
            "udp_bytes": 0,
            "udp_lost": 0,
            "udp_max_delay": 0.0,
        }

    async def _pump(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        loop = asyncio.get_running_loop()
        due_q: asyncio.Queue[tuple[float, bytes]] = asyncio.Queue()

        async def send() -> None:
            while True:
                due, chunk = await due_q.get()
                if not chunk:
                    break
                wait = due - loop.time()
                if wait > 0:
                    await asyncio.sleep(wait)
                writer.write(chunk)
                await writer.drain()

        sender = asyncio.ensure_future(send())
        last = 0.0
        try:
            while True:
                chunk = await reader.read(65536)
                now = loop.time()
                if not chunk:
                    break
                d = self.rng.uniform(self.delay - self.jitter, self.delay + self.jitter)
                last = max(now + d, last)  # never before the chunk read before it
                self.stats["chunks"] += 1
                self.stats["bytes"] += len(chunk)
                self.stats["max_delay"] = max(self.stats["max_delay"], last - now)
                due_q.put_nowait((last, chunk))
            due_q.put_nowait((last, b""))
            await sender
        except (ConnectionError, OSError):
            pass
        finally:
            sender.cancel()
            writer.close()

    def handler(self, target: tuple[str, int]):  # noqa: ANN201 - asyncio's callback type
        async def handle(r: asyncio.StreamReader, w: asyncio.StreamWriter) -> None:
            try:
                tr, tw = await asyncio.open_connection(*target)
            except OSError:
                self.stats["refused"] += 1  # the robot is not up yet: its peer retries
                w.close()
                return
            for s in (w, tw):
                sock = s.get_extra_info("socket")
                if sock is not None:
                    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.stats["connections"] += 1
            await asyncio.gather(self._pump(r, tw), self._pump(tr, w), return_exceptions=True)

        return handle


class _Held:
    """Datagrams of one direction of a flow, each sent after its delay, order kept."""

    def __init__(self, relay: Relay, send) -> None:  # noqa: ANN001 - a callable
        self.relay, self.send, self.last = relay, send, 0.0

    def hold(self, data: bytes) -> None:
        loop = asyncio.get_running_loop()
        now = loop.time()
        d = self.relay.rng.uniform(
            self.relay.delay - self.relay.jitter, self.relay.delay + self.relay.jitter
        )
        # never before the datagram before it (strictly after: equal times run in any order)
        self.last = max(now + d, self.last + 1e-6)
        st = self.relay.stats
        st["udp_datagrams"] += 1
        st["udp_bytes"] += len(data)
        st["udp_max_delay"] = max(st["udp_max_delay"], self.last - now)
        loop.call_at(self.last, self._send, data)

    def _send(self, data: bytes) -> None:
        try:
            self.send(data)
        except OSError:  # the link is down: the datagram is lost
            self.relay.stats["udp_lost"] += 1


class _Upstream(asyncio.DatagramProtocol):
    """The relay's side of one UDP flow, towards the target."""

    def __init__(self, back: _Held) -> None:
        self.back = back

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.back.hold(data)

    def error_received(self, exc: Exception) -> None:  # ICMP: unreachable while cut
        self.back.relay.stats["udp_lost"] += 1


class UdpListener(asyncio.DatagramProtocol):
    """A UDP LISTEN address of the relay: one flow per source, each to ``target``."""

    def __init__(self, relay: Relay, target: tuple[str, int]) -> None:
        self.relay, self.target = relay, target
        self.flows: dict[tuple[str, int], tuple[_Held, asyncio.Future]] = {}
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport) -> None:  # noqa: ANN001 - asyncio's type
        self.transport = transport

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        flow = self.flows.get(addr)
        if flow is None:
            flow = self.flows[addr] = self._open(addr)
        flow[0].hold(data)

    def error_received(self, exc: Exception) -> None:
        self.relay.stats["udp_lost"] += 1

    def _open(self, source: tuple[str, int]) -> tuple[_Held, asyncio.Future]:
        """A flow from ``source``: datagrams to the target wait until its socket is up."""
        loop = asyncio.get_running_loop()
        assert self.transport is not None
        listen = self.transport
        back = _Held(self.relay, lambda d: listen.sendto(d, source))
        up: asyncio.Future = asyncio.ensure_future(
            loop.create_datagram_endpoint(lambda: _Upstream(back), remote_addr=self.target)
        )
        self.relay.stats["udp_flows"] += 1

        def forward(data: bytes) -> None:
            if up.done() and not up.cancelled() and up.exception() is None:
                up.result()[0].sendto(data)
            else:
                self.relay.stats["udp_lost"] += 1

        return _Held(self.relay, forward), up


def _addr(s: str) -> tuple[str, int]:
    host, port = s.rsplit(":", 1)
    return host, int(port)


async def _serve(args: argparse.Namespace) -> None:
    relay = Relay(args.delay, args.jitter, args.seed)
    servers = []
    loop = asyncio.get_running_loop()
    for pair in args.map:
        listen, target = pair.split("=")
        host, port = _addr(listen)
        servers.append(await asyncio.start_server(relay.handler(_addr(target)), host, port))
        if args.udp:
            dst = _addr(target)
            await loop.create_datagram_endpoint(
                lambda dst=dst: UdpListener(relay, dst), local_addr=(host, port)
            )
    stop = asyncio.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    Path(args.ready).write_text("ready\n")
    await stop.wait()
    for s in servers:
        s.close()
    Path(args.stats).write_text(json.dumps(relay.stats) + "\n")


def main(argv: list[str] | None = None) -> int:
    """The relay's command line (see the module's docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--map", action="append", required=True, metavar="LISTEN=TARGET")
    p.add_argument("--delay", type=float, default=0.02)
    p.add_argument("--jitter", type=float, default=0.01)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--drop-one-in", type=int, default=0, metavar="N")
    p.add_argument("--udp", action="store_true", help="forward UDP on the same pairs too")
    p.add_argument("--ready", required=True)
    p.add_argument("--stats", required=True)
    args = p.parse_args(argv)
    if args.drop_one_in:
        install_loss(args.drop_one_in)
    asyncio.run(_serve(args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
