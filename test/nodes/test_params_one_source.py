"""The nodes' parameters and tf-fly's options come from tf_core.parameters: every node parameter of a core
field has that field's range converted to SI (in the spec and in the descriptor ROS shows), and its
default is the scenario's value converted; tf-fly refuses exactly outside the core ranges."""

from __future__ import annotations

import argparse
import re

import pytest
from node_test_support import params

from tf_bringup.fly_args import build_parser, check_arguments
from tf_controller_node import parameters as controller_parameters
from tf_controller_node.controller_node import ControllerNode
from tf_core.errors import InputError
from tf_core.parameters import (
    DISPERSION,
    FLIGHT,
    FLY_UP,
    LAW,
    NMPC,
    PLANT_ERROR,
    SIMULATION,
    WIND,
    Field,
    from_node_parameters,
)
from tf_core.protection import SI_FIELDS
from tf_core.scenarios import load_scenario
from tf_sim_node import parameters as sim_parameters
from tf_sim_node.sim_node import SimNode

pytestmark = pytest.mark.ros


def _si(fields, prefix=""):
    return {prefix + f.si().name: f for f in fields.values()}


SIM_FIELDS = {
    **{k: SIMULATION[k] for k in ("rate_hz", "substeps", "ground_contact")},
    **_si(DISPERSION, "dispersion_"),
    **_si(PLANT_ERROR),
    **_si(WIND, "wind_"),
    **_si(FLIGHT),
}
"""Sim node parameter name -> the core field it must be built from."""
CONTROLLER_FIELDS = {
    "rate_hz": SIMULATION["rate_hz"],
    **_si(LAW),
    "reference_timeout_s": FLIGHT["reference_timeout_s"],
    **{f"nmpc_{NMPC[k].si().name}": NMPC[k] for k in controller_parameters.NMPC_NODE_FIELDS},
    **{f.name: FLY_UP[f.field] for f in SI_FIELDS},
}


def _same_range(spec, field: Field):
    si = field.si()
    assert (spec.lo, spec.hi, spec.lo_open, spec.hi_open, spec.choices) == (
        si.lo,
        si.hi,
        si.lo_open,
        si.hi_open,
        si.choices,
    ), spec.name
    assert type(spec.default).__name__ == si.kind, spec.name


@pytest.mark.parametrize("scenario", ["case1", "wind600", "model_error"])
def test_sim_parameters_are_the_core_fields_in_si(scenario):
    sc = load_scenario(scenario)
    specs = {s.name: s for s in sim_parameters.specs(scenario)}
    assert set(SIM_FIELDS) <= set(specs)
    for name, field in SIM_FIELDS.items():
        _same_range(specs[name], field)
    assert specs["dispersion_gamma_rad"].default == DISPERSION["gamma_deg"].to_si(sc.dispersion.gamma_deg)
    assert specs["wind_amplitude_mps"].default == (sc.wind.amplitude_fps * 0.3048 if sc.wind else 0.0)
    assert specs["wind_amplitude_mps"].hi == pytest.approx(304.8, rel=1e-15)
    assert specs["dispersion_altitude_m"].lo == pytest.approx(-3048.0, rel=1e-15)


@pytest.mark.parametrize("scenario", ["case1", "wind600"])
def test_controller_parameters_are_the_core_fields_in_si(scenario):
    sc = load_scenario(scenario)
    specs = {s.name: s for s in controller_parameters.specs(scenario)}
    assert set(CONTROLLER_FIELDS) <= set(specs)
    for name, field in CONTROLLER_FIELDS.items():
        _same_range(specs[name], field)
    # the scenario's law, back from the node's SI defaults (the schedule's edges are in m on the node)
    node_law = from_node_parameters(LAW, {n: spec.default for n, spec in specs.items()})
    assert node_law.keys() == sc.law.as_dict().keys()
    assert all(node_law[k] == pytest.approx(v, rel=1e-15) for k, v in sc.law.as_dict().items())
    assert specs["nmpc_clearance_margin_m"].default == NMPC["clearance_margin_ft"].default * 0.3048


def test_descriptors_seen_by_ros_carry_the_core_ranges(context):
    sim = SimNode(context=context, parameter_overrides=params(scenario="wind600"))
    ctl = ControllerNode(context=context)
    try:
        for node, fields in ((sim, SIM_FIELDS), (ctl, CONTROLLER_FIELDS)):
            names = list(fields)
            for name, d in zip(names, node.describe_parameters(names), strict=True):
                si = fields[name].si()
                if si.kind == "float":
                    (r,) = d.floating_point_range
                    assert (r.from_value, r.to_value) == (si.lo, si.hi), name
                elif si.kind == "int":
                    (r,) = d.integer_range
                    assert (r.from_value, r.to_value) == (si.lo, si.hi), name
                if si.unit != "1":
                    assert f", {si.unit}" in d.description, (name, d.description)  # the SI unit shown
    finally:
        sim.destroy_node()
        ctl.destroy_node()


def _args(*argv) -> argparse.Namespace:
    return build_parser().parse_args(list(argv))


def test_tf_fly_options_are_checked_against_the_core_ranges():
    rate, max_t = SIMULATION["rate_hz"], FLIGHT["max_flight_time_s"]
    assert _args().rate == rate.default and _args().max_flight_time == max_t.default
    check_arguments(_args("--rate", repr(rate.hi), "--max-flight-time", repr(max_t.hi)))
    for option, value, field in (
        ("--rate", rate.hi * (1 + 1e-9), rate),
        ("--rate", rate.lo, rate),
        ("--max-flight-time", max_t.lo, max_t),
        ("--max-flight-time", max_t.hi + 1e-6, max_t),
    ):
        with pytest.raises(InputError, match=rf"^{option} .*: allowed range {re.escape(field.range())} "):
            check_arguments(_args(option, repr(value)))
