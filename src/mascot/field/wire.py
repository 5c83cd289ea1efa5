"""The field mode's payloads and keys, validated like every payload of the runtime.

Two payloads travel between robots, each sealed with the team's secret
(:mod:`mascot.runtime.auth`) and passing the two gates of :mod:`mascot.runtime.wire`
(schema here, with its codec :func:`~mascot.runtime.wire.decode`; team:
:class:`~mascot.runtime.team.Team` for messages, the key's robot for poses):

===================================== ============ ==========================================
key (under ``mascot/<team>/``)        publisher    payload
===================================== ============ ==========================================
``field/<id>/pose``                   robot ``id`` :class:`PoseWire`, every period
``field/<r>/msg/<s>``                 robot ``s``  :class:`FieldMessageWire` to ``r`` (no relay)
``field/<id>/log``                    robot ``id`` :class:`LogWire`: each journal line, as
                                                   journaled (for recorders)
``field/<id>/alive/<instance>``       robot ``id`` liveliness token of one process
===================================== ============ ==========================================

A robot publishes every line of its journal (:mod:`mascot.field.journal`) after it has
written it, with the journal's head, so that a recorder anywhere on the network (``mascot
record``) keeps a copy of it that starts wherever the recorder joined.

A message carries the sender's body position when it was sent, so that its receiver can
apply the radio range ``r`` of Section III-A (the emulated range): it drops, and records,
a message whose sender was beyond ``r`` of its own pose at the send time.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field

from ..runtime.keys import ROOT, KeyExprError, check_segment
from ..runtime.wire import (
    Finite,
    Id,
    MessageWire,
    Point,
    Time,
    WireModel,
)

__all__ = ["PoseWire", "FieldMessageWire", "LogWire", "FieldKeys"]


class PoseWire(WireModel):
    """A robot's broadcast of one period: its pose sample and the command it holds.

    ``t`` is the sample's time stamp on the robot's clock; ``point`` the control point,
    ``body`` the body, ``theta`` the heading of a unicycle; ``u`` the control point's
    velocity commanded for the period; ``k`` the period.
    """

    agent: Id
    k: Annotated[int, Field(ge=0)]
    t: Time
    point: Point
    body: Point
    theta: Finite | None = None
    u: Point = (0.0, 0.0)


class FieldMessageWire(WireModel):
    """A Section IV-C message sent peer to peer, with its sender's body at the send time."""

    message: MessageWire
    sender_body: Point


class LogWire(WireModel):
    """One line of a robot's journal as it publishes it: the journal's ``head`` and the
    ``line`` (a period entry or the end line; None with the head alone)."""

    head: dict[str, Any]
    line: dict[str, Any] | None = None


class FieldKeys:
    """The field keys of team ``team``.

    Parameters
    ----------
    team
        The team namespace (one key segment).
    """

    def __init__(self, team: str) -> None:
        self.team = check_segment("team", team)
        self.prefix = f"{ROOT}/{self.team}/field"

    def pose(self, agent: str) -> str:
        """Where robot ``agent`` broadcasts its pose.

        Parameters
        ----------
        agent
            The robot's agent id.
        """
        return f"{self.prefix}/{agent}/pose"

    @property
    def all_poses(self) -> str:
        """Every robot's pose key."""
        return f"{self.prefix}/*/pose"

    def log(self, agent: str) -> str:
        """Where robot ``agent`` publishes its journal's lines.

        Parameters
        ----------
        agent
            The robot's agent id.
        """
        return f"{self.prefix}/{agent}/log"

    @property
    def all_logs(self) -> str:
        """Every robot's journal lines."""
        return f"{self.prefix}/*/log"

    def message(self, receiver: str, sender: str) -> str:
        """Where ``sender`` sends its messages to ``receiver``.

        Parameters
        ----------
        receiver, sender
            The two robots' agent ids.
        """
        return f"{self.prefix}/{receiver}/msg/{sender}"

    def inbox(self, receiver: str) -> str:
        """Every message to ``receiver``.

        Parameters
        ----------
        receiver
            The robot's agent id.
        """
        return f"{self.prefix}/{receiver}/msg/*"

    def alive(self, agent: str, instance: str = "*") -> str:
        """The liveliness token of a process of robot ``agent``.

        Parameters
        ----------
        agent
            The robot's agent id.
        instance
            The process's name (``*``: any).
        """
        return f"{self.prefix}/{agent}/alive/{instance}"

    def parse(self, key: str) -> tuple[str, str, str | None]:
        """``(robot, channel, sender)`` of a received key: ``(id, "pose", None)``,
        ``(id, "log", None)`` or ``(receiver, "msg", sender)``.

        Parameters
        ----------
        key
            The key a sample arrived on.

        Raises
        ------
        KeyExprError
            A key outside the team's field namespace or of an unknown shape.
        """
        head = self.prefix + "/"
        if not key.startswith(head):
            raise KeyExprError(f"key {key!r} is not under {head}")
        parts = key[len(head) :].split("/")
        if len(parts) == 2 and parts[1] in ("pose", "log"):
            return check_segment("agent id", parts[0]), parts[1], None
        if len(parts) == 3 and parts[1] == "msg":
            return (
                check_segment("agent id", parts[0]),
                "msg",
                check_segment("agent id", parts[2]),
            )
        raise KeyExprError(f"key {key!r} is not a field key")
