"""The controller node's parameters: one :class:`~tf_ros.params.ParamSpec` each (default, unit, range).

``scenario`` is declared first (:data:`SCENARIO`): the weights take their defaults from it
(:func:`specs`); the fly-up's are :func:`fly_up_specs` (also what tf-fly's core comparison flies).
"""

from __future__ import annotations

from tf_core.interface import TOPIC_REFERENCE
from tf_core.nmpc import SOLVERS, NmpcParameters
from tf_core.protection import SI_FIELDS, FlyUpParameters
from tf_core.scenarios import load_scenario
from tf_ros.params import ParamSpec
from tf_ros.realtime import loop_specs

MODES = ("lockstep", "realtime")
LAWS = ("predictive", "nmpc")

SCENARIO = ParamSpec(
    "scenario",
    "case1",
    "scenario under config/scenarios/ (defaults of the weights)",
    read_only=True,
)


def specs(scenario_name: str) -> list[ParamSpec]:
    """The controller's parameters; weights default to the scenario's (ranges as LawParameters)."""
    sc = load_scenario(scenario_name)
    law = sc.law
    nm = NmpcParameters()
    return [
        ParamSpec(
            "law",
            "predictive",
            "predictive (the paper's law, Eqs. 47-52) or nmpc (the CasADi NMPC peer, tf_core.nmpc)",
            choices=LAWS,
            read_only=True,
        ),
        ParamSpec(
            "nmpc_horizon_steps", nm.horizon_steps, "nmpc: shooting intervals N", lo=1, hi=500, read_only=True
        ),
        ParamSpec(
            "nmpc_step",
            nm.step,
            "nmpc: interval length in dimensionless downrange X (0.01: about 386 ft)",
            lo=0.0,
            hi=0.1,
            lo_open=True,
            read_only=True,
        ),
        ParamSpec("nmpc_solver", nm.solver, "nmpc: NLP solver", choices=SOLVERS, read_only=True),
        ParamSpec(
            "nmpc_max_iterations",
            nm.max_iterations,
            "nmpc: solver iteration cap",
            lo=1,
            hi=10_000,
            read_only=True,
        ),
        ParamSpec(
            "nmpc_clearance", nm.clearance, "nmpc: hold h >= ground + margin over the horizon", read_only=True
        ),
        ParamSpec(
            "nmpc_clearance_margin_m",
            nm.clearance_margin_ft * 0.3048,
            "nmpc: margin over the ground (terrain without its set clearance), m",
            lo=0.0,
            hi=3048.0,
            read_only=True,
        ),
        ParamSpec(
            "mode",
            "lockstep",
            "lockstep (solve on each state) or realtime (wall-clock timer)",
            choices=MODES,
            read_only=True,
        ),
        ParamSpec(
            "rate_hz",
            sc.simulation.rate_hz,
            "control rate, Hz (realtime: timer rate; both: the deadline is 1/rate_hz)",
            lo=0.0,
            hi=10_000.0,
            lo_open=True,
            read_only=True,
        ),
        ParamSpec(
            "delta",
            law.delta,
            "prediction horizon in dimensionless downrange X (Eq. 52)",
            lo=0.0,
            hi=1.0,
            lo_open=True,
        ),
        ParamSpec("q_h", law.q_h, "altitude error weight Q_h (Eq. 9), dimensionless", lo=0.0, hi=1e12),
        ParamSpec("q_v", law.q_v, "speed error weight Q_V (Eq. 9), dimensionless", lo=0.0, hi=1e12),
        ParamSpec(
            "q_gamma", law.q_gamma, "flight-path error weight Q_gamma (Eq. 9), dimensionless", lo=0.0, hi=1e12
        ),
        ParamSpec(
            "r_eta", law.r_eta, "throttle weight R1 (Eq. 9), dimensionless", lo=0.0, hi=1e12, lo_open=True
        ),
        ParamSpec(
            "r_alpha",
            law.r_alpha,
            "angle-of-attack weight R2 (Eq. 9), dimensionless",
            lo=0.0,
            hi=1e12,
            lo_open=True,
        ),
        ParamSpec(
            "tolerance",
            law.tolerance,
            "fixed-point tolerance on eta [1] and alpha [rad] (Eq. 16)",
            lo=0.0,
            hi=1.0,
            lo_open=True,
        ),
        ParamSpec(
            "max_iterations", law.max_iterations, "fixed-point iteration cap (Eqs. 15-16)", lo=1, hi=10_000
        ),
        ParamSpec(
            "reference_timeout_s",
            30.0,
            f"longest wait for {TOPIC_REFERENCE} at start before exiting with status 1, s",
            lo=0.1,
            hi=3600.0,
            read_only=True,  # the wait is armed once, at start
        ),
        ParamSpec(
            "aircraft_file",
            "",
            "controller's (nominal) aircraft YAML (empty: config/aircraft.yaml)",
            read_only=True,
        ),
        *fly_up_specs(),
        *loop_specs(),
    ]


def fly_up_specs() -> list[ParamSpec]:
    """Fly-up protection (tf_core.protection): on/off, the terrain it guards against, and its settings
    (defaults and ranges those of FlyUpParameters, in SI)."""
    defaults = FlyUpParameters()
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
        lo, hi, lo_open = FlyUpParameters.LIMITS[f.field]
        specs.append(
            ParamSpec(
                f.name,
                getattr(defaults, f.field) * f.to_si,
                f"fly-up: {f.description}",
                lo=lo * f.to_si,
                hi=hi * f.to_si,
                lo_open=lo_open,
                hi_open=f.field == "climb_gamma_deg",
                read_only=True,
            )
        )
    return specs
