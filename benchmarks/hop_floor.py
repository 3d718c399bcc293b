"""The floor of a lock-step step on this machine (not a test): two rclpy processes that answer each other.

A lock-step control step is two publishes and two hops between the sim's and the controller's
processes, plus their work. This measures the publishes and hops alone: a *ping* process publishes a
state-sized message (``nav_msgs/Odometry``, CDR bytes, the suite's stream QoS), a *pong* process
busy-waits ``--work-us`` and answers, and the ping busy-waits ``--work-us`` after each answer before it
asks again, so both sides stop waiting for as long as a node that works would. Printed: the step
(ping's answer to answer: both works, two publishes, two hops), what is left of it without the work,
and the time of one ``publish`` call on each side::

    python benchmarks/hop_floor.py [--work-us 0 100 200] [--rounds 3000]

On a virtual machine whose idle CPUs halt (``cpuidle`` driver ``none``, printed), each hop wakes a
halted virtual CPU, and that costs more after a longer wait: the overhead grows with the work.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

TOPIC_PING, TOPIC_PONG = "/hop_floor/ping", "/hop_floor/pong"


def _busy(us: float) -> None:
    end = time.perf_counter() + us * 1e-6
    while time.perf_counter() < end:
        pass


def side(role: str, work_us: float, rounds: int) -> None:
    """One process: ``ping`` (prints the figures) or ``pong``."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.serialization import serialize_message

    from tf_ros import qos
    from tf_ros.polling import DirectWait

    rclpy.init()
    node = Node(f"hop_floor_{role}")
    out_topic, in_topic = (TOPIC_PING, TOPIC_PONG) if role == "ping" else (TOPIC_PONG, TOPIC_PING)
    pub = node.create_publisher(Odometry, out_topic, qos.STREAM_PUB)
    sub = node.create_subscription(Odometry, in_topic, lambda _m: None, qos.STREAM_LATEST_SUB, raw=True)
    wait = DirectWait(sub, node.context)
    payload = serialize_message(Odometry())
    end = time.monotonic() + 30.0
    while (pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1) and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)
    answers, publish_ns = [], []

    def send(data: bytes) -> None:
        t = time.perf_counter_ns()
        pub.publish(data)
        publish_ns.append(time.perf_counter_ns() - t)

    if role == "ping":
        send(payload)
    for k in range(rounds):
        got = wait.take(10.0)
        if got is None:
            sys.exit(f"hop_floor {role}: no answer within 10 s")
        answers.append(time.perf_counter_ns())
        if role == "ping" and k == rounds - 1:
            break
        _busy(work_us)
        send(bytes(got[0]))
    if role == "ping":
        step = np.diff(answers)[100:] / 1e3
        pub_us = np.asarray(publish_ns[100:]) / 1e3
        print(
            f"work {work_us:5.0f} us per side: step median {np.median(step):6.1f} us (p90 "
            f"{np.percentile(step, 90):6.1f}), without the work {np.median(step) - 2 * work_us:6.1f} us; "
            f"publish median {np.median(pub_us):5.1f} us",
            flush=True,
        )
    else:
        time.sleep(1.0)  # the ping's last answer out before this participant goes
    wait.destroy()
    node.destroy_node()
    rclpy.shutdown()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work-us", type=float, nargs="+", default=[0.0, 100.0, 200.0])
    ap.add_argument("--rounds", type=int, default=3000)
    ap.add_argument("--side", choices=("ping", "pong"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.side:
        side(args.side, args.work_us[0], args.rounds)
        return
    try:
        idle = Path("/sys/devices/system/cpu/cpuidle/current_driver").read_text().strip()
    except OSError:
        idle = "unknown"
    print(f"hop_floor: {os.cpu_count()} CPUs, cpuidle driver {idle}, load average {os.getloadavg()[0]:.2f}")
    for work in args.work_us:
        common = [sys.executable, __file__, "--work-us", str(work), "--rounds", str(args.rounds), "--side"]
        pong = subprocess.Popen([*common, "pong"])
        try:
            subprocess.run([*common, "ping"], check=True, timeout=600)
        finally:
            pong.wait(timeout=30)


if __name__ == "__main__":
    main()
