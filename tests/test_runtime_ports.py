"""``free_endpoint``'s ports lie below the kernel's ephemeral range, so that no outgoing
connection can be given one between its pick and the listener's bind (a robot process
binds its port seconds after the launcher picks it, while other processes on the host
open connections); they are free when picked and one process never hands one out twice;
where the range leaves too few ports below it, the kernel picks."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from mascot.runtime import launch
from mascot.runtime.launch import free_endpoint

RANGE = Path("/proc/sys/net/ipv4/ip_local_port_range")


def _port(endpoint: str) -> int:
    return int(endpoint.rsplit(":", 1)[1])


@pytest.mark.skipif(not RANGE.exists(), reason="Linux's ephemeral range is not readable here")
@pytest.mark.parametrize("protocol", ["tcp", "udp"])
def test_picked_ports_are_below_the_ephemeral_range_free_and_never_repeated(protocol):
    low = int(RANGE.read_text().split()[0])
    ports = [_port(free_endpoint(protocol=protocol)) for _ in range(200)]
    assert all(max(1024, low - 12_000) <= p < low for p in ports), (low, min(ports), max(ports))
    assert len(set(ports)) == len(ports)
    kind = socket.SOCK_STREAM if protocol == "tcp" else socket.SOCK_DGRAM
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", ports[-1]))  # free: the listener can take it


@pytest.mark.skipif(not RANGE.exists(), reason="Linux's ephemeral range is not readable here")
def test_no_outgoing_connection_is_given_a_picked_port():
    picked = {_port(free_endpoint()) for _ in range(50)}
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(512)
        clients = []
        try:
            for _ in range(300):
                c = socket.create_connection(server.getsockname())
                clients.append(c)
                assert c.getsockname()[1] not in picked
        finally:
            for c in clients:
                c.close()


def test_a_port_a_listener_holds_is_passed_over(monkeypatch):
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        port = held.getsockname()[1]
        monkeypatch.setattr(launch, "_listener_band", lambda text: range(port, port + 1))
        monkeypatch.setattr(launch, "_handed", set())
        # the one port of the band is taken: the kernel picks
        assert _port(free_endpoint()) != port


@pytest.mark.parametrize(
    ("text", "band"),
    [
        ("32768\t60999\n", range(20768, 32768)),
        ("10000 60999", range(1024, 10000)),
        ("1500 65535", None),  # fewer than 1000 ports below it
        ("", None),
        ("ports", None),
    ],
)
def test_the_band_below_the_stated_range(text, band):
    assert launch._listener_band(text) == band
