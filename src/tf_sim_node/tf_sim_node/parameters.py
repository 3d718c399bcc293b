"""The sim node's parameters: one :class:`~tf_ros.params.ParamSpec` each (default, unit, range).

``scenario`` is declared first (:data:`SCENARIO`): the others take their defaults from it
(:func:`specs`).
"""

from __future__ import annotations

from tf_core.scenarios import GROUND_CONTACT_MODES, load_scenario
from tf_ros.params import ParamSpec
from tf_ros.realtime import loop_specs

from .flight import PlantSettings

MODES = ("lockstep", "realtime")

SCENARIO = ParamSpec("scenario", "case1", "scenario under config/scenarios/", read_only=True)


def specs(scenario_name: str) -> list[ParamSpec]:
    """The sim node's parameters, with defaults from the scenario (SI units)."""
    sc = load_scenario(scenario_name)
    ps = PlantSettings.from_scenario(sc)
    ro = True  # plant and timing settings are fixed for a flight
    return [
        ParamSpec(
            "mode",
            "lockstep",
            "time mode: lockstep (simulated time, /clock) or realtime (wall clock)",
            choices=MODES,
            read_only=ro,
        ),
        ParamSpec(
            "rate_hz",
            sc.simulation.rate_hz,
            "control rate, Hz (plant advances 1/rate_hz s per command)",
            lo=0.0,
            hi=10_000.0,
            lo_open=True,
            read_only=ro,
        ),
        ParamSpec(
            "substeps",
            sc.simulation.substeps,
            "RK4 sub-steps of the plant per control period",
            lo=1,
            hi=1000,
            read_only=ro,
        ),
        ParamSpec(
            "dispersion_altitude_m",
            ps.dispersion_altitude_m,
            "initial altitude minus reference at x = 0, m (Eqs. 53-54)",
            lo=-3048.0,
            hi=30480.0,
            read_only=ro,
        ),
        ParamSpec(
            "dispersion_speed_mps",
            ps.dispersion_speed_mps,
            "initial speed minus reference at x = 0, m/s",
            lo=-3048.0,
            hi=3048.0,
            read_only=ro,
        ),
        ParamSpec(
            "dispersion_gamma_rad",
            ps.dispersion_gamma_rad,
            "initial flight-path angle minus reference at x = 0, rad",
            lo=-1.55,
            hi=1.55,
            read_only=ro,
        ),
        ParamSpec(
            "cl_alpha_factor",
            ps.cl_alpha_factor,
            "plant lift-slope factor (Eq. 55), 1 = nominal",
            lo=0.0,
            hi=10.0,
            lo_open=True,
            read_only=ro,
        ),
        ParamSpec(
            "cd0_factor",
            ps.cd0_factor,
            "plant zero-lift drag factor (Eq. 55), 1 = nominal",
            lo=0.0,
            hi=10.0,
            read_only=ro,
        ),
        ParamSpec(
            "wind_amplitude_mps",
            ps.wind_amplitude_mps,
            "vertical wind amplitude w0 of Eq. 59, m/s (0 = no wind)",
            lo=-304.8,
            hi=304.8,
            read_only=ro,
        ),
        ParamSpec(
            "wind_wavelength_m",
            ps.wind_wavelength_m,
            "vertical wind wavelength of Eq. 59, m",
            lo=0.0,
            hi=3.048e6,
            lo_open=True,
            read_only=ro,
        ),
        ParamSpec(
            "ground_contact",
            sc.simulation.ground_contact,
            "at ground contact: stop the flight, or continue to x_f (the paper)",
            choices=GROUND_CONTACT_MODES,
            read_only=ro,
        ),
        ParamSpec(
            "clock_period_s",
            0.1,
            "lock-step: simulated time between /clock messages, s (0: at every control step); "
            "every message carries its own stamp, so only the nodes' ROS time is this coarse",
            lo=0.0,
            hi=3600.0,
            read_only=ro,
        ),
        ParamSpec(
            "max_flight_time_s",
            600.0,
            "simulated time after which the flight ends (time_limit), s",
            lo=0.0,
            hi=3600.0,
            lo_open=True,
            read_only=ro,
        ),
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
        ParamSpec(
            "reference_timeout_s", 30.0, "longest wait for /tf/reference at start, s", lo=0.1, hi=3600.0
        ),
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
            "campaign_flight", 0, "the flight index K in campaign_dir", lo=0, hi=10_000_000, read_only=ro
        ),
        *loop_specs(),
    ]
