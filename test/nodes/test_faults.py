"""Faults: bad state messages injected mid-flight, a reference that never comes, a controller killed
and restarted in real time and in lock-step.
"""

from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from node_test_support import (
    core_flight,
    params,
    spin_until,
    start_node,
    stop_process,
    wait_for_monitor_commands,
)
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter_client import AsyncParameterClient

from tf_bringup.monitor import FlightMonitor
from tf_controller_node.controller_node import ControllerNode
from tf_core.interface import TOPIC_STATE
from tf_core.metrics import compare_logs
from tf_core.simulation import PlantState
from tf_reference_node.reference_node import ReferenceNode
from tf_ros import qos
from tf_ros.messages import state_msg, time_msg
from tf_sim_node.sim_node import SimNode

pytestmark = pytest.mark.ros


class Injector(Node):
    """Publishes bad states on /tf/state when the sim's state number ``at`` goes by."""

    def __init__(self, context, at: int) -> None:
        super().__init__("tf_test_injector", context=context)
        self.at = at
        self.seen = 0
        self.sent = 0
        self.pub = self.create_publisher(Odometry, TOPIC_STATE, qos.STREAM_PUB)
        self.create_subscription(Odometry, TOPIC_STATE, self.on_state, qos.STREAM_RECORD_SUB)

    def on_state(self, msg: Odometry) -> None:
        if msg.header.frame_id != "terrain" or self.sent:
            return
        self.seen += 1
        if self.seen != self.at:
            return
        good = PlantState(0.05, 0.01, 0.8, 0.01, 1.0)
        nan = state_msg(good)
        nan.pose.pose.position.z = math.nan
        nan.header.stamp = time_msg(10**12)  # would be the newest stamp, if it were used
        slow = state_msg(good._replace(V=-0.1))
        slow.header.stamp = time_msg(10**12)
        old = state_msg(good._replace(t_s=0.105))  # finite and possible, but older than the flight
        for m in (nan, slow, old):
            self.pub.publish(m)
        self.sent = 3


def test_bad_states_are_rejected_counted_and_never_used(context, reference_csv, received_reference):
    monitor = FlightMonitor(context=context)
    injector = Injector(context, at=50)
    ref = ReferenceNode(context=context, parameter_overrides=params(reference_file=str(reference_csv)))
    sim = SimNode(context=context, parameter_overrides=params(max_flight_time_s=2.0, wait_for_subscribers=3))
    ctl = ControllerNode(context=context, parameter_overrides=params(use_sim_time=True))
    ex = SingleThreadedExecutor(context=context)
    nodes = (monitor, injector, ref, sim, ctl)
    for n in nodes:
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: monitor.record.final is not None, 60.0), monitor.record.statuses
        spin_until(ex, lambda: len(monitor.record.diagnostics) >= len(monitor.record.states), 2.0)
    finally:
        for n in nodes:
            n.destroy_node()
        ex.shutdown()
    assert injector.sent == 3
    last = monitor.record.last_diagnostics()
    assert (last["rejected_non_finite"], last["rejected_impossible"], last["rejected_out_of_order"]) == (
        "1",
        "1",
        "1",
    )
    assert last["rejected_messages"] == "3"
    assert ctl.rejected == {
        "non_finite": 1,
        "impossible": 1,
        "malformed": 0,
        "out_of_order": 1,
        "implausible": 0,
    }
    # The monitor drops the NaN and v < 0 states as well; the old one (t = 0.105 s, off the sim's 10 ms
    # grid) it files under its stamp. Without it, the commands are one per sim state and the core's.
    sim_states = {ns: s for ns, s in monitor.record.states.items() if ns != 105_000_000}
    monitor.record.states = sim_states
    assert sorted(monitor.record.commands) == sorted(sim_states)
    core = core_flight(received_reference, "case1", max_time_s=2.0)
    arrays = monitor.record.arrays(lockstep=True)
    assert len(arrays["X"]) == len(core["X"])
    diff = compare_logs(arrays, core)
    assert max(diff.values()) < 1e-9, diff


def test_reference_that_never_arrives_is_a_clear_error_and_nonzero_exit(context):
    watcher = Node("tf_test_graph_watcher", context=context)
    proc = start_node("tf_controller_node.controller_node", "-p", "reference_timeout_s:=1.0")
    try:
        # Timed from the node's appearance in the graph, not from the process start (imports take
        # 1-8 s, following the host): 1 s and the default 30 s are then told apart at any speed.
        deadline = time.monotonic() + 60.0
        while "tf_controller_node" not in watcher.get_node_names() and proc.poll() is None:
            assert time.monotonic() < deadline, "the controller never joined the graph"
            time.sleep(0.05)
        appeared = time.monotonic()
        proc.wait(timeout=60.0)
        waited_s = time.monotonic() - appeared
    finally:
        code, err = stop_process(proc)
        watcher.destroy_node()
    assert code == 1, err
    assert waited_s < 15.0, waited_s
    assert "no reference on /tf/reference within reference_timeout_s = 1.0 s" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("kill_at_s", [1.0, 2.5])
def test_a_held_nominal_command_is_survivable(received_reference, kill_at_s):
    """The premise of the real-time restart test: the command of a nominal flight held for 30 s (a
    restart far slower than any seen) neither touches the ground nor diverges."""
    from tf_core.config import load_aircraft, load_terrain
    from tf_core.scenarios import load_scenario
    from tf_core.simulation import GroundMonitor

    sc = load_scenario("nominal")
    aircraft = load_aircraft()
    plant, controller = sc.plant(aircraft), sc.controller(aircraft, received_reference)
    ground = GroundMonitor(load_terrain())
    s = sc.initial_state(received_reference)
    controller.reset()
    while s.t_s < kill_at_s:
        res = controller.solve(s.X, s.h, s.V, s.gamma)
        s = plant.advance(s, 0.01, res.eta, res.alpha, 10)
    held = s.t_s
    while s.t_s < held + 30.0:
        assert not ground.check(s), f"ground contact {s.t_s - held:.2f} s into the hold"
        s = plant.advance(s, 0.01, res.eta, res.alpha, 10)
        assert math.isfinite(s.h) and s.V > 0.0 and abs(s.gamma) < 0.5 * math.pi, s


def test_realtime_controller_killed_and_restarted_is_detected_then_takes_over(context, reference_csv):
    """SIGKILL the controller mid-flight: stale_command is reported, a new controller takes over."""
    monitor = FlightMonitor(context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(monitor)
    # The nominal flight, not case 1: case 1 starts in a saturated dive (alpha = -10 deg), and that
    # command held through a restart that a loaded host makes slow hits the ground within ~2 s. On
    # the reference, the held command flies on for more than 30 s (checked on the core by
    # test_a_held_nominal_command_is_survivable), so the outcome does not depend on the restart time.
    rt = ("-p", "mode:=realtime", "-p", "scenario:=nominal")
    ref = start_node("tf_reference_node.reference_node", "-p", f"reference_file:={reference_csv}")
    ctl = start_node("tf_controller_node.controller_node", *rt)
    sim = start_node(
        "tf_sim_node.sim_node",
        *rt,
        # Long enough for a restart that discovery and a loaded host make slow (5-15 s) to still
        # leave the new controller well over 100 commands; a hold up to controller_timeout_s is safe.
        "-p", "max_flight_time_s:=30.0",
        "-p", "stale_command_timeout_s:=0.5",
        "-p", "controller_timeout_s:=20.0",
        "-p", "wait_for_subscribers:=2",
    )  # fmt: skip
    procs = [ref, ctl, sim]
    try:
        assert spin_until(ex, lambda: len(monitor.record.commands) > 100, 30.0), monitor.record.statuses
        ctl.send_signal(signal.SIGKILL)
        ctl.wait(timeout=10.0)
        killed_at = max(monitor.record.commands)
        assert spin_until(
            ex, lambda: any(s["event"] == "stale_command" for s in monitor.record.statuses), 5.0
        )
        ctl2 = start_node("tf_controller_node.controller_node", *rt)
        procs.append(ctl2)
        assert spin_until(ex, lambda: monitor.record.final is not None, 60.0), monitor.record.statuses
        wait_for_monitor_commands(ex, monitor)
    finally:
        results = {p.args[2]: stop_process(p) for p in procs if p is not ctl}
        monitor.destroy_node()
        ex.shutdown()
    events = [s["event"] for s in monitor.record.statuses]
    stale = events.index("stale_command")
    assert "flying" in events[stale:], events  # resumed: the restarted controller took over
    final = monitor.record.final
    assert final["event"] == "time_limit" and final["level"] == "0", final
    # At least the kill; a loaded machine (CI on 2 shared cores) may add a stall longer than the
    # timeout, which is reported the same way and is not what this test is about.
    assert int(monitor.record.final["stale_events"]) >= 1
    assert "controller_timeout" not in events
    resumed = [ns for ns in monitor.record.commands if ns > killed_at]
    assert len(resumed) > 100, "the restarted controller published no commands"
    # Real-time figures are counted and reported by the sim and the controller.
    assert int(monitor.record.final["loop_ticks"]) > 500
    assert monitor.record.final["loop_deadline_misses"].isdigit()
    assert float(monitor.record.final["loop_jitter_p99_us"]) > 0.0
    assert float(monitor.record.last_diagnostics()["latency_p99_us"]) > 0.0
    for name, (code, err) in results.items():
        assert code == 0, f"{name}: {err}"


FLIGHT_S = 60.0
"""The restart test's flight, s of case 1 (before its x_f at 66 s)."""


def test_lockstep_processes_serve_parameters_and_survive_a_controller_restart(
    context, reference_csv, received_reference
):
    """Lock-step across processes (the nodes wait on their subscriptions directly): the controller
    still answers parameter requests mid-flight; SIGKILLed, it leaves the sim waiting on its state
    (no step is taken without a command), and a new controller takes the flight on to its end."""
    monitor = FlightMonitor(context=context)
    client_node = Node("tf_test_param_client", context=context)
    client = AsyncParameterClient(client_node, "tf_controller_node")
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(monitor)
    ex.add_node(client_node)
    ls = ("-p", "mode:=lockstep")
    ctl_args = ("tf_controller_node.controller_node", *ls, "-p", "use_sim_time:=true")
    ref = start_node("tf_reference_node.reference_node", "-p", f"reference_file:={reference_csv}")
    ctl = start_node(*ctl_args)
    sim = start_node(
        "tf_sim_node.sim_node",
        *ls,
        "-p", f"max_flight_time_s:={FLIGHT_S}",
        "-p", "controller_timeout_s:=30.0",
        "-p", "wait_for_subscribers:=2",
    )  # fmt: skip
    procs = [ref, ctl, sim]
    try:
        # Discovery first: what follows must fit in the flight (60 s of case 1, before its x_f at
        # 66 s: 2.4-6 s of wall time at 10-25x; the compiled model flew 30 s in 1.3 s).
        assert client.wait_for_services(timeout_sec=30.0)
        assert spin_until(ex, lambda: len(monitor.record.commands) > 200, 30.0), monitor.record.statuses
        asked = time.monotonic()
        future = client.get_parameters(["q_h", "mode"])
        assert spin_until(ex, future.done, 5.0), "no parameter response during the lock-step flight"
        answered_s = time.monotonic() - asked
        values = [v.double_value for v in future.result().values[:1]] + [
            future.result().values[1].string_value
        ]
        assert values == [30000.0, "lockstep"]
        assert monitor.record.final is None  # the flight was still on when the service answered
        ctl.send_signal(signal.SIGKILL)
        ctl.wait(timeout=10.0)
        # 3 s first: a state the monitor lost before the kill may still come as a DDS repair (heartbeat
        # period 3 s), and must not read as a step taken after it.
        spin_until(ex, lambda: False, 3.0)
        frozen = len(monitor.record.states)
        spin_until(ex, lambda: False, 1.5)
        assert len(monitor.record.states) == frozen, "the sim stepped without a controller"
        killed_at = max(monitor.record.commands)
        ctl2 = start_node(*ctl_args)
        procs.append(ctl2)
        assert spin_until(ex, lambda: monitor.record.final is not None, 90.0), monitor.record.statuses
        wait_for_monitor_commands(ex, monitor)
    finally:
        results = {p.args[2]: stop_process(p) for p in procs if p is not ctl}
        monitor.destroy_node()
        client_node.destroy_node()
        ex.shutdown()
    record = monitor.record
    assert record.final["event"] == "time_limit" and record.final["level"] == "0", record.final
    assert "controller_timeout" not in [s["event"] for s in record.statuses]
    assert sorted(record.commands) == sorted(record.states)  # every state answered, none skipped
    core = core_flight(received_reference, "case1", max_time_s=FLIGHT_S)
    arrays = record.arrays(lockstep=True)
    assert len(arrays["X"]) == len(core["X"])
    before = arrays["t_s"] <= killed_at * 1e-9
    keys = ("X", "h", "V", "gamma", "eta", "alpha")
    diff = compare_logs({k: arrays[k][before] for k in keys}, {k: np.asarray(core[k])[before] for k in keys})
    assert max(diff.values()) < 1e-9, diff
    # The new controller starts its fixed point cold (no warm start), so it may land elsewhere within
    # the law's tolerance (1e-4): the flight after the restart agrees to that order.
    diff = compare_logs(arrays, core)
    assert max(diff.values()) < 1e-3, diff
    for name, (code, err) in results.items():
        assert code == 0, f"{name}: {err}"
    print(f"parameter response mid-flight after {answered_s * 1e3:.0f} ms")
