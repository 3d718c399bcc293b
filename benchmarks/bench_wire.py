"""Benchmark (not a test): tf_ros.wire's hand-packed CDR against rosbags' serializer, in one run.

For the lock-step loop's messages (``/tf/state`` as nav_msgs/Odometry, ``/tf/command`` as
sensor_msgs/JointState), times per message: ``tf_ros.wire`` from the plant state (or command) to CDR
bytes and back, against rosbags' Jazzy type store doing the same (building its message objects, then
``serialize_cdr``; ``deserialize_cdr``, then reading the fields the decoder reads), and, for the state,
rclpy's ``serialize_message`` / ``deserialize_message``. Both encoders are first checked to give the
same bytes. Prints each time (best of 5 repeats) and the ratio rosbags / wire.

    python benchmarks/bench_wire.py [--number 20000]
"""

from __future__ import annotations

import argparse
import sys
import timeit

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=20_000, help="calls per repeat (default 20000)")
    args = parser.parse_args()

    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from rosbags.typesys import Stores, get_typestore

    from tf_core.interface import (
        COMMAND_NAMES,
        FRAME_FLIGHT_PATH,
        FRAME_TERRAIN,
        gamma_quaternion,
        state_to_si,
    )
    from tf_core.simulation import PlantState
    from tf_ros import wire
    from tf_ros.messages import NS_PER_S, stamp_ns, state_from_msg, state_msg

    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    state = PlantState(0.123456789, 0.02, 1.25, -0.3, 12.34)
    state_cdr = wire.encode_state(state)
    command_ns, eta, alpha_rad = 123_456_789, 0.4, 0.05
    command_cdr = wire.encode_command(command_ns, eta, alpha_rad)

    def header(ns: int, frame: str):
        sec, nanosec = divmod(ns, NS_PER_S)
        return t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame
        )

    def rosbags_encode_state() -> bytes:
        si = state_to_si(state)
        qx, qy, qz, qw = gamma_quaternion(si.gamma_rad)
        vec = t["geometry_msgs/msg/Vector3"]
        msg = t["nav_msgs/msg/Odometry"](
            header=header(stamp_ns(si.t_s), FRAME_TERRAIN),
            child_frame_id=FRAME_FLIGHT_PATH,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=t["geometry_msgs/msg/Pose"](
                    position=t["geometry_msgs/msg/Point"](x=si.x_m, y=0.0, z=si.y_m),
                    orientation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
                ),
                covariance=np.zeros(36),
            ),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=t["geometry_msgs/msg/Twist"](
                    linear=vec(x=si.v_mps, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)
                ),
                covariance=np.zeros(36),
            ),
        )
        return store.serialize_cdr(msg, "nav_msgs/msg/Odometry")

    def rosbags_decode_state():
        m = store.deserialize_cdr(state_cdr, "nav_msgs/msg/Odometry")
        p, q = m.pose.pose.position, m.pose.pose.orientation
        return m.header.stamp.sec, m.header.frame_id, p.x, p.z, q.x, q.y, q.z, q.w, m.twist.twist.linear.x

    def rosbags_encode_command() -> bytes:
        msg = t["sensor_msgs/msg/JointState"](
            header=header(command_ns, ""),
            name=list(COMMAND_NAMES),
            position=np.array([eta, alpha_rad]),
            velocity=np.zeros(0),
            effort=np.zeros(0),
        )
        return store.serialize_cdr(msg, "sensor_msgs/msg/JointState")

    def rosbags_decode_command():
        m = store.deserialize_cdr(command_cdr, "sensor_msgs/msg/JointState")
        return m.header.stamp.sec, list(m.name), list(m.position)

    if bytes(rosbags_encode_state()) != state_cdr or bytes(rosbags_encode_command()) != command_cdr:
        print("rosbags and tf_ros.wire write different bytes: nothing to compare", file=sys.stderr)
        return 1

    def best_us(fn) -> float:
        return min(timeit.repeat(fn, number=args.number, repeat=5)) / args.number * 1e6

    rows = [
        (
            "encode state",
            best_us(lambda: wire.encode_state(state)),
            best_us(rosbags_encode_state),
            best_us(lambda: serialize_message(state_msg(state))),
        ),
        (
            "decode state",
            best_us(lambda: wire.decode_state(state_cdr)),
            best_us(rosbags_decode_state),
            best_us(lambda: state_from_msg(deserialize_message(state_cdr, Odometry))),
        ),
        (
            "encode command",
            best_us(lambda: wire.encode_command(command_ns, eta, alpha_rad)),
            best_us(rosbags_encode_command),
            None,
        ),
        (
            "decode command",
            best_us(lambda: wire.decode_command(command_cdr)),
            best_us(rosbags_decode_command),
            None,
        ),
    ]
    for name, ours, theirs, rclpy_us in rows:
        line = (
            f"{name:15s} wire {ours:6.2f} us   rosbags {theirs:6.2f} us   rosbags/wire {theirs / ours:5.1f}x"
        )
        if rclpy_us is not None:
            line += f"   rclpy {rclpy_us:6.1f} us ({rclpy_us / ours:.0f}x)"
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
