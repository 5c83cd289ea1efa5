"""Where an agent's messages go: the interface between a world and its radio.

:class:`Transport` is implemented by the simulator's
:class:`~mascot.sim.world.LoopbackTransport`, the runtime world's
:class:`~mascot.runtime.radio.RadioTransport` and the processes'
:class:`~mascot.runtime.transport.ZenohTransport`.
"""

from __future__ import annotations

from typing import Protocol

from .messages import Message

__all__ = ["Transport"]


class Transport(Protocol):
    """Delivery of messages between agents."""

    def send(self, msg: Message, distance: float) -> bool:
        """Deliver ``msg`` (sent across ``distance`` m); return whether it was taken.

        Parameters
        ----------
        msg
            The message.
        distance
            Distance between sender and receiver when it is sent (m).
        """
        ...

    def receive(self, agent: str) -> tuple[Message, ...]:
        """Messages delivered to ``agent`` since the last call.

        Parameters
        ----------
        agent
            The receiver.
        """
        ...
