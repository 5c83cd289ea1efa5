"""ROS 2 names on Zenoh as rmw_zenoh writes them: data keys and liveliness tokens.

rmw_zenoh (``ros2/rmw_zenoh``, ``docs/design.md`` and ``rmw_zenoh_cpp/src/detail/
liveliness_utils.cpp``) maps a topic to the data key

    ``<domain_id>/<fully qualified name without its leading slash>/<DDS type>/<type hash>``

e.g. ``0/robot3/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45...``, and announces
every node, publisher and subscription with a liveliness token

    ``@ros2_lv/<domain>/<zid>/<nid>/<id>/<kind>/<enclave>/<namespace>/<node>``
    ``[/<topic>/<type>/<hash>/<qos>]``

with ``kind`` ``NN`` (node), ``MP`` (publisher), ``MS`` (subscription); names are
*mangled* (every ``/`` becomes ``%``, so an empty namespace ``/`` is ``%``), and the QoS is
the compact form of ``qos_to_keyexpr`` (fields equal to rmw_zenoh's default are left
empty: ``::,10:,:,:,,`` is reliable, volatile, keep-last 10). Humble's rmw_zenoh has no
type hashes: its keys and tokens carry ``TypeHashNotSupported`` instead.

This module is strings only: no Zenoh, no message library.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ...errors import MascotError

__all__ = [
    "ADMIN_SPACE",
    "DISTROS",
    "TYPE_HASH_NOT_SUPPORTED",
    "DEFAULT_QOS",
    "Ros2NameError",
    "mangle",
    "dds_type_name",
    "qualify",
    "topic_key",
    "NodeName",
    "node_token",
    "endpoint_token",
]

ADMIN_SPACE = "@ros2_lv"
"""The liveliness tokens' admin space (a verbatim chunk: ``*`` and ``**`` do not match it)."""
DISTROS = ("humble", "jazzy", "kilted")
"""The ROS 2 distributions the port speaks to (``--ros-distro``)."""
TYPE_HASH_NOT_SUPPORTED = "TypeHashNotSupported"
"""The type hash Humble's rmw_zenoh writes in keys and tokens."""
DEFAULT_QOS = "::,10:,:,:,,"
"""Reliable, volatile, keep last 10 (deadline, lifespan, liveliness as rmw_zenoh's default):
the QoS of ``rclcpp::QoS(10)``, what ``cmd_vel`` and ``odom`` use on a TurtleBot."""

_NAME = re.compile(r"^[A-Za-z_~{][A-Za-z0-9_/{}~]*$")


class Ros2NameError(MascotError):
    """A ROS 2 name (namespace, topic) that is not valid."""


def mangle(name: str) -> str:
    """A name as a token's chunk: every ``/`` becomes ``%`` (``/`` alone is ``%``).

    Parameters
    ----------
    name
        A namespace, node or topic name.
    """
    return "%" if name in ("", "/") else name.replace("/", "%")


def dds_type_name(msgtype: str) -> str:
    """The DDS type name of a ROS type: ``geometry_msgs/msg/Twist`` ->
    ``geometry_msgs::msg::dds_::Twist_``.

    Parameters
    ----------
    msgtype
        ``package/msg/Name``.
    """
    pkg, kind, name = msgtype.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def _check(what: str, name: str) -> str:
    body = name.strip("/")
    if not body or not _NAME.match(body) or "//" in body:
        raise Ros2NameError(f"{what} {name!r}: not a ROS 2 name (letters, digits, _ and /)")
    return body


def qualify(namespace: str, topic: str) -> str:
    """The fully qualified name of ``topic`` in ``namespace`` (an absolute topic stays).

    Parameters
    ----------
    namespace
        The node's namespace (``/robot3``; ``/`` for none).
    topic
        A relative (``cmd_vel``) or absolute (``/cmd_vel``) topic name.

    Raises
    ------
    Ros2NameError
        Either is not a valid ROS 2 name.
    """
    t = _check("topic", topic)
    if topic.startswith("/"):
        return "/" + t
    ns = namespace.strip("/")
    if ns:
        _check("namespace", namespace)
    return f"/{ns}/{t}" if ns else f"/{t}"


def topic_key(domain: int, fqn: str, msgtype: str, type_hash: str) -> str:
    """The data key of a topic (rmw_zenoh's ``TopicInfo``).

    Parameters
    ----------
    domain
        ``ROS_DOMAIN_ID``.
    fqn
        The fully qualified topic name (``/robot3/cmd_vel``).
    msgtype
        ``package/msg/Name``.
    type_hash
        ``RIHS01_<64 hex>`` or :data:`TYPE_HASH_NOT_SUPPORTED`.
    """
    return f"{int(domain)}/{fqn.strip('/')}/{dds_type_name(msgtype)}/{type_hash}"


@dataclass(frozen=True)
class NodeName:
    """A node as its tokens name it.

    Attributes
    ----------
    domain
        ``ROS_DOMAIN_ID``.
    zid
        The Zenoh session's id (its hex string).
    namespace
        The node's namespace (``/robot3``; ``/`` for none).
    name
        The node's name.
    nid
        The node's id within its session.
    enclave
        The security enclave (``/``: none).
    """

    domain: int
    zid: str
    namespace: str
    name: str
    nid: int = 0
    enclave: str = "/"

    def _head(self, eid: int, kind: str) -> str:
        return (
            f"{ADMIN_SPACE}/{int(self.domain)}/{self.zid}/{self.nid}/{eid}/{kind}/"
            f"{mangle(self.enclave)}/{mangle(self.namespace)}/{mangle(self.name)}"
        )


def node_token(node: NodeName) -> str:
    """The node's liveliness token (kind ``NN``; its entity id is its node id).

    Parameters
    ----------
    node
        The node.
    """
    return node._head(node.nid, "NN")


def endpoint_token(
    node: NodeName,
    eid: int,
    kind: str,
    fqn: str,
    msgtype: str,
    type_hash: str,
    qos: str = DEFAULT_QOS,
) -> str:
    """A publisher's (``MP``) or subscription's (``MS``) liveliness token.

    Parameters
    ----------
    node
        Its node.
    eid
        Its entity id (unique in the session).
    kind
        ``MP`` or ``MS``.
    fqn
        The fully qualified topic name.
    msgtype
        ``package/msg/Name``.
    type_hash
        The type hash (or :data:`TYPE_HASH_NOT_SUPPORTED`).
    qos
        The QoS chunk (:data:`DEFAULT_QOS`).
    """
    if kind not in ("MP", "MS"):
        raise ValueError(f"kind must be MP or MS, got {kind!r}")
    return (
        f"{node._head(eid, kind)}/{mangle(fqn)}/{dds_type_name(msgtype)}/{mangle(type_hash)}/{qos}"
    )
