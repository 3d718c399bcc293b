"""Predictive terrain-following controller node.

Skeleton of issue 2: the node starts, spins and shuts down cleanly, and declares no parameters, topics
or timers yet; issue 4 gives it its interfaces. Run it as ``tf_controller_node --ros-args ...``.
"""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

NODE_NAME = 'tf_controller_node'
"""Default node name, also the executable name."""


class ControllerNode(Node):
    """Predictive terrain-following controller node.

    A ``Node`` subclass so that tests can compose it with the other nodes on one executor.
    """

    def __init__(self, node_name: str = NODE_NAME) -> None:
        super().__init__(node_name)
        self.get_logger().debug('started (skeleton: no interfaces declared yet)')


def main(args: list[str] | None = None) -> None:
    """Console-script entry point: run the node until Ctrl-C or an external shutdown."""
    rclpy.init(args=args)
    node = None
    try:
        node = ControllerNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
