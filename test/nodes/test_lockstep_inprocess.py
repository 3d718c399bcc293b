"""The three node classes in one process, on a single- and a multi-threaded executor, fly case 1 lock-step.

What the nodes published (collected by the tf-fly monitor from /tf/state and /tf/command) must be the
core's sampled-mode flight, sample for sample, to 1e-9 relative (compare_logs), with the same number of
samples and the same end. Also: a controller started after the sim (late), and a controller that
never comes (timeout status).
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from node_test_support import core_flight, params, spin_until, spin_while_progressing
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from tf_bringup.monitor import FlightMonitor
from tf_controller_node.controller_node import ControllerNode
from tf_core.interface import TOPIC_CLOCK
from tf_core.metrics import compare_logs
from tf_core.units import FT_TO_M, LENGTH_SCALE_FT
from tf_reference_node.reference_node import ReferenceNode
from tf_ros.messages import stamp_ns, time_ns
from tf_sim_node.sim_node import SimNode

pytestmark = pytest.mark.ros


def _executor(kind: str, context):
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    return MultiThreadedExecutor(num_threads=4, context=context)


def _destroy(executor, *nodes) -> None:
    for n in nodes:
        executor.remove_node(n)
        n.destroy_node()
    executor.shutdown()


@pytest.fixture
def short_gil_switch():
    """rclpy 7.1.6's MultiThreadedExecutor re-submits queued tasks in a loop that holds the GIL
    (ros2/rclpy#1452, fixed by #1547 after this release), so each lock-step hop waits for a GIL switch;
    a short switch interval keeps a step at a few ms instead of about 100 ms."""
    before = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    yield
    sys.setswitchinterval(before)


@pytest.mark.parametrize(
    ("kind", "max_time_s"),
    [
        ("single", None),
        # The whole flight on the multi-threaded executor takes about a minute (see short_gil_switch):
        # the first 3 s by default, all of it with the slow tests.
        ("multi", 3.0),
        pytest.param("multi", None, marks=pytest.mark.slow),
    ],
    ids=["single-full", "multi-3s", "multi-full"],
)
def test_case1_lockstep_reproduces_core_sampled_mode(
    kind, max_time_s, context, reference_csv, received_reference, core_case1, short_gil_switch
):
    core = core_case1 if max_time_s is None else core_flight(received_reference, "case1", max_time_s)
    extra = {} if max_time_s is None else {"max_flight_time_s": max_time_s}
    monitor = FlightMonitor(context=context)
    ref = ReferenceNode(context=context, parameter_overrides=params(reference_file=str(reference_csv)))
    sim = SimNode(
        context=context, parameter_overrides=params(scenario="case1", wait_for_subscribers=2, **extra)
    )
    ctl = ControllerNode(context=context, parameter_overrides=params(scenario="case1", use_sim_time=True))
    clocks = []
    listener = Node("tf_test_clock_listener", context=context)
    listener.create_subscription(Clock, TOPIC_CLOCK, lambda m: clocks.append(time_ns(m.clock)), 100)
    ex = _executor(kind, context)
    for n in (monitor, ref, sim, ctl, listener):
        ex.add_node(n)
    final_ns = None
    try:
        assert spin_while_progressing(
            ex, lambda: monitor.record.final is not None, lambda: len(monitor.record.states)
        ), monitor.record.statuses
        final_ns = stamp_ns(float(monitor.record.final["t_s"]))
        spin_until(
            ex,
            lambda: (
                min(len(monitor.record.commands), len(monitor.record.diagnostics))
                >= len(monitor.record.states)
                and ctl.get_clock().now().nanoseconds == final_ns
                and clocks[-1:] == [final_ns]
            ),
            2.0,
        )
    finally:
        _destroy(ex, monitor, ref, sim, ctl, listener)
    # /clock: every clock_period_s (0.1 s) of simulated time, and the controller's ROS time (use_sim_time)
    # ends at the flight's last state.
    assert clocks[0] == 0 and clocks[-1] == final_ns
    gaps = np.diff(clocks)
    assert np.all(gaps[:-1] == 100_000_000) and 0 < gaps[-1] <= 100_000_000, gaps
    assert ctl.get_clock().now().nanoseconds == final_ns
    assert monitor.record.final["event"] == ("x_final" if max_time_s is None else "time_limit")
    assert core["ended"] == ("x_final" if max_time_s is None else "time_limit")
    nodes = monitor.record.arrays(lockstep=True)
    assert len(nodes["X"]) == len(core["X"]) == len(monitor.record.states)
    diff = compare_logs(nodes, core)
    assert max(diff.values()) < 1e-9, diff
    # The stamps are the core's sample times, and a full flight ends exactly at x_f.
    np.testing.assert_allclose(nodes["t_s"], core["t_s"], rtol=0, atol=1e-9)
    if max_time_s is None:
        assert nodes["X"][-1] == received_reference.x_final
    # Per-solve diagnostics are the core's: iterations and saturation at every sample.
    np.testing.assert_array_equal(nodes["solve_iterations"], core["solve_iterations"])
    np.testing.assert_array_equal(nodes["eta_saturated"], core["eta_saturated"])
    np.testing.assert_array_equal(nodes["alpha_saturated"], core["alpha_saturated"])
    assert float(monitor.record.final["x_m"]) == pytest.approx(
        core["X"][-1] * LENGTH_SCALE_FT * FT_TO_M, rel=1e-12
    )
    assert int(monitor.record.final["steps"]) == len(core["X"]) - 1


def test_late_controller_is_waited_for(context, reference_csv, received_reference):
    """The sim publishes its first state before any controller exists; the late one still gets it."""
    monitor = FlightMonitor(context=context)
    ref = ReferenceNode(context=context, parameter_overrides=params(reference_file=str(reference_csv)))
    # wait_for_subscribers=1 is met by the monitor alone: the first state goes out with no controller.
    sim = SimNode(
        context=context, parameter_overrides=params(max_flight_time_s=2.0, controller_timeout_s=20.0)
    )
    ex = SingleThreadedExecutor(context=context)
    for n in (monitor, ref, sim):
        ex.add_node(n)
    ctl = None
    try:
        assert spin_until(ex, lambda: len(monitor.record.states) == 1, 20.0)
        spin_until(ex, lambda: False, 1.5)  # the controller is 1.5 s late
        assert (
            len(monitor.record.states) == 1 and not monitor.record.commands and monitor.record.final is None
        )
        ctl = ControllerNode(context=context, parameter_overrides=params(use_sim_time=True))
        ex.add_node(ctl)
        assert spin_until(ex, lambda: monitor.record.final is not None, 30.0), monitor.record.statuses
        spin_until(
            ex,
            lambda: (
                min(len(monitor.record.commands), len(monitor.record.diagnostics))
                >= len(monitor.record.states)
            ),
            2.0,
        )
    finally:
        _destroy(ex, *[n for n in (monitor, ref, sim, ctl) if n is not None])
    assert monitor.record.final["event"] == "time_limit"
    assert "controller_timeout" not in [s["event"] for s in monitor.record.statuses]
    nodes = monitor.record.arrays(lockstep=True)
    core = core_flight(received_reference, "case1", max_time_s=2.0)
    assert core["ended"] == "time_limit"
    assert len(nodes["X"]) == len(core["X"])
    diff = compare_logs(nodes, core)
    assert max(diff.values()) < 1e-9, diff


def test_missing_controller_times_out_with_a_clear_status(context, reference_csv):
    monitor = FlightMonitor(context=context)
    ref = ReferenceNode(context=context, parameter_overrides=params(reference_file=str(reference_csv)))
    sim = SimNode(context=context, parameter_overrides=params(controller_timeout_s=1.0))
    ex = SingleThreadedExecutor(context=context)
    for n in (monitor, ref, sim):
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: monitor.record.final is not None, 20.0), monitor.record.statuses
    finally:
        _destroy(ex, monitor, ref, sim)
    final = monitor.record.final
    assert final["event"] == "controller_timeout"
    assert final["level"] == "2"
    assert "controller_timeout_s = 1.0" in final["message"]
    assert len(monitor.record.states) == 1  # the initial state, then nothing after the timeout


def test_a_plant_that_can_not_be_compiled_under_model_code_compiled_stops_the_sim(
    context, reference_csv, monkeypatch
):
    """model_code compiled without a C compiler: the sim logs why and exits with failure before the
    flight; under auto (the default) the same node flies the core's Python steps and reports it."""
    monkeypatch.setenv("CC", "/nonexistent/cc")
    ref = ReferenceNode(context=context, parameter_overrides=params(reference_file=str(reference_csv)))
    strict = SimNode(context=context, parameter_overrides=params(model_code="compiled"))
    ex = SingleThreadedExecutor(context=context)
    for n in (ref, strict):
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: strict.done.done(), 20.0)
        assert strict.done.result() == 1 and strict.flight is None
    finally:
        _destroy(ex, ref, strict)
    ref = ReferenceNode(context=context, parameter_overrides=params(reference_file=str(reference_csv)))
    lenient = SimNode(context=context, parameter_overrides=params())
    ex = SingleThreadedExecutor(context=context)
    for n in (ref, lenient):
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: lenient.flight is not None, 20.0)
        assert lenient.flight.model_code == (
            "python (not compiled: the C compiler CC = '/nonexistent/cc' was not found)"
        )
        assert not lenient.done.done()
    finally:
        _destroy(ex, ref, lenient)
