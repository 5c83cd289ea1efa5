"""mascot export: a run as a ROS 2 bag in MCAP, read back with an independent reader.

The judge is ``rosbags`` (its own MCAP reader and CDR deserialiser) with the standard
ROS 2 Humble and Jazzy type stores, not the definitions this package writes; expectations
are computed from the run files with the csv and json modules.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from mascot.errors import RunDirError, ScenarioError
from mascot.export import export_mcap, quaternion_from_yaw, topic_name
from mascot.export.msgdefs import MSGDEFS

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag2 import Reader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from .synthetic_run import build_synthetic_run  # noqa: E402

HUMBLE = get_typestore(Stores.ROS2_HUMBLE)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, case_study):
    d = tmp_path_factory.mktemp("run")
    build_synthetic_run(d, case_study.resolved())
    return d


@pytest.fixture(scope="module")
def bag(run_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("bag") / "run.mcap"
    assert export_mcap(run_dir, out) == out
    return out


def _read(path: Path):
    """``topic -> [(log time ns, message)]`` and ``topic -> type`` through rosbags."""
    msgs: dict[str, list] = {}
    types = {}
    with Reader(path) as reader:
        for conn in reader.connections:
            types[conn.topic] = conn.msgtype
        last = -1
        for conn, t, raw in reader.messages():
            assert t >= last  # time order
            last = t
            msgs.setdefault(conn.topic, []).append((t, HUMBLE.deserialize_cdr(raw, conn.msgtype)))
    return msgs, types


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_topics_and_counts_match_the_run_files(run_dir, bag):
    msgs, types = _read(bag)
    traj = _csv(run_dir / "trajectory.csv")
    form = _csv(run_dir / "formation.csv")
    lines = (run_dir / "events.jsonl").read_text().splitlines()
    events = [json.loads(ln) for ln in lines]
    agents = list(dict.fromkeys(r["agent"] for r in traj))
    requests = list(dict.fromkeys(r["request"] for r in form))
    plans = Counter(e["agent"] for e in events if e["type"] in ("plan_initial", "plan_changed"))

    expected = {"/regions": ("visualization_msgs/msg/MarkerArray", 1)}
    expected["/events"] = ("std_msgs/msg/String", len(lines))
    for a in agents:
        expected[f"/agent_{a}/pose"] = (
            "geometry_msgs/msg/PoseStamped",
            sum(r["agent"] == a for r in traj),
        )
        expected[f"/agent_{a}/plan"] = ("nav_msgs/msg/Path", plans[a])
    for q in requests:
        n = sum(r["request"] == q for r in form)
        expected[f"/formation/{q}/mu"] = ("std_msgs/msg/Float64", n)
        expected[f"/formation/{q}/rho"] = ("std_msgs/msg/Float64", n)
        expected[f"/formation/{q}/h"] = ("std_msgs/msg/Bool", n)
    assert {t: (types[t], len(m)) for t, m in msgs.items()} == expected
    assert set(types) == set(expected)


def test_poses_equal_trajectory_csv(run_dir, bag):
    msgs, _ = _read(bag)
    traj = _csv(run_dir / "trajectory.csv")
    for a in dict.fromkeys(r["agent"] for r in traj):
        rows = [r for r in traj if r["agent"] == a]
        poses = msgs[f"/agent_{a}/pose"]
        for k in range(0, len(rows), 37):  # a sample, ends included below
            _check_pose(rows[k], *poses[k])
        _check_pose(rows[-1], *poses[-1])


def _check_pose(row, t_ns, msg):
    ns = round(float(row["t"]) * 1e9)
    assert t_ns == ns
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(ns, 1_000_000_000)
    assert msg.header.frame_id == "map"
    p, q = msg.pose.position, msg.pose.orientation
    assert (p.x, p.y, p.z) == (float(row["x"]), float(row["y"]), 0.0)
    assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 1.0)  # no theta column: identity


def test_events_formation_errors_plans_and_regions(run_dir, bag, case_study):
    msgs, _ = _read(bag)
    lines = (run_dir / "events.jsonl").read_text().splitlines()
    assert [m.data for _, m in msgs["/events"]] == lines
    assert [t for t, _ in msgs["/events"]] == [round(json.loads(ln)["t"] * 1e9) for ln in lines]

    form = [r for r in _csv(run_dir / "formation.csv") if r["request"] == "F24"]
    assert [m.data for _, m in msgs["/formation/F24/mu"]] == [float(r["mu"]) for r in form]
    assert [m.data for _, m in msgs["/formation/F24/rho"]] == [float(r["rho"]) for r in form]
    assert [m.data for _, m in msgs["/formation/F24/h"]] == [r["h"] == "true" for r in form]

    scenario = case_study.resolved()
    centre = {r["name"]: tuple(r["center"]) for r in scenario["regions"]}
    first = next(json.loads(ln) for ln in lines if '"plan_initial"' in ln)
    t, path = msgs[f"/agent_{first['agent']}/plan"][0]
    names = first["plan"]["prefix"] + first["plan"]["suffix"]
    assert [(p.pose.position.x, p.pose.position.y) for p in path.poses] == [
        centre[n] for n in names
    ]
    assert path.header.frame_id == "map" and t == round(first["t"] * 1e9)

    ((_, arr),) = msgs["/regions"]
    by_ns = Counter(m.ns for m in arr.markers)
    assert by_ns == {"workspace": 1, "regions": 7, "region_labels": 7}
    cyl = {m.id: m for m in arr.markers if m.ns == "regions"}
    for k, r in enumerate(scenario["regions"]):
        m = cyl[k]
        assert m.type == 3 and m.header.frame_id == "map"
        assert (m.pose.position.x, m.pose.position.y) == tuple(r["center"])
        assert m.scale.x == m.scale.y == pytest.approx(2 * r["radius"])
    texts = {m.text for m in arr.markers if m.ns == "region_labels"}
    assert texts == set(centre)
    ring = next(m for m in arr.markers if m.ns == "workspace")
    ws = scenario["workspace"]
    radii = [math.hypot(p.x - ws["center"][0], p.y - ws["center"][1]) for p in ring.points]
    assert radii == pytest.approx([ws["radius"]] * len(radii))


def test_heading_from_a_theta_column(run_dir, tmp_path):
    d = tmp_path / "run"
    shutil.copytree(run_dir, d)
    rows = _csv(d / "trajectory.csv")
    with open(d / "trajectory.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        columns = [c for c in rows[0] if c != "theta"]  # trajectory.csv's theta: replaced
        w.writerow([*columns, "theta"])
        for k, r in enumerate(rows):
            w.writerow([*(r[c] for c in columns), f"{(k % 13) * 0.5 - 3:.6f}"])
    msgs, _ = _read(export_mcap(d, tmp_path / "theta.mcap"))
    poses = [m for a in ("1", "2", "3", "4") for _, m in msgs[f"/agent_{a}/pose"]]
    by_agent = {a: [k for k, r in enumerate(rows) if r["agent"] == a] for a in "1234"}
    for a in "1234":
        for j in (0, 5, 100):
            k = by_agent[a][j]
            q = msgs[f"/agent_{a}/pose"][j][1].pose.orientation
            theta = (k % 13) * 0.5 - 3
            assert math.atan2(2 * q.w * q.z, 1 - 2 * q.z * q.z) == pytest.approx(theta)
            assert q.x == q.y == 0.0 and q.z**2 + q.w**2 == pytest.approx(1.0)
    assert len(poses) == len(rows)


def test_quaternion_and_topic_names():
    q = quaternion_from_yaw(math.pi / 2)
    assert (q["z"], q["w"]) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)))
    assert topic_name("agent_1", "pose") == "/agent_1/pose"
    assert topic_name("formation", "F-2.b", "mu") == "/formation/F_2_b/mu"
    assert topic_name("7up") == "/_7up"


@pytest.mark.parametrize("store", [Stores.ROS2_HUMBLE, Stores.ROS2_JAZZY])
def test_message_definitions_are_the_standard_ones(store):
    """Field names and types of every written type equal the distribution's (rosbags')."""
    ts = get_typestore(store)
    for datatype, text in MSGDEFS.items():
        sections = [s.strip() for s in text.split("=" * 80)]
        mine = {datatype: sections[0]}
        for s in sections[1:]:
            head, _, body = s.partition("\n")
            pkg, name = head.removeprefix("MSG: ").split("/")
            mine[f"{pkg}/msg/{name}"] = body
        for typ, body in mine.items():
            fields = [ln.split() for ln in body.splitlines() if ln and "=" not in ln]
            theirs = ts.generate_msgdef(typ, ros_version=2)[0].split("=" * 80)[0]
            want = [ln.split() for ln in theirs.splitlines() if ln and "=" not in ln]
            assert fields == want, typ


def test_no_temporary_file_is_left_and_a_rewrite_replaces(run_dir, tmp_path):
    out = tmp_path / "a.mcap"
    export_mcap(run_dir, out)
    size = out.stat().st_size
    export_mcap(run_dir, out)
    assert out.stat().st_size == size
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mcap"]


def test_bad_input_gives_one_line(run_dir, tmp_path):
    with pytest.raises(
        ScenarioError, match=r"^--mcap: .*a\.bag: the file name must end in \.mcap$"
    ):
        export_mcap(run_dir, tmp_path / "a.bag")
    with pytest.raises(RunDirError, match=r"missing: no such directory$"):
        export_mcap(tmp_path / "missing", tmp_path / "a.mcap")
    assert not list(tmp_path.iterdir())


def test_cli_export(run_dir, tmp_path):
    out = tmp_path / "cli.mcap"
    cmd = [sys.executable, "-m", "mascot.cli", "export", str(run_dir), "--mcap", str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == str(out) and out.stat().st_size > 10_000
    bad = subprocess.run(
        [*cmd[:4], str(tmp_path / "nope"), "--mcap", str(out)], capture_output=True, text=True
    )
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr
