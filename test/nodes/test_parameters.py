"""Parameters: descriptors with ranges, loading from a params file, refusal at start and when set later."""

from __future__ import annotations

import subprocess
import sys

import pytest
import rclpy
from node_test_support import REPO, params
from rclpy.context import Context
from rclpy.parameter import Parameter

from tf_controller_node.controller_node import ControllerNode
from tf_core.scenarios import load_scenario
from tf_core.units import FT_TO_M
from tf_reference_node.reference_node import ReferenceNode
from tf_ros.params import ParameterError, ParamSpec
from tf_ros.timing import LoopStats
from tf_sim_node.sim_node import SimNode

pytestmark = pytest.mark.ros

NODE_CLASSES = {
    "tf_sim_node": SimNode,
    "tf_controller_node": ControllerNode,
    "tf_reference_node": ReferenceNode,
}


def _all_parameters(node) -> dict:
    names = [
        n
        for n in node.get_parameters_by_prefix("")
        if n not in ("use_sim_time", "start_type_description_service")
    ]
    return dict(zip(names, node.describe_parameters(names), strict=True))


@pytest.mark.parametrize("name", ["tf_sim_node", "tf_controller_node"])
def test_every_parameter_has_a_description_and_numbers_a_range(name, context):
    node = NODE_CLASSES[name](context=context)
    try:
        described = _all_parameters(node)
        for pname, d in described.items():
            assert d.description, pname
            value = node.get_parameter(pname).value
            if isinstance(value, float):
                assert len(d.floating_point_range) == 1, pname
            elif isinstance(value, int) and not isinstance(value, bool):
                assert len(d.integer_range) == 1, pname
        assert described["mode"].read_only and described["rate_hz"].read_only
        assert "lockstep" in described["mode"].additional_constraints
    finally:
        node.destroy_node()


def test_defaults_come_from_the_scenario_in_si(context):
    sim = SimNode(context=context, parameter_overrides=params(scenario="case2"))
    ctl = ControllerNode(context=context, parameter_overrides=params(scenario="wind600"))
    try:
        sc2 = load_scenario("case2")
        assert sim.get_parameter("dispersion_altitude_m").value == sc2.dispersion.altitude_ft * FT_TO_M
        assert sim.get_parameter("ground_contact").value == sc2.simulation.ground_contact
        assert ctl.get_parameter("q_h").value == load_scenario("wind600").law.q_h
    finally:
        sim.destroy_node()
        ctl.destroy_node()


def test_params_file_is_loaded(tmp_path, domain_id):
    f = tmp_path / "p.yaml"
    f.write_text(
        "tf_sim_node:\n  ros__parameters:\n    max_flight_time_s: 12.5\n    stale_command_timeout_s: 0.3\n"
        "tf_controller_node:\n  ros__parameters:\n    q_h: 20000.0\n    max_iterations: 7\n"
    )
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, args=["--ros-args", "--params-file", str(f)])
    sim = SimNode(context=ctx)
    ctl = ControllerNode(context=ctx)
    try:
        assert sim.get_parameter("max_flight_time_s").value == 12.5
        assert sim.get_parameter("stale_command_timeout_s").value == 0.3
        assert ctl.get_parameter("q_h").value == 20000.0
        assert ctl.law_params.max_iterations == 7
    finally:
        sim.destroy_node()
        ctl.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_shipped_nodes_yaml_loads_in_every_node(domain_id):
    ctx = Context()
    args = ["--ros-args", "--params-file", str(REPO / "config" / "nodes.yaml")]
    rclpy.init(context=ctx, domain_id=domain_id, args=args)
    try:
        for cls in (SimNode, ControllerNode):
            node = cls(context=ctx)
            assert node.get_parameter("scenario").value == "case1"
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize(
    ("cls", "name", "value", "match"),
    [
        (SimNode, "rate_hz", -5.0, r"rate_hz.*\(0, 10000\]"),
        (SimNode, "rate_hz", 0.0, r"rate_hz.*\(0, 10000\]"),  # the open end, which the descriptor allows
        (SimNode, "rate_hz", 100, r"rate_hz: expected a float"),
        (SimNode, "mode", "fast", r"mode.*one of lockstep, realtime"),
        (SimNode, "substeps", 0, r"substeps.*\[1, 1000\]"),
        (SimNode, "ground_contact", "bounce", r"ground_contact.*one of stop, continue"),
        (SimNode, "scenario", "nope", r"scenario = 'nope'.*no such scenario"),
        (ControllerNode, "q_h", -1.0, r"q_h.*\[0, 1e\+12\]"),
        (ControllerNode, "r_eta", 0.0, r"r_eta.*\(0, 1e\+12\]"),
        (ControllerNode, "max_iterations", 0, r"max_iterations.*\[1, 10000\]"),
        (ReferenceNode, "path_poses", 1, r"path_poses.*\[2, 100000\]"),
        (SimNode, "cpu_affinity", 1.5, r"cpu_affinity = 1.5: allowed a str or an integer"),
        (ControllerNode, "cpu_affinity", True, r"cpu_affinity = True: allowed a str or an integer"),
        (SimNode, "cpu_affinity", "0-x", r"cpu_affinity"),
    ],
)
def test_bad_value_at_start_is_refused_naming_the_parameter_and_range(context, cls, name, value, match):
    with pytest.raises(ParameterError, match=match):
        cls(context=context, parameter_overrides=[Parameter(name, value=value)])


@pytest.mark.parametrize("cls", [SimNode, ControllerNode])
def test_a_single_cpu_given_as_an_integer_is_taken_as_its_text(context, cls):
    # `-p cpu_affinity:=1` is YAML, so the node gets the integer 1, not the text "1".
    node = cls(context=context, parameter_overrides=[Parameter("cpu_affinity", value=1)])
    try:
        assert node.p["cpu_affinity"] == "1"
        assert node.describe_parameters(["cpu_affinity"])[0].dynamic_typing
    finally:
        node.destroy_node()


def test_bad_value_at_start_exits_the_process_with_status_2(domain_id):
    proc = subprocess.run(
        [sys.executable, "-m", "tf_sim_node.sim_node", "--ros-args", "-p", "rate_hz:=-5.0"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 2
    assert "rate_hz" in proc.stderr and "(0, 10000]" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_set_later_is_refused_with_a_reason_or_applied(context):
    ctl = ControllerNode(context=context)
    sim = SimNode(context=context)
    try:
        bad = ctl.set_parameters([Parameter("q_h", value=-1.0)])[0]
        assert not bad.successful and "q_h" in bad.reason
        assert not ctl.set_parameters([Parameter("r_alpha", value=0.0)])[0].successful
        ro = ctl.set_parameters([Parameter("mode", value="realtime")])[0]
        assert not ro.successful and "read-only" in ro.reason
        assert ctl.get_parameter("q_h").value == 30000.0 and ctl.law_params.q_h == 30000.0
        ok = ctl.set_parameters([Parameter("q_h", value=20000.0)])[0]
        assert ok.successful
        assert ctl.law_params.q_h == 20000.0
        ok = sim.set_parameters([Parameter("stale_command_timeout_s", value=0.5)])[0]
        assert ok.successful and sim.p["stale_command_timeout_s"] == 0.5
        bad = sim.set_parameters([Parameter("controller_timeout_s", value=-1.0)])[0]
        assert not bad.successful and "controller_timeout_s" in bad.reason
        ro = sim.set_parameters([Parameter("dispersion_altitude_m", value=0.0)])[0]
        assert not ro.successful and "read-only" in ro.reason
    finally:
        ctl.destroy_node()
        sim.destroy_node()


def test_paramspec_check_is_strict_at_open_ends():
    spec = ParamSpec("x", 1.0, "a value, s", lo=0.0, hi=2.0, lo_open=True)
    assert spec.check(0.0) is not None and spec.check(1e-9) is None and spec.check(2.0) is None
    assert spec.check(float("nan")) is not None and "(0, 2]" in spec.check(3.0)


def test_loop_stats_latency_jitter_and_deadline_misses():
    period = 0.01
    stats = LoopStats(period, 0.0)
    # Ten on-time ticks 100 us late each, one tick that overruns, and one skipped period.
    for n in range(1, 11):
        stats.start(n * period + 1e-4)
        assert not stats.finish(n * period + 2e-4)
    stats.start(11 * period + 1e-4)
    assert stats.finish(12 * period + 1e-3)  # the work ended after the next release
    stats.start(13 * period + 5e-4)  # release 12 never ran
    s = stats.summary()
    assert s["ticks"] == 12 and s["skipped_periods"] == 1 and s["deadline_misses"] == 2
    assert s["latency_p99_us"] == pytest.approx(500.0, abs=10.0)
    assert s["jitter_max_us"] == pytest.approx(period * 1e6 + 400.0, abs=1.0)
