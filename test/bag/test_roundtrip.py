"""Bags written by tf_bag read back identically with rosbags AnyReader and with mcap + mcap_ros2."""

from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64MultiArray, String

from tf_bag import BagError, QosProfile, Writer
from tf_bag.qos import Durability, Reliability, parse_qos_profiles
from tf_bag.reader import Reader

LATCHED = QosProfile(depth=1, durability=Durability.TRANSIENT_LOCAL)
BEST_EFFORT = QosProfile(depth=5, reliability=Reliability.BEST_EFFORT)


def _pose(i: int) -> PoseStamped:
    p = PoseStamped()
    p.header.stamp.sec, p.header.stamp.nanosec = 100 + i, 7 * i
    p.header.frame_id = f"frame{i}"
    p.pose.position.x, p.pose.position.y, p.pose.position.z = 1.5 * i, -2.0 * i, 1e3 + i
    p.pose.orientation.w = 1.0
    return p


def _array(i: int) -> Float64MultiArray:
    return Float64MultiArray(data=[i * 0.1, -i * 1e-9, float(i) ** 2])


@pytest.fixture
def written(tmp_path: Path) -> Path:
    bag = tmp_path / "flight"
    with Writer(bag, chunk_size=4096, custom_data={"scenario": "case1"}) as w:
        w.add_topic("/reference", "std_msgs/msg/String", [LATCHED])
        w.add_topic("/pose", "geometry_msgs/msg/PoseStamped", [BEST_EFFORT])
        w.add_topic("/array", "std_msgs/msg/Float64MultiArray")
        w.write("/reference", String(data="latched table"), 1_000)
        for i in range(300):
            t = 2_000 + i * 10_000_000
            w.write("/pose", _pose(i), t, t - 5)
            # Already-serialised CDR is accepted as is (the recorder's path).
            w.write("/array", serialize_message(_array(i)), t + 1)
    return bag


def _expected():
    out = [("/reference", 1_000, "latched table")]
    for i in range(300):
        t = 2_000 + i * 10_000_000
        out.append(("/pose", t, _pose(i)))
        out.append(("/array", t + 1, _array(i)))
    return sorted(out, key=lambda x: x[1])


def _fields(topic: str, msg) -> tuple:
    if topic == "/reference":
        return (msg.data,)
    if topic == "/pose":
        p = msg.pose.position
        return (
            msg.header.stamp.sec,
            msg.header.stamp.nanosec,
            msg.header.frame_id,
            p.x,
            p.y,
            p.z,
            msg.pose.orientation.w,
        )
    return tuple(float(v) for v in msg.data)


def _expected_fields():
    return [(topic, t, _fields(topic, m) if topic != "/reference" else (m,)) for topic, t, m in _expected()]


def test_rosbags_anyreader_reads_same_messages(written: Path):
    with AnyReader([written]) as reader:
        got = [
            (c.topic, t, _fields(c.topic, reader.deserialize(raw, c.msgtype)))
            for c, t, raw in reader.messages()
        ]
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert got == _expected_fields()
    assert qos["/reference"][0].durability.name == "TRANSIENT_LOCAL"
    assert qos["/pose"][0].reliability.name == "BEST_EFFORT"


def test_mcap_ros2_decoder_reads_same_messages(written: Path):
    with (written / "flight_0.mcap").open("rb") as fh:
        decoded = list(make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    got = [(ch.topic, m.log_time, _fields(ch.topic, obj)) for _, ch, m, obj in decoded]
    assert sorted(got, key=lambda x: x[1]) == _expected_fields()
    publish = {m.log_time: m.publish_time for _, ch, m, _ in decoded if ch.topic == "/pose"}
    assert len(publish) == 300 and all(p == t - 5 for t, p in publish.items())


def test_own_reader_matches(written: Path):
    with Reader(written) as reader:
        got = [(m.topic, m.log_time_ns, _fields(m.topic, m.message)) for m in reader.decoded()]
        assert reader.message_count == 601
        assert reader.start_time_ns == 1_000
        assert reader.end_time_ns == 2_000 + 299 * 10_000_000 + 1
    assert got == _expected_fields()


def test_mcap_layout_is_rosbag2s(written: Path):
    with (written / "flight_0.mcap").open("rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    schemas = {s.name: s for s in summary.schemas.values()}
    assert {s.encoding for s in schemas.values()} == {"ros2msg"}
    pose_def = schemas["geometry_msgs/msg/PoseStamped"].data.decode()
    for dep in (
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
    ):
        assert "=" * 80 + f"\nMSG: {dep}\n" in pose_def
    channels = {c.topic: c for c in summary.channels.values()}
    assert {c.message_encoding for c in channels.values()} == {"cdr"}
    assert "durability: transient_local" in channels["/reference"].metadata["offered_qos_profiles"]
    assert channels["/pose"].metadata["topic_type_hash"].startswith("RIHS01_")
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert len(summary.chunk_indexes) > 1
    stored = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    assert stored["version"] == 9 and stored["message_count"] == 601


def test_metadata_yaml_matches_counts(written: Path):
    doc = yaml.safe_load((written / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert doc["version"] == 9
    assert doc["storage_identifier"] == "mcap"
    assert doc["ros_distro"] == "jazzy"
    assert doc["relative_file_paths"] == ["flight_0.mcap"]
    assert doc["message_count"] == 601
    assert doc["starting_time"]["nanoseconds_since_epoch"] == 1_000
    assert doc["duration"]["nanoseconds"] == 2_000 + 299 * 10_000_000 + 1 - 1_000
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in doc["topics_with_message_count"]}
    assert counts == {"/reference": 1, "/pose": 300, "/array": 300}
    ref = next(t for t in doc["topics_with_message_count"] if t["topic_metadata"]["name"] == "/reference")
    assert parse_qos_profiles(ref["topic_metadata"]["offered_qos_profiles"], "x") == [LATCHED]
    assert doc["custom_data"] == {"scenario": "case1"}
    assert doc["files"][0]["message_count"] == 601


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (lambda w: w.write("/x", b"", 0), "not open"),
        (lambda w: w.add_topic("/x", "std_msgs/msg/String"), "not open"),
    ],
)
def test_writer_guards_use_before_open(tmp_path: Path, action, match):
    with pytest.raises(BagError, match=match):
        action(Writer(tmp_path / "b"))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"chunk_size": 0}, "chunk_size"),
        ({"flush_interval_ns": -1}, "flush_interval_ns"),
        ({"compression": "bz2"}, "compression"),
    ],
)
def test_writer_validates_arguments(tmp_path: Path, kwargs, match):
    with pytest.raises(BagError, match=match):
        Writer(tmp_path / "b", **kwargs)


def test_writer_refuses_to_overwrite(written: Path):
    with pytest.raises(BagError, match="refusing to overwrite"):
        Writer(written)


def test_writer_rejects_bad_input(tmp_path: Path):
    with Writer(tmp_path / "b") as w:
        w.add_topic("/s", "std_msgs/msg/String")
        with pytest.raises(BagError, match="not added"):
            w.write("/other", b"", 0)
        with pytest.raises(BagError, match="PoseStamped, topic has std_msgs/msg/String"):
            w.write("/s", PoseStamped(), 0)
        with pytest.raises(BagError, match="log_time_ns"):
            w.write("/s", String(), -1)
        with pytest.raises(BagError, match="already added with type"):
            w.add_topic("/s", "std_msgs/msg/Float64")
        with pytest.raises(BagError, match="no definition nosuch_msgs/msg/Thing.msg"):
            w.add_topic("/t", "nosuch_msgs/msg/Thing")
        with pytest.raises(BagError, match="not of the form"):
            w.add_topic("/t", "not a type")
