"""The Zenoh adapter's links (``mascot.runtime.bus``): with a ``tcp/`` and a ``udp/``
locator and ``max_links`` 2, a session holds two links to its peer, one reliable (TCP) and
one best effort (UDP); a best-effort publication and a reliable one both arrive; the
settings given are applied."""

from __future__ import annotations

import socket
import threading
import time

from mascot.runtime.bus import Bus, BusConfig


def _free_port() -> int:
    """A port free for both TCP and UDP on the loopback now."""
    while True:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as t:
            t.bind(("127.0.0.1", 0))
            port = t.getsockname()[1]
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as u:
                try:
                    u.bind(("127.0.0.1", port))
                except OSError:
                    continue
        return port


def _wait(cond, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def test_a_tcp_and_a_udp_link_carry_reliable_and_best_effort_traffic():
    port = _free_port()
    here = (f"tcp/127.0.0.1:{port}", f"udp/127.0.0.1:{port}")
    settings = (("transport/link/tx/keep_alive", 10),)
    with Bus(BusConfig(listen=here, max_links=2, settings=settings)) as a:
        with Bus(BusConfig(connect=here, max_links=2)) as b:
            assert b.wait_for_links(here, timeout=10.0) == []
            kinds = sorted(line.split("(")[-1].rstrip(")") for line in b.links())
            assert kinds == ["best effort", "reliable"], b.links()
            assert any(x.startswith("udp/") and x.endswith("(best effort)") for x in b.links())
            assert any(x.startswith("tcp/") and x.endswith("(reliable)") for x in b.links())
            got: list[tuple[str, bytes]] = []
            lock = threading.Lock()

            def take(key: str, payload: bytes) -> None:
                with lock:
                    got.append((key, payload))

            a.subscribe("t/**", take)
            time.sleep(0.5)  # the subscription reaches b
            for i in range(20):
                b.put("t/pose", b"%d" % i, best_effort=True)
                b.put("t/msg", b"%d" % i)
                time.sleep(0.005)
            assert _wait(lambda: sum(k == "t/msg" for k, _ in got) == 20)
            # best effort on the loopback: nothing is lost here, but nothing is waited for
            assert _wait(lambda: sum(k == "t/pose" for k, _ in got) >= 15)


def test_with_one_link_allowed_a_second_protocol_is_not_linked():
    port = _free_port()
    here = (f"tcp/127.0.0.1:{port}", f"udp/127.0.0.1:{port}")
    with Bus(BusConfig(listen=here)) as a, Bus(BusConfig(connect=here)) as b:
        assert a is not b
        # Zenoh's default, one link per peer: whichever opened first
        assert _wait(lambda: len(b.links()) >= 1)
        time.sleep(0.5)
        assert len(b.links()) == 1, b.links()
        assert b.wait_for_links(here, timeout=0.2) != []


def test_settings_reach_the_zenoh_configuration():
    conf = BusConfig(max_links=3, settings=(("transport/unicast/open_timeout", 2000),))
    z = conf.zenoh_config()
    assert z.get_json("transport/unicast/max_links") == "3"
    assert z.get_json("transport/unicast/open_timeout") == "2000"
    assert BusConfig().zenoh_config().get_json("transport/unicast/max_links") == "1"
