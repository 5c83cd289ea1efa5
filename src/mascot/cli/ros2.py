"""The ROS 2 options of ``mascot robot --port ros2`` and the ``mascot ros2-standin``
command (docs/robots.md).

The library does the work (:mod:`mascot.field.ros2`); this module parses and calls.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from ..errors import MascotError
from ..scenario import Scenario, load_scenario
from ..scenario.schema import AgentSpec
from .runtime import stop_on_signals, timestamped_logs

TYPE_CHECKING = False
if TYPE_CHECKING:
    from ..field.ports import PortFactory
    from ..field.ros2.frame import Frame

__all__ = ["ros2_args", "ros2_factory", "configure_standin", "cmd_standin"]

log = logging.getLogger(__name__)

# mascot.field.ros2's ROUTER and DISTROS, written out: building the parser (mascot --help)
# must not import the adapter, which loads Zenoh (tests/test_field_ros2_port.py)
ROUTER = "tcp/localhost:7447"
DISTROS = ("humble", "jazzy", "kilted")


def ros2_args(p: argparse.ArgumentParser, *, standin: bool = False) -> None:
    """The ROS 2 options (a group of their own).

    Parameters
    ----------
    p
        The command's parser.
    standin
        For ``mascot ros2-standin`` (no pose topic, no age bound; a rate).
    """
    g = p.add_argument_group("ROS 2 (rmw_zenoh)" + ("" if standin else ": with --port ros2"))
    g.add_argument(
        "--ros-domain",
        type=int,
        default=None,
        metavar="N",
        help="ROS_DOMAIN_ID (default: the environment's ROS_DOMAIN_ID, else 0)",
    )
    g.add_argument(
        "--ros-distro",
        choices=DISTROS,
        default="jazzy",
        help="the robot's ROS 2 distribution: its keys carry type hashes "
        "(humble: TypeHashNotSupported); default jazzy",
    )
    g.add_argument(
        "--ros-namespace",
        default=None,
        metavar="NS",
        help="the robot's namespace (default /robot<id>)",
    )
    g.add_argument(
        "--odom-topic", default="odom", help="nav_msgs/msg/Odometry topic (default odom)"
    )
    g.add_argument(
        "--cmd-vel-topic",
        default="cmd_vel",
        help="geometry_msgs/msg/Twist topic (default cmd_vel)",
    )
    g.add_argument(
        "--ros-frame",
        default=None,
        metavar="X,Y,YAW",
        help="where the robot's frame (odom, or the pose topic's) lies in the workspace: "
        "origin (m) and angle (rad); default: the agent's start pose for odometry, "
        "0,0,0 for --pose-topic (write --ros-frame=-1,0,0 for a negative first number)",
    )
    g.add_argument(
        "--ros-endpoint",
        action="append",
        default=None,
        metavar="LOCATOR",
        help=f"where the ROS 2 session connects (repeatable; default {ROUTER}, rmw_zenoh's router)",
    )
    g.add_argument(
        "--ros-listen",
        action="append",
        default=None,
        metavar="LOCATOR",
        help="an endpoint the ROS 2 session listens on (repeatable)",
    )
    if standin:
        g.add_argument(
            "--rate",
            type=float,
            default=None,
            metavar="HZ",
            help="odometry samples per second of the robot's clock (default 1/controller.dt)",
        )
        return
    g.add_argument(
        "--pose-topic",
        default=None,
        metavar="TOPIC",
        help="read geometry_msgs/msg/PoseStamped (motion capture) instead of odometry",
    )
    g.add_argument(
        "--odom-max-age",
        type=float,
        default=None,
        metavar="S",
        help="hold still (zero Twist) while the newest pose is older than S s (default 0.25)",
    )


def _endpoints(values: list[str] | None, default: tuple[str, ...]) -> tuple[str, ...]:
    from ..runtime.bus import endpoints

    return endpoints(values) if values else default


def _frame(args: argparse.Namespace) -> Frame | None:
    from ..field.ros2.frame import parse_frame

    return None if args.ros_frame is None else parse_frame(args.ros_frame)


def _agent(sc: Scenario, aid: str) -> AgentSpec:
    for a in sc.agents:
        if a.id == aid:
            return a
    raise MascotError(
        f"no agent {aid!r} in scenario {sc.name} (agents: {', '.join(a.id for a in sc.agents)})"
    )


def ros2_factory(args: argparse.Namespace, sc: Scenario, pace: float) -> PortFactory:
    """The ``ros2`` port's factory from the command line.

    Parameters
    ----------
    args
        The parsed command line of ``mascot robot``.
    sc
        The scenario.
    pace
        The robot's clock's pace.
    """
    from ..field.ros2.messages import Codec
    from ..field.ros2.port import DEFAULT_ODOM_AGE, Ros2Options, ros2_port

    Codec(args.ros_distro)  # rosbags installed? (one line naming the extra if not)
    age = args.odom_max_age
    if age is not None and not age > 0:
        raise MascotError(f"--odom-max-age must be > 0, got {age}")
    opts = Ros2Options(
        domain=args.ros_domain,
        distro=args.ros_distro,
        namespace=args.ros_namespace,
        odom_topic=args.odom_topic,
        cmd_vel_topic=args.cmd_vel_topic,
        pose_topic=args.pose_topic,
        frame=_frame(args),
        endpoints=_endpoints(args.ros_endpoint, (ROUTER,)),
        listen=_endpoints(args.ros_listen, ()),
        max_age=DEFAULT_ODOM_AGE if age is None else age,
        pace=pace,
        dt=sc.controller.dt,
    )
    return ros2_port(opts)


# ----------------------------------------------------------------- stand-in


def configure_standin(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot ros2-standin``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("scenario", type=Path, help="scenario TOML file (the robot's start and model)")
    p.add_argument("--id", required=True, help="the agent whose robot it stands in for")
    p.add_argument(
        "--pace",
        type=float,
        default=1.0,
        metavar="X",
        help="its clock runs X times as fast as the wall clock (default 1: real time)",
    )
    p.add_argument(
        "--cmd-timeout",
        type=float,
        default=0.5,
        metavar="S",
        help="with no Twist for S s of its clock it stops, as a base's command watchdog "
        "does (default 0.5; inf: hold the last Twist)",
    )
    ros2_args(p, standin=True)


def cmd_standin(args: argparse.Namespace) -> int:
    """``mascot ros2-standin SCENARIO --id I``: a ROS 2 robot base on rmw_zenoh until
    SIGINT/SIGTERM.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..field.ros2.port import domain_from_env
    from ..field.ros2.standin import StandIn, StandInOptions

    sc = load_scenario(args.scenario)
    agent = _agent(sc, str(args.id))
    rate = args.rate if args.rate is not None else 1.0 / sc.controller.dt
    opts = StandInOptions(
        rate=rate,
        domain=domain_from_env() if args.ros_domain is None else args.ros_domain,
        distro=args.ros_distro,
        namespace=args.ros_namespace,
        odom_topic=args.odom_topic,
        cmd_vel_topic=args.cmd_vel_topic,
        frame=_frame(args),
        endpoints=_endpoints(args.ros_endpoint, () if args.ros_listen else (ROUTER,)),
        listen=_endpoints(args.ros_listen, ()),
        pace=args.pace,
        cmd_timeout=args.cmd_timeout,
    )
    standin = StandIn(agent, opts)
    timestamped_logs()
    return standin.run(stop_on_signals())
