"""The streams' writer QoS: a whole flight of history in lock-step, a bounded one in real time.

A reader that matches a transient_local writer late is sent the writer's kept history at once, while
the writer's ``publish`` waits (``tf_ros.qos``): in real time what a late joiner can hold the loop for
is bounded by the history the writer keeps, checked here through DDS itself.
"""

from __future__ import annotations

import time

import pytest
from node_test_support import params
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from std_msgs.msg import UInt32

from tf_ros import qos
from tf_ros.polling import take_all
from tf_sim_node.sim_node import SimNode


def test_real_time_writers_keep_two_seconds_of_periods_and_lockstep_a_whole_flight():
    assert qos.stream_pub("lockstep", 100.0) is qos.STREAM_PUB
    assert qos.STREAM_PUB.depth == qos.STREAM_HISTORY == 10_000
    assert qos.stream_pub("realtime", 100.0).depth == 200
    assert qos.stream_pub("realtime", 1000.0).depth == 2000
    assert qos.stream_pub("realtime", 0.5).depth == qos.LATEST_HISTORY  # never fewer than a reader keeps
    rt = qos.stream_pub("realtime", 100.0)
    # Only the depth differs, so every reader that matched before still matches.
    assert rt.durability == DurabilityPolicy.TRANSIENT_LOCAL == qos.STREAM_PUB.durability
    assert rt.reliability == ReliabilityPolicy.RELIABLE == qos.STREAM_PUB.reliability


@pytest.mark.ros
@pytest.mark.parametrize(("mode", "depth"), [("realtime", 200), ("lockstep", 10_000)])
def test_the_sim_publishes_its_state_with_its_modes_history(context, mode, depth):
    node = SimNode(context=context, parameter_overrides=params(mode=mode))
    try:
        assert node.state_pub.qos_profile.depth == depth
    finally:
        node.destroy_node()


@pytest.mark.ros
@pytest.mark.parametrize(("mode", "replayed"), [("realtime", 200), ("lockstep", 500)])
def test_a_late_joiner_is_sent_no_more_than_the_writer_keeps(context, mode, replayed):
    from rclpy.node import Node

    node = Node("late_joiner_test", context=context)
    pub = node.create_publisher(UInt32, "/late_joiner_test", qos.stream_pub(mode, 100.0))
    try:
        for i in range(500):
            pub.publish(UInt32(data=i))
        sub = node.create_subscription(UInt32, "/late_joiner_test", lambda m: None, qos.STREAM_RECORD_SUB)
        got: list[int] = []
        deadline = time.monotonic() + 20.0
        while len(got) < replayed and time.monotonic() < deadline:
            got += [m.data for m, _info in take_all(sub)]
            time.sleep(0.02)
        time.sleep(0.3)  # anything beyond the kept history would have come by now
        got += [m.data for m, _info in take_all(sub)]
        assert got == list(range(500 - replayed, 500))  # the newest ones, in order, and no more
    finally:
        node.destroy_node()
