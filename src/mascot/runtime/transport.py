"""The transport interface and its two implementations.

:class:`Transport` (``send(msg, distance) -> bool``, ``receive(agent) -> messages``) is the
interface of :mod:`mascot.agent.transport`, re-exported here. Implementations:

* :class:`LoopbackTransport` -- in process, in memory, within the communication radius:
  the simulator's radio (and, wrapped with faults, :class:`~.radio.RadioTransport`, the
  runtime world's);
* :class:`ZenohTransport` -- over Zenoh: ``send`` publishes a message on its receiver's
  inbox key ``mascot/<team>/agent/<receiver>/inbox/<sender>``; the receiving process
  hands every sample to :meth:`ZenohTransport.accept`, which lets it through the two gates
  of :mod:`mascot.runtime.wire` (schema, then the team's rules: the sender in the payload
  must be the sender in the key), and ``receive`` returns what was accepted. The world
  process sends with the radio's delivery numbers (``seq``) and lists them in the tick,
  so a lockstep agent steps on exactly the messages the in-process simulator would give
  it (:meth:`ZenohTransport.take`).

The agent object is the same in both cases; only the shell around it differs.
"""

from __future__ import annotations

import math
from typing import Any

from ..agent.messages import Message
from ..agent.transport import Transport
from ..sim.world import LoopbackTransport
from .keys import KeyExprError, Keys
from .payloads import message_payload, to_message
from .team import Team
from .wire import MessageWire, decode, encode

__all__ = ["Transport", "LoopbackTransport", "ZenohTransport"]

MAX_PENDING = 10_000
"""Most accepted messages held for an agent before the oldest are discarded."""


class ZenohTransport:
    """Messages between processes over a :class:`~mascot.runtime.bus.Bus`.

    Parameters
    ----------
    bus
        The process's Zenoh session (anything with ``put(key, payload)``).
    keys
        The team's key expressions.
    team
        The team's rules (:class:`~mascot.runtime.team.Team`).
    radius
        Messages sent farther than this are not sent (``send`` returns False); the world
        process checks the radius itself and leaves the default.
    """

    def __init__(self, bus: Any, keys: Keys, team: Team, radius: float = math.inf) -> None:
        self.bus = bus
        self.keys = keys
        self.team = team
        self.radius = radius
        self._numbered: dict[str, dict[int, Message]] = {}
        self._loose: dict[str, list[Message]] = {}

    # ---------------------------------------------------------------- send
    def send(self, msg: Message, distance: float, *, seq: int | None = None) -> bool:
        """Publish ``msg`` on its receiver's inbox key (with delivery number ``seq``).

        Parameters
        ----------
        msg
            The message.
        distance
            The distance between sender and receiver (m); beyond the radio radius nothing is sent.
        seq
            The world's delivery number, or ``None``.
        """
        if distance > self.radius:
            return False
        self.bus.put(self.keys.inbox(msg.receiver, msg.sender), encode(message_payload(msg, seq)))
        return True

    # ------------------------------------------------------------- receive
    def accept(self, key: str, payload: bytes, *, receiver: str) -> Message:
        """Validate a sample that arrived for ``receiver`` and keep it for :meth:`receive`.

        Parameters
        ----------
        key
            The key expression the sample arrived on.
        payload
            The sample's payload (wire JSON).
        receiver
            The agent whose inbox this process serves.

        Raises
        ------
        WireError, KeyExprError
            Outside the namespace, not ``receiver``'s inbox, malformed, spoofed sender, or
            not allowed by the scenario. Nothing is kept.
        """
        info = self.keys.parse(key)
        if info.channel != "inbox" or info.agent != receiver or info.sender is None:
            raise KeyExprError(f"key {key!r} is not an inbox key of agent {receiver}")
        w = decode(MessageWire, payload)
        self.team.check_message(w, sender=info.sender, receiver=receiver)
        msg = to_message(w)
        if w.seq is None:
            self._loose.setdefault(receiver, []).append(msg)
        else:
            box = self._numbered.setdefault(receiver, {})
            box[w.seq] = msg
            while len(box) > MAX_PENDING:
                del box[min(box)]
        return msg

    def receive(self, agent: str) -> tuple[Message, ...]:
        """Every message accepted for ``agent`` since the last call (numbered ones in
        delivery order, then the others in arrival order).

        Parameters
        ----------
        agent
            The receiving agent's id.
        """
        box = self._numbered.pop(agent, {})
        loose = self._loose.pop(agent, [])
        return tuple(box[s] for s in sorted(box)) + tuple(loose)

    def has(self, agent: str, seqs: list[int]) -> bool:
        """Whether every message numbered in ``seqs`` has been accepted for ``agent``.

        Parameters
        ----------
        agent
            The receiving agent's id.
        seqs
            Delivery numbers announced by the world.
        """
        box = self._numbered.get(agent, {})
        return all(s in box for s in seqs)

    def take(self, agent: str, seqs: list[int]) -> tuple[tuple[Message, ...], list[int]]:
        """The messages numbered ``seqs`` (in that order) and the numbers missing.

        Numbered messages up to ``max(seqs)`` that were not listed, and every message
        without a number, are discarded: the world numbers in increasing order, so they
        will never be listed (they did not come through the world's radio).

        Parameters
        ----------
        agent
            The receiving agent's id.
        seqs
            Delivery numbers announced by the world, in delivery order.
        """
        box = self._numbered.setdefault(agent, {})
        missing = [s for s in seqs if s not in box]
        got = tuple(box.pop(s) for s in seqs if s in box)
        top = max(seqs, default=-1)
        for s in [s for s in box if s <= top]:
            del box[s]
        self._loose.pop(agent, None)
        return got, missing
