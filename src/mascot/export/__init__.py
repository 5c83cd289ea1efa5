"""Runs in the formats of robotics tools: ROS 2 bags in MCAP (docs/export.md).

This package is the only importer of ``mcap`` and ``mcap_ros2``. It reads a run directory
(docs/outputs.md) and never simulates.
"""

from __future__ import annotations

from .mcap_bag import FRAME_ID, export_mcap, quaternion_from_yaw, topic_name

__all__ = ["export_mcap", "topic_name", "quaternion_from_yaw", "FRAME_ID"]
