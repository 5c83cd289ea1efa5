"""Zenoh key expressions of a team: one namespace, ``mascot/<team>/...``.

====================================== ============= ===================================
key (under ``mascot/<team>/``)         publisher     payload (:mod:`mascot.runtime.wire`)
====================================== ============= ===================================
``agent/<id>/tick``                    world         :class:`~.wire.TickWire`
``agent/<id>/inbox/<s>``               world (radio) :class:`~.wire.MessageWire` from ``s``
``agent/<id>/out``                     agent ``id``  :class:`~.wire.ResultWire`
``agent/<id>/state``                   agent ``id``  :class:`~.wire.StateWire`
``agent/<id>/alive/<instance>``        agent ``id``  liveliness token of one process
``world/status``                       world         :class:`~.wire.StatusWire`
``world/alive``                        world         liveliness token
====================================== ============= ===================================

``<instance>`` is a random name each agent process draws when it starts: the world tells
the processes of one id apart by it and admits one of them (the first whose token it
sees); the others learn from the world's ticks and status that the id is taken.

A team name, an agent id and an instance are single key segments: letters, digits, ``_``, ``-`` and
``.`` (no ``/`` and none of Zenoh's wildcard or reserved characters ``* $ ? #``).
:func:`parse_key` is the gate every received sample passes: a key outside the team's
namespace, or not one of the shapes above, is rejected.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..errors import ProtocolError

__all__ = ["ROOT", "Keys", "KeyInfo", "check_segment", "parse_key", "KeyExprError"]

ROOT = "mascot"
_SEGMENT = re.compile(r"^[A-Za-z0-9_.\-]{1,64}$")
AGENT_CHANNELS = ("tick", "out", "state")
WORLD_CHANNELS = ("status", "alive")


class KeyExprError(ProtocolError):
    """A key expression outside the team namespace or of an unknown shape."""


def check_segment(what: str, value: str) -> str:
    """``value`` if it can be one key segment (a team name or an agent id), else raise.

    Parameters
    ----------
    what
        What the value is (``team`` or ``agent id``), for the message.
    value
        The candidate key segment.

    Raises
    ------
    KeyExprError
        If ``value`` is empty, too long, or holds ``/``, a wildcard or another character
        outside ``[A-Za-z0-9_.-]``.
    """
    if not isinstance(value, str) or not _SEGMENT.match(value) or value in (".", ".."):
        raise KeyExprError(
            f"{what} {value!r} cannot be a key segment: use 1-64 letters, digits, '_', '-', '.'"
        )
    return value


@dataclass(frozen=True)
class KeyInfo:
    """A parsed key: ``scope`` is ``agent`` or ``world``; ``agent`` is the id in the key
    (``None`` for world keys); ``channel`` the last fixed segment; ``sender`` the last
    segment of an inbox key; ``instance`` that of an agent's liveliness token."""

    scope: str
    agent: str | None
    channel: str
    sender: str | None = None
    instance: str | None = None


@dataclass(frozen=True)
class Keys:
    """The key expressions of one team."""

    team: str

    def __post_init__(self) -> None:
        check_segment("team", self.team)

    @property
    def prefix(self) -> str:
        """``mascot/<team>``."""
        return f"{ROOT}/{self.team}"

    # ------------------------------------------------------------------ agent
    def tick(self, agent: str) -> str:
        """The world's observation for ``agent``, one per period.

        Parameters
        ----------
        agent
            The agent id.
        """
        return f"{self.prefix}/agent/{agent}/tick"

    def inbox(self, agent: str, sender: str) -> str:
        """A message from ``sender`` delivered to ``agent``.

        Parameters
        ----------
        agent
            The receiving agent's id.
        sender
            The sending agent's id.
        """
        return f"{self.prefix}/agent/{agent}/inbox/{sender}"

    def inbox_all(self, agent: str) -> str:
        """Every message delivered to ``agent`` (subscription).

        Parameters
        ----------
        agent
            The receiving agent's id.
        """
        return f"{self.prefix}/agent/{agent}/inbox/*"

    def out(self, agent: str) -> str:
        """``agent``'s step result: control, outgoing messages, events.

        Parameters
        ----------
        agent
            The agent id.
        """
        return f"{self.prefix}/agent/{agent}/out"

    def state(self, agent: str) -> str:
        """``agent``'s state (position, mode, goal) after each step.

        Parameters
        ----------
        agent
            The agent id.
        """
        return f"{self.prefix}/agent/{agent}/state"

    def alive(self, agent: str, instance: str = "*") -> str:
        """The liveliness token of process ``instance`` of ``agent`` (``*``: of any).

        Parameters
        ----------
        agent
            The agent id.
        instance
            The process instance name (see :func:`mascot.runtime.auth.instance_name`), or ``*`` for
            any.
        """
        return f"{self.prefix}/agent/{agent}/alive/{instance}"

    def all_agents(self, channel: str) -> str:
        """``channel`` of every agent (subscription), e.g. ``all_agents("out")``.

        Parameters
        ----------
        channel
            The last key segment, e.g. ``out`` or ``state``.
        """
        return f"{self.prefix}/agent/*/{channel}"

    # ------------------------------------------------------------------ world
    @property
    def status(self) -> str:
        """The world's run status (running / finished / stopped)."""
        return f"{self.prefix}/world/status"

    @property
    def world_alive(self) -> str:
        """The world's liveliness token."""
        return f"{self.prefix}/world/alive"

    # ------------------------------------------------------------------ parse
    def parse(self, key: str) -> KeyInfo:
        """See :func:`parse_key`.

        Parameters
        ----------
        key
            A received key expression.
        """
        # a node receives on a handful of keys: parse each once (a rejected key raises
        # every time and is never kept; the cache is bounded against a peer inventing keys)
        info = _PARSED.get((self.team, key))
        if info is None:
            info = parse_key(self.team, key)
            if len(_PARSED) >= _PARSED_MAX:
                _PARSED.clear()
            _PARSED[(self.team, key)] = info
        return info


_PARSED: dict[tuple[str, str], KeyInfo] = {}
"""Keys already parsed, by team and key: :class:`KeyInfo` is frozen, so one may be shared."""

_PARSED_MAX = 4096
"""The most keys :data:`_PARSED` holds before it starts afresh."""


def parse_key(team: str, key: str) -> KeyInfo:
    """Parse a received key of ``team``'s namespace.

    Parameters
    ----------
    team
        The team name (the second key segment).
    key
        A received key expression.

    Raises
    ------
    KeyExprError
        If ``key`` is outside ``mascot/<team>/`` or not one of the shapes of this module.
    """
    parts = str(key).split("/")
    if len(parts) < 3 or parts[0] != ROOT or parts[1] != team:
        raise KeyExprError(f"key {key!r} is outside the team namespace {ROOT}/{team}/")
    rest = parts[2:]
    try:
        if rest[0] == "agent" and len(rest) == 3 and rest[2] in AGENT_CHANNELS:
            return KeyInfo("agent", check_segment("agent id", rest[1]), rest[2])
        if rest[0] == "agent" and len(rest) == 4 and rest[2] == "inbox":
            return KeyInfo(
                "agent",
                check_segment("agent id", rest[1]),
                "inbox",
                check_segment("sender", rest[3]),
            )
        if rest[0] == "agent" and len(rest) == 4 and rest[2] == "alive":
            return KeyInfo(
                "agent",
                check_segment("agent id", rest[1]),
                "alive",
                instance=check_segment("instance", rest[3]),
            )
        if rest[0] == "world" and len(rest) == 2 and rest[1] in WORLD_CHANNELS:
            return KeyInfo("world", None, rest[1])
    except KeyExprError as err:
        raise KeyExprError(f"key {key!r}: {err}") from None
    raise KeyExprError(f"key {key!r} is not a key of the mascot runtime")
