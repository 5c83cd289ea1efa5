"""The robot's sends off its control loop (``mascot.field.sender``): a publisher that
blocks, as the bus does while a link is down, never holds up the caller; broadcasts are
dropped once too many wait, messages never; order is kept; close drains what is queued."""

from __future__ import annotations

import threading
import time

from mascot.field.sender import Sender


class Stuck:
    """A publisher that blocks until released (a link that takes nothing)."""

    def __init__(self) -> None:
        self.open = threading.Event()
        self.sent: list[tuple[str, bytes]] = []

    def put(self, key: str, payload: bytes, *, best_effort: bool = False) -> None:
        self.open.wait()
        self.sent.append((key, payload))


def test_a_blocked_network_never_holds_up_the_caller():
    pub = Stuck()
    s = Sender(pub, "1", limit=10)
    t0 = time.monotonic()
    for i in range(100):
        s.put("pose", b"%d" % i, droppable=True)
    s.put("msg", b"request")
    assert time.monotonic() - t0 < 0.5
    # ten wait (and the thread may hold one more, blocked in put), the rest of the
    # broadcasts are dropped; the message is queued behind them
    assert 89 <= s.dropped <= 90
    pub.open.set()
    assert s.close(timeout=5.0)
    keys = [k for k, _ in pub.sent]
    assert keys[-1] == "msg" and len(keys) == 100 - s.dropped + 1
    pays = [int(p) for k, p in pub.sent if k == "pose"]
    assert pays == sorted(pays)  # in the order given


def test_messages_are_never_dropped_and_close_reports_what_it_could_not_send():
    pub = Stuck()
    s = Sender(pub, "2", limit=1)
    for i in range(20):
        s.put("msg", b"%d" % i)
    assert s.dropped == 0
    assert not s.close(timeout=0.2)  # still stuck: it says so instead of hanging
    pub.open.set()
    time.sleep(0.2)
    assert [int(p) for _, p in pub.sent] == list(range(20))


def test_a_failing_publisher_is_logged_and_the_sender_goes_on(caplog):
    sent = []

    class Flaky:
        def put(self, key: str, payload: bytes, *, best_effort: bool = False) -> None:
            if payload == b"bad":
                raise RuntimeError("session closed")
            sent.append(payload)

    s = Sender(Flaky(), "3")
    for p in (b"a", b"bad", b"b"):
        s.put("k", p)
    assert s.close(timeout=5.0)
    assert sent == [b"a", b"b"]
    assert "publishing on k failed" in caplog.text


def test_best_effort_is_asked_for_the_poses_only():
    calls: list[tuple[str, bool]] = []

    class Pub:
        def put(self, key: str, payload: bytes, *, best_effort: bool = False) -> None:
            calls.append((key, best_effort))

    s = Sender(Pub(), "4")
    s.put("pose", b"p", droppable=True, best_effort=True)
    s.put("log", b"l", droppable=True)
    s.put("msg", b"m")
    assert s.close(timeout=5.0)
    assert calls == [("pose", True), ("log", False), ("msg", False)]
