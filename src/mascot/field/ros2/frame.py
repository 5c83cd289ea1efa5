"""The robot's frame and the scenario's workspace frame: a stated planar transform.

A ROS 2 robot reports its pose in its own frame (``odom``: where it was when its
odometry was reset, usually at boot; or a motion-capture world frame). The scenario's
positions are in the workspace frame. :class:`Frame` is where the robot's frame lies in
the workspace: its origin ``(x, y)`` and the angle ``yaw`` of its x axis, so a point
``p`` of the robot's frame is ``R(yaw) p + (x, y)`` in the workspace and a heading
``theta`` is ``theta + yaw``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...errors import MascotError

__all__ = ["Frame", "parse_frame"]


@dataclass(frozen=True)
class Frame:
    """The robot's frame in the workspace.

    Attributes
    ----------
    x, y
        Its origin in the workspace (m).
    yaw
        The angle of its x axis from the workspace's (rad).
    """

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def rotate(self, vx: float, vy: float, angle: float) -> tuple[float, float]:
        """``R(angle) (vx, vy)``.

        Parameters
        ----------
        vx, vy
            A vector.
        angle
            The rotation (rad).
        """
        c, s = math.cos(angle), math.sin(angle)
        return c * vx - s * vy, s * vx + c * vy

    def to_workspace(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """A pose of the robot's frame in the workspace.

        Parameters
        ----------
        x, y, yaw
            The pose in the robot's frame.
        """
        rx, ry = self.rotate(x, y, self.yaw)
        return rx + self.x, ry + self.y, yaw + self.yaw

    def from_workspace(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """A workspace pose in the robot's frame (the inverse of :meth:`to_workspace`).

        Parameters
        ----------
        x, y, yaw
            The pose in the workspace.
        """
        rx, ry = self.rotate(x - self.x, y - self.y, -self.yaw)
        return rx, ry, yaw - self.yaw


def parse_frame(text: str, where: str = "--ros-frame") -> Frame:
    """``X,Y,YAW`` (m, m, rad) as a :class:`Frame`.

    Parameters
    ----------
    text
        The option's value.
    where
        The option's name, for the error.

    Raises
    ------
    MascotError
        Not three finite numbers.
    """
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise MascotError(f"{where} {text!r}: expected X,Y,YAW (three finite numbers: m, m, rad)")
    return Frame(*vals)
