"""The wire of the ros2 port, checked against rmw_zenoh's rules and worked examples, and
against rosbags (an independent ROS 2 type system): data keys, liveliness tokens, the
attachment, RIHS01 type hashes, CDR, and the frame transform.

Where the rules come from (ros2/rmw_zenoh):

* data keys, ``TopicInfo`` in ``rmw_zenoh_cpp/src/detail/liveliness_utils.cpp``:
  ``<domain_id>/<fully qualified name, slashes at its ends stripped>/<type>/<type hash>``;
* liveliness tokens, ``Entity::Entity`` in the same file: ``@ros2_lv/<domain>/<zid>/<nid>/
  <id>/<NN|MP|MS|SS|SC>/<enclave>/<namespace>/<node>[/<topic>/<type>/<hash>/<qos>]``, every
  name mangled (``/`` -> ``%``; docs/design.md, "Namespaces": an empty namespace is ``%``),
  the QoS written by ``qos_to_keyexpr`` (a field equal to the default is left empty);
* the attachment, ``AttachmentData::serialize_to_zbytes`` in
  ``rmw_zenoh_cpp/src/detail/attachment_helpers.cpp``: ``int64`` sequence number, ``int64``
  source time stamp, the 16-byte GID as a sequence (its length, then the bytes), in Zenoh's
  serialization (little-endian integers, LEB128 lengths).

The worked examples are a capture of ``ros2 topic echo /chatter`` (and a talker publishing
``std_msgs/msg/String 'data: Hello World'``) on rmw_zenoh, Jazzy: the node and
subscription tokens of the ros2 CLI's node, the data key, and one sample's payload and
attachment bytes.
"""

from __future__ import annotations

import math
import struct

import pytest
import zenoh.ext as zext

from mascot.errors import MascotError
from mascot.field.ros2.attachment import Attachment, AttachmentError, gid_of
from mascot.field.ros2.frame import Frame, parse_frame
from mascot.field.ros2.messages import ODOMETRY, POSE_STAMPED, TWIST, Codec, MessageError
from mascot.field.ros2.names import (
    TYPE_HASH_NOT_SUPPORTED,
    NodeName,
    Ros2NameError,
    dds_type_name,
    endpoint_token,
    mangle,
    node_token,
    qualify,
    topic_key,
)

rosbags_typesys = pytest.importorskip("rosbags.typesys")

STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
CAPTURED_ZID = "22363ddafe5dc19901b95b42cce0393b"
CAPTURED_NODE = f"@ros2_lv/0/{CAPTURED_ZID}/0/0/NN/%/%/_ros2cli_1106"
CAPTURED_SUB = (
    f"@ros2_lv/0/{CAPTURED_ZID}/0/4/MS/%/%/_ros2cli_1106/%chatter/"
    f"std_msgs::msg::dds_::String_/{STRING_HASH}/::,5:,:,:,,"
)
CAPTURED_KEY = f"0/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}"
CAPTURED_PAYLOAD = bytes.fromhex("000100000c00000048656c6c6f20576f726c6400")
CAPTURED_ATTACHMENT = bytes.fromhex(
    "0400000000000000e3e2c2cf003e621810c63a35bee987062d540cb3f1641c0ef2"
)


@pytest.fixture(scope="module")
def jazzy():
    return rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)


# ------------------------------------------------------------------ keys and tokens


def test_the_captured_key_and_tokens_are_rebuilt_by_the_rules():
    assert topic_key(0, "/chatter", "std_msgs/msg/String", STRING_HASH) == CAPTURED_KEY
    node = NodeName(0, CAPTURED_ZID, "/", "_ros2cli_1106")
    assert node_token(node) == CAPTURED_NODE
    sub = endpoint_token(
        node, 4, "MS", "/chatter", "std_msgs/msg/String", STRING_HASH, qos="::,5:,:,:,,"
    )
    assert sub == CAPTURED_SUB


def test_the_issue_example_key_of_a_namespaced_cmd_vel(jazzy):
    # docs/robots.md and the issue: 0/robot3/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_...
    fqn = qualify("/robot3", "cmd_vel")
    assert fqn == "/robot3/cmd_vel"
    key = topic_key(0, fqn, TWIST, jazzy.hash_rihs01(TWIST))
    assert key == f"0/robot3/cmd_vel/geometry_msgs::msg::dds_::Twist_/{jazzy.hash_rihs01(TWIST)}"
    assert topic_key(7, fqn, TWIST, TYPE_HASH_NOT_SUPPORTED) == (
        "7/robot3/cmd_vel/geometry_msgs::msg::dds_::Twist_/TypeHashNotSupported"
    )


def test_tokens_of_a_namespaced_node_mangle_every_name():
    node = NodeName(3, "abc123", "/robot3", "mascot")
    assert node_token(node) == "@ros2_lv/3/abc123/0/0/NN/%/%robot3/mascot"
    pub = endpoint_token(node, 1, "MP", "/robot3/cmd_vel", TWIST, "RIHS01_x")
    assert pub == (
        "@ros2_lv/3/abc123/0/1/MP/%/%robot3/mascot/%robot3%cmd_vel/"
        "geometry_msgs::msg::dds_::Twist_/RIHS01_x/::,10:,:,:,,"
    )
    # a token splits into the 13 parts rmw_zenoh's Entity::make expects, none empty
    parts = pub.split("/")
    assert len(parts) == 13 and all(parts)
    assert parts[5] == "MP" and parts[-1] == "::,10:,:,:,,"
    with pytest.raises(ValueError):
        endpoint_token(node, 1, "SS", "/x", TWIST, "h")


def test_mangling_dds_names_and_qualification():
    assert mangle("/") == "%" and mangle("") == "%"
    assert mangle("/robot3/cmd_vel") == "%robot3%cmd_vel"
    assert dds_type_name("nav_msgs/msg/Odometry") == "nav_msgs::msg::dds_::Odometry_"
    assert qualify("/", "odom") == "/odom"
    assert qualify("/robot3", "/vicon/robot3") == "/vicon/robot3"
    assert qualify("/lab/robot3", "odom") == "/lab/robot3/odom"
    for bad in ("", "3robot", "a b", "odom//x"):
        with pytest.raises(Ros2NameError):
            qualify("/robot3", bad)
    with pytest.raises(Ros2NameError):
        qualify("/9lives", "odom")


# ------------------------------------------------------------------ type hashes and CDR


@pytest.mark.parametrize("msgtype", [TWIST, ODOMETRY, POSE_STAMPED])
@pytest.mark.parametrize("distro", ["jazzy", "kilted"])
def test_type_hashes_are_rosbags_rihs01(msgtype, distro):
    store = rosbags_typesys.get_typestore(getattr(rosbags_typesys.Stores, f"ROS2_{distro.upper()}"))
    h = Codec(distro).type_hash(msgtype)
    assert h == store.hash_rihs01(msgtype)
    assert h.startswith("RIHS01_") and len(h) == len("RIHS01_") + 64


def test_humble_keys_carry_no_type_hash():
    assert Codec("humble").type_hash(TWIST) == TYPE_HASH_NOT_SUPPORTED


def test_the_captured_string_hash_and_payload(jazzy):
    # the type hash in the captured key is rosbags' RIHS01 of std_msgs/msg/String, and the
    # captured payload is its CDR (little-endian encapsulation 00 01 00 00)
    assert jazzy.hash_rihs01("std_msgs/msg/String") == STRING_HASH
    assert jazzy.deserialize_cdr(CAPTURED_PAYLOAD, "std_msgs/msg/String").data == "Hello World"


def test_a_twist_decodes_with_rosbags_own_deserializer(jazzy):
    data = Codec("jazzy").twist(0.25, -0.1, 1.5)
    assert data[:4] == b"\x00\x01\x00\x00"
    msg = jazzy.deserialize_cdr(data, TWIST)
    assert (msg.linear.x, msg.linear.y, msg.linear.z) == (0.25, -0.1, 0.0)
    assert (msg.angular.x, msg.angular.y, msg.angular.z) == (0.0, 0.0, 1.5)


def test_odometry_round_trip_heading_from_the_quaternion(jazzy):
    c = Codec("jazzy")
    data = c.odometry(1_700_000_000_123_456_789, (1.0, 2.0, 2.5), (0.3, 0.0, -0.7))
    msg = jazzy.deserialize_cdr(data, ODOMETRY)
    assert msg.header.stamp.sec == 1_700_000_000 and msg.header.stamp.nanosec == 123_456_789
    assert msg.header.frame_id == "odom" and msg.child_frame_id == "base_link"
    got = c.read_odometry(data)
    assert (got.x, got.y) == (1.0, 2.0) and got.yaw == pytest.approx(2.5)
    assert got.twist == (0.3, 0.0, -0.7) and got.stamp_ns == 1_700_000_000_123_456_789
    ps = c.read_pose_stamped(c.pose_stamped(5, (0.5, -0.5, -3.0), "world"))
    assert ps.yaw == pytest.approx(-3.0) and ps.stamp_ns == 5


@pytest.mark.parametrize(
    "payload",
    [b"", b"\x00\x01\x00\x00abc", b"\xff" * 7, bytes(400), CAPTURED_PAYLOAD],
)
def test_malformed_cdr_is_a_message_error(payload):
    with pytest.raises(MessageError):
        Codec("jazzy").read_odometry(payload)


def test_non_finite_or_non_unit_poses_are_message_errors():
    c = Codec("jazzy")
    with pytest.raises(MessageError):
        c.read_odometry(c.odometry(0, (math.nan, 0.0, 0.0), (0.0, 0.0, 0.0)))
    with pytest.raises(MessageError):
        c.read_twist(c.twist(math.inf, 0.0, 0.0))
    t = c.store.types
    q = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=2.0)
    p = t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0), orientation=q
    )
    hdr = t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="w"
    )
    bad = bytes(c.store.serialize_cdr(t[POSE_STAMPED](header=hdr, pose=p), POSE_STAMPED))
    with pytest.raises(MessageError, match="unit quaternion"):
        c.read_pose_stamped(bad)


# ------------------------------------------------------------------ the attachment


def test_the_captured_attachment_reads():
    a = Attachment.from_bytes(CAPTURED_ATTACHMENT)
    assert a.seq == 4
    assert a.stamp_ns == struct.unpack("<q", bytes.fromhex("e3e2c2cf003e6218"))[0]
    assert a.gid == CAPTURED_ATTACHMENT[17:] and len(a.gid) == 16
    assert a.to_bytes() == CAPTURED_ATTACHMENT


def test_the_attachment_is_zenoh_serialization_of_int64_int64_and_16_bytes():
    gid = gid_of("@ros2_lv/0/z/0/1/MP/%/%robot1/mascot/%robot1%cmd_vel/T/H/::,10:,:,:,,")
    a = Attachment(17, 1_735_000_000_000_000_000, gid)
    zb = zext.z_serialize((zext.Int64(17), zext.Int64(1_735_000_000_000_000_000), gid))
    assert a.to_bytes() == zb.to_bytes()
    assert len(a.to_bytes()) == 33
    seq, stamp, g = zext.z_deserialize(tuple[zext.Int64, zext.Int64, bytes], zb)
    assert (int(seq), int(stamp), g) == (17, a.stamp_ns, gid)


def test_bad_attachments_and_gids():
    with pytest.raises(AttachmentError):
        Attachment.from_bytes(CAPTURED_ATTACHMENT[:-1])
    with pytest.raises(AttachmentError):
        Attachment.from_bytes(CAPTURED_ATTACHMENT[:16] + b"\x0f" + CAPTURED_ATTACHMENT[17:])
    with pytest.raises(AttachmentError):
        Attachment(1, 2, b"short").to_bytes()
    assert gid_of("a") == gid_of("a") != gid_of("b")


# ------------------------------------------------------------------ the frame


def test_the_frame_maps_the_robot_frame_into_the_workspace():
    f = Frame(1.0, 2.0, math.pi / 2)
    x, y, yaw = f.to_workspace(1.0, 0.0, 0.25)
    assert (x, y) == pytest.approx((1.0, 3.0)) and yaw == pytest.approx(math.pi / 2 + 0.25)
    assert f.from_workspace(x, y, yaw) == pytest.approx((1.0, 0.0, 0.25))
    assert parse_frame("0.3,0.5,3.14") == Frame(0.3, 0.5, 3.14)
    for bad in ("1,2", "a,b,c", "1,2,nan", ""):
        with pytest.raises(MascotError, match="X,Y,YAW"):
            parse_frame(bad)
