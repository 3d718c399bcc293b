"""DDS smoke tests: messages flow on this machine, and only on this machine.

``scripts/test`` runs the suite with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, a private
``ROS_DOMAIN_ID`` and, where ``unshare -n`` works, inside a network namespace with only ``lo`` up
(``TF_TEST_NETNS=1``). These tests check that set-up and that discovery works inside it.
"""

from __future__ import annotations

import os
import socket
import time
import uuid

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from std_msgs.msg import String

pytestmark = pytest.mark.ros

TIMEOUT_S = 20.0
QOS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE, durability=QoSDurabilityPolicy.VOLATILE)


def test_discovery_is_limited_to_localhost() -> None:
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST"


def test_domain_id_is_set_and_valid() -> None:
    domain = os.environ.get("ROS_DOMAIN_ID", "")
    assert domain.isdigit(), f"ROS_DOMAIN_ID must be set to an integer, got {domain!r}"
    assert 0 <= int(domain) <= 101, "ROS_DOMAIN_ID outside the range that is safe on Linux (0-101)"


def test_network_namespace_has_only_loopback() -> None:
    if os.environ.get("TF_TEST_NETNS") != "1":
        pytest.skip("suite not run in a private network namespace (see the note of scripts/test)")
    names = sorted(name for _, name in socket.if_nameindex())
    assert names == ["lo"]


def _exchange(pub_context: Context, sub_context: Context) -> list[str]:
    """Publish a unique token from a node of ``pub_context`` until a node of ``sub_context`` has it."""
    topic = f"/tf_smoke_{uuid.uuid4().hex[:8]}"
    token = uuid.uuid4().hex
    received: list[str] = []
    pub_node = Node("tf_smoke_pub", context=pub_context)
    sub_node = Node("tf_smoke_sub", context=sub_context)
    executors = []
    try:
        pub = pub_node.create_publisher(String, topic, QOS)
        sub_node.create_subscription(String, topic, lambda msg: received.append(msg.data), QOS)
        for context, node in ((pub_context, pub_node), (sub_context, sub_node)):
            if not any(ex.context is context for ex in executors):
                executors.append(SingleThreadedExecutor(context=context))
            next(ex for ex in executors if ex.context is context).add_node(node)
        deadline = time.monotonic() + TIMEOUT_S
        next_pub = 0.0
        while not received and time.monotonic() < deadline:
            if time.monotonic() >= next_pub:
                pub.publish(String(data=token))
                next_pub = time.monotonic() + 0.1
            for ex in executors:
                ex.spin_once(timeout_sec=0.02)
    finally:
        for ex in executors:
            ex.shutdown()
        pub_node.destroy_node()
        sub_node.destroy_node()
    assert received, f"no message on {topic} within {TIMEOUT_S} s"
    assert received[0] == token
    return received


def test_pub_sub_one_context_one_executor() -> None:
    context = Context()
    rclpy.init(context=context)
    try:
        _exchange(context, context)
    finally:
        rclpy.try_shutdown(context=context)


def test_pub_sub_across_participants_needs_discovery() -> None:
    """Two contexts are two DDS participants: they meet only through discovery on loopback."""
    pub_context, sub_context = Context(), Context()
    rclpy.init(context=pub_context)
    rclpy.init(context=sub_context)
    try:
        _exchange(pub_context, sub_context)
    finally:
        rclpy.try_shutdown(context=sub_context)
        rclpy.try_shutdown(context=pub_context)
