"""A ROS 2 robot stand-in: what a robot on rmw_zenoh does, for tests and demos here.

:class:`StandIn` behaves, on the wire, like a ROS 2 robot base running
``RMW_IMPLEMENTATION=rmw_zenoh_cpp``: the node ``<namespace>/standin`` (its ``NN`` token),
a subscription to ``cmd_vel`` (``geometry_msgs/msg/Twist``, its ``MS`` token) and a
publisher of ``odom`` (``nav_msgs/msg/Odometry``, its ``MP`` token), keyed and attached
as rmw_zenoh does (:mod:`~mascot.field.ros2.participant`). It integrates the agent's
robot model from the scenario (a unicycle from ``linear.x, angular.z``, within its
``max_v``/``max_omega``; a holonomic base from ``linear.x, linear.y`` in its base frame)
with the last Twist held for at most ``cmd_timeout`` s (then it stops, as a base's
command watchdog stops it when its driver falls silent), and publishes its odometry
``rate`` times per second of the robot's clock: its pose in its ``odom`` frame, which
lies at :class:`~mascot.field.ros2.frame.Frame` in the workspace (default: the agent's
start pose, as a robot whose odometry was reset there), stamped with the wall time (ROS
time). ``pace`` runs its physics ``pace`` times as fast as the wall clock, as the robot
processes of a paced field run do, so a metre per second of a command is a metre per
second of the robot's clock.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import Counter
from dataclasses import dataclass

from ...control.robots import saturate_inputs, unicycle_step
from ...errors import MascotError
from ...runtime.bus import BusConfig
from ...runtime.wire import should_log
from ...scenario.schema import AgentSpec
from .frame import Frame
from .messages import ODOMETRY, TWIST, MessageError
from .names import DISTROS
from .participant import Participant, Ros2Net
from .port import ROUTER

__all__ = ["StandInOptions", "StandIn"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StandInOptions:
    """How a stand-in runs.

    Attributes
    ----------
    rate
        Odometry samples per second of the robot's clock.
    domain
        ``ROS_DOMAIN_ID``.
    distro
        ``humble``, ``jazzy`` or ``kilted``.
    namespace
        Its namespace (None: ``/robot<id>``).
    odom_topic, cmd_vel_topic
        Its topics.
    frame
        Its ``odom`` frame in the workspace (None: the agent's start pose).
    endpoints, listen
        Its Zenoh session's endpoints (default: connect to rmw_zenoh's router).
    pace
        Its clock runs ``pace`` times as fast as the wall clock.
    node
        Its node's name.
    cmd_timeout
        Seconds of its clock a Twist is held: with no Twist for that long it stops (the
        command watchdog of a robot base; ``math.inf``: the last Twist is held for ever).
    """

    rate: float = 50.0
    domain: int = 0
    distro: str = "jazzy"
    namespace: str | None = None
    odom_topic: str = "odom"
    cmd_vel_topic: str = "cmd_vel"
    frame: Frame | None = None
    endpoints: tuple[str, ...] = (ROUTER,)
    listen: tuple[str, ...] = ()
    pace: float = 1.0
    node: str = "standin"
    cmd_timeout: float = 0.5

    def __post_init__(self) -> None:
        if self.distro not in DISTROS:
            raise MascotError(f"--ros-distro {self.distro!r}: one of {', '.join(DISTROS)}")
        for name in ("rate", "pace"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise MascotError(f"--{name} must be > 0, got {v}")
        if not (self.cmd_timeout > 0):  # inf allowed: no watchdog
            raise MascotError(f"--cmd-timeout must be > 0, got {self.cmd_timeout}")


class StandIn:
    """One simulated ROS 2 robot base.

    Parameters
    ----------
    agent
        The scenario agent it stands in for (its start and robot model).
    options
        Rate, topics, frame, endpoints.
    """

    def __init__(self, agent: AgentSpec, options: StandInOptions | None = None) -> None:
        o = options or StandInOptions()
        self.options = o
        self.agent = agent
        self.model = agent.robot.robot_model()
        self.unicycle = agent.robot.model == "unicycle"
        self.state: tuple[float, ...] = agent.robot.initial_state(agent.start)
        theta0 = float(agent.robot.theta) if self.unicycle else 0.0
        self.frame = o.frame or Frame(float(agent.start[0]), float(agent.start[1]), theta0)
        self.heading = theta0  # a holonomic base's (fixed) heading in the workspace
        self.twist = (0.0, 0.0, 0.0)
        self._twist_t = 0.0  # its clock when the held Twist arrived
        self.watchdog_stops = 0
        self.commands = 0
        self.rejected: Counter[str] = Counter()
        self._lock = threading.Lock()
        self._wall0 = time.time()
        self._t = 0.0
        net = Ros2Net(
            domain=o.domain,
            distro=o.distro,
            namespace=o.namespace or f"/robot{agent.id}",
            node=o.node,
            bus=BusConfig(connect=o.endpoints, listen=o.listen),
        )
        self.participant = Participant(net)
        self.codec = self.participant.codec
        try:
            self.odom = self.participant.publisher(o.odom_topic, ODOMETRY)
            self.participant.subscribe(o.cmd_vel_topic, TWIST, self._on_twist)
        except Exception:
            self.participant.close()
            raise

    def now(self, wall: float | None = None) -> float:
        """Its clock: seconds since it started, times the pace (on the wall clock, which
        stamps its odometry: a sample's stamp is the time of its pose).

        Parameters
        ----------
        wall
            The wall time to read it at (default: now).
        """
        return self.options.pace * ((time.time() if wall is None else wall) - self._wall0)

    def _advance(self, now: float) -> None:
        """Integrate the held Twist to ``now`` (under the lock); a Twist older than the
        command timeout is held only to its expiry, and zero from then on."""
        expiry = self._twist_t + self.options.cmd_timeout
        if now > expiry and self.twist != (0.0, 0.0, 0.0):
            self._integrate(expiry)
            self.twist = (0.0, 0.0, 0.0)
            self.watchdog_stops += 1
            log.warning(
                "stand-in %s: no Twist for %g s: stopped (command timeout)",
                self.agent.id,
                self.options.cmd_timeout,
            )
        self._integrate(now)

    def _integrate(self, now: float) -> None:
        """Integrate the held Twist from the last integration to ``now``."""
        h = now - self._t
        if h <= 0:
            return
        vx, vy, wz = self.twist
        if self.unicycle:
            v, om, _ = saturate_inputs(vx, wz, self.model.max_v, self.model.max_omega)  # type: ignore[union-attr]
            self.state = unicycle_step(self.state, v, om, h)
        else:
            gx, gy = self.frame.rotate(vx, vy, self.heading)
            n = math.hypot(gx, gy)
            cap = float(getattr(self.model, "max_speed", math.inf))
            if n > cap:
                gx, gy = gx * cap / n, gy * cap / n
            self.state = (self.state[0] + h * gx, self.state[1] + h * gy)
        self._t = now

    def _on_twist(self, payload: bytes) -> None:
        try:
            twist = self.codec.read_twist(payload)
        except MessageError as err:
            self.rejected["cmd_vel"] += 1
            if should_log(self.rejected["cmd_vel"]):
                log.warning("stand-in %s rejected a Twist: %s", self.agent.id, err)
            return
        with self._lock:
            now = self.now()
            self._advance(now)
            self.twist = twist
            self._twist_t = now
            self.commands += 1

    def pose(self) -> tuple[float, float, float]:
        """Its pose in the workspace now: ``(x, y, heading)``."""
        with self._lock:
            self._advance(self.now())
            st = self.state
        return float(st[0]), float(st[1]), float(st[2]) if self.unicycle else self.heading

    def publish_odometry(self) -> None:
        """Publish one ``Odometry`` of its pose now (in its ``odom`` frame)."""
        with self._lock:
            stamp = time.time_ns()
            self._advance(self.now(stamp * 1e-9))
            st, twist = self.state, self.twist
        heading = float(st[2]) if self.unicycle else self.heading
        x, y, yaw = self.frame.from_workspace(float(st[0]), float(st[1]), heading)
        self.odom.publish(self.codec.odometry(stamp, (x, y, yaw), twist))

    def run(self, stop: threading.Event) -> int:
        """Publish odometry at the rate until ``stop`` is set; return 0.

        Parameters
        ----------
        stop
            Set (e.g. by a signal handler) to end.
        """
        period = 1.0 / (self.options.rate * self.options.pace)
        log.info(
            "stand-in %s: ROS 2 node %s/%s publishes %s at %g Hz (robot clock), hears %s",
            self.agent.id,
            self.participant.net.namespace,
            self.options.node,
            self.participant.fqn(self.options.odom_topic),
            self.options.rate,
            self.participant.fqn(self.options.cmd_vel_topic),
        )
        t0 = time.monotonic()
        k = 0
        try:
            while not stop.is_set():
                self.publish_odometry()
                k += 1
                # drift-free: the k-th sample is due at t0 + k period; a late one is not
                # made up for
                due = t0 + k * period
                lag = due - time.monotonic()
                if lag < 0:
                    k = int((time.monotonic() - t0) / period) + 1
                    lag = t0 + k * period - time.monotonic()
                stop.wait(max(0.0, lag))
        finally:
            log.info(
                "stand-in %s: %d odometry samples, %d commands heard, %d rejected, "
                "%d stops by the command timeout",
                self.agent.id,
                self.odom.seq,
                self.commands,
                sum(self.rejected.values()),
                self.watchdog_stops,
            )
            self.close()
        return 0

    def close(self) -> None:
        """Close its session (its tokens go)."""
        self.participant.close()
