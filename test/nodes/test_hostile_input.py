"""Hostile and careless live input (issue 10): a rogue rclpy node publishes on the flight's topics.

Each fault is injected into a lock-step flight of the real nodes, and the test asserts that the
message is refused, counted by kind by the node that refused it, reported in the final flight status
and by the monitor, and never used: the flight still equals the core's sampled flight to 1e-9. The
rogue's writers are in the ROS graph, so the flight is also reported as compromised, naming them.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import pytest
from nav_msgs.msg import Odometry
from node_test_support import core_flight, params, spin_until
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tf_bringup.monitor import FlightMonitor
from tf_controller_node.controller_node import ControllerNode
from tf_core.interface import TOPIC_COMMAND, TOPIC_REFERENCE, TOPIC_STATE
from tf_core.metrics import compare_logs
from tf_core.simulation import PlantState
from tf_reference_node.reference_node import ReferenceNode
from tf_ros import qos
from tf_ros.messages import LEVEL_ERROR, reference_msg
from tf_ros.wire import decode_state, encode_command, encode_state
from tf_sim_node.sim_node import SimNode

pytestmark = pytest.mark.ros

ROGUE = "tf_test_rogue"
GARBAGE_BIG_ENDIAN = b"\x00\x00\x00\x00" + bytes(range(256)) * 3  # encapsulation says big endian


class Rogue(Node):
    """When the sim's state number ``at`` goes by, publishes every kind of bad input at once."""

    def __init__(self, context, at: int, reference) -> None:
        super().__init__(ROGUE, context=context)
        self.at = at
        self.seen = 0
        self.sent: list[str] = []
        self.reference = reference
        self.state_pub = self.create_publisher(Odometry, TOPIC_STATE, qos.STREAM_PUB)
        self.command_pub = self.create_publisher(JointState, TOPIC_COMMAND, qos.STREAM_PUB)
        self.reference_pub = self.create_publisher(Float64MultiArray, TOPIC_REFERENCE, qos.LATCHED)
        self.create_subscription(Odometry, TOPIC_STATE, self.on_state, qos.STREAM_RECORD_SUB, raw=True)

    def on_state(self, data: bytes) -> None:
        self.seen += 1
        if self.seen != self.at or self.sent:
            return
        ns, _ = decode_state(data)
        far = PlantState(0.05, 0.01, 0.8, 0.01, 3000.0)  # well formed, stamped t = 3000 s
        self.state_pub.publish(GARBAGE_BIG_ENDIAN)
        self.state_pub.publish(encode_state(far))
        self.command_pub.publish(GARBAGE_BIG_ENDIAN)
        self.command_pub.publish(encode_command(ns, 50.0, 1.2))  # far outside the envelope
        self.command_pub.publish(encode_command(ns + 10**12, 0.5, 0.0))  # answers no state sent yet
        other = dataclasses.replace(self.reference, h=self.reference.h + 0.01)
        self.reference_pub.publish(reference_msg(other))
        self.sent = ["state_malformed", "state_implausible", "command_malformed", "envelope", "ahead", "ref"]


def test_every_kind_of_bad_input_is_refused_counted_reported_and_never_used(
    context, reference_csv, received_reference
):
    monitor = FlightMonitor(context=context)
    rogue = Rogue(context, at=40, reference=received_reference)
    ref = ReferenceNode(context=context, parameter_overrides=params(reference_file=str(reference_csv)))
    sim = SimNode(context=context, parameter_overrides=params(max_flight_time_s=2.0, wait_for_subscribers=3))
    ctl = ControllerNode(context=context, parameter_overrides=params(use_sim_time=True))
    ex = SingleThreadedExecutor(context=context)
    nodes = (monitor, rogue, ref, sim, ctl)
    for n in nodes:
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: monitor.record.final is not None, 90.0), monitor.record.statuses
        spin_until(ex, lambda: len(monitor.record.diagnostics) >= len(monitor.record.commands), 2.0)
        spin_until(ex, lambda: bool(monitor.writer_alarms), 3.0)
    finally:
        for n in nodes:
            n.destroy_node()
        ex.shutdown()
    assert len(rogue.sent) == 6
    record = monitor.record
    final = record.final
    # The flight went on to its end: the far-ahead state did not lock the real ones out.
    assert final["event"] == "time_limit", final
    assert "controller_timeout" not in [s["event"] for s in record.statuses]
    # Each refusal, counted by kind where it happened.
    assert ctl.rejected["malformed"] == 1 and ctl.rejected["implausible"] == 1, ctl.rejected
    assert ctl.rejected_references == 1
    assert final["rejected_commands_malformed"] == "1"
    assert final["rejected_commands_out_of_envelope"] == "1"
    assert final["rejected_commands_implausible"] == "1"
    assert final["rejected_references"] == "1"
    assert sim.reference is not None and ctl.core.reference is not None
    arrays = record.arrays(lockstep=True)
    assert record.rejected == {
        "tf_state_malformed": 1,
        "tf_command_malformed": 1,
        "tf_command_out_of_envelope": 1,
        "tf_reference_second_reference": 1,
        "tf_state_implausible": 1,
    }, record.rejected
    # Compromised: the second writers are named, with their GIDs, by the sim and by the monitor.
    assert final["compromised"] == "true" and final["level"] == str(LEVEL_ERROR)
    assert ROGUE in final["writer_alarms"] and "tf_sim_node" in final["writer_alarms"]
    assert "gid" in final["writer_alarms"]
    assert "compromised" in [s["event"] for s in record.statuses]
    assert any(ROGUE in a and TOPIC_STATE in a for a in monitor.writer_alarms), monitor.writer_alarms
    # Never used: the flight is the core's, sample for sample; the intruder's reference was not taken.
    assert float(received_reference.h[0]) == float(record.reference.h[0])
    core = core_flight(received_reference, "case1", max_time_s=2.0)
    assert len(arrays["X"]) == len(core["X"])
    diff = compare_logs(arrays, core)
    assert max(diff.values()) < 1e-9, diff
    assert max(arrays["eta"]) <= 1.0 and max(arrays["alpha"]) < 0.35


def test_a_clean_flight_has_no_alarm_and_no_refusal(context, reference_csv):
    """The guards' other side: nothing is refused and no alarm raised when nobody interferes."""
    monitor = FlightMonitor(context=context)
    ref = ReferenceNode(context=context, parameter_overrides=params(reference_file=str(reference_csv)))
    sim = SimNode(context=context, parameter_overrides=params(max_flight_time_s=1.0, wait_for_subscribers=2))
    ctl = ControllerNode(context=context, parameter_overrides=params(use_sim_time=True))
    ex = SingleThreadedExecutor(context=context)
    nodes = (monitor, ref, sim, ctl)
    for n in nodes:
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: monitor.record.final is not None, 90.0), monitor.record.statuses
        monitor.check_writers()
    finally:
        for n in nodes:
            n.destroy_node()
        ex.shutdown()
    final = monitor.record.final
    assert final["event"] == "time_limit" and final["level"] == "0", final
    assert final["compromised"] == "false" and final["writer_alarms"] == ""
    assert sum(ctl.rejected.values()) == 0 and ctl.rejected_references == 0
    assert final["rejected_commands"] == "0"
    assert monitor.record.rejected == {} and monitor.writer_alarms == []


@pytest.mark.skipif(os.environ.get("TF_TEST_NETNS") != "1", reason="needs the private domain per test")
def test_tf_fly_reports_a_second_command_writer_as_compromised(tmp_path, context):
    """tf-fly end to end: a rogue process-external writer on /tf/command makes the flight compromised
    (exit 1), the rogue's out-of-envelope commands are refused by the sim and counted in the summary."""
    import json
    import subprocess
    import sys
    import time

    rogue = Node(ROGUE, context=context)
    pub = rogue.create_publisher(JointState, TOPIC_COMMAND, qos.STREAM_PUB)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(rogue)
    timer = rogue.create_timer(0.05, lambda: pub.publish(encode_command(10_000_000, 50.0, 1.2)))
    proc = subprocess.Popen(
        # The sim's process must discover the rogue before the flight ends. If Fast DDS's first
        # participant announcements are missed, the next come every 3 s; 3 s and 10 s flights (about
        # 0.6 and 2 s of wall time in lock-step) ended before that in full suite runs. 30 s of flight
        # lasts 4-6 s of wall time, past two announcement periods.
        [sys.executable, "-m", "tf_bringup.fly", "--max-flight-time", "30", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        while proc.poll() is None:
            ex.spin_once(timeout_sec=0.05)
        out, err = proc.communicate(timeout=30)
    finally:
        timer.cancel()
        rogue.destroy_node()
        ex.shutdown()
        if proc.poll() is None:
            proc.kill()
        time.sleep(0)
    assert proc.returncode == 1, err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["ended"] == "time_limit", summary
    assert summary["compromised"] is True
    assert any(ROGUE in a and TOPIC_COMMAND in a for a in summary["writer_alarms"]), summary
    assert summary["rejected_by_kind"].get("sim_command_out_of_envelope", 0) >= 1, summary
    assert "Traceback" not in err


def _children(pid: int) -> list[tuple[int, str]]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid:
                cmd = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()
                out.append((int(stat.parent.name), cmd))
        except (OSError, IndexError, ValueError):
            continue
    return out


def test_a_recorder_killed_mid_flight_is_reported_and_the_flight_goes_on(tmp_path):
    """SIGKILL of tf-fly's recorder: the flight flies on to x_f, its results are written, the summary
    says the bag is incomplete, and tf-fly exits 1 (a recording was asked for and is not whole)."""
    import json
    import signal
    import subprocess
    import sys
    import threading
    import time

    out = tmp_path / "flight"
    proc = subprocess.Popen(
        [sys.executable, "-m", "tf_bringup.fly", "--out", str(out), "--json", "--log-level", "info"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # The kill must come after the sim has started (it waits for the recorder's subscription before
    # that): the sim's "flight started" line, then a bag grown well past the latched topics it held then.
    err: list[str] = []
    outs: list[str] = []
    started = threading.Event()

    def read(stream, into):
        for line in stream:
            into.append(line)
            if "flight started" in line:
                started.set()

    readers = [
        threading.Thread(target=read, args=(proc.stderr, err), daemon=True),
        threading.Thread(target=read, args=(proc.stdout, outs), daemon=True),
    ]
    for reader in readers:
        reader.start()
    killed = None
    try:
        deadline = time.monotonic() + 300
        at_start = None
        while killed is None and proc.poll() is None and time.monotonic() < deadline:
            files = list((out / "bag").glob("*.mcap")) if (out / "bag").is_dir() else []
            if started.is_set() and files:
                size = files[0].stat().st_size
                at_start = size if at_start is None else at_start
                if size > at_start + 100_000:  # the flight is well under way
                    for pid, cmd in _children(proc.pid):
                        if "tf_bag.cli record" in cmd:
                            os.kill(pid, signal.SIGKILL)
                            killed = pid
            time.sleep(0.05)
        proc.wait(timeout=600)
        for reader in readers:
            reader.join(timeout=60)
        stdout, stderr = "".join(outs), "".join(err)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert killed is not None, "the recorder was not found"
    assert proc.returncode == 1, stderr
    summary = json.loads(stdout.strip().splitlines()[-1])
    assert summary["ended"] == "x_final", f"{summary}\n{stderr[-4000:]}"
    assert "tf_bag_recorder exited with status -9" in summary["recorder_error"]
    assert summary["max_rel_diff_vs_core"] < 1e-9
    assert (out / "summary.json").is_file() and (out / "flight.csv").is_file()
    assert "node_failure" not in stdout
