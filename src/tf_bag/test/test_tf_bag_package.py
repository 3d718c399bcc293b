"""tf_bag's own fast tests (run by ``colcon test``): a bag it writes reads back with rosbags and mcap."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rosbags.highlevel import AnyReader
from std_msgs.msg import String

from tf_bag import QosProfile, Writer
from tf_bag.info import format_info
from tf_bag.qos import Durability
from tf_bag.reader import Reader


def _odometry(i: int) -> Odometry:
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(i * 10_000_000, 1_000_000_000)
    m.header.frame_id = "terrain"
    m.pose.pose.position.x, m.pose.pose.position.z = 170.0 * i, 61.0 + i
    return m


def _write(bag: Path) -> None:
    with Writer(bag) as w:
        latched = QosProfile(depth=1, durability=Durability.TRANSIENT_LOCAL)
        w.add_topic("/tf/reference", "std_msgs/msg/String", [latched])
        w.add_topic("/tf/state", "nav_msgs/msg/Odometry")
        w.write("/tf/reference", String(data="table"), 1_000)
        for i in range(50):
            w.write("/tf/state", _odometry(i), 2_000 + i * 10_000_000)


def test_written_bag_reads_back_with_three_readers(tmp_path):
    bag = tmp_path / "bag"
    _write(bag)
    with Reader(bag) as reader:
        ours = [(m.topic, m.message.pose.pose.position.z) for m in reader.decoded(["/tf/state"])]
    assert ours == [("/tf/state", 61.0 + i) for i in range(50)]
    with AnyReader([bag]) as reader:
        theirs = [
            reader.deserialize(raw, c.msgtype).pose.pose.position.z
            for c, _t, raw in reader.messages()
            if c.topic == "/tf/state"
        ]
    assert theirs == [61.0 + i for i in range(50)]
    with open(next(bag.glob("*.mcap")), "rb") as f:
        decoded = [
            (c.topic, m)
            for _s, c, _r, m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
        ]
    assert decoded[0][1].data == "table" and len(decoded) == 51


def test_info_counts_the_messages(tmp_path):
    bag = tmp_path / "bag"
    _write(bag)
    text = format_info(bag)
    assert "Messages:          51" in text
    assert "Topic: /tf/state | Type: nav_msgs/msg/Odometry | Count: 50" in text
