"""Tests of tf_core.config: the default files load to the NOTES.md data, and every validation error of
issue 2 names the file, the dotted field and the allowed range.

Each error case edits one line of a copy of config/aircraft.yaml or config/reference.yaml (a plain text
substitution, so ``.nan`` and broken syntax reach the YAML parser as written) and loads the copy.
"""

from __future__ import annotations

import math
import pathlib
import re

import pytest

from tf_core.aircraft import BDH_1969_THRUST_KLBF
from tf_core.config import load_aircraft, load_reference_problem
from tf_core.errors import ConfigError

CONFIG_DIR = pathlib.Path(__file__).resolve().parents[2] / "config"

AIRCRAFT_YAML = (CONFIG_DIR / "aircraft.yaml").read_text(encoding="utf-8")
REFERENCE_YAML = (CONFIG_DIR / "reference.yaml").read_text(encoding="utf-8")
FIRST_THRUST_ROW = "- [24.2, 24.0, 20.3, 17.3, 14.5, 12.2, 10.2,  5.7,  3.4, 0.1]"


def _edited(tmp_path, text: str, old: str, new: str, name: str):
    """A copy of ``text`` with the single occurrence of ``old`` replaced, written to tmp_path/name."""
    assert text.count(old) == 1, f"test setup: {old!r} must occur exactly once in the default file"
    path = tmp_path / name
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


# ---------------------------------------------------------------------------------------------------
# The default files
# ---------------------------------------------------------------------------------------------------


def test_default_aircraft_matches_notes(aircraft):
    # NOTES.md "Aircraft model": W = 34,000 lb, S = 530 ft^2 (substitute), rho0 = 0.0023769 slug/ft^3,
    # H = 23,800 ft, -10 deg <= alpha <= 20 deg, 0 <= eta <= 1, and the BDH 1969 thrust table.
    assert aircraft.weight_lbf == 34_000.0
    assert aircraft.reference_area_ft2 == 530.0
    assert aircraft.atmosphere.rho0_slug_ft3 == 0.0023769
    assert aircraft.atmosphere.scale_height_ft == 23_800.0
    assert aircraft.alpha_min_rad == pytest.approx(math.radians(-10.0), abs=1e-15)
    assert aircraft.alpha_max_rad == pytest.approx(math.radians(20.0), abs=1e-15)
    assert (aircraft.eta_min, aircraft.eta_max) == (0.0, 1.0)
    assert aircraft.thrust.mach == (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8)
    assert aircraft.thrust.altitude_ft == (0.0, 5e3, 10e3, 15e3, 20e3, 25e3, 30e3, 40e3, 50e3, 70e3)
    # klbf in the file -> lbf in the model; two cells checked against NOTES.md's table directly.
    assert aircraft.thrust.thrust_lbf[0][0] == pytest.approx(24_200.0, abs=1e-9)
    assert aircraft.thrust.thrust_lbf[9][2] == pytest.approx(45_700.0, abs=1e-9)
    for row_file, row_notes in zip(aircraft.thrust.thrust_lbf, BDH_1969_THRUST_KLBF, strict=True):
        assert row_file == pytest.approx([1000.0 * t for t in row_notes], abs=1e-9)


def test_default_reference_problem_matches_notes(problem, terrain):
    # NOTES.md "Reference trajectory" / Eqs. 45-46 and Sec. IV: band 0.3-0.7, phi = 0.5, step 1e-4.
    # The boundary altitudes and angles are left to the terrain (h* = F): the default terrain's ends.
    assert problem.initial_altitude_ft is None and problem.final_gamma_deg is None
    problem = problem.resolved(terrain)
    # (the angles to the 1e-47 deg residue of cos(pi/2) in the bumps, see tf_core.terrain)
    initial = (problem.initial_altitude_ft, problem.initial_gamma_deg, problem.initial_speed_fps)
    final = (problem.final_altitude_ft, problem.final_gamma_deg, problem.final_speed_fps)
    assert initial == pytest.approx((200.0, 0.0, 557.5), rel=0, abs=1e-30)
    assert final == pytest.approx((640.0, 0.0, 1114.9), rel=0, abs=1e-30)
    assert (problem.eta_low, problem.eta_high, problem.phi, problem.step) == (0.3, 0.7, 0.5, 1e-4)


# ---------------------------------------------------------------------------------------------------
# Validation errors: (file, old text, new text, dotted field, pattern of the allowed range / reason)
# ---------------------------------------------------------------------------------------------------

AIRCRAFT_ERRORS = [
    pytest.param("weight_lbf: 34000.0", "", "weight_lbf", r"missing required key", id="missing-key"),
    pytest.param(
        "  scale_height_ft: 23800.0",
        "",
        "atmosphere.scale_height_ft",
        r"missing required key",
        id="missing-nested-key",
    ),
    pytest.param(
        "weight_lbf: 34000.0",
        "weight_lbf: 34000.0\nwing_span_ft: 40.0",
        "wing_span_ft",
        r"unknown key \(allowed keys here: aerodynamics, atmosphere, bounds, .*weight_lbf\)",
        id="unknown-key",
    ),
    pytest.param(
        "  cd0_factor: 1.0",
        "  cd0_factor: 1.0\n  cd1_factor: 1.0",
        "aerodynamics.cd1_factor",
        r"unknown key \(allowed keys here: cd0_coeffs, cd0_factor, cl_alpha_factor, "
        r"cl_alpha_per_rad_coeffs\)",
        id="unknown-nested-key",
    ),
    pytest.param(
        "weight_lbf: 34000.0",
        "weight_lbf: .nan",
        "weight_lbf",
        r"nan is not finite \(allowed range \(0, 1e\+07\]\)",
        id="nan",
    ),
    pytest.param(
        "scale_height_ft: 23800.0",
        "scale_height_ft: .inf",
        "atmosphere.scale_height_ft",
        r"inf is not finite \(allowed range \(0, 1e\+06\]\)",
        id="inf",
    ),
    pytest.param(
        "weight_lbf: 34000.0",
        "weight_lbf: 0.0",
        "weight_lbf",
        r"0 is outside the allowed range \(0, 1e\+07\]",
        id="weight-zero",
    ),
    pytest.param(
        "weight_lbf: 34000.0",
        "weight_lbf: -34000.0",
        "weight_lbf",
        r"-34000 is outside the allowed range \(0, 1e\+07\]",
        id="weight-negative",
    ),
    pytest.param(
        "weight_lbf: 34000.0",
        "weight_lbf: heavy",
        "weight_lbf",
        r"expected a number, got 'heavy'",
        id="weight-not-a-number",
    ),
    pytest.param(
        "mach: [0.0, 0.2, 0.4,",
        "mach: [0.0, 0.4, 0.4,",
        "thrust.mach[2]",
        r"values must be strictly increasing, but 0.4 follows 0.4",
        id="mach-axis-repeated",
    ),
    pytest.param(
        "altitude_ft: [0.0, 5000.0,",
        "altitude_ft: [6000.0, 5000.0,",
        "thrust.altitude_ft[1]",
        r"values must be strictly increasing, but 5000.0 follows 6000.0",
        id="altitude-axis-decreasing",
    ),
    pytest.param(
        FIRST_THRUST_ROW,
        FIRST_THRUST_ROW.replace(", 0.1]", ", 0.1, 0.0]"),
        "thrust.max_thrust_klbf[0]",
        r"expected 10 values \(one per altitude\)",
        id="thrust-row-long",
    ),
    pytest.param(
        "  alpha_min_deg: -10.0",
        "  alpha_min_deg: 25.0",
        "bounds.alpha_max_deg",
        r"20 must be greater than alpha_min_deg = 25",
        id="alpha-bounds-reversed",
    ),
    pytest.param(
        "  alpha_max_deg: 20.0",
        "  alpha_max_deg: 90.0",
        "bounds.alpha_max_deg",
        r"90 is outside the allowed range \(-90, 90\)",
        id="alpha-max-out-of-range",
    ),
    pytest.param(
        "  eta_min: 0.0 ",
        "  eta_min: 1.0 ",
        "bounds.eta_max",
        r"1 must be greater than eta_min = 1",
        id="eta-bounds-reversed",
    ),
    pytest.param(
        "  eta_max: 1.0",
        "  eta_max: 1.5",
        "bounds.eta_max",
        r"1.5 is outside the allowed range \[0, 1\]",
        id="eta-max-out-of-range",
    ),
    pytest.param(
        "substitutes: [reference_area_ft2, thrust]",
        "substitutes: [weight_lbf]",
        "substitutes",
        r"a list drawn from reference_area_ft2, thrust",
        id="bad-substitute",
    ),
]


@pytest.mark.parametrize(("old", "new", "field", "reason"), AIRCRAFT_ERRORS)
def test_aircraft_validation_error(tmp_path, old, new, field, reason):
    path = _edited(tmp_path, AIRCRAFT_YAML, old, new, "aircraft.yaml")
    with pytest.raises(ConfigError, match=re.escape(f"{path}: {field}: ") + reason) as info:
        load_aircraft(path)
    assert info.value.source == str(path)
    assert info.value.field == field


THRUST_ROW_ERRORS = [
    # (new first row, dotted field, reason, reason as first reported)
    pytest.param(
        FIRST_THRUST_ROW.replace(", 0.1]", "]"),
        "thrust.max_thrust_klbf[0]",
        r"expected 10 values",
        r"10 values, got 9",
        id="row-short",
    ),
    pytest.param(
        FIRST_THRUST_ROW.replace("24.2", "-1.0"),
        "thrust.max_thrust_klbf[0][0]",
        r"-1 is outside the allowed range \[0, 10000\]",
        r"-1 is outside the allowed range \[0, 10000\]",
        id="element-negative",
    ),
]


@pytest.mark.parametrize(("new", "field", "reason", "reason_today"), THRUST_ROW_ERRORS)
def test_thrust_row_error_exact_field(tmp_path, new, field, reason, reason_today):
    path = _edited(tmp_path, AIRCRAFT_YAML, FIRST_THRUST_ROW, new, "aircraft.yaml")
    with pytest.raises(ConfigError, match=re.escape(f"{path}: {field}: ") + reason):
        load_aircraft(path)


def test_thrust_row_count_mismatch(tmp_path):
    # One row per Mach number (10); dropping the first row leaves 9.
    path = _edited(tmp_path, AIRCRAFT_YAML, "    " + FIRST_THRUST_ROW + "\n", "", "aircraft.yaml")
    with pytest.raises(ConfigError, match=re.escape(f"{path}: thrust.max_thrust_klbf: expected 10 rows")):
        load_aircraft(path)


REFERENCE_ERRORS = [
    pytest.param(
        "  speed_fps: 557.5       # M 0.5", "", "initial.speed_fps", r"missing required key", id="missing-key"
    ),
    pytest.param(
        "phi: 0.5 ",
        "phi: 0.5\nmu: 0.5 ",
        "mu",
        r"unknown key \(allowed keys here: description, "
        r"final, initial, phi, step, throttle_band\)",
        id="unknown-key",
    ),
    pytest.param(
        "  speed_fps: 557.5 ",
        "  speed_fps: 557.5\n  mach: 0.5 ",
        "initial.mach",
        r"unknown key \(allowed keys here: altitude_ft, gamma_deg, speed_fps\)",
        id="unknown-nested-key",
    ),
    pytest.param(
        "phi: 0.5 ", "phi: .nan ", "phi", r"nan is not finite \(allowed range \(0, 1\)\)", id="phi-nan"
    ),
    pytest.param(
        "  speed_fps: 1114.9 ",
        "  speed_fps: -.inf ",
        "final.speed_fps",
        r"-inf is not finite \(allowed range \(0, 10000\]\)",
        id="speed-inf",
    ),
    pytest.param("phi: 0.5 ", "phi: 0.0 ", "phi", r"0 is outside the allowed range \(0, 1\)", id="phi-zero"),
    pytest.param("phi: 0.5 ", "phi: 1.0 ", "phi", r"1 is outside the allowed range \(0, 1\)", id="phi-one"),
    pytest.param(
        "phi: 0.5 ", "phi: 1.5 ", "phi", r"1.5 is outside the allowed range \(0, 1\)", id="phi-above"
    ),
    pytest.param(
        "  eta_low: 0.3",
        "  eta_low: 0.8",
        "throttle_band.eta_high",
        r"0.7 must be greater than eta_low = 0.8",
        id="throttle-band-reversed",
    ),
    pytest.param(
        "  eta_high: 0.7",
        "  eta_high: 0.3",
        "throttle_band.eta_high",
        r"0.3 must be greater than eta_low = 0.3",
        id="throttle-band-empty",
    ),
    pytest.param(
        "  speed_fps: 557.5 ",
        "  speed_fps: 0.0 ",
        "initial.speed_fps",
        r"0 is outside the allowed range \(0, 10000\]",
        id="speed-zero",
    ),
    pytest.param(
        "step: 1.0e-4 ",
        "step: 0.02 ",
        "step",
        r"0.02 is outside the allowed range \(0, 0.01\]",
        id="step-too-large",
    ),
]


@pytest.mark.parametrize(("old", "new", "field", "reason"), REFERENCE_ERRORS)
def test_reference_validation_error(tmp_path, old, new, field, reason):
    path = _edited(tmp_path, REFERENCE_YAML, old, new, "reference.yaml")
    with pytest.raises(ConfigError, match=re.escape(f"{path}: {field}: ") + reason) as info:
        load_reference_problem(path)
    assert info.value.field == field


@pytest.mark.parametrize(
    ("text", "old", "new", "loader"),
    [
        pytest.param(
            AIRCRAFT_YAML, "weight_lbf: 34000.0", "weight_lbf: [34000.0", load_aircraft, id="aircraft"
        ),
        pytest.param(REFERENCE_YAML, "phi: 0.5 ", "phi: {0.5 ", load_reference_problem, id="reference"),
    ],
)
def test_invalid_yaml_syntax_names_file_and_line(tmp_path, text, old, new, loader):
    path = _edited(tmp_path, text, old, new, "broken.yaml")
    edited_line = text.splitlines().index(next(ln for ln in text.splitlines() if old in ln)) + 1
    with pytest.raises(ConfigError, match=re.escape(f"{path}: line ") + r"\d+: not valid YAML: ") as info:
        loader(path)
    # The parser reports the edited line or one shortly after it (where it notices the open bracket).
    reported = int(info.value.field.split()[1])
    assert edited_line <= reported <= edited_line + 3


def test_missing_file_names_file(tmp_path):
    path = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError, match=re.escape(f"{path}: <file>: cannot read")):
        load_aircraft(path)


def test_document_not_a_mapping(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape(f"{path}: <root>: expected a mapping, got list")):
        load_reference_problem(path)
