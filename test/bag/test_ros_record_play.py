"""Recorder and player against live ROS topics (loopback DDS, private domain)."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

N = 5000


def _spin_for(executor, seconds: float, until=lambda: False) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end and not until():
        executor.spin_once(timeout_sec=0.01)


def test_record_counted_stream_and_latched_topic(tmp_path: Path, ros_context):
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String, UInt32

    node = Node("counted_publisher", context=ros_context)
    latched = node.create_publisher(
        String,
        "/latched",
        QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
        ),
    )
    latched.publish(String(data="published before the recorder started"))
    reliable = QoSProfile(depth=N, reliability=ReliabilityPolicy.RELIABLE)
    counted = node.create_publisher(UInt32, "/count", reliable)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    bag = tmp_path / "rec"
    proc = subprocess.Popen(
        [sys.executable, "-m", "tf_bag.cli", "record", "--out", str(bag), "--topics", "/count", "/latched"]
    )
    try:
        _spin_for(
            executor,
            15.0,
            until=lambda: counted.get_subscription_count() > 0 and latched.get_subscription_count() > 0,
        )
        assert counted.get_subscription_count() > 0, "recorder never subscribed"
        t0 = time.monotonic()
        for i in range(N):
            counted.publish(UInt32(data=i))
            # Pace to ~2,500 msg/s: fast enough for the requirement, even on a loaded machine.
            while time.monotonic() - t0 < i / 2500:
                pass
        # Every message is in the recorder's reader once acknowledged; its final poll writes them.
        assert counted.wait_for_all_acked(Duration(seconds=20))
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
        executor.shutdown()
        node.destroy_node()
    with AnyReader([bag]) as reader:
        conns = {c.topic: c for c in reader.connections}
        values = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages([conns["/count"]])]
        latched_msgs = [
            reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages([conns["/latched"]])
        ]
        assert conns["/latched"].ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
    assert sorted(values) == list(range(N)), f"lost {N - len(set(values))} of {N}"
    assert latched_msgs == ["published before the recorder started"]
    # The recorder polls in batches, yet each log time is the message's own reception time: in the
    # file, across both topics, log times never go backwards, none precedes its send time, and they
    # are spread over the ~2 s of publishing, not bunched at the 20 Hz polls.
    from mcap.reader import make_reader

    with open(next(bag.glob("*.mcap")), "rb") as f:
        messages = make_reader(f).iter_messages(log_time_order=False)
        times = [(m.log_time, m.publish_time) for _, _, m in messages]
    logs = [t for t, _ in times]
    assert all(a <= b for a, b in zip(logs, logs[1:], strict=False))
    assert all(log >= pub for log, pub in times)
    assert len(set(logs)) > N // 2
    # The load offered: at least 2,000 msg/s in the densest second of send times (the sender's
    # stamps, in the bag). A whole-burst average would count a stall of the test process against it.
    import numpy as np

    sent = np.sort([pub for _, pub in times])
    per_second = np.searchsorted(sent, sent + 1_000_000_000) - np.arange(len(sent))
    assert per_second.max() >= 2000, per_second.max()


@pytest.fixture
def player_bag(tmp_path: Path) -> Path:
    from std_msgs.msg import String

    from tf_bag import QosProfile, Writer
    from tf_bag.qos import Durability

    bag = tmp_path / "play"
    with Writer(bag) as w:
        latched = QosProfile(depth=1, durability=Durability.TRANSIENT_LOCAL)
        w.add_topic("/latched", "std_msgs/msg/String", [latched])
        w.add_topic("/tick", "std_msgs/msg/String", [QosProfile(depth=10)])
        w.write("/latched", String(data="table"), 5_000_000_000)
        for k in range(9):
            w.write("/tick", String(data=str(k)), 5_000_000_000 + k * 50_000_000)
    return bag


def _play(reader, ros_context, subscribe, received=lambda got, count: True, **kwargs):
    """Run a Player on a thread while the test's node spins.

    Returns (what ``subscribe`` collected, messages published, monotonic start of playback in s,
    wall seconds of playback, the player).
    """
    import threading

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from tf_bag.player import Player

    node = Node("play_listener", context=ros_context)
    got = subscribe(node)
    player = Player(reader, context=ros_context, **kwargs)
    # Single-threaded: its callbacks run inside spin_once, so none is still running on a pool thread
    # when the spin thread has joined (rclpy 7.1's MultiThreadedExecutor.shutdown does not wait for
    # them, and one taking from a destroyed subscription ends as "exception never retrieved").
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(player)
    done = threading.Event()

    def spin_until_done():
        while not done.is_set():
            executor.spin_once(timeout_sec=0.05)

    spin = threading.Thread(target=spin_until_done, daemon=True)
    spin.start()
    time.sleep(0.5)  # discovery before the first volatile message
    t0 = time.monotonic()
    count = player.play()
    wall = time.monotonic() - t0
    # Delivery trails publication when the machine is busy: wait (bounded) for the subscriber to drain
    # rather than for a fixed time, so a loaded machine does not drop the tail of the stream.
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and not received(got, count):
        time.sleep(0.05)
    time.sleep(0.2)
    # Stop spinning before shutting the executor down: a spin still waiting when shutdown destroys the
    # executor's guard condition leaves a task failing with "cannot use Destroyable".
    done.set()
    spin.join(timeout=5)
    executor.shutdown()
    node.destroy_node()
    return got, count, t0, wall, player


def test_play_talker_fixture(fixtures_dir, ros_context):
    from tf_bag.reader import Reader

    def subscribe(node):
        from std_msgs.msg import String

        got = []
        node.create_subscription(String, "/chatter", lambda m: got.append(m.data), 50)
        return got

    with Reader(fixtures_dir / "talker") as reader:
        # Ten messages spread over 4.5 s: play at 8x with /topic remapped.
        got, count, _, _, player = _play(
            reader,
            ros_context,
            subscribe,
            lambda got, n: len(got) >= n,
            rate=8.0,
            topics=["/topic"],
            remaps={"/topic": "/chatter"},
        )
        player.destroy_node()
    assert count == 10
    assert got == [f"Hello, world! {i}" for i in range(10)]


def test_wall_offsets_follow_the_bag_spacing_divided_by_the_rate():
    from tf_bag import BagError
    from tf_bag.player import wall_offset_ns

    start = 5_000_000_000
    logs = [start + k * 50_000_000 for k in range(9)]
    assert [wall_offset_ns(t, start, 1.0) for t in logs] == [k * 50_000_000 for k in range(9)]
    assert [wall_offset_ns(t, start, 4.0) for t in logs] == [k * 12_500_000 for k in range(9)]
    assert wall_offset_ns(start + 1_000_000_000, start, 0.5) == 2_000_000_000
    with pytest.raises(BagError, match="rate must be > 0"):
        wall_offset_ns(start, start, 0.0)
    with pytest.raises(BagError, match="precedes the start"):
        wall_offset_ns(start - 1, start, 1.0)


def test_play_rate_latched_and_clock(player_bag, ros_context):
    from tf_bag.reader import Reader

    def subscribe(node):
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import String

        got = {"tick": [], "tick_wall": [], "clock": []}

        def on_tick(m):
            got["tick"].append(m.data)
            got["tick_wall"].append(time.monotonic())

        node.create_subscription(String, "/tick", on_tick, 50)
        node.create_subscription(
            Clock, "/clock", lambda m: got["clock"].append(m.clock.sec * 1_000_000_000 + m.clock.nanosec), 50
        )
        return got

    with Reader(player_bag) as reader:

        def ticks(got, n):
            return len(got["tick"]) >= 9

        slow, n_slow, t0_slow, wall_slow, slow_player = _play(
            reader, ros_context, subscribe, ticks, rate=1.0, clock_hz=50.0
        )
        slow_player.destroy_node()
        fast, n_fast, t0_fast, wall_fast, player = _play(reader, ros_context, subscribe, ticks, rate=4.0)
    assert n_slow == n_fast == 10
    assert slow["tick"] == fast["tick"] == [str(k) for k in range(9)]
    # Tick k is logged k * 50 ms into the bag. The player may never send it before k * 50 ms / rate
    # of playback (the schedule itself is checked exactly above); a busy machine can only make it
    # later, so these lower bounds hold at any load, where "4x is quicker than 1x" would not.
    for got, t0, rate in ((slow, t0_slow, 1.0), (fast, t0_fast, 4.0)):
        for k, arrived in enumerate(got["tick_wall"]):
            assert arrived - t0 >= k * 0.05 / rate - 1e-3, f"tick {k} at rate {rate} came early"
    assert wall_slow >= 0.4 - 1e-3 and wall_fast >= 0.4 / 4.0 - 1e-3
    clock = slow["clock"]
    assert clock and all(5_000_000_000 <= c <= 5_400_000_000 for c in clock)
    assert clock == sorted(clock)
    # The latched message is still offered after playback: a late subscriber gets it.
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    late = Node("late_joiner", context=ros_context)
    got = []
    late.create_subscription(
        String,
        "/latched",
        lambda m: got.append(m.data),
        QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(late)
    executor.add_node(player)
    _spin_for(executor, 5.0, until=lambda: bool(got))
    executor.shutdown()
    late.destroy_node()
    player.destroy_node()
    assert got == ["table"]
    assert rclpy.ok(context=ros_context)
