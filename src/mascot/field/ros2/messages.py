"""The ROS 2 messages the port and the stand-in exchange, in CDR, through ``rosbags``.

``rosbags`` (a ROS-free library: message definitions of every distribution, its own CDR
codec, RIHS01 type hashes) is imported here only, and only when a port or a stand-in is
built: ``mascot --help`` and ``mascot plan`` never load it. Without it installed the
``ros2`` port is a one-line error naming the extra that brings it
(``pip install mascot[ros2]``).

Types: ``geometry_msgs/msg/Twist`` (the velocity command), ``nav_msgs/msg/Odometry`` (the
robot's pose in its odometry frame, heading from the orientation quaternion) and
``geometry_msgs/msg/PoseStamped`` (a pose from motion capture). A payload that does not
decode, or decodes to a non-finite number, raises :class:`MessageError` for the caller to
count and drop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ...errors import MascotError
from .names import TYPE_HASH_NOT_SUPPORTED

__all__ = [
    "TWIST",
    "ODOMETRY",
    "POSE_STAMPED",
    "Ros2Unavailable",
    "MessageError",
    "PoseMsg",
    "Codec",
    "yaw_of",
]

TWIST = "geometry_msgs/msg/Twist"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"

INSTALL_HINT = "pip install mascot[ros2]"


class Ros2Unavailable(MascotError):
    """``rosbags`` is not installed."""


class MessageError(ValueError):
    """A payload that is not the message its topic carries."""


@dataclass(frozen=True)
class PoseMsg:
    """A planar pose read from an ``Odometry`` or a ``PoseStamped``.

    Attributes
    ----------
    stamp_ns
        The header's time stamp (ns; ROS time, since the epoch on a real robot).
    x, y
        The position (m) in the message's frame.
    yaw
        The heading (rad) from the orientation quaternion.
    twist
        ``(vx, vy, wz)`` in the robot's base frame (an ``Odometry``'s twist; zero for a
        ``PoseStamped``).
    """

    stamp_ns: int
    x: float
    y: float
    yaw: float
    twist: tuple[float, float, float] = (0.0, 0.0, 0.0)


def yaw_of(qx: float, qy: float, qz: float, qw: float) -> float:
    """The heading (rotation about z) of a unit quaternion.

    Parameters
    ----------
    qx, qy, qz, qw
        The quaternion.
    """
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def _store(distro: str) -> Any:
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise Ros2Unavailable(f"the ros2 port needs the rosbags package: {INSTALL_HINT}") from None
    stores = {
        "humble": Stores.ROS2_HUMBLE,
        "jazzy": Stores.ROS2_JAZZY,
        "kilted": getattr(Stores, "ROS2_KILTED", Stores.ROS2_JAZZY),
    }
    return get_typestore(stores[distro])


def _finite(*xs: float) -> None:
    if not all(math.isfinite(x) for x in xs):
        raise MessageError("a non-finite number")


class Codec:
    """CDR of the port's messages for one ROS 2 distribution.

    Parameters
    ----------
    distro
        ``humble``, ``jazzy`` or ``kilted`` (:data:`~mascot.field.ros2.names.DISTROS`).

    Raises
    ------
    Ros2Unavailable
        ``rosbags`` is not installed.
    """

    def __init__(self, distro: str) -> None:
        self.distro = distro
        self.store = _store(distro)
        self._t = self.store.types

    def type_hash(self, msgtype: str) -> str:
        """The type hash keys and tokens carry: ``RIHS01_...``, or Humble's
        ``TypeHashNotSupported``.

        Parameters
        ----------
        msgtype
            ``package/msg/Name``.
        """
        if self.distro == "humble":
            return TYPE_HASH_NOT_SUPPORTED
        return str(self.store.hash_rihs01(msgtype))

    # -------------------------------------------------------------- encode
    def _vec(self, x: float, y: float, z: float) -> Any:
        return self._t["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def twist(self, vx: float, vy: float, wz: float) -> bytes:
        """A ``Twist``: ``linear = (vx, vy, 0)``, ``angular = (0, 0, wz)``.

        Parameters
        ----------
        vx, vy
            Linear velocity (m/s) in the robot's base frame.
        wz
            Turn rate (rad/s).
        """
        msg = self._t[TWIST](linear=self._vec(vx, vy, 0.0), angular=self._vec(0.0, 0.0, wz))
        return bytes(self.store.serialize_cdr(msg, TWIST))

    def _header(self, stamp_ns: int, frame: str) -> Any:
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        stamp = self._t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        return self._t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def odometry(
        self,
        stamp_ns: int,
        pose: tuple[float, float, float],
        twist: tuple[float, float, float],
        frame: str = "odom",
        child: str = "base_link",
    ) -> bytes:
        """An ``Odometry``: the pose ``(x, y, yaw)`` in ``frame``, the twist
        ``(vx, vy, wz)`` in ``child``.

        Parameters
        ----------
        stamp_ns
            The header's stamp (ns).
        pose
            ``(x, y, yaw)``.
        twist
            ``(vx, vy, wz)``.
        frame, child
            ``header.frame_id`` and ``child_frame_id``.
        """
        import numpy as np

        t = self._t
        x, y, yaw = pose
        q = t["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)
        )
        p = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0), orientation=q
        )
        tw = t["geometry_msgs/msg/Twist"](
            linear=self._vec(twist[0], twist[1], 0.0), angular=self._vec(0.0, 0.0, twist[2])
        )
        msg = t[ODOMETRY](
            header=self._header(stamp_ns, frame),
            child_frame_id=child,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=p, covariance=np.zeros(36, dtype=np.float64)
            ),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=tw, covariance=np.zeros(36, dtype=np.float64)
            ),
        )
        return bytes(self.store.serialize_cdr(msg, ODOMETRY))

    def pose_stamped(self, stamp_ns: int, pose: tuple[float, float, float], frame: str) -> bytes:
        """A ``PoseStamped`` of the planar pose ``(x, y, yaw)``.

        Parameters
        ----------
        stamp_ns
            The header's stamp (ns).
        pose
            ``(x, y, yaw)``.
        frame
            ``header.frame_id``.
        """
        t = self._t
        x, y, yaw = pose
        q = t["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)
        )
        p = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0), orientation=q
        )
        msg = t[POSE_STAMPED](header=self._header(stamp_ns, frame), pose=p)
        return bytes(self.store.serialize_cdr(msg, POSE_STAMPED))

    # -------------------------------------------------------------- decode
    def _decode(self, data: bytes, msgtype: str) -> Any:
        try:
            return self.store.deserialize_cdr(data, msgtype)
        except Exception as err:  # rosbags raises SerdeError, struct errors, ...
            raise MessageError(f"not a CDR {msgtype}: {err}") from None

    @staticmethod
    def _pose(stamp: Any, pose: Any) -> PoseMsg:
        p, q = pose.position, pose.orientation
        vals = (float(p.x), float(p.y), float(q.x), float(q.y), float(q.z), float(q.w))
        _finite(*vals)
        if abs(math.hypot(*vals[2:]) - 1.0) > 1e-3:
            raise MessageError("the orientation is not a unit quaternion")
        stamp_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
        return PoseMsg(stamp_ns, vals[0], vals[1], yaw_of(*vals[2:]))

    def read_odometry(self, data: bytes) -> PoseMsg:
        """The pose of an ``Odometry``.

        Parameters
        ----------
        data
            The CDR payload.

        Raises
        ------
        MessageError
            Not an ``Odometry``, a non-finite number or a non-unit quaternion.
        """
        msg = self._decode(data, ODOMETRY)
        pose = self._pose(msg.header.stamp, msg.pose.pose)
        tw = msg.twist.twist
        twist = (float(tw.linear.x), float(tw.linear.y), float(tw.angular.z))
        _finite(*twist)
        return PoseMsg(pose.stamp_ns, pose.x, pose.y, pose.yaw, twist)

    def read_pose_stamped(self, data: bytes) -> PoseMsg:
        """The pose of a ``PoseStamped``.

        Parameters
        ----------
        data
            The CDR payload.

        Raises
        ------
        MessageError
            Not a ``PoseStamped``, a non-finite number or a non-unit quaternion.
        """
        msg = self._decode(data, POSE_STAMPED)
        return self._pose(msg.header.stamp, msg.pose)

    def read_twist(self, data: bytes) -> tuple[float, float, float]:
        """``(linear.x, linear.y, angular.z)`` of a ``Twist``.

        Parameters
        ----------
        data
            The CDR payload.

        Raises
        ------
        MessageError
            Not a ``Twist``, or a non-finite number.
        """
        msg = self._decode(data, TWIST)
        out = (float(msg.linear.x), float(msg.linear.y), float(msg.angular.z))
        _finite(*out)
        return out
