"""ROS helpers shared by the terrain-following nodes (QoS, message packing, parameters, entry points)."""
