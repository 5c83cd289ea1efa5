"""The ros2 port end to end with real processes: ``mascot field --port ros2`` runs the case
study and its unicycle version against one ROS 2 robot stand-in per robot (``mascot
ros2-standin``), every robot driving its stand-in through rmw_zenoh's wire: every request
finishes, ``mascot verify`` finds no violation (the funnels hold), and a stand-in alone
behaves like a ROS 2 robot (tokens, keyed odometry with rmw_zenoh's attachment, a base
that moves by the Twists it hears and stops on a zero one).

The pace is 0.2 (a fifth of real time): four robots and four stand-ins per case study
share this machine's two cores with whatever else runs (the two case studies run at the
same time, beside the field case study and the other worker's tests, after the lockstep
tests: tests/conftest.py, ``AheadRuns``), and the case studies measure no real time.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import pytest
import zenoh

from mascot.field.ros2.attachment import Attachment
from mascot.field.ros2.messages import ODOMETRY, TWIST
from mascot.runtime.launch import free_endpoint

from .conftest import CASE_STUDY, ROS2_AHEAD, ROS2_SCENARIOS, start_ahead

pytestmark = pytest.mark.slow
rosbags_typesys = pytest.importorskip("rosbags.typesys")


@pytest.fixture(scope="module")
def ros2_runs(tmp_path_factory):
    """Both case studies against their stand-ins, side by side (the second started 8 s after the
    first's robots are ready), each paced (a fifth of real time, about a third of one
    core): started with the field case study by the first module fixture that reads one
    of them, after the lockstep tests (tests/conftest.py, ``AheadRuns``)."""
    start_ahead(tmp_path_factory, ROS2_AHEAD)
    return ROS2_AHEAD.wait(timeout=900)


@pytest.mark.parametrize("name", list(ROS2_SCENARIOS))
def test_the_case_study_runs_against_ros2_standins(name, ros2_runs):
    scenario = ROS2_SCENARIOS[name]
    out, returncode, text = ros2_runs[name]
    logs = "\n".join(f.read_text()[-3000:] for f in sorted((out / "logs").glob("*.log")))
    assert returncode == 0, text + logs
    from mascot.verify import verify_run

    report = verify_run(out)
    assert report.ok, report.format_text()
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["requests"]) == 6
    for r in summary["requests"]:
        assert r["sent_at"] is not None and r["confirmed_at"] is not None, r
        assert r["finished_at"] is not None, r
    # every robot drove its own stand-in (its log names it), and neither side rejected a
    # sample or had to hold its robot still
    for aid in "1234":
        robot = (out / "logs" / f"{aid}.log").read_text()
        standin = (out / "logs" / f"standin-{aid}.log").read_text()
        assert f"ros2-standin {scenario.resolve()}" in standin and f"--id {aid}" in standin
        assert "rejected" not in robot + standin and "holding still" not in robot
    assert all(not r["rejected_payloads"] for r in summary["runtime"]["robots"].values())
    # each robot states how far a new sample moved the poses its port carried (verify
    # allows a step that much beyond the cap): a stand-in takes up a Twist when it hears it
    robots = summary["runtime"]["robots"]
    assert all(isinstance(robots[a]["max_pose_correction_m"], float) for a in "1234"), robots


def test_a_standin_is_a_ros2_robot_on_the_wire(tmp_path):
    ep = free_endpoint()
    proc = subprocess.Popen(
        [sys.executable, "-m", "mascot", "-v", "ros2-standin", str(CASE_STUDY), "--id", "2",
         "--ros-listen", ep, "--rate", "50", "--cmd-timeout", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
    )  # fmt: skip
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([ep]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(conf)
    store = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)
    odom_key = f"0/robot2/odom/nav_msgs::msg::dds_::Odometry_/{store.hash_rihs01(ODOMETRY)}"
    cmd_key = f"0/robot2/cmd_vel/geometry_msgs::msg::dds_::Twist_/{store.hash_rihs01(TWIST)}"
    samples: list = []
    sub = session.declare_subscriber(
        odom_key,
        lambda s: samples.append((s.payload.to_bytes(), s.attachment.to_bytes())),
    )
    try:
        t0 = time.monotonic()
        while len(samples) < 10 and time.monotonic() - t0 < 30:
            time.sleep(0.05)
        assert len(samples) >= 10, "no odometry from the stand-in"
        tokens = [
            str(r.ok.key_expr)
            for r in session.liveliness().get("@ros2_lv/0/**", timeout=1.0)
            if r.ok is not None
        ]
        kinds = sorted(t.split("/")[5] for t in tokens if "/robot2/standin" in t.replace("%", "/"))
        assert kinds == ["MP", "MS", "NN"], tokens
        msg = store.deserialize_cdr(samples[-1][0], ODOMETRY)
        # its odometry frame lies at the agent's start: it reports (0, 0) until it moves
        assert (msg.pose.pose.position.x, msg.pose.pose.position.y) == (0.0, 0.0)
        seqs = [Attachment.from_bytes(a).seq for _, a in samples[:5]]
        assert seqs == list(range(seqs[0], seqs[0] + 5))
        # drive it: 0.5 m/s along x for a while, then a zero Twist holds it
        t = store.types
        vec = t["geometry_msgs/msg/Vector3"]

        def twist(vx: float) -> bytes:
            msg = t[TWIST](linear=vec(vx, 0.0, 0.0), angular=vec(0.0, 0.0, 0.0))
            return bytes(store.serialize_cdr(msg, TWIST))

        go, halt = twist(0.5), twist(0.0)
        session.put(cmd_key, go)
        time.sleep(0.4)
        session.put(cmd_key, halt)
        session.put(cmd_key, b"\x00\x01\x00\x00junk")  # counted, not a crash
        time.sleep(0.3)
        a = store.deserialize_cdr(samples[-1][0], ODOMETRY).pose.pose.position.x
        time.sleep(0.3)
        b = store.deserialize_cdr(samples[-1][0], ODOMETRY).pose.pose.position.x
        assert a == b and 0.1 < a < 0.35 and not math.isnan(a)
        # a driver that falls silent mid-motion: the base's command watchdog stops it one
        # command timeout (1 s of its clock) after the last Twist, where that Twist took it
        session.put(cmd_key, go)
        time.sleep(1.6)
        c = store.deserialize_cdr(samples[-1][0], ODOMETRY).pose.pose.position.x
        time.sleep(0.3)
        d = store.deserialize_cdr(samples[-1][0], ODOMETRY).pose.pose.position.x
        assert c == d == pytest.approx(b + 0.5 * 1.0, abs=1e-9), (b, c, d)
        assert proc.poll() is None
    finally:
        sub.undeclare()
        session.close()
        proc.terminate()
        text = proc.communicate(timeout=30)[0].decode()
    assert proc.returncode == 0, text
    assert "ROS 2 node /robot2/standin publishes /robot2/odom" in text
    assert "rejected a Twist" in text and "no Twist for 1 s: stopped (command timeout)" in text
    assert "3 commands heard, 1 rejected, 1 stops by the command timeout" in text


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_a_robot_stopped_by_a_signal_leaves_a_zero_twist(sig, tmp_path):
    import signal
    import threading

    ep = free_endpoint()
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", json.dumps([ep]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(conf)
    store = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)
    odom_key = f"0/robot1/odom/nav_msgs::msg::dds_::Odometry_/{store.hash_rihs01(ODOMETRY)}"
    cmd_key = f"0/robot1/cmd_vel/geometry_msgs::msg::dds_::Twist_/{store.hash_rihs01(TWIST)}"
    twists: list = []
    sub = session.declare_subscriber(
        cmd_key, lambda s: twists.append(store.deserialize_cdr(s.payload.to_bytes(), TWIST))
    )
    from mascot.field.ros2.messages import Codec

    codec = Codec("jazzy")
    done = threading.Event()

    def odometry() -> None:  # a robot that stays where it is, at 50 Hz
        while not done.is_set():
            session.put(odom_key, codec.odometry(time.time_ns(), (0.0, 0.0, 0.0), (0, 0, 0)))
            done.wait(0.02)

    feeder = threading.Thread(target=odometry, daemon=True)
    feeder.start()
    proc = subprocess.Popen(
        [sys.executable, "-m", "mascot", "robot", str(CASE_STUDY), "--id", "1",
         "--port", "ros2", "--ros-endpoint", ep, "--start-at", repr(time.time() + 2.0),
         "--horizon", "60", "--listen", free_endpoint()],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
    )  # fmt: skip
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60 and not any(tw.linear.x != 0.0 for tw in twists):
            time.sleep(0.05)
        assert any(tw.linear.x != 0.0 or tw.linear.y != 0.0 for tw in twists), "never moved"
        proc.send_signal(getattr(signal, sig))
        text = proc.communicate(timeout=30)[0].decode()
        time.sleep(0.2)
    finally:
        if proc.poll() is None:
            proc.kill()
        done.set()
        feeder.join()
        sub.undeclare()
        session.close()
    assert proc.returncode == 0, text
    last = twists[-1]
    assert (last.linear.x, last.linear.y, last.angular.z) == (0.0, 0.0, 0.0), text
