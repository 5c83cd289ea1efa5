"""A ROS 2 node on Zenoh, as rmw_zenoh makes one: a session, tokens, keyed samples.

:class:`Participant` is one Zenoh session (:class:`~mascot.runtime.bus.Bus`, its own,
apart from the team's) that shows itself to ROS 2 as one node: it declares the node's
liveliness token (``NN``), a token per publisher (``MP``) and per subscription (``MS``)
(:mod:`~mascot.field.ros2.names`), and puts every sample on its topic's data key with
the attachment rmw_zenoh writes (:mod:`~mascot.field.ros2.attachment`). A subscription
listens on the topic's key with any type hash (``*``), so a robot whose distribution
hashes a type differently is still heard; its payloads go to the caller's callback as
bytes. Closing the session takes every token away: ``ros2 node list`` forgets the node.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from ...runtime.bus import Bus, BusConfig
from .attachment import Attachment, gid_of
from .messages import Codec
from .names import NodeName, endpoint_token, node_token, qualify, topic_key

__all__ = ["Ros2Net", "Participant", "Publisher"]


@dataclass(frozen=True)
class Ros2Net:
    """Where and as what a participant joins ROS 2.

    Attributes
    ----------
    domain
        ``ROS_DOMAIN_ID``.
    distro
        ``humble``, ``jazzy`` or ``kilted`` (type hashes or not in keys and tokens).
    namespace
        The node's namespace (``/robot3``).
    node
        The node's name.
    bus
        The session's configuration (rmw_zenoh's default: peer, connect to the router at
        ``tcp/localhost:7447``).
    """

    domain: int
    distro: str
    namespace: str
    node: str
    bus: BusConfig


class Publisher:
    """One topic's publisher: its key, its token's GID, its sequence numbers.

    Parameters
    ----------
    bus
        The participant's session.
    key
        The topic's data key.
    token
        The publisher's liveliness token (its GID is derived from it).
    """

    def __init__(self, bus: Bus, key: str, token: str) -> None:
        self.bus = bus
        self.key = key
        self.token = token
        self.gid = gid_of(token)
        self.seq = 0
        self._lock = threading.Lock()

    def publish(self, payload: bytes) -> None:
        """Put one CDR sample with its attachment (the next sequence number, now).

        Parameters
        ----------
        payload
            The CDR bytes.
        """
        with self._lock:
            self.seq += 1
            att = Attachment(self.seq, time.time_ns(), self.gid).to_bytes()
            self.bus.put(self.key, payload, attachment=att)


class Participant:
    """A ROS 2 node on its own Zenoh session.

    Parameters
    ----------
    net
        Domain, distribution, namespace, node name and the session's endpoints.

    Raises
    ------
    MascotError
        The session cannot be opened (:class:`~mascot.runtime.bus.BusError`), a name is
        invalid, or ``rosbags`` is missing.
    """

    def __init__(self, net: Ros2Net) -> None:
        self.net = net
        self.codec = Codec(net.distro)
        self.bus = Bus(net.bus)
        self._next_id = 1
        self.name = NodeName(net.domain, self.bus.zid(), net.namespace, net.node)
        self.tokens: list[str] = [node_token(self.name)]
        self.bus.declare_token(self.tokens[0])

    def fqn(self, topic: str) -> str:
        """``topic`` qualified in the node's namespace.

        Parameters
        ----------
        topic
            A relative or absolute topic name.
        """
        return qualify(self.net.namespace, topic)

    def _endpoint(self, kind: str, topic: str, msgtype: str) -> tuple[str, str, str]:
        fqn = self.fqn(topic)
        th = self.codec.type_hash(msgtype)
        token = endpoint_token(self.name, self._next_id, kind, fqn, msgtype, th)
        self._next_id += 1
        self.tokens.append(token)
        self.bus.declare_token(token)
        return fqn, topic_key(self.net.domain, fqn, msgtype, th), token

    def publisher(self, topic: str, msgtype: str) -> Publisher:
        """Declare a publisher of ``msgtype`` on ``topic`` (its ``MP`` token).

        Parameters
        ----------
        topic
            The topic (relative names are in the node's namespace).
        msgtype
            ``package/msg/Name``.
        """
        _, key, token = self._endpoint("MP", topic, msgtype)
        return Publisher(self.bus, key, token)

    def subscribe(self, topic: str, msgtype: str, callback: Callable[[bytes], None]) -> str:
        """Declare a subscription (its ``MS`` token); ``callback(payload)`` runs on a Zenoh
        thread for every sample. Returns the data key (with the node's type hash).

        Parameters
        ----------
        topic
            The topic.
        msgtype
            ``package/msg/Name``.
        callback
            Called with each sample's payload.
        """
        fqn, key, _ = self._endpoint("MS", topic, msgtype)
        any_hash = key.rsplit("/", 1)[0] + "/*"
        self.bus.subscribe(any_hash, lambda _k, payload: callback(payload))
        return key

    def close(self) -> None:
        """Close the session (its tokens go with it)."""
        self.bus.close()
