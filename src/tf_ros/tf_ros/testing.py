"""What the node packages' own tests (``colcon test``) share: a context per test, and the check that
every declared parameter has a description and, if it is a number, its range.

Each test starts rclpy in a context of its own (``ROS_DOMAIN_ID`` from the environment; keep DDS on
loopback with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` as ``scripts/test`` does).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager

import rclpy
from rclpy.context import Context
from rclpy.node import Node

IMPLICIT_PARAMETERS = ("use_sim_time", "start_type_description_service")
"""Declared by rclpy itself, not by the node."""


@contextmanager
def rclpy_context() -> Iterator[Context]:
    """An initialised rclpy context, shut down afterwards."""
    ctx = Context()
    rclpy.init(context=ctx, args=[])
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def check_parameters_described(
    make_node: Callable[..., Node], context: Context, required: Iterable[str]
) -> None:
    """Build the node with its defaults; ``required`` are among its parameters, and every parameter
    has a description, a float one a floating-point range, an integer one an integer range."""
    node = make_node(context=context)
    try:
        names = [n for n in node.get_parameters_by_prefix("") if n not in IMPLICIT_PARAMETERS]
        assert set(required) <= set(names)
        for name, d in zip(names, node.describe_parameters(names), strict=True):
            assert d.description, name
            value = node.get_parameter(name).value
            if isinstance(value, float):
                assert len(d.floating_point_range) == 1, name
            elif isinstance(value, int) and not isinstance(value, bool):
                assert len(d.integer_range) == 1, name
    finally:
        node.destroy_node()
