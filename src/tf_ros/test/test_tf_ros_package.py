"""tf_ros's own fast tests (run by ``colcon test``): the hand-packed CDR is the standard message."""

from __future__ import annotations

import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from tf_core.simulation import PlantState
from tf_ros import wire
from tf_ros.messages import state_from_msg, state_msg

STATES = [PlantState(0.0, 0.0311, 0.9, 0.0, 0.0), PlantState(0.123456789, 0.02, 1.25, -0.3, 12.34)]


@pytest.mark.parametrize("state", STATES)
def test_state_bytes_decode_with_rclpy_as_the_packed_state(state):
    data = wire.encode_state(state)
    assert len(data) == len(serialize_message(state_msg(state)))
    assert state_from_msg(deserialize_message(data, Odometry)) == state_from_msg(state_msg(state))
    assert wire.decode_state(data) == state_from_msg(state_msg(state))


def test_command_and_clock_bytes_decode_with_rclpy():
    cmd = deserialize_message(wire.encode_command(1_234_567_890, 0.7, -0.05), JointState)
    assert list(cmd.name) == ["throttle", "angle_of_attack"]
    assert list(cmd.position) == [0.7, -0.05]
    assert (cmd.header.stamp.sec, cmd.header.stamp.nanosec) == (1, 234_567_890)
    clock = deserialize_message(wire.encode_clock(70_180_000_001), Clock)
    assert (clock.clock.sec, clock.clock.nanosec) == (70, 180_000_001)
