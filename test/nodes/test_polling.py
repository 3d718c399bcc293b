"""Polled subscriptions (tf_ros.polling): never run by an executor, every message taken in order."""

from __future__ import annotations

import time

import pytest
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt32

from tf_ros.polling import PolledGroup, take_all

pytestmark = pytest.mark.ros
N = 500
QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=N,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


@pytest.mark.parametrize("executor_type", [SingleThreadedExecutor, MultiThreadedExecutor])
@pytest.mark.parametrize("raw", [False, True])
def test_polled_subscription_is_never_executed_and_loses_nothing(context, executor_type, raw):
    node = Node("polling_test", context=context)
    calls = []
    group = PolledGroup()
    sub = node.create_subscription(UInt32, "/polled", calls.append, QOS, callback_group=group, raw=raw)
    pub = node.create_publisher(UInt32, "/polled", QOS)
    executor = executor_type(context=context)
    executor.add_node(node)
    try:
        for i in range(N):
            pub.publish(UInt32(data=i))
        assert pub.wait_for_all_acked()
        got = []
        end = time.monotonic() + 10.0
        first = True
        while len(got) < N and time.monotonic() < end:
            # The executor spins (it would run a normal subscription's callback here) ...
            executor.spin_once(timeout_sec=0.01)
            # ... and the owner takes the messages in batches, the first one capped.
            batch = take_all(sub, limit=7 if first else None)
            if first and batch:
                assert len(batch) <= 7
                first = False
            got += batch
        assert calls == []
        values = [m.data if not raw else int.from_bytes(m[4:8], "little") for m, _ in got]
        assert values == list(range(N))
        info = got[0][1]
        assert info["received_timestamp"] >= info["source_timestamp"] > 0
        assert take_all(sub) == []
    finally:
        executor.shutdown()
        node.destroy_subscription(sub)
        assert take_all(sub) == []  # a destroyed subscription has nothing more to give
        node.destroy_node()
