"""The controller node's parameters: one :class:`~tf_ros.params.ParamSpec` each (default, unit, range).

``scenario`` is declared first (:data:`SCENARIO`): the weights take their defaults from it
(:func:`specs`); the fly-up's are :func:`fly_up_specs` (also what tf-fly's core comparison flies).
"""

from __future__ import annotations

from tf_core.interface import TOPIC_REFERENCE
from tf_core.parameters import CODE, FLIGHT, FLY_UP, LAW, NMPC, RUN, SIMULATION
from tf_core.protection import SI_FIELDS
from tf_core.scenarios import load_scenario
from tf_ros.params import ParamSpec
from tf_ros.realtime import CONTROLLER_LOCKSTEP_SPIN_S, loop_specs

MODES = RUN["mode"].choices
LAWS = RUN["law"].choices
NMPC_NODE_FIELDS = ("horizon_steps", "step", "solver", "max_iterations", "clearance", "clearance_margin_ft")
"""The NmpcParameters fields the node sets (``nmpc_<name>``, in SI); the others keep their defaults."""

SCENARIO = ParamSpec(
    "scenario",
    "case1",
    "scenario under config/scenarios/ (defaults of the weights)",
    read_only=True,
)


def specs(scenario_name: str) -> list[ParamSpec]:
    """The controller's parameters; weights default to the scenario's (ranges: tf_core.parameters)."""
    sc = load_scenario(scenario_name)
    return [
        ParamSpec.from_field(RUN["law"], read_only=True),
        *(
            ParamSpec.from_field(NMPC[k], prefix="nmpc_", context="nmpc: ", read_only=True)
            for k in NMPC_NODE_FIELDS
        ),
        ParamSpec.from_field(
            RUN["mode"],
            description="lockstep (solve on each state) or realtime (wall-clock timer)",
            read_only=True,
        ),
        ParamSpec.from_field(
            SIMULATION["rate_hz"],
            value=sc.simulation.rate_hz,
            description="control rate, {unit} (realtime: timer rate; both: the deadline is 1/rate_hz)",
            read_only=True,
        ),
        *(ParamSpec.from_field(f, value=getattr(sc.law, k)) for k, f in LAW.items()),
        ParamSpec.from_field(
            FLIGHT["reference_timeout_s"],
            description=f"longest wait for {TOPIC_REFERENCE} at start before exiting with status 1, {{unit}}",
            read_only=True,  # the wait is armed once, at start
        ),
        ParamSpec(
            "aircraft_file",
            "",
            "controller's (nominal) aircraft YAML (empty: config/aircraft.yaml)",
            read_only=True,
        ),
        *fly_up_specs(),
        ParamSpec.from_field(CODE["model_code"], read_only=True),
        *loop_specs(lockstep_spin_s=CONTROLLER_LOCKSTEP_SPIN_S),
    ]


def fly_up_specs() -> list[ParamSpec]:
    """Fly-up protection (tf_core.protection): on/off, the terrain it guards against, and its settings
    (defaults and ranges those of tf_core.parameters.FLY_UP, in SI)."""
    specs = [
        ParamSpec("fly_up", True, "automatic fly-up protection (ground-collision monitor)", read_only=True),
        ParamSpec(
            "terrain_file",
            "",
            "terrain YAML of the ground that the fly-up and the NMPC's clearance guard "
            "(empty: the scenario's, else config/terrain.yaml)",
            read_only=True,
        ),
    ]
    for f in SI_FIELDS:
        specs.append(ParamSpec.from_field(FLY_UP[f.field], name=f.name, context="fly-up: ", read_only=True))
    return specs
