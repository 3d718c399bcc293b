"""The controller node's fly-up parameters: SI, ranges from tf_core.protection.FlyUpParameters, refusal."""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

from tf_controller_node.controller_node import ControllerNode
from tf_controller_node.parameters import fly_up_specs
from tf_core.protection import FlyUpParameters, parameters_from_si
from tf_ros.params import ParameterError

pytestmark = pytest.mark.ros


def test_defaults_in_si_give_back_the_core_defaults():
    p = parameters_from_si({s.name: s.default for s in fly_up_specs()})
    for name, value in FlyUpParameters().as_dict().items():
        assert getattr(p, name) == pytest.approx(value, rel=1e-12), name
    specs = {s.name: s for s in fly_up_specs()}
    assert specs["fly_up"].default is True  # on by default for node flights
    assert specs["fly_up_min_clearance_m"].default == pytest.approx(50.0 * 0.3048)
    assert specs["fly_up_min_clearance_m"].hi == pytest.approx(5000.0 * 0.3048)


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("fly_up_min_clearance_m", -1.0, r"fly_up_min_clearance_m.*\[0, 1524\]"),
        ("fly_up_look_ahead_s", 0.0, r"fly_up_look_ahead_s.*\(0, 60\]"),
        ("fly_up_climb_angle_rad", 1.5, r"fly_up_climb_angle_rad.*\(0, 1.0472\)"),
        ("fly_up", 1.0, r"fly_up: expected a bool"),
    ],
)
def test_bad_fly_up_value_at_start_is_refused(context, name, value, match):
    with pytest.raises(ParameterError, match=match):
        ControllerNode(context=context, parameter_overrides=[Parameter(name, value=value)])


def test_fly_up_off_builds_no_monitor(context):
    node = ControllerNode(context=context, parameter_overrides=[Parameter("fly_up", value=False)])
    try:
        assert node.fly_up is None
    finally:
        node.destroy_node()
    node = ControllerNode(context=context)
    try:
        assert node.fly_up is not None and node.fly_up.params.min_clearance_ft == pytest.approx(50.0)
    finally:
        node.destroy_node()
