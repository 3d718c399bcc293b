"""tf_bag's metadata and QoS against rosbags' own parse, for rosbag2's fixtures and for the bags we write.

rosbags' rosbag2 reader (``rosbags.rosbag2.Reader``) is the independent parse of ``metadata.yaml``
(counts, times, topics, QoS, type hashes); ``rosbags.rosbag2.metadata.parse_qos`` that of the QoS string
in each MCAP channel. tf_bag normalises the Foxy-era infinities (``{2147483647, 4294967295}``) to rmw's
``{9223372036, 854775807}`` where rosbags keeps them as stored; that is the one difference allowed.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from rosbags.interfaces import QosTime
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import String

from tf_bag import QosProfile, Writer
from tf_bag.msgdef import type_description_hash
from tf_bag.qos import INFINITE, Durability, History, Liveliness, Reliability, qos_to_yaml_string
from tf_bag.reader import Reader

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "bags" / "case1_50hz" / "bag"
# The MCAP bag directories among the fixtures that rosbags' reader opens (it refuses wrong_format's
# serialization format; tf-bag refuses the sqlite3 one).
FIXTURE_DIRS = ("talker", "test_bag_for_seek", "service_events")
FOXY_INFINITIES = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}


def _normalised(profiles) -> list[tuple]:
    """rosbags' profiles with the Foxy-era infinities as tf_bag stores them."""

    def time(t: QosTime) -> QosTime:
        return INFINITE if (t.sec, t.nsec) in FOXY_INFINITIES else t

    return [
        tuple(
            p._replace(
                deadline=time(p.deadline),
                lifespan=time(p.lifespan),
                liveliness_lease_duration=time(p.liveliness_lease_duration),
            )
        )
        for p in profiles
    ]


def _assert_same_as_rosbags(bag: Path) -> None:
    """metadata.yaml as rosbags' reader parses it, and each channel's QoS string as rosbags parses it."""
    with RosbagsReader(bag) as theirs, Reader(bag) as ours:
        meta = ours.metadata
        assert meta is not None
        # rosbags counts the duration inclusive of the last nanosecond.
        assert (meta.message_count, meta.starting_time_ns, meta.duration_ns + 1) == (
            theirs.message_count,
            theirs.start_time,
            theirs.duration,
        )
        assert meta.ros_distro == (theirs.storage.metadata.ros_distro or "")
        assert meta.custom_data == (theirs.storage.metadata.custom or {})
        assert [t.name for t in meta.topics] == [c.topic for c in theirs.connections]
        for t, c in zip(meta.topics, theirs.connections, strict=True):
            assert (t.type, t.message_count, t.serialization_format) == (
                c.msgtype,
                c.msgcount,
                c.ext.serialization_format,
            ), t.name
            assert t.type_description_hash == c.digest, t.name
            got = [tuple(p) for p in t.offered_qos_profiles]
            assert got == _normalised(c.ext.offered_qos_profiles), t.name
    for mcap_file in sorted(bag.glob("*.mcap")):
        _assert_channels_same_as_rosbags(mcap_file)


def _assert_channels_same_as_rosbags(mcap_file: Path) -> None:
    with mcap_file.open("rb") as fh:
        channels = make_reader(fh).get_summary().channels
    with Reader(mcap_file) as ours:
        topics = ours.topics
    assert channels
    for ch in channels.values():
        got = [tuple(p) for p in topics[ch.topic].offered_qos_profiles]
        assert got == _normalised(parse_qos(ch.metadata.get("offered_qos_profiles", ""))), ch.topic


@pytest.mark.parametrize("name", FIXTURE_DIRS)
def test_rosbag2_fixtures_parse_as_rosbags_parses_them(fixtures_dir, name):
    _assert_same_as_rosbags(fixtures_dir / name)


@pytest.mark.parametrize("name", ["only_topics.mcap", "wrong_format/wrong_rmw_test_0.mcap"])
def test_fixture_channels_parse_as_rosbags_parses_them(fixtures_dir, name):
    """The bare .mcap, and the bag whose format rosbags' reader refuses (its channels still parse)."""
    _assert_channels_same_as_rosbags(fixtures_dir / name)


def _keys(text: str) -> list[str]:
    return re.findall(r"^[- ]*([a-z_]+):", text, flags=re.MULTILINE)


def test_channel_qos_string_keeps_rosbag2s_key_order(fixtures_dir):
    """The yaml-cpp layout tf_bag writes lists the keys in the order rosbag2 itself writes them."""
    with (fixtures_dir / "service_events" / "bag_with_topics_and_service_events.mcap").open("rb") as fh:
        channel = next(iter(make_reader(fh).get_summary().channels.values()))
    theirs = channel.metadata["offered_qos_profiles"]
    ours = qos_to_yaml_string([QosProfile._make(p) for p in parse_qos(theirs)])
    assert _keys(ours) == _keys(theirs)
    assert [tuple(p) for p in parse_qos(ours)] == [tuple(p) for p in parse_qos(theirs)]


@pytest.fixture
def written(tmp_path: Path) -> Path:
    """A bag with every kind of QoS we record (latched, best effort, several publishers, none)."""
    from rcl_interfaces.srv import GetParameters

    bag = tmp_path / "parity"
    odd = QosProfile(
        history=History.KEEP_ALL,
        depth=0,
        reliability=Reliability.BEST_EFFORT,
        durability=Durability.VOLATILE,
        deadline=QosTime(1, 500),
        lifespan=QosTime(0, 250_000_000),
        liveliness=Liveliness.MANUAL_BY_TOPIC,
        liveliness_lease_duration=QosTime(3, 0),
        avoid_ros_namespace_conventions=True,
    )
    with Writer(bag, custom_data={"scenario": "case1"}) as w:
        latched = QosProfile(depth=1, durability=Durability.TRANSIENT_LOCAL)
        w.add_topic("/latched", "std_msgs/msg/String", [latched])
        w.add_topic("/two", "std_msgs/msg/String", [QosProfile(), odd])
        w.add_topic("/none", "std_msgs/msg/String")
        w.add_topic("/probe/_service_event", "rcl_interfaces/srv/GetParameters_Event")
        w.write("/latched", String(data="a"), 1_000)
        for i in range(20):
            w.write("/two", serialize_message(String(data=str(i))), 2_000 + i)
        w.write("/probe/_service_event", GetParameters.Event(), 5_000)
    return bag


def test_bags_we_write_parse_as_rosbags_parses_them(written):
    _assert_same_as_rosbags(written)


def test_the_shipped_sample_bag_parses_as_rosbags_parses_it():
    assert SAMPLE.is_dir(), "bags/case1_50hz is missing"
    _assert_same_as_rosbags(SAMPLE)


@pytest.mark.parametrize(
    "msgtype",
    [
        "nav_msgs/msg/Odometry",
        "sensor_msgs/msg/JointState",
        "diagnostic_msgs/msg/DiagnosticArray",
        "rosgraph_msgs/msg/Clock",
        "std_msgs/msg/String",
        "std_msgs/msg/Float64MultiArray",
        "geometry_msgs/msg/PoseStamped",
        "rcl_interfaces/msg/Log",
    ],
)
def test_type_hash_from_rosidl_equals_rosbags_hash(msgtype):
    """The RIHS01 hash tf_bag reads from rosidl's .json is the one rosbags computes from the type."""
    assert type_description_hash(msgtype) == get_typestore(Stores.ROS2_JAZZY).hash_rihs01(msgtype)
