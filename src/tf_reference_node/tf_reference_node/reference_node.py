"""Reference trajectory node: publishes the reference table, the terrain and the reference as paths.

The table comes from ``reference_file`` (the CSV written by ``tf-reference generate``) or, if that is
empty, is generated from the configuration files by inverse dynamics (about 1 s, done while the node
is built, before it spins). It is published once on latched topics (reliable, transient_local, depth 1),
so late subscribers get it too:

* ``/tf/reference``: ``std_msgs/Float64MultiArray``, the whole table in SI (:mod:`tf_core.interface`);
* ``/tf/reference_path``, ``/tf/terrain_path``: ``nav_msgs/Path`` in frame ``terrain`` with
  ``path_poses`` poses, for visualisation; the terrain path is the raw ground (for a sampled ground
  every sample as well, so a bag holds the ground the flight was measured against); the points are
  :func:`tf_core.reference.path_points`'s.

The reference carries what it was built from (terrain and aircraft files and content hashes,
:func:`tf_core.flight_files.provenance`); the sim and the controller refuse to fly on another.
"""

from __future__ import annotations

from nav_msgs.msg import Path
from std_msgs.msg import Float64MultiArray

from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.errors import TfCoreError
from tf_core.flight_files import provenance
from tf_core.interface import LENGTH_M, TOPIC_REFERENCE, TOPIC_REFERENCE_PATH, TOPIC_TERRAIN_PATH
from tf_core.reference import ReferenceGenerator, ReferenceTable, path_points
from tf_core.units import ft_to_m
from tf_ros import qos
from tf_ros.loop import FlightNode
from tf_ros.messages import path_msg, reference_msg
from tf_ros.params import ParameterError, declare
from tf_ros.runner import run

from . import parameters

NODE_NAME = "tf_reference_node"
"""Default node name, also the executable name."""


class ReferenceNode(FlightNode):
    """Reference trajectory node (see the module docstring): the table is built and published once, in
    the constructor; the node then only keeps the latched topics."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        p = declare(self, parameters.specs())
        try:
            terrain = load_terrain(p["terrain_file"] or None)
            aircraft = load_aircraft(p["aircraft_file"] or None)
            if p["reference_file"]:
                self.table = ReferenceTable.load(p["reference_file"])
                source = p["reference_file"]
            else:
                gen = ReferenceGenerator(
                    aircraft, terrain, load_reference_problem(p["reference_problem_file"] or None)
                )
                self.table = gen.generate()
                source = "generated from the configuration files"
        except (TfCoreError, OSError) as exc:
            raise ParameterError(f"reference: {exc}") from None
        t = self.table
        points = path_points(t, terrain, p["path_poses"])
        ref = t.at(points.reference_X)
        ground_m = ft_to_m(terrain.ground_ft(points.ground_x_ft))
        self.provenance = provenance(terrain, aircraft, p["terrain_file"], p["aircraft_file"])
        self.reference_pub = self.create_publisher(Float64MultiArray, TOPIC_REFERENCE, qos.LATCHED)
        self.reference_path_pub = self.create_publisher(Path, TOPIC_REFERENCE_PATH, qos.LATCHED)
        self.terrain_path_pub = self.create_publisher(Path, TOPIC_TERRAIN_PATH, qos.LATCHED)
        self.reference_pub.publish(reference_msg(t, self.provenance))
        self.reference_path_pub.publish(path_msg(points.reference_X * LENGTH_M, ref.h * LENGTH_M, ref.gamma))
        self.terrain_path_pub.publish(path_msg(ft_to_m(points.ground_x_ft), ground_m))
        self.get_logger().info(
            f"reference published ({source}): {len(t.X)} rows, x_f = {t.x_final * LENGTH_M:.1f} m, "
            f"flight time {t.flight_time_s:.2f} s"
        )


def main(args: list[str] | None = None) -> int:
    """Console-script entry point: publish, then spin (keeping the latched topics) until Ctrl-C."""
    return run(ReferenceNode, NODE_NAME, args)


if __name__ == "__main__":
    raise SystemExit(main())
