"""A robot's links (``mascot.field.node.pose_links``): given a ``udp/`` locator beside a
reliable one, a robot holds a link per protocol to each peer, with the link settings a
lossy UDP handshake needs; otherwise its bus configuration is left as given."""

from __future__ import annotations

from pathlib import Path

from mascot.field.node import LINK_ORDER_TIMEOUT, LINK_SETTINGS, pose_links
from mascot.runtime.bus import BusConfig


def test_tcp_and_udp_locators_give_two_links_per_peer():
    conf = pose_links(
        BusConfig(listen=("tcp/0.0.0.0:7447", "udp/0.0.0.0:7447"), connect=("tcp/r1:7447",))
    )
    assert conf.max_links == 2
    assert conf.settings == LINK_SETTINGS  # nothing to order: no UDP endpoint to connect to
    keys = dict(conf.settings)
    # the open timeout outlasts a keep-alive interval (the lease, 10 s, over keep_alive)
    assert keys["transport/unicast/open_timeout"] > 10_000 / keys["transport/link/tx/keep_alive"]


def test_tcp_only_or_udp_only_is_left_as_given():
    for conf in (
        BusConfig(listen=("tcp/0.0.0.0:7447",), connect=("tcp/r1:7447", "tcp/r2:7447")),
        BusConfig(listen=("udp/0.0.0.0:7447",)),
        BusConfig(),
    ):
        assert pose_links(conf) is conf


def test_a_zenoh_file_keeps_its_settings_and_an_explicit_link_count_is_kept(tmp_path: Path):
    f = tmp_path / "z.json5"
    f.write_text("{}")
    conf = pose_links(BusConfig(listen=("tcp/a:1", "udp/a:1"), config_file=f))
    assert conf.max_links == 2 and conf.settings == ()
    given = BusConfig(listen=("tcp/a:1", "udp/a:1"), max_links=4)
    assert pose_links(given) is given


def test_the_reliable_endpoints_are_connected_first():
    given = BusConfig(
        listen=("tcp/0.0.0.0:7447", "udp/0.0.0.0:7447"),
        connect=("udp/r1:7447", "tcp/r1:7447", "tcp/rec:7447#iface=eth0"),
    )
    conf = pose_links(given)
    assert conf.connect == (
        "tcp/r1:7447#exit_on_failure=true",
        "tcp/rec:7447#iface=eth0;exit_on_failure=true",
        "udp/r1:7447",
    )
    assert ("connect/timeout_ms", round(1000 * LINK_ORDER_TIMEOUT)) in conf.settings
    unordered = pose_links(given, ordered=False)
    assert unordered.connect == given.connect and unordered.max_links == 2
