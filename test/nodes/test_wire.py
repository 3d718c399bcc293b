"""tf_ros.wire: the hand-packed CDR of state, command and clock against rclpy and rosbags."""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from tf_core.errors import InputError
from tf_core.simulation import PlantState
from tf_ros import wire
from tf_ros.messages import (
    StateError,
    command_from_msg,
    command_msg,
    diagnostics_msg,
    state_from_msg,
    state_msg,
    time_ns,
)

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
STATES = [
    PlantState(0.0, 0.0311, 0.9, 0.0, 0.0),
    PlantState(0.123456789, 0.02, 1.25, -0.3, 12.34),
    PlantState(2.7, 0.004, 0.75, 1.2, 70.18),
]


@pytest.mark.parametrize("state", STATES)
def test_state_bytes_are_the_standard_cdr(state):
    data = wire.encode_state(state)
    rclpy_data = serialize_message(state_msg(state))
    # rclpy leaves alignment padding uninitialised; rosbags' writer zeroes it, as encode_state does.
    standard = TYPESTORE.serialize_cdr(
        TYPESTORE.deserialize_cdr(rclpy_data, "nav_msgs/msg/Odometry"), "nav_msgs/msg/Odometry"
    )
    assert data == bytes(standard)
    assert len(data) == len(rclpy_data)
    assert wire.decode_state(data) == state_from_msg(state_msg(state)) == wire.decode_state(rclpy_data)


@pytest.mark.parametrize("state", STATES)
def test_state_read_by_rosbags(state):
    msg = TYPESTORE.deserialize_cdr(wire.encode_state(state), "nav_msgs/msg/Odometry")
    ref = state_msg(state)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (
        ref.header.stamp.sec,
        ref.header.stamp.nanosec,
    )
    assert (msg.header.frame_id, msg.child_frame_id) == (ref.header.frame_id, ref.child_frame_id)
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    assert (p.x, p.y, p.z) == (ref.pose.pose.position.x, 0.0, ref.pose.pose.position.z)
    r = ref.pose.pose.orientation
    assert (q.x, q.y, q.z, q.w) == (r.x, r.y, r.z, r.w)
    assert msg.twist.twist.linear.x == ref.twist.twist.linear.x
    assert not np.any(msg.pose.covariance) and not np.any(msg.twist.covariance)


def test_state_decoder_reads_any_odometry_layout():
    # Other string lengths move every later field; covariances and unused fields must be skipped.
    msg = state_msg(STATES[1])
    msg.child_frame_id = "a"
    msg.pose.pose.position.y = 5.0
    msg.pose.covariance = np.arange(36, dtype=float)
    msg.twist.twist.linear.y = 7.0
    msg.twist.covariance = -np.arange(36, dtype=float)
    assert wire.decode_state(serialize_message(msg)) == state_from_msg(msg)


def test_state_big_endian_falls_back_to_rclpy():
    ref = state_msg(STATES[1])
    msg = TYPESTORE.deserialize_cdr(serialize_message(ref), "nav_msgs/msg/Odometry")
    big = bytes(TYPESTORE.serialize_cdr(msg, "nav_msgs/msg/Odometry", little_endian=False))
    assert big[:2] == b"\x00\x00"
    assert wire.decode_state(big) == state_from_msg(ref)


@pytest.mark.parametrize(
    ("mutate", "kind"),
    [
        (lambda m: setattr(m.pose.pose.position, "x", math.nan), "non_finite"),
        (lambda m: setattr(m.twist.twist.linear, "x", math.inf), "non_finite"),
        (lambda m: setattr(m.twist.twist.linear, "x", -1.0), "impossible"),
        (lambda m: setattr(m.header, "frame_id", "map"), "malformed"),
        (lambda m: setattr(m.pose.pose.orientation, "z", 0.5), "malformed"),
    ],
)
def test_state_errors_match_the_typed_path(mutate, kind):
    msg = state_msg(STATES[1])
    mutate(msg)
    with pytest.raises(StateError) as typed:
        state_from_msg(msg)
    with pytest.raises(StateError) as raw:
        wire.decode_state(serialize_message(msg))
    assert raw.value.kind == typed.value.kind == kind
    assert str(raw.value) == str(typed.value)


@pytest.mark.parametrize("cut", [0, 3, 4, 11, 20, 41, 100, 400, 723])
def test_truncated_state_is_malformed(cut):
    data = wire.encode_state(STATES[1])[:cut]
    with pytest.raises(StateError, match="state message") as err:
        wire.decode_state(data)
    assert err.value.kind == "malformed"


@pytest.mark.parametrize(
    ("ns", "eta", "alpha"), [(0, 0.0, 0.0), (1_234_567_890, 0.7, 0.03), (70_180_000_000, 1.0, -0.1)]
)
def test_command_bytes_read_by_rclpy_and_rosbags(ns, eta, alpha):
    data = wire.encode_command(ns, eta, alpha)
    msg = deserialize_message(data, JointState)
    ref = command_msg(ns, eta, alpha)
    assert (time_ns(msg.header.stamp), msg.header.frame_id) == (ns, "")
    assert (list(msg.name), list(msg.position)) == (list(ref.name), [eta, alpha])
    assert list(msg.velocity) == [] and list(msg.effort) == []
    other = TYPESTORE.deserialize_cdr(data, "sensor_msgs/msg/JointState")
    assert list(other.name) == list(ref.name) and list(other.position) == [eta, alpha]
    assert wire.decode_command(serialize_message(ref)) == command_from_msg(ref) == (ns, (eta, alpha))
    assert wire.decode_command(data) == (ns, (eta, alpha))


def test_command_errors_match_the_typed_path():
    wrong = command_msg(5, 0.5, 0.1)
    wrong.name = ["throttle", "elevator"]
    nan = command_msg(5, math.nan, 0.1)
    extra = command_msg(5, 0.5, 0.1)
    extra.position = [0.5, 0.1, 0.2]
    for msg in (wrong, nan, extra):
        with pytest.raises(InputError) as typed:
            command_from_msg(msg)
        with pytest.raises(InputError) as raw:
            wire.decode_command(serialize_message(msg))
        assert str(raw.value) == str(typed.value)
    with pytest.raises(InputError, match="not a valid JointState"):
        wire.decode_command(wire.encode_command(5, 0.5, 0.1)[:70])
    with pytest.raises(InputError, match="encapsulation"):
        wire.decode_command(b"\x07\x07\x00\x00" + bytes(88))


@pytest.mark.parametrize(
    ("level", "message", "values"),
    [
        (0, "converged", {"iterations": 1, "converged": True, "eta": 0.7, "solve_time_us": 50.1}),
        (1, "not converged after 50 iterations", {"ticks": 12345, "latency_p99_us": None, "x": "äb"}),
        (2, "", {}),
    ],
)
def test_diagnostics_bytes_are_the_standard_cdr(level, message, values):
    data = wire.encode_diagnostics(987_654_321, "tf_controller_node/solve", level, message, values)
    ref = diagnostics_msg(987_654_321, "tf_controller_node/solve", level, message, values)
    assert deserialize_message(data, DiagnosticArray) == ref
    typename = "diagnostic_msgs/msg/DiagnosticArray"
    standard = TYPESTORE.serialize_cdr(TYPESTORE.deserialize_cdr(serialize_message(ref), typename), typename)
    assert data == bytes(standard)


def test_clock_bytes():
    msg = deserialize_message(wire.encode_clock(65_432_100_000), Clock)
    assert time_ns(msg.clock) == 65_432_100_000
