"""Robot ports: how a robot process reads its robot's pose and commands it.

A port is the one place a field robot touches hardware (or its stand-in). The robot
process (:mod:`mascot.field.node`) calls, every control period, :meth:`RobotPort.read`
(the pose with the time stamp the port gives it, on the robot's clock), then
:meth:`RobotPort.command` with the agent's control (a
:class:`~mascot.agent.Velocity` of the control point, Section III-A; a port of a unicycle
turns it into ``(v, omega)`` with :func:`mascot.control.robots.velocity_inputs`), and
:meth:`RobotPort.stop` once, when the run ends or the process is stopped.

:class:`SimPort` is the ``sim`` port: the robot's own model from its scenario spec
(:meth:`~mascot.scenario.schema.RobotSpec.robot_model`, :mod:`mascot.control.robots`)
integrated inside the robot process from the commands it is given, on the robot's clock
(software in the loop). A user's driver plugs in the same way: any class whose instances
have ``read``, ``command`` and ``stop``, built as ``Class(agent, clock)`` (the scenario's
:class:`~mascot.scenario.schema.AgentSpec` and the robot's clock in seconds), named on the
command line as ``--port package.module:Class`` (:func:`port_factory`) or passed to
:class:`~mascot.field.node.RobotNode`.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from ..agent import Velocity
from ..errors import MascotError
from ..scenario.schema import AgentSpec

__all__ = ["Pose", "RobotPort", "PortFactory", "SimPort", "port_factory", "PORTS"]

Clock = Callable[[], float]
"""The robot's clock: seconds since the run's start."""


@dataclass(frozen=True)
class Pose:
    """One pose sample of a robot.

    Attributes
    ----------
    t
        When it was taken (s, the robot's clock).
    point
        The control point (what the controllers steer; the body for a single integrator).
    body
        The body position (regions and the radio range refer to it).
    theta
        The heading (rad) of a robot that has one, else None.
    """

    t: float
    point: tuple[float, float]
    body: tuple[float, float]
    theta: float | None = None


@runtime_checkable
class RobotPort(Protocol):
    """The interface between a robot process and its robot.

    A port may also have ``stats() -> dict[str, float]``: figures of its own that the robot
    adds to its end line (``runtime.robots.<id>``), as the ros2 port states its largest
    pose correction (``max_pose_correction_m``, which ``mascot verify`` reads)."""

    def read(self) -> Pose:
        """The robot's newest pose, stamped with the robot's clock."""
        ...

    def command(self, u: Velocity) -> None:
        """Hold the control point's velocity until the next command.

        Parameters
        ----------
        u
            The agent's control (``u.u``, m/s).
        """
        ...

    def stop(self) -> None:
        """Stop the robot (zero velocity); called once at the end."""
        ...


PortFactory = Callable[[AgentSpec, Clock], RobotPort]
"""What builds a port: ``factory(agent, clock)``."""


class SimPort:
    """The ``sim`` port: the robot's model integrated from the commands it is given.

    The command last given is held (zero-order hold, as the in-process world holds it)
    from the time it was given until the next; :meth:`read` integrates up to the clock's
    now in steps of at most ``max_step`` (the scenario's ``controller.dt``).

    Parameters
    ----------
    agent
        The scenario agent: its start and its robot spec.
    clock
        The robot's clock (s since the run's start).
    max_step
        The longest integration step (s).
    """

    def __init__(self, agent: AgentSpec, clock: Clock, max_step: float = 0.01) -> None:
        self.model = agent.robot.robot_model()
        self.state: tuple[float, ...] = agent.robot.initial_state(agent.start)
        self.clock = clock
        self.max_step = float(max_step)
        self.u: tuple[float, float] = (0.0, 0.0)
        self.t = 0.0

    def _advance(self, now: float) -> None:
        if self.u == (0.0, 0.0):
            # a robot held still stays where it is (every model's step is the identity
            # at zero input): no steps to take, however long it stood
            self.t = max(self.t, now)
            return
        while now - self.t > 1e-12:
            h = min(self.max_step, now - self.t)
            self.state = self.model.step(self.state, self.u, h).state
            self.t += h

    def read(self) -> Pose:
        """The pose now (the model integrated to the clock's now)."""
        now = self.clock()
        self._advance(now)
        st = self.state
        point = self.model.control_point(st)
        theta = float(st[2]) if len(st) > 2 else None
        return Pose(now, point, (float(st[0]), float(st[1])), theta)

    def command(self, u: Velocity) -> None:
        """Hold ``u`` from now on (the model is first integrated to now).

        Parameters
        ----------
        u
            The control point's velocity.
        """
        self._advance(self.clock())
        self.u = (float(u.u[0]), float(u.u[1]))
        if not all(math.isfinite(c) for c in self.u):
            self.u = (0.0, 0.0)

    def stop(self) -> None:
        """Hold zero velocity."""
        self.command(Velocity((0.0, 0.0)))

    def resume(self, entry: Mapping[str, Any]) -> None:
        """Put the robot back where a journal's last period left it (a restarted robot
        process: the simulated robot kept moving with the command it held).

        Parameters
        ----------
        entry
            The last journaled period (its ``pose`` and ``u``).
        """
        pose = entry["pose"]
        body = pose["body"]
        theta = pose.get("theta")
        self.state = (float(body[0]), float(body[1])) + (() if theta is None else (float(theta),))
        self.t = float(pose["t"])
        u = entry.get("u") or (0.0, 0.0)
        self.u = (float(u[0]), float(u[1]))


def _sim(agent: AgentSpec, clock: Clock) -> RobotPort:
    return SimPort(agent, clock)


def _ros2(agent: AgentSpec, clock: Clock) -> RobotPort:
    # the ROS 2 adapter (and rosbags) load only when a ros2 port is built
    from .ros2.port import Ros2Port

    return Ros2Port(agent, clock)


PORTS: dict[str, PortFactory] = {"sim": _sim, "ros2": _ros2}
"""The ports named by a word on the command line (``ros2`` with its default options:
:func:`mascot.field.ros2.ros2_port` takes others)."""


def port_factory(name: str) -> PortFactory:
    """The port factory ``name`` names: ``sim``, or ``package.module:Class``.

    Parameters
    ----------
    name
        A port's name or a class's import path.

    Raises
    ------
    MascotError
        Unknown name, a module that cannot be imported, or no such class in it.
    """
    if name in PORTS:
        return PORTS[name]
    mod, sep, attr = name.partition(":")
    if not sep or not mod or not attr:
        raise MascotError(
            f"--port {name!r}: not one of {', '.join(PORTS)} nor package.module:Class"
        )
    try:
        obj = getattr(importlib.import_module(mod), attr)
    except (ImportError, AttributeError) as err:
        raise MascotError(f"--port {name!r}: {type(err).__name__}: {err}") from None
    if not callable(obj):
        raise MascotError(f"--port {name!r}: {attr} is not a class")
    return obj
