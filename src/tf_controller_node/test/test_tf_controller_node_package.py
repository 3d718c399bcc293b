"""tf_controller_node's own fast tests (run by ``colcon test``): the node starts with its declared parameters.

Each test starts rclpy in a context of its own (``ROS_DOMAIN_ID`` from the environment; keep DDS on
loopback with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` as ``scripts/test`` does).
"""

from __future__ import annotations

import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from tf_controller_node.controller_node import ControllerNode
from tf_ros.params import ParameterError


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx, args=[])
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_every_parameter_is_described_with_its_range(context):
    node = ControllerNode(context=context)
    try:
        names = [n for n in node.get_parameters_by_prefix("")
                 if n not in ("use_sim_time", "start_type_description_service")]
        assert {"mode", "rate_hz", "q_h", "max_iterations"} <= set(names)
        for name, d in zip(names, node.describe_parameters(names), strict=True):
            assert d.description, name
            value = node.get_parameter(name).value
            if isinstance(value, float):
                assert len(d.floating_point_range) == 1, name
            elif isinstance(value, int) and not isinstance(value, bool):
                assert len(d.integer_range) == 1, name
    finally:
        node.destroy_node()


def test_a_bad_value_at_start_names_the_parameter_and_its_range(context):
    with pytest.raises(ParameterError, match=r"max_iterations.*\[1, 10000\]"):
        ControllerNode(context=context, parameter_overrides=[Parameter("max_iterations", value=0)])
