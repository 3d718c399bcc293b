"""The reference node's parameters: one :class:`~tf_ros.params.ParamSpec` each."""

from __future__ import annotations

from tf_core.reference.paths import PATH_POSES
from tf_ros.params import ParamSpec


def specs() -> list[ParamSpec]:
    """The reference node's parameters (files, and the poses of the visualisation paths)."""
    return [
        ParamSpec(
            "reference_file",
            "",
            "reference table CSV (tf-reference format); empty: generate from the configuration files",
            read_only=True,
        ),
        ParamSpec(
            "aircraft_file", "", "aircraft YAML for generation (empty: config/aircraft.yaml)", read_only=True
        ),
        ParamSpec("terrain_file", "", "terrain YAML (empty: config/terrain.yaml)", read_only=True),
        ParamSpec(
            "reference_problem_file",
            "",
            "reference problem YAML (empty: config/reference.yaml)",
            read_only=True,
        ),
        ParamSpec.from_field(PATH_POSES, read_only=True),
    ]
