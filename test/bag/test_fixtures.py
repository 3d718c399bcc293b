"""The real rosbag2 bags (v4 directory, bare .mcap, v6 directory) open in info and in the reader."""

import warnings

import pytest

from tf_bag.cli import main
from tf_bag.qos import Durability
from tf_bag.reader import Reader


def test_talker_v4(fixtures_dir):
    with Reader(fixtures_dir / "talker") as reader:
        assert reader.metadata.version == 4
        topics = reader.topics
        assert topics["/topic"].type == "std_msgs/msg/String"
        assert topics["/topic"].message_count == 10
        assert topics["/rosout"].offered_qos_profiles[0].durability is Durability.TRANSIENT_LOCAL
        strings = [m.message.data for m in reader.decoded(["/topic"])]
        assert reader.duration_ns == 4_531_096_768
    assert strings == [f"Hello, world! {i}" for i in range(10)]


def test_bare_mcap_without_metadata(fixtures_dir):
    with Reader(fixtures_dir / "only_topics.mcap") as reader:
        assert reader.metadata is None
        assert reader.message_count == 7
        assert reader.topics["/parameter_events"].message_count == 7
        assert len(reader.topics["/parameter_events"].offered_qos_profiles) == 2
        events = list(reader.decoded())
    assert [e.topic for e in events] == ["/parameter_events"] * 7
    assert all(e.message.node for e in events)


def test_v6_unknown_type_skipped_with_warning_or_raw(fixtures_dir):
    with Reader(fixtures_dir / "test_bag_for_seek") as reader:
        assert reader.metadata.version == 6
        with pytest.warns(UserWarning, match="test_msgs/BasicTypes .* not installed"):
            assert list(reader.decoded()) == []
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            raw = list(reader.decoded(unknown="raw"))
    assert [m.log_time_ns for m in raw] == [1_000_000_000 + k * 100_000_000 for k in range(5)]
    assert all(isinstance(m.message, bytes) for m in raw)


@pytest.mark.parametrize(
    ("name", "expect"),
    [
        (
            "talker",
            [
                "Messages:          20",
                "Topic: /topic | Type: std_msgs/msg/String | Count: 10",
                "Metadata:          version 4",
            ],
        ),
        (
            "only_topics.mcap",
            [
                "Messages:          7",
                "none (read from the .mcap)",
                "rosbag2_interfaces/msg/WriteSplitEvent | Count: 0",
            ],
        ),
        (
            "test_bag_for_seek",
            [
                "Messages:          5",
                "Duration:          0.400000000s",
                "Type: test_msgs/BasicTypes | Count: 5",
            ],
        ),
    ],
)
def test_info_cli(fixtures_dir, capsys, name, expect):
    assert main(["info", str(fixtures_dir / name)]) == 0
    out = capsys.readouterr().out
    for line in expect:
        assert line in out


def test_info_cli_bad_path_is_one_line_error(tmp_path, capsys):
    assert main(["info", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert "tf-bag info: error:" in err and "no such bag" in err
