"""tf-bag against rosbag2's own bags: service events, another serialization format, sqlite3 storage,
and playing into a subscriber that is not there yet.

rosbag2 (Jazzy) is the reference: ``ros2 bag info`` lists service-event topics as services with their
event count, apart from the topics' message count; ``ros2 bag play`` publishes them as topics of the
service's event type; it refuses a bag in a serialization format it has no converter for
("Could not find converter for format wrong_format", rosbag2_tests' play_end_to_end test).
"""

import contextlib
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tf_bag import BagError
from tf_bag.cli import main
from tf_bag.player import Player
from tf_bag.reader import Reader
from tf_bag.services import event_class, is_service_event_topic, service_name, service_type

pytestmark = pytest.mark.ros


def _spin(executor, until, timeout_s):
    deadline = time.monotonic() + timeout_s
    while not until() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    return until()


def _play_in_thread(player):
    result = {}

    def run():
        try:
            result["count"] = player.play()
        except BagError as exc:
            result["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread, result


# -- info --------------------------------------------------------------------------------------
def test_service_event_names_and_types_as_rosbag2():
    assert is_service_event_topic("/test_service1/_service_event", "test_msgs/srv/BasicTypes_Event")
    assert not is_service_event_topic("/test_service1/_service_event", "test_msgs/msg/BasicTypes")
    assert not is_service_event_topic("/test_topic1", "test_msgs/srv/BasicTypes_Event")
    assert not is_service_event_topic("/_service_event", "test_msgs/srv/BasicTypes_Event")
    assert service_name("/ns/add/_service_event") == "/ns/add"
    assert service_type("rcl_interfaces/srv/GetParameters_Event") == "rcl_interfaces/srv/GetParameters"
    from rcl_interfaces.srv import GetParameters

    assert event_class("rcl_interfaces/srv/GetParameters_Event") is GetParameters.Event


def test_info_lists_services_apart_from_topics(fixtures_dir, capsys):
    assert main(["info", str(fixtures_dir / "service_events")]) == 0
    out = capsys.readouterr().out
    # metadata.yaml counts 10 messages: 8 service events and 2 topic messages.
    assert "Messages:          2\n" in out
    assert "Topic information: 3 topics" in out
    assert "Topic: /test_service" not in out
    assert "Service:           2\n" in out
    assert (
        "  Service: /test_service1 | Type: test_msgs/srv/BasicTypes | Event Count: 4 | "
        "Serialization Format: cdr"
    ) in out
    assert (
        "  Service: /test_service2 | Type: test_msgs/srv/BasicTypes | Event Count: 4 | "
        "Serialization Format: cdr"
    ) in out


def test_info_of_a_bag_without_services_says_so(fixtures_dir, capsys):
    assert main(["info", str(fixtures_dir / "talker")]) == 0
    out = capsys.readouterr().out
    assert "Messages:          20\n" in out and "Service:           0\n" in out


def test_sqlite3_bag_is_refused_with_how_to_convert_it(fixtures_dir, tmp_path, capsys):
    bag = fixtures_dir / "sqlite3_cdr_test"
    for command in ("info", "play"):
        assert main([command, str(bag)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1
        assert "sqlite3" in err and "not read" in err and "rosbags-convert" in err
    # The advice works: rosbags-convert (in the venv) turns it into an MCAP bag that tf-bag reads.
    out = tmp_path / "converted"
    convert = str(Path(sys.executable).parent / "rosbags-convert")
    done = subprocess.run(
        [convert, "--src", str(bag), "--dst", str(out), "--dst-storage", "mcap"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    with Reader(out) as reader:
        assert {n: t.message_count for n, t in reader.topics.items()} == {"/array_topic": 4, "/test_topic": 3}


# -- play: serialization format ----------------------------------------------------------------
def test_wrong_serialization_format_is_refused_as_rosbag2_does(fixtures_dir, capsys, ros_context):
    bag = fixtures_dir / "wrong_format"
    assert main(["play", str(bag)]) == 2
    err = capsys.readouterr().err
    assert "Could not find converter for format wrong_format" in err
    assert "published" not in err
    refused = pytest.raises(BagError, match="Could not find converter for format wrong_format")
    with Reader(bag) as reader, refused:
        Player(reader, context=ros_context)
    # info still reads it, as ros2 bag info does.
    assert main(["info", str(bag)]) == 0
    assert "Serialization Format: wrong_format" in capsys.readouterr().out


# -- play: service events ----------------------------------------------------------------------
def test_rosbag2_service_event_bag_is_played_as_jazzy_does(fixtures_dir, ros_context):
    """The fixture's events are test_msgs/srv/BasicTypes_Event: published when test_msgs is installed
    (the ros-jazzy-test-msgs wheel), else refused per topic with what to install, never as 'unknown'."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message

    with Reader(fixtures_dir / "service_events") as reader:
        missing = event_class("test_msgs/srv/BasicTypes_Event") is None
        with pytest.warns(UserWarning) if missing else contextlib.nullcontext():
            player = Player(reader, context=ros_context, delay_s=0.0, wait_for_subscribers=1, rate=4.0)
        try:
            assert player.service_event_topics == [
                "/test_service1/_service_event",
                "/test_service2/_service_event",
            ]
            cls = event_class("test_msgs/srv/BasicTypes_Event")
            if cls is None:
                for topic in player.service_event_topics:
                    assert "test_msgs/srv/BasicTypes_Event is not installed" in player.skipped[topic]
                    assert "ros-jazzy-test-msgs" in player.skipped[topic]
                return
            recorded = {t: [m.data for m in reader.messages([t])] for t in player.service_event_topics}
            node = Node("service_event_listener", context=ros_context)
            got = {t: [] for t in recorded}
            for topic in recorded:
                node.create_subscription(cls, topic, lambda m, t=topic: got[t].append(m), 10)
            from test_msgs.msg import Strings

            node.create_subscription(Strings, "/test_topic1", lambda m: None, 10)
            node.create_subscription(Strings, "/test_topic2", lambda m: None, 10)
            executor = SingleThreadedExecutor(context=ros_context)
            executor.add_node(node)
            thread, result = _play_in_thread(player)
            assert _spin(executor, lambda: all(len(got[t]) == 4 for t in got), 30.0), got
            thread.join(timeout=10)
            executor.shutdown()
            node.destroy_node()
        finally:
            player.destroy_node()
    assert result["count"] == 10
    for topic, messages in got.items():
        # Every event arrives whole: the recorded one, request and response included.
        assert messages == [deserialize_message(data, cls) for data in recorded[topic]]
        # The client's side as recorded: REQUEST_SENT (0) and RESPONSE_RECEIVED (3) of two calls.
        assert [m.info.event_type for m in messages] == [0, 3, 0, 3]


def test_live_service_events_record_and_play_back(tmp_path, ros_context):
    """A service with introspection on (rclpy), recorded with tf-bag record, listed as a service by
    tf-bag info, and played back as rcl_interfaces/srv/GetParameters_Event into a subscriber."""
    from rcl_interfaces.msg import ParameterValue
    from rcl_interfaces.srv import GetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_system_default
    from rclpy.service_introspection import ServiceIntrospectionState

    node = Node("introspected_server", context=ros_context)

    def answer(request, response):
        response.values = [ParameterValue(type=4, string_value=name.upper()) for name in request.names]
        return response

    service = node.create_service(GetParameters, "/probe", answer)
    service.configure_introspection(
        node.get_clock(), qos_profile_system_default, ServiceIntrospectionState.CONTENTS
    )
    client = node.create_client(GetParameters, "/probe")
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    bag = tmp_path / "services"
    recorder = subprocess.Popen(
        [sys.executable, "-m", "tf_bag.cli", "record", "--out", str(bag), "--topics", "/probe/_service_event"]
    )
    event_pub = None
    try:
        assert _spin(executor, lambda: node.count_subscribers("/probe/_service_event") > 0, 30.0)
        assert client.wait_for_service(timeout_sec=10.0)
        for names in (["a"], ["b", "c"], ["d"]):
            future = client.call_async(GetParameters.Request(names=names))
            assert _spin(executor, future.done, 10.0)
            assert [v.string_value for v in future.result().values] == [n.upper() for n in names]
        event_pub = node.get_publishers_info_by_topic("/probe/_service_event")
        time.sleep(1.0)  # the recorder's next poll
    finally:
        recorder.send_signal(signal.SIGINT)
        assert recorder.wait(timeout=20) == 0
    assert event_pub, "the service published no introspection events"
    with Reader(bag) as reader:
        info = reader.topics["/probe/_service_event"]
        assert info.type == "rcl_interfaces/srv/GetParameters_Event"
        recorded = [m.message for m in reader.decoded(["/probe/_service_event"])]
    # The server side of introspection: REQUEST_RECEIVED (1) and RESPONSE_SENT (2) per call.
    assert [e.info.event_type for e in recorded] == [1, 2] * 3
    assert [list(e.request[0].names) for e in recorded[::2]] == [["a"], ["b", "c"], ["d"]]

    from tf_bag.info import format_info

    text = format_info(bag)
    assert "Messages:          0\n" in text
    assert (
        "Service: /probe | Type: rcl_interfaces/srv/GetParameters | Event Count: 6 | "
        "Serialization Format: cdr"
    ) in text

    # Played back: the events arrive on the same topic as the same type.
    listener = Node("event_listener", context=ros_context)
    got = []
    listener.create_subscription(GetParameters.Event, "/replayed/_service_event", got.append, 10)
    executor.add_node(listener)
    with Reader(bag) as reader:
        player = Player(
            reader,
            context=ros_context,
            delay_s=0.0,
            wait_for_subscribers=1,
            remaps={"/probe/_service_event": "/replayed/_service_event"},
        )
        try:
            thread, result = _play_in_thread(player)
            assert _spin(executor, lambda: len(got) == 6, 30.0), got
            thread.join(timeout=10)
        finally:
            player.destroy_node()
    executor.shutdown()
    listener.destroy_node()
    node.destroy_node()
    assert result["count"] == 6
    assert [[v.string_value for v in e.response[0].values] for e in got[1::2]] == [["A"], ["B", "C"], ["D"]]
    assert [e.info.event_type for e in got] == [1, 2] * 3


def test_services_filter_selects_service_events_apart_from_topics(tmp_path, ros_context):
    from rcl_interfaces.srv import GetParameters
    from std_msgs.msg import String

    from tf_bag import Writer

    bag = tmp_path / "mixed"
    with Writer(bag) as w:
        w.add_topic("/probe/_service_event", "rcl_interfaces/srv/GetParameters_Event")
        w.add_topic("/other/_service_event", "rcl_interfaces/srv/GetParameters_Event")
        w.add_topic("/chatter", "std_msgs/msg/String")
        w.write("/probe/_service_event", GetParameters.Event(), 1_000)
        w.write("/other/_service_event", GetParameters.Event(), 2_000)
        w.write("/chatter", String(data="x"), 3_000)
    with Reader(bag) as reader:
        every = Player(reader, context=ros_context)
        only_topics = Player(reader, context=ros_context, topics=["/chatter"], node_name="p2")
        one_service = Player(reader, context=ros_context, topics=[], services=["/probe"], node_name="p3")
        try:
            assert every.service_event_topics == ["/other/_service_event", "/probe/_service_event"]
            # As rosbag2: --topics selects topics; services are chosen by --services (default all).
            assert only_topics.service_event_topics == ["/other/_service_event", "/probe/_service_event"]
            assert one_service.service_event_topics == ["/probe/_service_event"]
            assert sorted(one_service._pubs) == ["/probe/_service_event"]
            with pytest.raises(BagError, match="no service"):
                Player(reader, context=ros_context, services=["/absent"], node_name="p4")
        finally:
            for p in (every, only_topics, one_service):
                p.destroy_node()


# -- play: late subscribers --------------------------------------------------------------------
def test_wait_for_subscribers_keeps_a_late_subscriber_from_missing_a_short_bag(fixtures_dir, ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String

    with Reader(fixtures_dir / "talker") as reader:
        # Ten volatile messages, 0.45 s at 10x: without waiting, a subscriber that appears 1 s after
        # the start of playback gets none of them.
        player = Player(
            reader,
            context=ros_context,
            rate=10.0,
            topics=["/topic"],
            delay_s=0.0,
            wait_for_subscribers=1,
            wait_timeout_s=60.0,
        )
        try:
            thread, result = _play_in_thread(player)
            time.sleep(1.0)
            assert player.published == 0 and thread.is_alive()
            node = Node("late_subscriber", context=ros_context)
            got = []
            node.create_subscription(String, "/topic", lambda m: got.append(m.data), 50)
            executor = SingleThreadedExecutor(context=ros_context)
            executor.add_node(node)
            assert _spin(executor, lambda: len(got) == 10, 30.0), got
            thread.join(timeout=10)
            executor.shutdown()
            node.destroy_node()
        finally:
            player.destroy_node()
    assert result["count"] == 10
    assert got == [f"Hello, world! {i}" for i in range(10)]


def test_waiting_for_subscribers_that_never_come_gives_up_with_a_message(fixtures_dir, ros_context):
    with Reader(fixtures_dir / "talker") as reader:
        player = Player(
            reader, context=ros_context, topics=["/topic"], wait_for_subscribers=1, wait_timeout_s=0.5
        )
        try:
            with pytest.raises(BagError, match=r"after 0.5 s fewer than 1 subscriber\(s\) on /topic"):
                player.play()
            assert player.published == 0
        finally:
            player.destroy_node()


def test_delay_holds_the_first_message(fixtures_dir, ros_context):
    with Reader(fixtures_dir / "talker") as reader:
        player = Player(reader, context=ros_context, rate=20.0, topics=["/topic"], delay_s=1.0)
        try:
            first = []
            publish = player._pubs["/topic"].publish
            player._pubs["/topic"].publish = lambda m: (first or first.append(time.monotonic()), publish(m))
            t0 = time.monotonic()
            assert player.play() == 10
        finally:
            player.destroy_node()
    assert first[0] - t0 >= 1.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"delay_s": -1.0}, "delay must be >= 0 s"),
        ({"wait_for_subscribers": -1}, "subscribers to wait for must be >= 0"),
        ({"wait_timeout_s": 0.0}, "wait timeout must be > 0 s"),
    ],
)
def test_bad_play_options_are_refused(fixtures_dir, ros_context, kwargs, match):
    with Reader(fixtures_dir / "talker") as reader, pytest.raises(BagError, match=match):
        Player(reader, context=ros_context, **kwargs)
