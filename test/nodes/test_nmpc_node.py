"""The controller node with ``law: nmpc``: the NMPC peer flown through the nodes, lock-step, in one process.

The node's flight must be the core's sampled flight with :class:`tf_core.nmpc.NmpcController` (no time
budget in lock-step, so both are deterministic), sample for sample, with the NMPC's solve status and
counts on the diagnostics topic. Also: the law parameter is declared with its choices and refused
outside them, and the paper's weights cannot be changed on an NMPC node.
"""

from __future__ import annotations

import pytest
from node_test_support import params, spin_until, spin_while_progressing
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from tf_bringup.monitor import FlightMonitor
from tf_controller_node.controller_node import ControllerNode
from tf_core.config import load_aircraft, load_terrain
from tf_core.metrics import compare_logs
from tf_core.nmpc import NmpcController, NmpcParameters, NmpcProblem
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled
from tf_reference_node.reference_node import ReferenceNode
from tf_ros.params import ParameterError
from tf_sim_node.sim_node import SimNode

pytestmark = pytest.mark.ros

FLIGHT_S = 1.5


def test_nmpc_lockstep_reproduces_the_core(context, reference_csv, received_reference):
    sc = load_scenario("case2")
    ac = load_aircraft()
    terrain = load_terrain()
    core_ctl = NmpcController(NmpcProblem(ac, NmpcParameters(), terrain), received_reference)
    core = simulate_sampled(
        sc.plant(ac), core_ctl, terrain, sc.initial_state(received_reference), max_time_s=FLIGHT_S
    ).arrays()
    monitor = FlightMonitor(context=context)
    ref = ReferenceNode(context=context, parameter_overrides=params(reference_file=str(reference_csv)))
    sim = SimNode(
        context=context,
        parameter_overrides=params(scenario="case2", wait_for_subscribers=2, max_flight_time_s=FLIGHT_S),
    )
    ctl = ControllerNode(
        context=context, parameter_overrides=params(scenario="case2", use_sim_time=True, law="nmpc")
    )
    ex = SingleThreadedExecutor(context=context)
    for n in (monitor, ref, sim, ctl):
        ex.add_node(n)
    try:
        assert spin_while_progressing(
            ex, lambda: monitor.record.final is not None, lambda: len(monitor.record.states)
        ), monitor.record.statuses
        spin_until(ex, lambda: len(monitor.record.diagnostics) >= len(monitor.record.states), 5.0)
    finally:
        for n in (monitor, ref, sim, ctl):
            ex.remove_node(n)
            n.destroy_node()
        ex.shutdown()
    nodes = monitor.record.arrays(lockstep=True)
    assert len(nodes["X"]) == len(core["X"])
    diff = compare_logs(nodes, core)
    assert max(diff.values()) < 1e-9, diff
    last = monitor.record.last_diagnostics()
    assert last["law"] == "nmpc" and last["nmpc_status"] == "Solve_Succeeded"
    assert int(last["solves"]) == len(core["X"])
    assert int(last["nmpc_failures"]) == core_ctl.failures == 0
    assert int(last["nmpc_held_total"]) == 0 and int(last["nmpc_late"]) == 0
    assert float(last["solve_time_max_us"]) > 0.0


def test_law_parameter_is_declared_with_its_choices(context):
    with pytest.raises(ParameterError, match=r"law.*one of predictive, nmpc"):
        ControllerNode(context=context, parameter_overrides=[Parameter("law", value="lqr")])
    with pytest.raises(ParameterError, match=r"nmpc_solver.*one of sqp, ipopt"):
        ControllerNode(context=context, parameter_overrides=params(law="nmpc", nmpc_solver="snopt"))
    with pytest.raises(ParameterError, match=r"nmpc_horizon_steps.*\[1, 500\]"):
        ControllerNode(context=context, parameter_overrides=params(law="nmpc", nmpc_horizon_steps=0))
    ctl = ControllerNode(context=context, parameter_overrides=params(law="nmpc", nmpc_clearance=True))
    try:
        d = ctl.describe_parameters(["law"])[0]
        assert d.read_only and "predictive" in d.additional_constraints
        assert ctl.nmpc_problem.params.clearance
        assert ctl.nmpc_problem.params.clearance_margin_ft == pytest.approx(100.0)
        refused = ctl.set_parameters([Parameter("q_h", value=20000.0)])[0]
        assert not refused.successful and "law nmpc" in refused.reason
    finally:
        ctl.destroy_node()
