"""The sim node's parameters: one :class:`~tf_ros.params.ParamSpec` each (default, unit, range).

``scenario`` is declared first (:data:`SCENARIO`): the others take their defaults from it
(:func:`specs`).
"""

from __future__ import annotations

from tf_core.parameters import CAMPAIGN, CODE, DISPERSION, FLIGHT, PLANT_ERROR, RUN, SIMULATION, WIND
from tf_core.scenarios import load_scenario
from tf_ros.params import ParamSpec
from tf_ros.realtime import loop_specs

MODES = RUN["mode"].choices

SCENARIO = ParamSpec("scenario", "case1", "scenario under config/scenarios/", read_only=True)


def specs(scenario_name: str) -> list[ParamSpec]:
    """The sim node's parameters, with defaults from the scenario (SI units)."""
    sc = load_scenario(scenario_name)
    ro = True  # plant and timing settings are fixed for a flight
    return [
        ParamSpec.from_field(RUN["mode"], read_only=ro),
        ParamSpec.from_field(
            SIMULATION["rate_hz"],
            value=sc.simulation.rate_hz,
            description="control rate, {unit} (plant advances 1/rate_hz s per command)",
            read_only=ro,
        ),
        ParamSpec.from_field(SIMULATION["substeps"], value=sc.simulation.substeps, read_only=ro),
        *(
            ParamSpec.from_field(f, prefix="dispersion_", value=getattr(sc.dispersion, k), read_only=ro)
            for k, f in DISPERSION.items()
        ),
        ParamSpec.from_field(PLANT_ERROR["cl_alpha_factor"], value=sc.cl_alpha_factor, read_only=ro),
        ParamSpec.from_field(PLANT_ERROR["cd0_factor"], value=sc.cd0_factor, read_only=ro),
        ParamSpec.from_field(
            WIND["amplitude_fps"],
            prefix="wind_",
            value=sc.wind.amplitude_fps if sc.wind else 0.0,
            read_only=ro,
        ),
        ParamSpec.from_field(
            WIND["wavelength_ft"],
            prefix="wind_",
            value=sc.wind.wavelength_ft if sc.wind else WIND["wavelength_ft"].default,
            read_only=ro,
        ),
        ParamSpec.from_field(SIMULATION["ground_contact"], value=sc.simulation.ground_contact, read_only=ro),
        ParamSpec.from_field(CODE["model_code"], read_only=ro),
        ParamSpec(
            "clock_period_s",
            0.1,
            "lock-step: simulated time between /clock messages, s (0: at every control step); "
            "every message carries its own stamp, so only the nodes' ROS time is this coarse",
            lo=0.0,
            hi=3600.0,
            read_only=ro,
        ),
        ParamSpec.from_field(FLIGHT["max_flight_time_s"], read_only=ro),
        ParamSpec(
            "controller_timeout_s",
            10.0,
            "longest wait for a command (lock-step: for the command of a state; real time: "
            "since the last command) before the flight ends with controller_timeout, s",
            lo=0.05,
            hi=3600.0,
        ),
        ParamSpec(
            "stale_command_timeout_s",
            0.1,
            "real time: a command older than this is reported stale (controller lost), s",
            lo=0.001,
            hi=60.0,
        ),
        ParamSpec.from_field(FLIGHT["reference_timeout_s"]),
        ParamSpec(
            "wait_for_subscribers",
            1,
            "the flight starts once /tf/state has this many subscriptions (controller, monitors)",
            lo=0,
            hi=100,
            read_only=ro,
        ),
        ParamSpec("exit_on_end", False, "exit the process after the final status", read_only=ro),
        ParamSpec("aircraft_file", "", "aircraft YAML (empty: config/aircraft.yaml)", read_only=ro),
        ParamSpec("terrain_file", "", "terrain YAML (empty: config/terrain.yaml)", read_only=ro),
        ParamSpec(
            "campaign_dir",
            "",
            "fly one flight of this tf-campaign run directory instead of the scenario's plant "
            "(its drawn dispersions, plant errors, wind and actuators; empty: off)",
            read_only=ro,
        ),
        ParamSpec(
            "campaign_flight",
            0,
            "the flight index K in campaign_dir",
            lo=0,
            hi=CAMPAIGN["flights"].hi,
            read_only=ro,
        ),
        *loop_specs(),
    ]
