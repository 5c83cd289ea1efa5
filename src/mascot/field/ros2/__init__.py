"""The ``ros2`` robot port: a field robot drives a ROS 2 robot through rmw_zenoh.

Every ROS 2 detail of mascot is in this package (docs/robots.md):

* :mod:`~mascot.field.ros2.names`: rmw_zenoh's data keys and liveliness tokens;
* :mod:`~mascot.field.ros2.attachment`: the attachment of every sample;
* :mod:`~mascot.field.ros2.messages`: ``Twist``, ``Odometry``, ``PoseStamped`` in CDR and
  their type hashes, through ``rosbags`` (imported only when a port is built);
* :mod:`~mascot.field.ros2.frame`: the robot's frame in the workspace;
* :mod:`~mascot.field.ros2.participant`: a ROS 2 node on its own Zenoh session;
* :mod:`~mascot.field.ros2.port`: :class:`Ros2Port`, the robot port;
* :mod:`~mascot.field.ros2.standin`: :class:`StandIn`, a ROS 2 robot for tests and demos.
"""

from __future__ import annotations

from .frame import Frame
from .port import Ros2Options, Ros2Port, ros2_port
from .standin import StandIn, StandInOptions

__all__ = ["Frame", "Ros2Options", "Ros2Port", "ros2_port", "StandIn", "StandInOptions"]
