"""The ros2 robot port against a robot made here from raw Zenoh and rosbags (no mascot
code on the robot's side): the commands it publishes decode, with rosbags' own CDR
deserializer, to the inputs the agent's control asks for; every sample carries
rmw_zenoh's attachment; its node, publisher and subscription tokens are on the network;
odometry that stops makes it send a zero Twist within the age bound and say so once; a
malformed payload is counted, never a crash; stop sends a zero Twist. Without rosbags the
port is a one-line error naming the extra, and ``mascot --help`` / ``mascot plan`` never
load it."""

from __future__ import annotations

import json
import logging
import math
import subprocess
import sys
import threading
import time

import pytest
import zenoh

from mascot.agent import Velocity
from mascot.control.robots import displacement_inputs
from mascot.field.ports import RobotPort, port_factory
from mascot.field.ros2.attachment import Attachment, gid_of
from mascot.field.ros2.messages import ODOMETRY, TWIST, Ros2Unavailable
from mascot.field.ros2.port import Ros2Options, Ros2Port
from mascot.runtime.launch import free_endpoint
from mascot.scenario import load_scenario

from .conftest import CASE_STUDY

rosbags_typesys = pytest.importorskip("rosbags.typesys")
UNICYCLE = CASE_STUDY.with_name("paper_case_study_unicycle.toml")


class Robot:
    """A ROS 2 robot's side of the wire, from raw Zenoh and rosbags: it publishes
    ``Odometry`` on ``0/robot1/odom/...`` and records what arrives on ``cmd_vel``."""

    def __init__(self, endpoint: str, ns: str = "robot1") -> None:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("listen/endpoints", json.dumps([endpoint]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        self.session = zenoh.open(conf)
        self.store = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)
        self.odom_key = f"0/{ns}/odom/nav_msgs::msg::dds_::Odometry_/" + self.store.hash_rihs01(
            ODOMETRY
        )
        self.cmd_key = f"0/{ns}/cmd_vel/geometry_msgs::msg::dds_::Twist_/" + (
            self.store.hash_rihs01(TWIST)
        )
        self.twists: list[tuple[float, str, object, bytes]] = []
        self._lock = threading.Lock()
        self.sub = self.session.declare_subscriber(self.cmd_key, self._on_cmd)

    def _on_cmd(self, sample) -> None:
        att = sample.attachment.to_bytes() if sample.attachment is not None else b""
        msg = self.store.deserialize_cdr(sample.payload.to_bytes(), TWIST)
        with self._lock:
            self.twists.append((time.monotonic(), str(sample.key_expr), msg, att))

    def last(self):
        with self._lock:
            return self.twists[-1] if self.twists else None

    def odometry(self, x: float, y: float, yaw: float, v=(0.0, 0.0, 0.0)) -> None:
        t = self.store.types
        stamp = time.time_ns()
        msg = t[ODOMETRY](
            header=t["std_msgs/msg/Header"](
                stamp=t["builtin_interfaces/msg/Time"](
                    sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000
                ),
                frame_id="odom",
            ),
            child_frame_id="base_link",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=t["geometry_msgs/msg/Pose"](
                    position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                    orientation=t["geometry_msgs/msg/Quaternion"](
                        x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
                    ),
                ),
                covariance=__import__("numpy").zeros(36),
            ),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=t["geometry_msgs/msg/Twist"](
                    linear=t["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=0.0),
                    angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=v[2]),
                ),
                covariance=__import__("numpy").zeros(36),
            ),
        )
        self.session.put(self.odom_key, bytes(self.store.serialize_cdr(msg, ODOMETRY)))

    def garbage(self, payload: bytes) -> None:
        self.session.put(self.odom_key, payload)

    def tokens(self) -> list[str]:
        out = []
        for r in self.session.liveliness().get("@ros2_lv/0/**", timeout=1.0):
            if r.ok is not None:
                out.append(str(r.ok.key_expr))
        return out

    def close(self) -> None:
        self.session.close()


def _wait(cond, timeout: float = 5.0) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.01)
    return False


@pytest.fixture
def link():
    """A robot and a port connected to it; the port is stopped after the test."""
    made: list = []

    def make(scenario=CASE_STUDY, agent="1", **opts):
        ep = free_endpoint()
        robot = Robot(ep, ns=f"robot{agent}")
        sc = load_scenario(scenario)
        spec = next(a for a in sc.agents if a.id == agent)
        t0 = time.monotonic()
        port = Ros2Port(
            spec,
            lambda: time.monotonic() - t0,
            Ros2Options(endpoints=(ep,), dt=sc.controller.dt, **opts),
        )
        made.append((robot, port))
        return robot, port, spec

    yield make
    for robot, port in made:
        port.stop()
        robot.close()


def _fresh_pose(robot, port, x=0.0, y=0.0, yaw=0.0):
    """Odometry until the port reads it."""
    for _ in range(300):
        robot.odometry(x, y, yaw)
        time.sleep(0.01)
        if port._latest is not None:
            return port.read()
    raise AssertionError("the port never heard the odometry")


def test_a_holonomic_command_is_linear_x_y_with_rmw_zenoh_attachment(link):
    robot, port, spec = link()
    assert isinstance(port, RobotPort)
    pose = _fresh_pose(robot, port)
    # the odometry frame lies at the agent's start (odometry reset there)
    assert pose.body == pytest.approx(tuple(spec.start)) and pose.theta is None
    port.command(Velocity((0.3, -0.2)))
    port.command(Velocity((0.1, 0.05)))
    assert _wait(lambda: len(robot.twists) >= 2)
    (_, key1, m1, a1), (_, key2, m2, a2) = robot.twists[:2]
    assert key1 == robot.cmd_key
    assert (m1.linear.x, m1.linear.y, m1.angular.z) == pytest.approx((0.3, -0.2, 0.0))
    assert (m2.linear.x, m2.linear.y) == pytest.approx((0.1, 0.05))
    att1, att2 = Attachment.from_bytes(a1), Attachment.from_bytes(a2)
    assert (att1.seq, att2.seq) == (1, 2)
    assert att1.gid == att2.gid == gid_of(port.cmd.token)
    assert abs(att1.stamp_ns * 1e-9 - time.time()) < 5.0


def test_a_unicycle_command_is_v_and_omega_of_the_control_point(link):
    robot, port, spec = link(UNICYCLE, "2")  # robot 2 starts facing -x (theta = pi)
    assert spec.robot.model == "unicycle"
    pose = _fresh_pose(robot, port)  # odometry (0, 0, 0) = the start pose, heading pi
    assert pose.theta == pytest.approx(math.pi)
    b = spec.robot.offset
    assert pose.point == pytest.approx((spec.start[0] - b, spec.start[1]))
    u = (0.2, 0.1)
    port.command(Velocity(u))
    assert _wait(lambda: robot.last() is not None)
    _, _, msg, _ = robot.last()
    dt = 0.01
    v, om = displacement_inputs(math.pi, (u[0] * dt, u[1] * dt), dt, b)
    assert (msg.linear.x, msg.linear.y, msg.angular.z) == pytest.approx((v, 0.0, om))
    # within the model's limits: a command beyond them is scaled into max_v, max_omega
    port.command(Velocity((0.0, 50.0)))
    assert _wait(lambda: len(robot.twists) >= 2)
    _, _, msg, _ = robot.last()
    assert abs(msg.angular.z) <= spec.robot.max_omega + 1e-9
    assert abs(msg.linear.x) <= spec.robot.max_v + 1e-9


def test_the_node_publisher_and_subscription_tokens_are_on_the_network(link):
    robot, port, _ = link()
    zid = port.participant.bus.zid()
    assert _wait(lambda: len([t for t in robot.tokens() if zid in t]) >= 3)
    mine = sorted(t for t in robot.tokens() if zid in t)
    store = robot.store
    assert mine == sorted(
        [
            f"@ros2_lv/0/{zid}/0/0/NN/%/%robot1/mascot",
            f"@ros2_lv/0/{zid}/0/1/MP/%/%robot1/mascot/%robot1%cmd_vel/"
            f"geometry_msgs::msg::dds_::Twist_/{store.hash_rihs01(TWIST)}/::,10:,:,:,,",
            f"@ros2_lv/0/{zid}/0/2/MS/%/%robot1/mascot/%robot1%odom/"
            f"nav_msgs::msg::dds_::Odometry_/{store.hash_rihs01(ODOMETRY)}/::,10:,:,:,,",
        ]
    )


def test_no_odometry_yet_holds_still_and_says_so_once(link, caplog):
    caplog.set_level(logging.WARNING, logger="mascot.field.ros2.port")
    robot, port, spec = link()
    zid = port.participant.bus.zid()
    assert _wait(lambda: any(zid in t for t in robot.tokens()))  # the link is up
    for _ in range(3):
        pose = port.read()
        port.command(Velocity((0.5, 0.5)))
    assert pose.body == tuple(spec.start)
    assert _wait(lambda: len(robot.twists) >= 3)
    assert all(m.linear.x == m.linear.y == m.angular.z == 0.0 for _, _, m, _ in robot.twists)
    said = [r.getMessage() for r in caplog.records if "holding still" in r.getMessage()]
    assert len(said) == 1 and "no pose yet" in said[0] and "/robot1/odom" in said[0]


def test_odometry_that_stops_gets_a_zero_twist_within_the_age_bound(link, caplog):
    caplog.set_level(logging.WARNING, logger="mascot.field.ros2.port")
    age = 0.1
    robot, port, _ = link(max_age=age)
    _fresh_pose(robot, port)
    # a robot that sends odometry at 100 Hz for a while, then falls silent; the port runs
    # a 100 Hz control loop throughout
    # The judge is the test's own record of when it sent odometry and when the port read
    # (not the wall clock's idea of a 100 Hz loop): on a loaded machine this thread may
    # stall for longer than the age bound, and the port must then hold still too.
    sent: list[float] = []
    reads: list[float] = []  # when the port read, in the silent phase
    t_end = time.monotonic() + 0.3
    while time.monotonic() < t_end:
        robot.odometry(0.0, 0.0, 0.0)
        sent.append(time.monotonic())
        port.read()
        port.command(Velocity((0.4, 0.0)))
        time.sleep(0.01)
    silent = sent[-1]
    n0 = len(robot.twists)
    for _ in range(40):
        t_read = time.monotonic()
        port.read()
        port.command(Velocity((0.4, 0.0)))
        reads.append(t_read)
        time.sleep(0.01)
    assert _wait(lambda: len(robot.twists) >= n0 + 40)
    after = robot.twists[n0:]
    commanded = [m.linear.x for _, _, m, _ in after[:40]]
    # every read whose newest odometry was sent longer ago than the age bound (and the
    # 20 ms the pose's delivery and stamp may add) gave a zero Twist, and so did every read
    # after the first zero: the port never drives on a pose older than the bound
    late = [i for i, t in enumerate(reads) if t - silent > age + 0.02]
    assert late, "the silent phase did not outlast the age bound"
    assert all(commanded[i] == 0.0 for i in late), (commanded, [reads[i] - silent for i in late])
    first_zero = next(i for i, v in enumerate(commanded) if v == 0.0)
    assert all(v == 0.0 for v in commanded[first_zero:])
    # and it did not stop early: a read within the bound of the last odometry (and late
    # enough for that odometry to have arrived) moved it
    fresh = [i for i, t in enumerate(reads) if 0.03 < t - silent < age - 0.03]
    assert all(commanded[i] == pytest.approx(0.4) for i in fresh), commanded
    said = [r.getMessage() for r in caplog.records if "holding still" in r.getMessage()]
    again = [r.getMessage() for r in caplog.records if "again: moving" in r.getMessage()]
    # once for the silence (and once more for every stall of this thread that outlasted the
    # bound while it still sent odometry, each ended by an "again")
    assert len(said) == len(again) + 1 and all("younger than 0.1 s" in m for m in said)

    # odometry again: it moves again, and says so
    def moves_again() -> bool:
        robot.odometry(0.0, 0.0, 0.0)
        time.sleep(0.01)
        port.read()
        port.command(Velocity((0.4, 0.0)))
        return robot.last()[2].linear.x == pytest.approx(0.4)

    assert _wait(moves_again)
    assert any("again" in r.getMessage() for r in caplog.records)


def test_a_sample_that_moves_the_carried_pose_is_its_largest_correction(link):
    """A robot still at its start: the poses read are its samples, and a new sample moves
    them by nothing. It then reports itself 5 cm on, with no command sent: the pose read
    jumps 5 cm, and that is the port's largest pose correction, which the robot's end
    line gives verify (``max_pose_correction_m``, rounded up to the micrometre)."""
    robot, port, spec = link(max_age=1.0)
    _fresh_pose(robot, port)
    seen = port._latest
    for _ in range(3):  # further samples at the same pose
        robot.odometry(0.0, 0.0, 0.0)
        assert _wait(lambda old=seen: port._latest is not old)
        seen = port._latest
        port.read()
    assert port.stats() == {"max_pose_correction_m": 0.0}
    robot.odometry(0.05, 0.0, 0.0)
    assert _wait(lambda: port._latest is not seen)
    pose = port.read()
    assert pose.body == pytest.approx((spec.start[0] + 0.05, spec.start[1]))
    assert port.stats()["max_pose_correction_m"] == pytest.approx(0.05, abs=2e-6)
    assert port.stats()["max_pose_correction_m"] >= 0.05


def test_malformed_cdr_is_a_counted_rejection(link, caplog):
    caplog.set_level(logging.WARNING, logger="mascot.field.ros2.port")
    robot, port, _ = link()
    _fresh_pose(robot, port)  # the link is up (a sample put before it is lost, not rejected)
    for bad in (b"", b"\x00\x01\x00\x00", b"\xde\xad\xbe\xef" * 40, bytes(1000)):
        robot.garbage(bad)
    assert _wait(lambda: port.rejected["pose"] == 4)
    assert any("rejected a sample on /robot1/odom" in r.getMessage() for r in caplog.records)
    pose = _fresh_pose(robot, port, 0.5, 0.0, 0.0)
    assert pose.body[0] == pytest.approx(0.3 + 0.5)


def test_stop_sends_a_zero_twist_and_takes_the_tokens_away(link):
    robot, port, _ = link()
    _fresh_pose(robot, port)
    port.command(Velocity((0.3, 0.0)))
    zid = port.participant.bus.zid()
    assert _wait(lambda: any(zid in t for t in robot.tokens()))
    port.stop()
    port.stop()  # once is enough
    assert _wait(lambda: robot.last() is not None and robot.last()[2].linear.x == 0.0)
    assert _wait(lambda: not any(zid in t for t in robot.tokens()))
    port.command(Velocity((1.0, 0.0)))  # after stop: nothing more is sent
    n = len(robot.twists)
    time.sleep(0.1)
    assert len(robot.twists) == n


def test_port_factory_names_ros2_and_the_options_are_checked():
    assert callable(port_factory("ros2"))
    from mascot.errors import MascotError

    with pytest.raises(MascotError, match="--ros-distro"):
        Ros2Options(distro="rolling")
    with pytest.raises(MascotError, match="max_age"):
        Ros2Options(max_age=0.0)


def test_without_rosbags_the_port_is_one_line_naming_the_extra(monkeypatch):
    from mascot.field.ros2.messages import Codec

    monkeypatch.setitem(sys.modules, "rosbags.typesys", None)
    with pytest.raises(Ros2Unavailable, match=r"pip install mascot\[ros2\]"):
        Codec("jazzy")


def _fresh(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )


def test_mascot_robot_port_ros2_without_rosbags_exits_2_in_one_line():
    p = _fresh(
        "import sys; sys.modules['rosbags'] = None; sys.modules['rosbags.typesys'] = None\n"
        "from mascot.cli import main\n"
        f"sys.exit(main(['robot', {str(CASE_STUDY)!r}, '--id', '1', '--port', 'ros2']))"
    )
    assert p.returncode == 2, p.stdout + p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "pip install mascot[ros2]" in lines[0], p.stderr
    assert "Traceback" not in p.stderr


def test_help_and_plan_do_not_import_rosbags(tmp_path):
    code = (
        "import sys, contextlib, io\n"
        "from mascot.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        "        main(['--help'])\n"
        "    except SystemExit:\n"
        "        pass\n"
        f"    main(['plan', {str(CASE_STUDY)!r}])\n"
        "print(sorted(m for m in sys.modules if m.startswith(('rosbags', 'mascot.field.ros2'))))"
    )
    p = _fresh(code)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1] == "[]"


def test_a_motion_capture_pose_stamped_in_its_own_frame(link):
    robot, port, spec = link(pose_topic="/vicon/robot1")
    assert port.source == "/vicon/robot1"
    store = robot.store
    t = store.types
    key = "0/vicon/robot1/geometry_msgs::msg::dds_::PoseStamped_/" + store.hash_rihs01(
        "geometry_msgs/msg/PoseStamped"
    )
    for _ in range(300):
        stamp = time.time_ns()
        msg = t["geometry_msgs/msg/PoseStamped"](
            header=t["std_msgs/msg/Header"](
                stamp=t["builtin_interfaces/msg/Time"](
                    sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000
                ),
                frame_id="world",
            ),
            pose=t["geometry_msgs/msg/Pose"](
                position=t["geometry_msgs/msg/Point"](x=1.25, y=-0.5, z=0.1),
                orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            ),
        )
        robot.session.put(key, bytes(store.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped")))
        time.sleep(0.01)
        if port._latest is not None:
            break
    # the motion-capture frame is the workspace frame unless --ros-frame says otherwise
    assert port.read().body == pytest.approx((1.25, -0.5))


def test_the_frame_rotates_a_holonomic_command_into_the_base_frame(link):
    from mascot.field.ros2.frame import Frame

    robot, port, _ = link(frame=Frame(1.0, 1.0, math.pi / 2))
    pose = _fresh_pose(robot, port, 0.5, 0.0, 0.0)
    assert pose.body == pytest.approx((1.0, 1.5))  # R(90 deg) (0.5, 0) + (1, 1)
    port.command(Velocity((0.3, 0.0)))  # +x of the workspace is -y of the base
    assert _wait(lambda: robot.last() is not None)
    m = robot.last()[2]
    assert (m.linear.x, m.linear.y) == pytest.approx((0.0, -0.3), abs=1e-12)


def test_humble_keys_and_tokens_carry_type_hash_not_supported():
    ep = free_endpoint()
    robot = Robot(ep)
    sc = load_scenario(CASE_STUDY)
    port = Ros2Port(sc.agents[0], time.monotonic, Ros2Options(endpoints=(ep,), distro="humble"))
    try:
        assert (
            port.cmd.key == "0/robot1/cmd_vel/geometry_msgs::msg::dds_::Twist_/TypeHashNotSupported"
        )
        assert all(
            tok.split("/")[-2] == "TypeHashNotSupported" for tok in port.participant.tokens[1:]
        )
    finally:
        port.stop()
        robot.close()


def test_the_domain_comes_from_the_option_or_ros_domain_id(monkeypatch):
    from mascot.errors import MascotError
    from mascot.field.ros2.port import domain_from_env

    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    assert domain_from_env() == 0 and Ros2Options().net("3").domain == 0
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert Ros2Options().net("3").domain == 42
    assert Ros2Options(domain=7).net("3").domain == 7
    assert Ros2Options().net("3").namespace == "/robot3"
    assert Ros2Options(namespace="/lab/tb3").net("3").namespace == "/lab/tb3"
    monkeypatch.setenv("ROS_DOMAIN_ID", "many")
    with pytest.raises(MascotError, match="ROS_DOMAIN_ID"):
        domain_from_env()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--ros-frame", "1,2"], "--ros-frame '1,2': expected X,Y,YAW"),
        (["--ros-namespace", "/9lives"], "namespace '/9lives'"),
        (["--odom-max-age", "0"], "--odom-max-age must be > 0"),
    ],
)
def test_bad_ros2_options_are_one_line_and_exit_2(extra, message):
    p = subprocess.run(
        [sys.executable, "-m", "mascot", "robot", str(CASE_STUDY), "--id", "1", "--port", "ros2",
         "--ros-endpoint", free_endpoint(), *extra],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert p.returncode == 2, p.stdout + p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and message in lines[0], p.stderr


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--cmd-timeout", "0"], "--cmd-timeout must be > 0, got 0.0"),
        (["--cmd-timeout", "nan"], "--cmd-timeout must be > 0, got nan"),
        (["--pace", "-1"], "--pace must be > 0, got -1.0"),
    ],
)
def test_bad_standin_options_are_one_line_and_exit_2(extra, message):
    p = subprocess.run(
        [sys.executable, "-m", "mascot", "ros2-standin", str(CASE_STUDY), "--id", "1",
         "--ros-listen", free_endpoint(), *extra],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert p.returncode == 2, p.stdout + p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and message in lines[0], p.stderr
