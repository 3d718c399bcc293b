"""Tests of tf_core.aircraft and tf_core.units: Eqs. 20-23 and 39-44 with the NOTES.md data.

Expected values are computed independently of the module: the polynomials of Eqs. 41-42 are typed in
again from NOTES.md and evaluated with numpy.polynomial, and thrust expectations come from the NOTES.md
table (exact grid values and the mean of a cell's four corners).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from tf_core import units
from tf_core.aircraft import Aircraft, ThrustTable
from tf_core.errors import InputError

# NOTES.md "Aircraft model", retyped (not imported) so a typo in the module can not hide.
CL_ALPHA_NOTES = Polynomial([2.2371, 0.34008, -0.2615, 0.01085])  # Eq. 41, per rad
CD0_NOTES = Polynomial([0.0065, -0.0022187, -0.01649, 0.043848, -0.028402, 0.005493])  # Eq. 42
MACH_NOTES = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8]
ALT_NOTES_FT = [0.0, 5e3, 10e3, 15e3, 20e3, 25e3, 30e3, 40e3, 50e3, 70e3]
THRUST_NOTES_KLBF = np.array(
    [
        [24.2, 24.0, 20.3, 17.3, 14.5, 12.2, 10.2, 5.7, 3.4, 0.1],
        [28.0, 24.6, 21.1, 18.1, 15.2, 12.8, 10.7, 6.5, 3.9, 0.2],
        [28.3, 25.2, 21.9, 18.7, 15.9, 13.4, 11.2, 7.3, 4.4, 0.4],
        [30.8, 27.2, 23.8, 20.5, 17.3, 14.7, 12.3, 8.1, 4.9, 0.8],
        [34.5, 30.3, 26.6, 23.2, 19.8, 16.8, 14.1, 9.4, 5.6, 1.1],
        [37.9, 34.3, 30.4, 26.8, 23.3, 19.8, 16.8, 11.2, 6.8, 1.4],
        [36.1, 38.0, 34.9, 31.3, 27.3, 23.6, 20.1, 13.4, 8.3, 1.7],
        [34.3, 36.6, 38.5, 36.1, 31.6, 28.1, 24.2, 16.2, 10.0, 2.2],
        [32.5, 35.2, 42.1, 38.7, 35.7, 32.0, 28.1, 19.3, 11.9, 2.9],
        [30.7, 33.8, 45.7, 41.3, 39.8, 34.6, 31.1, 21.7, 13.3, 3.1],
    ]
)


# ---------------------------------------------------------------------------------------------------
# Eq. 20 scalings
# ---------------------------------------------------------------------------------------------------


def test_length_scale_is_vs_squared_over_g():
    # L = v_s^2 / g = 1114.9^2 / 32.174 = 1,243,002.01 / 32.174 = 38,633.74 ft (hand arithmetic).
    # NOTES.md prints 38,634.6 ft; that is 2.2e-5 off (NOTES.md arithmetic), the definition wins.
    assert units.LENGTH_SCALE_FT == pytest.approx(38_633.74, abs=0.01)
    assert units.LENGTH_SCALE_FT == pytest.approx(38_634.6, rel=3e-5)
    # v_s / g = 1114.9 / 32.174 = 34.652 s (units.py docstring; paper's time scale).
    assert units.TIME_SCALE_S == pytest.approx(34.652, abs=5e-4)
    assert units.TIME_SCALE_S == pytest.approx(1114.9 / 32.174, rel=1e-15)


def test_horizon_delta_is_193_ft():
    # Sec. IV text: delta = 0.005 "corresponds to 193 ft".
    assert units.dimensionless_to_ft(0.005) == pytest.approx(193.0, abs=0.5)
    assert units.dimensionless_to_ft(0.005) == pytest.approx(193.17, abs=0.01)  # 0.005 * 38,633.74


def test_final_downrange_is_1_6824():
    # NOTES.md: x_f = 65,000 ft <-> X_f ~ 1.6824; integration step 1e-4 ~ 3.9 ft.
    assert units.ft_to_dimensionless(65_000.0) == pytest.approx(1.6824, abs=1e-4)
    assert units.dimensionless_to_ft(1e-4) == pytest.approx(3.9, abs=0.05)


def test_speed_and_time_scalings():
    # V = v / v_s, so 557.5 ft/s is M 0.5 and 1114.9 ft/s is M 1.0 (Eqs. 45-46).
    assert units.fps_to_dimensionless(557.5) == pytest.approx(0.5, abs=1e-4)
    assert units.fps_to_dimensionless(1114.9) == 1.0
    # 70 s of flight is tau = 70 / 34.652 = 2.0201.
    assert units.seconds_to_dimensionless(70.0) == pytest.approx(2.0201, abs=1e-4)
    # SI: 1 dimensionless unit of length is 38,633.74 ft * 0.3048 = 11,775.56 m; speed 339.82 m/s.
    assert units.length_to_si(1.0) == pytest.approx(11_775.56, abs=0.01)
    assert units.speed_to_si(1.0) == pytest.approx(339.82, abs=0.005)


@pytest.mark.parametrize(
    ("forward", "inverse"),
    [
        (units.ft_to_dimensionless, units.dimensionless_to_ft),
        (units.fps_to_dimensionless, units.dimensionless_to_fps),
        (units.seconds_to_dimensionless, units.dimensionless_to_seconds),
        (units.length_to_si, units.length_from_si),
        (units.speed_to_si, units.speed_from_si),
    ],
)
def test_scalings_round_trip_on_floats_and_arrays(forward, inverse):
    values = np.array([-3.5, 0.0, 1e-4, 0.7, 1234.5])
    np.testing.assert_allclose(inverse(forward(values)), values, rtol=1e-15, atol=1e-18)
    assert inverse(forward(0.7)) == pytest.approx(0.7, rel=1e-15)


# ---------------------------------------------------------------------------------------------------
# Aerodynamics, Eqs. 41-42
# ---------------------------------------------------------------------------------------------------

MACHS = [0.0, 0.3, 0.5, 0.8, 0.95, 1.0, 1.2, 1.6]


@pytest.mark.parametrize("mach", MACHS)
def test_cl_alpha_and_cd0_against_notes_polynomials(aircraft, mach):
    assert aircraft.cl_alpha(mach) == pytest.approx(CL_ALPHA_NOTES(mach), rel=1e-13)
    assert aircraft.cd0(mach) == pytest.approx(CD0_NOTES(mach), rel=1e-12, abs=1e-15)


def test_cl_alpha_and_cd0_hand_values(aircraft):
    # By hand from NOTES.md: at M = 0 the constant terms; at M = 1 the coefficient sums,
    # C_Lalpha(1) = 2.2371 + 0.34008 - 0.2615 + 0.01085 = 2.32653,
    # C_D0(1) = 0.0065 - 0.0022187 - 0.01649 + 0.043848 - 0.028402 + 0.005493 = 0.0087303.
    assert aircraft.cl_alpha(0.0) == pytest.approx(2.2371, abs=1e-15)
    assert aircraft.cd0(0.0) == pytest.approx(0.0065, abs=1e-15)
    assert aircraft.cl_alpha(1.0) == pytest.approx(2.32653, abs=1e-12)
    assert aircraft.cd0(1.0) == pytest.approx(0.0087303, abs=1e-12)


def test_aerodynamics_array_path_matches_scalar(aircraft):
    machs = np.array(MACHS)
    np.testing.assert_allclose(aircraft.cl_alpha(machs), CL_ALPHA_NOTES(machs), rtol=1e-13)
    np.testing.assert_allclose(aircraft.cd0(machs), CD0_NOTES(machs), rtol=1e-12, atol=1e-15)
    assert aircraft.cl_alpha(machs).tolist() == [aircraft.cl_alpha(m) for m in MACHS]


def test_model_error_factors_scale_coefficients(aircraft):
    # Eq. 55: plant C_Lalpha = 0.7 C_Lalpha*, C_D0 = 2 C_D0*.
    plant = aircraft.with_model_error(0.7, 2.0)
    for mach in (0.5, 0.9, 1.0):
        assert plant.cl_alpha(mach) == pytest.approx(0.7 * CL_ALPHA_NOTES(mach), rel=1e-13)
        assert plant.cd0(mach) == pytest.approx(2.0 * CD0_NOTES(mach), rel=1e-12)
    assert aircraft.cl_alpha_factor == 1.0  # the original is untouched (frozen dataclass)


def test_state_terms_against_eq_23(aircraft):
    # q S / W = 1/2 rho0 exp(-y/H) v^2 S / W, with NOTES.md data, at y = 5,000 ft, M 0.8;
    # thrust there is the grid value 30.3 klbf, so A_Tmax = 30,300 / 34,000.
    y_ft, mach = 5000.0, 0.8
    v = mach * 1114.9
    qs_w = 0.5 * 0.0023769 * math.exp(-y_ft / 23_800.0) * v * v * 530.0 / 34_000.0
    terms = aircraft.state_terms(units.ft_to_dimensionless(y_ft), mach)
    assert terms.qs_w == pytest.approx(qs_w, rel=1e-13)
    assert terms.a_tmax == pytest.approx(30_300.0 / 34_000.0, rel=1e-13)
    assert terms.cl_alpha == pytest.approx(CL_ALPHA_NOTES(mach), rel=1e-13)
    assert terms.cd0 == pytest.approx(CD0_NOTES(mach), rel=1e-12)
    assert terms.thrust_clamped is False
    arr = aircraft.state_terms(np.array([units.ft_to_dimensionless(y_ft)]), np.array([mach]))
    for scalar, array in zip(terms, arr, strict=True):
        assert float(np.asarray(array)[0]) == pytest.approx(float(scalar), rel=1e-14)


# ---------------------------------------------------------------------------------------------------
# Thrust table (Eq. 22, bilinear; clamp and report outside)
# ---------------------------------------------------------------------------------------------------


def test_thrust_at_every_grid_point_is_the_table_value(aircraft):
    table = aircraft.thrust
    for i, mach in enumerate(MACH_NOTES):
        for j, alt in enumerate(ALT_NOTES_FT):
            sample = table(mach, alt)
            assert sample.thrust_lbf == pytest.approx(1000.0 * THRUST_NOTES_KLBF[i, j], abs=1e-9)
            assert sample.clamped is False
    m, y = np.meshgrid(MACH_NOTES, ALT_NOTES_FT, indexing="ij")
    sample = table(m, y)
    np.testing.assert_allclose(sample.thrust_lbf, 1000.0 * THRUST_NOTES_KLBF, atol=1e-9)
    assert not np.any(sample.clamped)


def test_thrust_at_cell_midpoints_is_mean_of_corners(aircraft):
    # Bilinear interpolation at a cell centre is the mean of its four corners.
    table = aircraft.thrust
    mm = 0.5 * (np.array(MACH_NOTES[:-1]) + np.array(MACH_NOTES[1:]))
    ym = 0.5 * (np.array(ALT_NOTES_FT[:-1]) + np.array(ALT_NOTES_FT[1:]))
    g = 1000.0 * THRUST_NOTES_KLBF
    expected = 0.25 * (g[:-1, :-1] + g[1:, :-1] + g[:-1, 1:] + g[1:, 1:])
    for i, mach in enumerate(mm.tolist()):
        for j, alt in enumerate(ym.tolist()):
            assert table(mach, alt).thrust_lbf == pytest.approx(expected[i, j], rel=1e-13)
    m, y = np.meshgrid(mm, ym, indexing="ij")
    np.testing.assert_allclose(table(m, y).thrust_lbf, expected, rtol=1e-13)
    # One cell by hand: M 0.9, y 2,500 ft -> (34.5 + 30.3 + 37.9 + 34.3) / 4 = 34.25 klbf.
    assert table(0.9, 2500.0).thrust_lbf == pytest.approx(34_250.0, rel=1e-13)


def test_thrust_edge_midpoint_is_linear_in_one_axis(aircraft):
    # On a grid line the bilinear form is linear in the other axis: M 0.5 at y = 10,000 ft is
    # (21.9 + 23.8) / 2 = 22.85 klbf; M 1.0 at y = 35,000 ft is (16.8 + 11.2) / 2 = 14.0 klbf.
    assert aircraft.thrust(0.5, 10_000.0).thrust_lbf == pytest.approx(22_850.0, rel=1e-13)
    assert aircraft.thrust(1.0, 35_000.0).thrust_lbf == pytest.approx(14_000.0, rel=1e-13)


CLAMP_CASES = [
    # (M, y ft, expected T klbf: the held edge value, from the NOTES.md table)
    pytest.param(2.5, 80_000.0, 3.1, id="above-both"),
    pytest.param(-0.1, -500.0, 24.2, id="below-both"),
    pytest.param(1.8000001, 0.0, 30.7, id="just-above-mach"),
    pytest.param(1.0, 90_000.0, 1.4, id="above-altitude"),
    pytest.param(0.5, 80_000.0, 0.6, id="above-altitude-mid-mach"),  # (0.4 + 0.8) / 2 at y = 70,000
    pytest.param(2.0, 2500.0, 32.25, id="above-mach-mid-altitude"),  # (30.7 + 33.8) / 2 at M = 1.8
    pytest.param(0.9, -1.0, 36.2, id="below-altitude-mid-mach"),  # (34.5 + 37.9) / 2 at y = 0
]


@pytest.mark.parametrize(("mach", "alt", "expected_klbf"), CLAMP_CASES)
def test_thrust_clamps_and_reports_outside_the_table(aircraft, mach, alt, expected_klbf):
    sample = aircraft.thrust(mach, alt)
    assert sample.clamped is True
    assert sample.thrust_lbf == pytest.approx(1000.0 * expected_klbf, rel=1e-13)
    arr = aircraft.thrust(np.array([mach]), np.array([alt]))
    assert arr.clamped.tolist() == [True]
    assert arr.thrust_lbf[0] == pytest.approx(1000.0 * expected_klbf, rel=1e-13)


def test_thrust_on_the_table_edge_is_not_clamped(aircraft):
    # The closed table range is inside: M = 1.8, y = 70,000 ft is the last grid value 3.1 klbf.
    sample = aircraft.thrust(1.8, 70_000.0)
    assert (sample.thrust_lbf, sample.clamped) == (pytest.approx(3100.0, abs=1e-9), False)
    assert aircraft.thrust(np.array(1.8), np.array(70_000.0)).clamped.item() is False


def test_thrust_float_and_array_paths_agree(aircraft):
    rng = np.random.default_rng(20250601)
    mach = rng.uniform(-0.3, 2.1, 400)  # ~20 % of points outside the table in Mach
    alt = rng.uniform(-3000.0, 80_000.0, 400)
    arr = aircraft.thrust(mach, alt)
    for k in range(len(mach)):
        s = aircraft.thrust(float(mach[k]), float(alt[k]))
        assert s.thrust_lbf == pytest.approx(float(arr.thrust_lbf[k]), rel=1e-13, abs=1e-9)
        assert s.clamped == bool(arr.clamped[k])
    assert arr.clamped.any() and not arr.clamped.all()
    # Broadcasting: a column of Mach numbers against a row of altitudes.
    grid = aircraft.thrust(mach[:5, None], alt[None, :7])
    assert grid.thrust_lbf.shape == (5, 7)
    assert grid.thrust_lbf[3, 4] == pytest.approx(aircraft.thrust(float(mach[3]), float(alt[4])).thrust_lbf)
    # numpy scalars and ints go through the scalar path.
    assert aircraft.thrust(np.float64(0.9), 2500).thrust_lbf == pytest.approx(34_250.0, rel=1e-13)


def test_thrust_interpolation_is_bilinear_against_scipy(aircraft):
    # Independent bilinear interpolant over the NOTES.md table.
    from scipy.interpolate import RegularGridInterpolator

    ref = RegularGridInterpolator((MACH_NOTES, ALT_NOTES_FT), 1000.0 * THRUST_NOTES_KLBF, method="linear")
    rng = np.random.default_rng(7)
    pts = np.column_stack([rng.uniform(0.0, 1.8, 300), rng.uniform(0.0, 70_000.0, 300)])
    got = aircraft.thrust(pts[:, 0], pts[:, 1]).thrust_lbf
    np.testing.assert_allclose(got, ref(pts), rtol=1e-12)


THRUST_TABLE_ERRORS = [
    pytest.param(
        dict(mach=(0.0,), altitude_ft=(0.0, 1.0), thrust_lbf=((1.0, 1.0),)),
        r"thrust table mach: needs at least 2 values, got 1",
        id="short-axis",
    ),
    pytest.param(
        dict(mach=(0.0, 0.0), altitude_ft=(0.0, 1.0), thrust_lbf=((1.0, 1.0), (1.0, 1.0))),
        r"thrust table mach\[1\] = 0: axis values must be strictly increasing",
        id="flat-axis",
    ),
    pytest.param(
        dict(mach=(0.0, 1.0), altitude_ft=(0.0, 1.0), thrust_lbf=((1.0, 1.0),)),
        r"thrust table thrust_lbf: 1 rows, expected one per Mach \(2\)",
        id="row-count",
    ),
    pytest.param(
        dict(mach=(0.0, 1.0), altitude_ft=(0.0, 1.0), thrust_lbf=((1.0, 1.0), (1.0,))),
        r"thrust table thrust_lbf\[1\]: 1 values, expected one per altitude \(2\)",
        id="row-length",
    ),
    pytest.param(
        dict(mach=(0.0, 1.0), altitude_ft=(0.0, 1.0), thrust_lbf=((1.0, -1.0), (1.0, 1.0))),
        r"thrust table thrust_lbf\[0\]\[1\] = -1.0: allowed range \[0, inf\)",
        id="negative",
    ),
    pytest.param(
        dict(mach=(0.0, math.nan), altitude_ft=(0.0, 1.0), thrust_lbf=((1.0, 1.0), (1.0, 1.0))),
        r"thrust table mach\[1\] = nan is not finite",
        id="nan-axis",
    ),
]


@pytest.mark.parametrize(("kwargs", "message"), THRUST_TABLE_ERRORS)
def test_thrust_table_rejects_bad_data(kwargs, message):
    with pytest.raises(InputError, match=message):
        ThrustTable(**kwargs)


AIRCRAFT_ERRORS = [
    pytest.param(dict(weight_lbf=0.0), r"weight_lbf = 0.0: allowed range \(0, 1e\+07\]", id="weight-zero"),
    pytest.param(dict(reference_area_ft2=math.inf), r"reference_area_ft2 = inf is not finite", id="area-inf"),
    pytest.param(
        dict(alpha_min_rad=0.4, alpha_max_rad=0.3), r"alpha bounds \[0.4, 0.3\] rad: need", id="alpha"
    ),
    pytest.param(
        dict(eta_min=0.8, eta_max=0.2),
        r"throttle bounds \[0.8, 0.2\]: need 0 <= eta_min < eta_max <= 1",
        id="eta",
    ),
]


@pytest.mark.parametrize(("kwargs", "message"), AIRCRAFT_ERRORS)
def test_aircraft_rejects_bad_parameters(kwargs, message):
    with pytest.raises(InputError, match=message):
        Aircraft(**kwargs)


# ---------------------------------------------------------------------------------------------------
# One copy of exp(-y/H) and of Eq. 55's factors (issue #9)
# ---------------------------------------------------------------------------------------------------


def test_density_ratio_eq_23_for_floats_arrays_and_casadi():
    import casadi

    from tf_core.atmosphere import ExponentialAtmosphere
    from tf_core.elementary import MATH_OPS, NUMPY_OPS
    from tf_core.symbolic import casadi_ops

    atm = ExponentialAtmosphere()
    ys = [0.0, 5000.0, 23_800.0, 65_000.0]
    for y in ys:
        assert atm.density_ratio(y) == pytest.approx(math.exp(-y / 23_800.0), rel=1e-15)
        assert atm.density_slug_ft3(y) == pytest.approx(0.0023769 * math.exp(-y / 23_800.0), rel=1e-15)
    assert atm.density_ratio(23_800.0) == pytest.approx(1.0 / math.e, rel=1e-15)  # one scale height
    arr = atm.density_ratio(np.array(ys), NUMPY_OPS)
    assert arr.tolist() == pytest.approx([atm.density_ratio(y, MATH_OPS) for y in ys], rel=1e-15)
    assert atm.density_slug_ft3(np.array(ys)).tolist() == pytest.approx(
        [atm.density_slug_ft3(y) for y in ys], rel=1e-15
    )
    y = casadi.SX.sym("y")
    f = casadi.Function("rho", [y], [atm.density_slug_ft3(y), atm.density_ratio(y, casadi_ops())])
    for v in ys:
        rho, ratio = (float(o) for o in f(v))
        assert rho == pytest.approx(atm.density_slug_ft3(v), rel=1e-15)
        assert ratio == pytest.approx(atm.density_ratio(v), rel=1e-15)


def test_state_terms_take_the_atmospheres_density_ratio_bit_for_bit(aircraft):
    """The float path writes exp(-y/H) out for speed: the same bits as the atmosphere's definition."""
    from tf_core.elementary import NUMPY_OPS

    rng = np.random.default_rng(3)
    h = rng.uniform(-0.01, 0.06, 200)
    V = rng.uniform(0.3, 1.9, 200)
    coeff = 0.5 * aircraft.atmosphere.rho0_slug_ft3 * units.SPEED_OF_SOUND_FTPS**2
    coeff = coeff * aircraft.reference_area_ft2 / aircraft.weight_lbf
    arr = aircraft.state_terms(h, V)
    ratio = aircraft.atmosphere.density_ratio(h * units.LENGTH_SCALE_FT, NUMPY_OPS)
    assert np.array_equal(arr.qs_w, coeff * ratio * V * V)
    for i in range(len(h)):
        hi, Vi = float(h[i]), float(V[i])
        want = coeff * aircraft.atmosphere.density_ratio(hi * units.LENGTH_SCALE_FT) * Vi * Vi
        assert aircraft.state_terms(hi, Vi).qs_w == want


def test_model_error_coefficients_are_eq_55_on_floats_and_per_flight_arrays(aircraft):
    cla, cd0 = aircraft.model_error_coefficients(0.7, 2.0)
    plant = aircraft.with_model_error(0.7, 2.0)
    assert (plant._cla, plant._cd0) == (cla, cd0)
    assert cla == tuple(0.7 * c for c in CL_ALPHA_NOTES.coef) and cd0 == tuple(
        2.0 * c for c in CD0_NOTES.coef
    )
    # a batch's per-flight factors: each flight's coefficients are that flight's aircraft's, bit for bit
    f_cla, f_cd0 = np.array([0.7, 1.0, 1.1]), np.array([2.0, 1.0, 0.9])
    cla_a, cd0_a = plant.model_error_coefficients(f_cla, f_cd0)  # from the unscaled coefficients
    for i in range(3):
        one = aircraft.with_model_error(float(f_cla[i]), float(f_cd0[i]))
        assert tuple(float(c[i]) for c in cla_a) == one._cla
        assert tuple(float(c[i]) for c in cd0_a) == one._cd0
