"""A robot's sends, off its control loop: the network never holds up a period.

The bus publishes reliably with blocking congestion control (:mod:`mascot.runtime.bus`):
while a link is down, or a TCP connection waits out its retransmission timer after a
partition, a publication blocks once the link's queues are full. A robot must not stop
steering for that. :class:`Sender` takes each publication from the control loop into a
queue and publishes it from a thread of its own, in the order given.

What may be dropped is said by the caller. Pose broadcasts and journal lines for
recorders are *droppable*: when ``limit`` publications are waiting, a droppable one is
dropped, counted and logged (a pose that old is of no use, and a recorder's copy is
filled from the robot's own journal, docs/runtime.md); a message of Section IV-C is
never dropped, only queued. A pose broadcast is also published *best effort*
(:meth:`~mascot.runtime.bus.Bus.put`): over a peer's ``udp/`` link where the robots open
one, so that a lost datagram costs one sample, not a TCP retransmission stall; the
messages and the journal lines stay reliable.
"""

from __future__ import annotations

import logging
import queue
import threading
from typing import Protocol

__all__ = ["Sender", "Publisher"]

log = logging.getLogger(__name__)

_END = ("", b"", False)


class Publisher(Protocol):
    """What :class:`Sender` publishes through (a :class:`~mascot.runtime.auth.Sealed`)."""

    def put(self, key: str, payload: bytes, *, best_effort: bool = False) -> None:
        """Publish ``payload`` on ``key`` (may block).

        Parameters
        ----------
        key
            The key expression.
        payload
            The bytes to publish.
        best_effort
            Publish it best effort (not retransmitted, dropped under congestion).
        """


class Sender:
    """Publishes through ``out`` from a thread of its own.

    Parameters
    ----------
    out
        Where to publish (its ``put`` may block).
    name
        The robot's id, for the thread's name and the log.
    limit
        Droppable publications are dropped while this many are waiting.
    """

    def __init__(self, out: Publisher, name: str, limit: int = 1000) -> None:
        self._out = out
        self._name = name
        self._limit = limit
        self._q: queue.Queue[tuple[str, bytes, bool]] = queue.Queue()
        self.dropped = 0
        self._thread = threading.Thread(target=self._run, name=f"send-{name}", daemon=True)
        self._thread.start()

    def put(
        self, key: str, payload: bytes, *, droppable: bool = False, best_effort: bool = False
    ) -> None:
        """Queue ``payload`` for ``key``; never blocks.

        Parameters
        ----------
        key
            The key expression.
        payload
            The bytes to publish.
        droppable
            Drop it instead if ``limit`` publications are waiting.
        best_effort
            Publish it best effort (latest-value data: a pose broadcast).
        """
        if droppable and self._q.qsize() >= self._limit:
            self.dropped += 1
            if self.dropped == 1 or self.dropped % 1000 == 0:
                log.warning(
                    "robot %s: the network takes nothing; %d broadcast(s) dropped so far",
                    self._name,
                    self.dropped,
                )
            return
        self._q.put((key, payload, best_effort))

    def close(self, timeout: float) -> bool:
        """Publish what is queued, waiting ``timeout`` seconds at most; whether all was.

        Parameters
        ----------
        timeout
            Seconds to wait for the queue to drain.
        """
        self._q.put(_END)
        self._thread.join(timeout)
        if self._thread.is_alive():
            log.warning(
                "robot %s: %d publication(s) not sent in %g s at the end",
                self._name,
                self._q.qsize(),
                timeout,
            )
            return False
        return True

    def _run(self) -> None:
        while True:
            item = self._q.get()
            if item == _END:
                return
            key, payload, best_effort = item
            try:
                self._out.put(key, payload, best_effort=best_effort)
            except Exception:  # a closed session at exit, a bus error: log, go on
                log.exception("robot %s: publishing on %s failed", self._name, key)
