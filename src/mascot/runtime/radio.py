"""The world's radio with faults: the communication radius, seeded message drops and delays,
and agents that are down.

:class:`RadioTransport` is a :class:`~mascot.agent.transport.Transport` (the interface the
in-process simulator's :class:`~mascot.sim.world.LoopbackTransport` implements), so the
runtime's world process, and a test in process, put it in a
:class:`~mascot.sim.world.World` in place of the loopback and reuse ``World.advance``
unchanged. It has no network code: the world process forwards what it delivers over Zenoh.

Semantics, for a message sent in period ``k`` (``World.advance`` calls :meth:`send`):

* farther than ``radius``: ``send`` returns False and the world records ``message_dropped``
  with reason ``out of range`` (as the simulator does);
* sender or receiver down (its process is dead), or lost to the fault model (probability
  ``drop_rate``, from a generator seeded with ``seed``): the radio records its own
  ``message_dropped`` event (reason ``agent down`` / ``fault: dropped``) in :attr:`dropped`
  and ``send`` returns True (the radio took the message; the world node moves these events
  into the run's records);
* otherwise the message is delivered ``delay + j`` seconds later, rounded up to whole
  periods: with ``delay = 0`` and ``jitter = 0`` it is in the receiver's inbox in period
  ``k + 1``, as in the simulator. ``j`` is the variable part of the delay, drawn for each
  delivered message uniformly from ``[0, jitter]`` with the same seeded generator as the
  drops, after its drop draw (so a run is deterministic given ``seed`` and the world's
  order of sends); with ``jitter = 0`` nothing is drawn, and the drops, the delivery
  periods and the records are those of a radio without jitter;
* a link (sender -> receiver) delivers in the order it was sent, as Zenoh's reliable
  channel keeps one publisher's order: a message is due no earlier than the message sent
  before it on its link (a message drawn a shorter lag waits for it). Messages of different
  links may overtake each other; the messages due for one receiver in one period are handed
  over in the order they were sent.

A message due for an agent that is down when it is due is dropped the same way
(:meth:`receive` then records it).
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..agent.events import message_dropped
from ..agent.messages import Message
from ..epsilons import TIME_EPS

__all__ = ["RadioTransport", "DROP_FAULT", "DROP_DOWN"]

DROP_FAULT = "fault: dropped"
DROP_DOWN = "agent down"


@dataclass
class RadioTransport:
    """A seeded, lossy, delaying radio with range ``radius``.

    Parameters
    ----------
    radius
        Communication radius ``r`` (m), Section III-A.
    clock
        Returns the world's time now (s); :meth:`send` and :meth:`receive` read it.
    dt
        The control period (s): delays are whole periods.
    drop_rate
        Probability in ``[0, 1)`` that a message within range is lost.
    delay
        Extra latency (s) of every delivered message.
    seed
        Seed of the drop and jitter generator (same seed, same drops and lags).
    jitter
        Bound (s) of the variable latency: each delivered message is late by a further
        amount drawn uniformly from ``[0, jitter]``; 0 (the default) draws nothing.
    """

    radius: float
    clock: Callable[[], float]
    dt: float
    drop_rate: float = 0.0
    delay: float = 0.0
    seed: int = 0
    jitter: float = 0.0
    down: set[str] = field(default_factory=set)
    """Agents whose process is dead: nothing reaches them or comes from them."""
    dropped: list[dict[str, Any]] = field(default_factory=list)
    """``message_dropped`` events of the radio itself (fault, agent down) not yet taken."""
    _rng: random.Random = field(init=False)
    _queue: list[tuple[int, int, Message]] = field(init=False, default_factory=list)
    _seq: int = field(init=False, default=0)
    _lag: int = field(init=False)
    _last_due: dict[tuple[str, str], int] = field(init=False, default_factory=dict)
    """The period the last message on each link (sender, receiver) is due: no later one
    on that link is due earlier."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.drop_rate < 1.0:
            raise ValueError(f"`drop_rate` must be in [0, 1), got {self.drop_rate!r}")
        if not (math.isfinite(self.delay) and self.delay >= 0.0):
            raise ValueError(f"`delay` must be finite and >= 0, got {self.delay!r}")
        if not (math.isfinite(self.jitter) and self.jitter >= 0.0):
            raise ValueError(f"`jitter` must be finite and >= 0, got {self.jitter!r}")
        self._rng = random.Random(self.seed)
        self._lag = math.ceil(self.delay / self.dt - TIME_EPS)

    def _k(self) -> int:
        return int(round(self.clock() / self.dt))

    def send(self, msg: Message, distance: float) -> bool:
        """Take ``msg`` from its sender; False only when it is out of range.

        Parameters
        ----------
        msg
            The message.
        distance
            The distance between sender and receiver when it is sent (m); beyond the communication
            radius ``r`` it is lost.
        """
        if distance > self.radius:
            return False
        if msg.sender in self.down or msg.receiver in self.down:
            self._drop(msg, distance, DROP_DOWN)
            return True
        # One draw per message in range, in the world's deterministic order.
        if self.drop_rate > 0.0 and self._rng.random() < self.drop_rate:
            self._drop(msg, distance, DROP_FAULT)
            return True
        self._seq += 1
        self._queue.append((self._due(msg), self._seq, msg))
        return True

    def _due(self, msg: Message) -> int:
        """The period ``msg``, sent now and not dropped, is due at its receiver."""
        lag = self._lag
        if self.jitter > 0.0:  # one draw per delivered message, after its drop draw
            lag = math.ceil((self.delay + self._rng.uniform(0.0, self.jitter)) / self.dt - TIME_EPS)
        link = (msg.sender, msg.receiver)
        due = max(self._k() + 1 + lag, self._last_due.get(link, 0))
        self._last_due[link] = due
        return due

    def receive(self, agent: str) -> tuple[Message, ...]:
        """Messages due for ``agent`` now, in the order they were sent.

        Parameters
        ----------
        agent
            The receiving agent's id.
        """
        now = self._k()
        due = [(k, s, m) for (k, s, m) in self._queue if m.receiver == agent and k <= now]
        if not due:
            return ()
        self._queue = [e for e in self._queue if not (e[2].receiver == agent and e[0] <= now)]
        due.sort(key=lambda e: (e[0], e[1]))
        if agent in self.down:
            for _, _, m in due:
                self._drop(m, math.nan, DROP_DOWN)
            return ()
        return tuple(m for _, _, m in due)

    def take_dropped(self) -> list[dict[str, Any]]:
        """The radio's own ``message_dropped`` events since the last call."""
        out, self.dropped = self.dropped, []
        return out

    def _drop(self, msg: Message, distance: float, reason: str) -> None:
        self.dropped.append(message_dropped(self.clock(), msg, distance, reason).to_dict())
