"""Benchmark (not a test): does ``tf-bag record`` keep up with a fast reliable stream?

Starts ``tf-bag record`` in a subprocess, publishes a counted std_msgs/UInt32 stream paced to
``--rate`` (default 2,500 msg/s; 0 for as fast as possible), stops the recorder with SIGINT and counts what is
in the bag with rosbags' AnyReader. Prints the achieved publish rate and the loss count.

Run (DDS on loopback, private domain)::

    AMENT_PREFIX_PATH=.venv ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=21 \\
        .venv/bin/python benchmarks/bench_recorder.py --count 10000 --rate 2500
"""

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=10_000, help="messages to publish")
    parser.add_argument(
        "--rate", type=float, default=2500.0, help="target msgs/s (default 2500; 0 = as fast as possible)"
    )
    args = parser.parse_args()

    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosbags.highlevel import AnyReader
    from std_msgs.msg import UInt32

    rclpy.init()
    node = rclpy.create_node("bench_publisher")
    qos = QoSProfile(depth=args.count, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(UInt32, "/bench", qos)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bench"
        proc = subprocess.Popen(
            [sys.executable, "-m", "tf_bag.cli", "record", "--out", str(bag), "--topics", "/bench"]
        )
        end = time.monotonic() + 15
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        if pub.get_subscription_count() == 0:
            proc.kill()
            print("recorder never subscribed", file=sys.stderr)
            return 1
        t0 = time.monotonic()
        for i in range(args.count):
            pub.publish(UInt32(data=i))
            if args.rate:
                while time.monotonic() - t0 < i / args.rate:
                    pass
        elapsed = time.monotonic() - t0
        # Stop the recorder only once its reader has acknowledged every message: at full speed some
        # are only delivered by a retransmission after the next heartbeat (Fast DDS: every 3 s).
        acked = pub.wait_for_all_acked(Duration(seconds=30))
        executor.spin_once(timeout_sec=0.1)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        with AnyReader([bag]) as reader:
            values = {reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()}
    node.destroy_node()
    rclpy.try_shutdown()
    lost = args.count - len(values & set(range(args.count)))
    print(
        f"published {args.count} messages in {elapsed:.3f} s: {args.count / elapsed:,.0f} msgs/s; "
        f"recorded {len(values)}; lost {lost}" + ("" if acked else " (not all acknowledged within 30 s)")
    )
    return 0 if lost == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
