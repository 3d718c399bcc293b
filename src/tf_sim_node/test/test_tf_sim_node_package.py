"""tf_sim_node's own fast tests (run by ``colcon test``): the node starts with its declared parameters
(a context of its own per test: :func:`tf_ros.testing.rclpy_context`)."""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

from tf_ros.params import ParameterError
from tf_ros.testing import check_parameters_described, rclpy_context
from tf_sim_node.sim_node import SimNode


@pytest.fixture
def context():
    with rclpy_context() as ctx:
        yield ctx


def test_every_parameter_is_described_with_its_range(context):
    check_parameters_described(SimNode, context, {"mode", "rate_hz", "substeps", "scenario"})


def test_a_bad_value_at_start_names_the_parameter_and_its_range(context):
    with pytest.raises(ParameterError, match=r"rate_hz.*\(0, 10000\]"):
        SimNode(context=context, parameter_overrides=[Parameter("rate_hz", value=-5.0)])
