"""The ``ros2`` robot port: odometry in, ``cmd_vel`` out, over rmw_zenoh's wire.

:class:`Ros2Port` is a :class:`~mascot.field.ports.RobotPort` whose robot is a ROS 2 robot
running ``RMW_IMPLEMENTATION=rmw_zenoh_cpp``. On its own Zenoh session
(:class:`~mascot.field.ros2.participant.Participant`; by default connected to the
rmw_zenoh router at ``tcp/localhost:7447``, apart from the team's session) it is the node
``<namespace>/mascot``: it subscribes to the robot's ``odom`` (``nav_msgs/msg/Odometry``)
or, with ``pose_topic``, to a motion-capture ``geometry_msgs/msg/PoseStamped``, and
publishes ``geometry_msgs/msg/Twist`` on ``cmd_vel``.

* **Pose.** A sample's position and heading are taken into the workspace through the
  stated :class:`~mascot.field.ros2.frame.Frame` (default for odometry: the agent's start
  and initial heading, i.e. the robot was put there with its odometry reset). Its time
  stamp (ROS time, wall seconds) is put on the robot's clock by its age:
  ``t = clock() - pace (time.time() - stamp)`` (the hosts' clocks agree, as field mode
  assumes). The pose a period reads is the newest sample carried forward over its age
  (at most the age bound; with the command in force then, and each one sent since): the pose
  at the period's time, as the ``sim`` port gives it. A unicycle's control point is
  ``offset`` ahead of the base.
* **Command.** A unicycle gets ``linear.x = v``, ``angular.z = omega``: the inputs that
  move the control point by ``u dt`` over a period
  (:func:`~mascot.control.robots.displacement_inputs`), scaled into the robot model's
  ``max_v`` and ``max_omega``; a holonomic base gets ``linear.x, linear.y``: ``u`` in its base
  frame, scaled into the model's ``max_speed``.
* **Safety.** No odometry yet, or none younger than the age bound: the robot is sent a
  zero Twist every period and the process says so once (and once when it is back). A
  payload that does not decode is counted and dropped. :meth:`Ros2Port.stop` (the end of
  the run, SIGINT/SIGTERM, an error: the robot process calls it in all cases) sends a zero
  Twist before the session closes.
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

from ...agent import Velocity
from ...control.robots import displacement_inputs, saturate_inputs, unicycle_step
from ...errors import MascotError
from ...runtime.bus import BusConfig
from ...runtime.wire import should_log
from ...scenario.schema import AgentSpec
from ..ports import PortFactory, Pose, RobotPort
from .frame import Frame
from .messages import ODOMETRY, POSE_STAMPED, TWIST, MessageError, PoseMsg
from .names import DISTROS
from .participant import Participant, Ros2Net

__all__ = ["ROUTER", "Ros2Options", "Ros2Port", "ros2_port", "domain_from_env"]

log = logging.getLogger(__name__)

ROUTER = "tcp/localhost:7447"
"""Where rmw_zenoh's router (``ros2 run rmw_zenoh_cpp rmw_zenohd``) listens by default."""
DEFAULT_ODOM_AGE = 0.25
"""The default age bound of the robot's own pose (s of the robot's clock)."""


def domain_from_env() -> int:
    """``ROS_DOMAIN_ID`` from the environment (0 when unset).

    Raises
    ------
    MascotError
        Set to something that is not a number in 0..232.
    """
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 232:
        raise MascotError(f"ROS_DOMAIN_ID {text!r}: expected a number in 0..232")
    return value


@dataclass(frozen=True)
class Ros2Options:
    """How the ``ros2`` port reaches its robot.

    Attributes
    ----------
    domain
        ``ROS_DOMAIN_ID`` (None: the environment's, else 0).
    distro
        ``humble``, ``jazzy`` (default) or ``kilted``.
    namespace
        The robot's namespace (None: ``/robot<id>``).
    odom_topic, cmd_vel_topic
        The topics (relative names are in the namespace).
    pose_topic
        A ``PoseStamped`` topic read instead of odometry (motion capture), or None.
    frame
        The robot's frame in the workspace (None: the agent's start pose for odometry, the
        identity for ``pose_topic``).
    endpoints
        Where the port's Zenoh session connects (rmw_zenoh's router by default).
    listen
        Endpoints it listens on (none by default).
    max_age
        The age bound of the robot's pose (s of the robot's clock).
    pace
        The robot's clock runs ``pace`` times as fast as the wall clock.
    dt
        The control period (s): a command is held for it.
    node
        The node's name.
    """

    domain: int | None = None
    distro: str = "jazzy"
    namespace: str | None = None
    odom_topic: str = "odom"
    cmd_vel_topic: str = "cmd_vel"
    pose_topic: str | None = None
    frame: Frame | None = None
    endpoints: tuple[str, ...] = (ROUTER,)
    listen: tuple[str, ...] = field(default=())
    max_age: float = DEFAULT_ODOM_AGE
    pace: float = 1.0
    dt: float = 0.01
    node: str = "mascot"

    def __post_init__(self) -> None:
        if self.distro not in DISTROS:
            raise MascotError(f"--ros-distro {self.distro!r}: one of {', '.join(DISTROS)}")
        if self.domain is not None and not 0 <= self.domain <= 232:
            raise MascotError(f"--ros-domain {self.domain}: expected 0..232")
        for name in ("max_age", "pace", "dt"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise MascotError(f"ros2 port: {name} must be > 0, got {v}")

    def net(self, agent_id: str) -> Ros2Net:
        """The participant's network settings for robot ``agent_id``.

        Parameters
        ----------
        agent_id
            The robot's agent id.
        """
        return Ros2Net(
            domain=domain_from_env() if self.domain is None else self.domain,
            distro=self.distro,
            namespace=self.namespace or f"/robot{agent_id}",
            node=self.node,
            bus=BusConfig(connect=self.endpoints, listen=self.listen),
        )


Twist = tuple[float, float, float]
"""``(linear.x, linear.y, angular.z)`` in the robot's base frame."""


_S = TypeVar("_S")


@dataclass(frozen=True)
class _Sample:
    t: float  # the robot's clock (read: from the stamp; taken: the ROS stamp, wall s)
    x: float
    y: float
    yaw: float  # workspace


def carry_forward(
    sample: _S,
    ts: float,
    now: float,
    sent: Sequence[tuple[float, Twist]],
    carry: Callable[[_S, float, Twist], _S],
) -> _S:
    """A pose taken at ``ts`` carried forward to ``now`` (latency compensation).

    The robot is taken to hold, at each instant, the newest command sent by then (a robot
    base holds its last ``cmd_vel``): from ``ts`` the newest sent at or before ``ts``, then
    each one sent since from when it was sent until the next; before any command, it
    stays where it is. Every command sent since the sample counts (the pose rate may be
    below the control rate: 50 Hz odometry under a 100 Hz agent). The rule is the same at
    every instant, so the pose carried from one sample to successive times only grows
    along one path: two poses read from the same sample are the commanded motion apart,
    and a pose carried from the pose read before (as :class:`Ros2Port` measures its
    corrections) is where that one is now.

    Parameters
    ----------
    sample
        The pose.
    ts
        Its time on the robot's clock (s).
    now
        The time to carry it to (s, the same clock).
    sent
        The commands sent, ``(time, twist)`` on the robot's clock, oldest first.
    carry
        ``carry(pose, h, twist)``: the pose moved on by ``twist`` held for ``h`` seconds.

    Returns
    -------
    _S
        The pose at ``now``, made by ``carry``.
    """
    t, twist = ts, None
    for t_c, next_twist in sent:
        if t_c > ts:
            t_c = min(t_c, now)
            if twist is not None:
                sample = carry(sample, t_c - t, twist)
            t = t_c
        twist = next_twist
    return sample if twist is None else carry(sample, now - t, twist)


class Ros2Port:
    """A ROS 2 robot as a :class:`~mascot.field.ports.RobotPort`.

    Parameters
    ----------
    agent
        The scenario agent (its start, its robot model).
    clock
        The robot's clock (s since the run's start).
    options
        Topics, frame, domain, distribution, endpoints, age bound.

    Raises
    ------
    MascotError
        ``rosbags`` missing (``pip install mascot[ros2]``), a bad name, or a session that
        cannot be opened.
    """

    def __init__(
        self, agent: AgentSpec, clock: Callable[[], float], options: Ros2Options | None = None
    ) -> None:
        o = options or Ros2Options()
        self.options = o
        self.agent = agent
        self.clock = clock
        self.model = agent.robot.robot_model()
        self.unicycle = agent.robot.model == "unicycle"
        self.offset = float(agent.robot.offset) if self.unicycle else 0.0
        theta0 = float(agent.robot.theta) if self.unicycle else 0.0
        x0, y0 = float(agent.start[0]), float(agent.start[1])
        if o.frame is not None:
            self.frame = o.frame
        else:
            self.frame = Frame() if o.pose_topic else Frame(x0, y0, theta0)
        self.rejected: Counter[str] = Counter()
        self._lock = threading.Lock()
        self._latest: _Sample | None = None
        self._last = _Sample(-math.inf, x0, y0, theta0)
        # the commands sent, (robot clock, Twist), oldest first: those a sample younger
        # than the age bound may predate, and the newest before them (carry_forward)
        self._sent_log: list[tuple[float, Twist]] = []
        self._holding: bool | None = None  # None: not yet said
        self._stopped = False
        self._read_t: float | None = None  # when the last pose was read (its clock)
        self.max_correction = 0.0
        """The largest move a new sample made of the pose read (m): see :meth:`stats`."""
        self.participant = Participant(o.net(agent.id))
        self.codec = self.participant.codec
        try:
            self.cmd = self.participant.publisher(o.cmd_vel_topic, TWIST)
            if o.pose_topic:
                self.source = self.participant.fqn(o.pose_topic)
                self.participant.subscribe(o.pose_topic, POSE_STAMPED, self._on_pose_stamped)
            else:
                self.source = self.participant.fqn(o.odom_topic)
                self.participant.subscribe(o.odom_topic, ODOMETRY, self._on_odometry)
        except Exception:
            self.participant.close()
            raise
        log.info(
            "robot %s: ROS 2 node %s/%s (domain %d, %s) reads %s, commands %s",
            agent.id,
            self.participant.net.namespace,
            o.node,
            self.participant.net.domain,
            o.distro,
            self.source,
            self.participant.fqn(o.cmd_vel_topic),
        )

    # ------------------------------------------------------------ incoming
    def _on_odometry(self, payload: bytes) -> None:
        self._take(payload, self.codec.read_odometry)

    def _on_pose_stamped(self, payload: bytes) -> None:
        self._take(payload, self.codec.read_pose_stamped)

    def _take(self, payload: bytes, read: Callable[[bytes], PoseMsg]) -> None:
        try:
            msg = read(payload)
            stamp = msg.stamp_ns * 1e-9
            ahead = self.options.pace * (stamp - time.time())
            if ahead > self.options.max_age:
                raise MessageError(f"stamped {ahead:.3f} s ahead of this host's clock")
            x, y, yaw = self.frame.to_workspace(msg.x, msg.y, msg.yaw)
            s = _Sample(stamp, x, y, yaw)
        except MessageError as err:
            self.rejected["pose"] += 1
            if should_log(self.rejected["pose"]):
                log.warning("robot %s rejected a sample on %s: %s", self.agent.id, self.source, err)
            return
        with self._lock:
            if self._latest is None or s.t >= self._latest.t:
                self._latest = s

    # ------------------------------------------------------------ the port
    def _hold(self, holding: bool, why: str) -> None:
        if holding == self._holding:
            return
        if holding:
            log.warning(
                "robot %s: %s on %s: holding still (zero Twist on %s)",
                self.agent.id,
                why,
                self.source,
                self.participant.fqn(self.options.cmd_vel_topic),
            )
        elif self._holding is not None:
            log.warning("robot %s: pose on %s again: moving", self.agent.id, self.source)
        self._holding = holding

    def read(self) -> Pose:
        """The robot's pose now, in the workspace, on the robot's clock.

        The newest sample carried forward over its age (at most the age bound) by
        :func:`carry_forward`: with the command in force at its stamp (the newest sent
        by then), then with each command sent since, each from when it was sent (latency
        compensation: the pose at the period's time, as the ``sim`` port gives it); the
        jump a new sample makes beyond the commanded motion is noted (:meth:`stats`).
        While the robot holds still: the last pose known (at first the agent's start).
        """
        now, wall = self._clocks()
        with self._lock:
            s = self._latest
        if s is None:
            self._hold(True, "no pose yet")
            s = self._last
        else:
            # the sample's age on the robot's clock (taken now: the clock may have been
            # set since the sample came, at the start of the run)
            age = max(0.0, self.options.pace * (wall - s.t))
            if age > self.options.max_age:
                self._hold(True, f"no pose younger than {self.options.max_age:g} s")
                s = self._last
            else:
                self._hold(False, "")
                fresh = carry_forward(s, now - age, now, self._sent_log, self._carry)
                self._note_correction(fresh, now)
                s = fresh
        self._last, self._read_t = s, now
        body = (s.x, s.y)
        if self.unicycle:
            point = (s.x + self.offset * math.cos(s.yaw), s.y + self.offset * math.sin(s.yaw))
            return Pose(now, point, body, s.yaw)
        return Pose(now, body, body, None)

    def _note_correction(self, fresh: _Sample, now: float) -> None:
        """Note how far ``fresh`` (the newest sample carried to ``now``) is from the pose
        read before carried to ``now`` by the same rule (:func:`carry_forward`): zero while
        no new sample came, the jump a new sample makes in the poses read beyond the
        commanded motion when one did."""
        if self._read_t is None:
            return  # the first pose read: nothing was logged before it
        was = carry_forward(self._last, self._read_t, now, self._sent_log, self._carry)
        jump = math.hypot(fresh.x - was.x, fresh.y - was.y)
        self.max_correction = max(self.max_correction, jump)

    def stats(self) -> dict[str, float]:
        """What the robot process adds to its end line (``runtime.robots.<id>``):
        ``max_pose_correction_m``, the largest jump a new sample made in the poses read
        (m, rounded up to the micrometre).

        Between two samples the poses read are one sample carried forward with the
        commands sent, so they move at most the commands' speed; when a sample arrives,
        the pose read moves by that plus the sample's correction of the prediction (the
        robot took up a command later than it was sent, or followed it less closely).
        ``mascot verify`` allows a logged step that much beyond the speed cap
        (docs/verification.md, "Field runs").
        """
        return {"max_pose_correction_m": math.ceil(self.max_correction * 1e6) / 1e6}

    def _clocks(self) -> tuple[float, float]:
        """The robot's clock and the wall clock read together: a pair whose two readings
        of the robot's clock are more than 0.2 ms apart (the process was preempted between
        them) is read again, so that a sample's age is its age."""
        for _ in range(5):
            a = self.clock()
            wall = time.time()
            b = self.clock()
            if b - a <= 2e-4 * self.options.pace:
                break
        return b, wall

    def _carry(self, s: _Sample, h: float, twist: Twist) -> _Sample:
        """``s`` moved on by ``twist`` (base frame) held for ``h`` seconds."""
        vx, vy, wz = twist
        if h <= 0.0 or (vx == 0.0 and vy == 0.0 and wz == 0.0):
            return s
        if self.unicycle:
            x, y, yaw = unicycle_step((s.x, s.y, s.yaw), vx, wz, h)
            return _Sample(s.t, x, y, yaw)
        gx, gy = self.frame.rotate(vx, vy, s.yaw)
        return _Sample(s.t, s.x + h * gx, s.y + h * gy, s.yaw)

    def command(self, u: Velocity) -> None:
        """Send the Twist that moves the control point at ``u`` (zero while holding still).

        Parameters
        ----------
        u
            The agent's control.
        """
        if self._stopped:
            return
        ux, uy = float(u.u[0]), float(u.u[1])
        # moving needs a fresh pose: holding, or no pose read yet, sends zero
        if self._holding is not False or not (math.isfinite(ux) and math.isfinite(uy)):
            self._send(0.0, 0.0, 0.0)
            return
        dt = self.options.dt
        s = self._last
        if self.unicycle:
            v, om = displacement_inputs(s.yaw, (ux * dt, uy * dt), dt, self.offset)
            v, om, _ = saturate_inputs(v, om, self.model.max_v, self.model.max_omega)  # type: ignore[union-attr]
            self._send(v, 0.0, om)
            return
        n = math.hypot(ux, uy)
        cap = float(getattr(self.model, "max_speed", math.inf))
        if n > cap:
            ux, uy = ux * cap / n, uy * cap / n
        bx, by = self.frame.rotate(ux, uy, -s.yaw)
        self._send(bx, by, 0.0)

    def _send(self, vx: float, vy: float, wz: float) -> None:
        now = self.clock()
        log_ = self._sent_log
        log_.append((now, (vx, vy, wz)))
        # a pose is carried from a sample younger than the age bound, or from the pose
        # read last: a command followed by another one sent before both is never used
        horizon = now - self.options.max_age
        if self._read_t is not None:
            horizon = min(horizon, self._read_t)
        while len(log_) > 1 and log_[1][0] <= horizon:
            del log_[0]
        self.cmd.publish(self.codec.twist(vx, vy, wz))

    def stop(self) -> None:
        """Send a zero Twist, then close the session (idempotent)."""
        if self._stopped:
            return
        self._stopped = True
        try:
            self._send(0.0, 0.0, 0.0)
            log.info(
                "robot %s: zero Twist sent on %s; %d rejected samples",
                self.agent.id,
                self.participant.fqn(self.options.cmd_vel_topic),
                sum(self.rejected.values()),
            )
        finally:
            # a moment for the last sample to leave before the session closes
            time.sleep(0.05)
            self.participant.close()


def ros2_port(options: Ros2Options | None = None) -> PortFactory:
    """The factory of :class:`Ros2Port` with ``options``
    (:func:`~mascot.field.ports.port_factory` ``("ros2")`` uses the defaults).

    Parameters
    ----------
    options
        The port's options.
    """

    def factory(agent: AgentSpec, clock: Callable[[], float]) -> RobotPort:
        return Ros2Port(agent, clock, options)

    return factory
