"""A reader that joins a real-time flight late (not a test): what its match costs the loops.

Flies ``tf-fly --scenario case1 --mode realtime`` for ``--flight-s`` seconds of flight and, ``--join-s``
seconds of wall time after the start, starts a reader of ``--topic`` in a process of its own (the
middleware's default transports, the recorders' QoS: reliable, transient_local, deep history), as a
recorder, a live view or ``ros2 topic echo`` started mid-flight would be. The reader keeps taking for
``--hold-s`` seconds and is then stopped (``--signal``). Prints the flight's deadline misses, the
loops' maximum jitter and their worst stalls with their causes (the nodes' own stall records), and
how many messages the reader was sent::

    python benchmarks/late_joiner.py [--topic /tf/command] [--join-s 40] [--signal TERM|KILL] [--json]

A transient_local writer sends a reader that matches its whole kept history at once, holding the
writer's lock (``tf_ros.qos``): the number of messages the reader got on joining is that history.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time

READER = """
import importlib, sys, time
import rclpy
from rclpy.node import Node
from tf_ros import qos
topic, type_name = sys.argv[1], sys.argv[2]
package, _, name = type_name.split("/")
rclpy.init()
node = Node("late_joiner")
got = [0]
msg_type = getattr(importlib.import_module(package + ".msg"), name)
count = lambda m: got.__setitem__(0, got[0] + 1)  # noqa: E731
node.create_subscription(msg_type, topic, count, qos.STREAM_RECORD_SUB, raw=True)
first = None
while True:
    rclpy.spin_once(node, timeout_sec=0.05)
    if got[0] and first is None:
        first = time.monotonic()
    if first is not None and time.monotonic() - first > 0.5:
        print(got[0], flush=True)  # the history it was sent on matching, and what came in 0.5 s
        first = float("inf")
"""

TYPES = {
    "/tf/command": "sensor_msgs/msg/JointState",
    "/tf/state": "nav_msgs/msg/Odometry",
    "/tf/controller/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}

KEYS = (
    "ended",
    "deadline_misses",
    "controller_jitter_max_us",
    "controller_stalls_worst",
    "sim_loop_deadline_misses",
    "sim_loop_jitter_max_us",
    "sim_loop_stalls_worst",
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--topic", default="/tf/command", choices=sorted(TYPES))
    ap.add_argument("--flight-s", type=float, default=60.0, help="flight time, s")
    ap.add_argument("--join-s", type=float, default=40.0, help="tf-fly's start to the reader's, s")
    ap.add_argument("--hold-s", type=float, default=8.0, help="how long the reader runs, s")
    ap.add_argument("--signal", default="TERM", choices=("TERM", "KILL", "INT"))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if not 0.0 < args.join_s < args.flight_s:
        sys.exit(f"late_joiner: --join-s {args.join_s} must be in (0, --flight-s = {args.flight_s})")
    exe = shutil.which("tf-fly")
    if exe is None:
        sys.exit("late_joiner: tf-fly is not on PATH; source scripts/env.sh first")
    fly = subprocess.Popen(
        [exe, "--json", "--scenario", "case1", "--mode", "realtime", "--max-flight-time", str(args.flight_s)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(args.join_s)
    reader = subprocess.Popen(
        [sys.executable, "-c", READER, args.topic, TYPES[args.topic]],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ,
    )
    time.sleep(args.hold_s)
    reader.send_signal(getattr(signal, f"SIG{args.signal}"))
    got_text, reader_err = reader.communicate(timeout=30)
    out, err = fly.communicate(timeout=args.flight_s + 120)
    lines = [ln for ln in out.splitlines() if ln.startswith("{")]
    if not lines:
        sys.exit(f"late_joiner: tf-fly failed ({fly.returncode}):\n{err[-2000:]}")
    summary = json.loads(lines[0])
    got = got_text.split()
    if not got:
        sys.exit(f"late_joiner: the reader took nothing in --hold-s = {args.hold_s} s:\n{reader_err[-2000:]}")
    result = {k: summary.get(k) for k in KEYS}
    result.update(
        topic=args.topic,
        join_s=args.join_s,
        signal=args.signal,
        reader_got_within_0_5_s=int(got[0]) if got else None,
        load_average=os.getloadavg()[0],
    )
    if args.json:
        print(json.dumps(result))
        return
    print(
        f"late joiner on {args.topic} {args.join_s:g} s after the start, stopped with SIG{args.signal}: "
        f"it got {result['reader_got_within_0_5_s']} messages in its first 0.5 s"
    )
    for k in KEYS:
        print(f"  {k}: {result[k]}")


if __name__ == "__main__":
    main()
