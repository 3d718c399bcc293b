"""Tests of tf_core.terrain: the NOTES.md default terrain, sampled terrain, and configuration loading.

Run with ``PYTHONPATH=src/tf_core``.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
import yaml

from tf_core import units
from tf_core.config import load_terrain, terrain_from_section
from tf_core.errors import ConfigError, InputError
from tf_core.schema import Section
from tf_core.terrain import (
    AnalyticTerrain,
    SampledTerrain,
    Terrain,
    read_profile_csv,
)

REPO = pathlib.Path(__file__).resolve().parents[2]
CONFIG = REPO / "config" / "terrain.yaml"
RIDGES_CSV = REPO / "config" / "terrain_profiles" / "ridges.csv"

# NOTES.md "Default terrain": x ft -> (F ft, dF/dx).
SPOT_VALUES = [
    (0.0, 200.000, 0.0),
    (10000.0, 341.066, 0.06211),
    (14000.0, 530.984, 0.00580),
    (20000.0, 312.107, -0.02175),
    (33000.0, 826.345, 0.01269),
    (40000.0, 546.041, -0.01900),
    (51000.0, 809.016, 0.00580),
    (58000.0, 652.441, -0.01331),
    (65000.0, 640.000, 0.0),
]


@pytest.fixture(scope="module")
def default() -> AnalyticTerrain:
    return AnalyticTerrain()


@pytest.fixture(scope="module")
def ridges() -> SampledTerrain:
    return SampledTerrain.from_csv(
        RIDGES_CSV, x_final_ft=65000.0, clearance_ft=200.0, max_slope_deg=8.0, max_curvature_per_ft=3.0e-5
    )


def central_differences(terrain: Terrain, x: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    f_plus = terrain.profile_ft(x + step)[0]
    f_minus = terrain.profile_ft(x - step)[0]
    f_mid = terrain.profile_ft(x)[0]
    return (f_plus - f_minus) / (2 * step), (f_plus - 2 * f_mid + f_minus) / step**2


# ---------------------------------------------------------------- analytic default


@pytest.mark.parametrize(("x_ft", "f_ft", "slope"), SPOT_VALUES)
def test_spot_values_match_notes(default, x_ft, f_ft, slope):
    f, d1, _ = default.profile_ft(x_ft)
    assert f == pytest.approx(f_ft, abs=1e-3)
    assert d1 == pytest.approx(slope, abs=1e-5)


def test_ends_are_flat_and_held(default):
    for x_ft in (0.0, 65000.0):
        _, d1, d2 = default.profile_ft(x_ft)
        assert abs(d1) < 1e-15 and abs(d2) < 1e-15
    # Held outside; the derivatives carry only the cos(pi/2) = 6e-17 residue of the clipped bumps.
    for x_out, x_end in ((-1000.0, 0.0), (80000.0, 65000.0)):
        f, d1, d2 = default.profile_ft(x_out)
        assert f == default.profile_ft(x_end)[0]
        assert abs(d1) < 1e-30 and abs(d2) < 1e-30
    assert default.ground_ft(0.0) == pytest.approx(0.0, abs=1e-12)
    assert default.ground_ft(65000.0) == pytest.approx(440.0, abs=1e-9)


def test_max_slope_is_about_4_95_deg(default):
    x = np.linspace(0.0, 65000.0, 130001)
    slope_deg = np.degrees(np.arctan(np.abs(default.profile_ft(x)[1]).max()))
    assert slope_deg == pytest.approx(4.95, abs=0.01)


def test_analytic_derivatives_match_finite_differences(default):
    x = np.linspace(500.0, 64500.0, 257)
    _, d1, d2 = default.profile_ft(x)
    fd1, fd2 = central_differences(default, x, 1.0)
    # Truncation errors: F''' h^2 / 6 ~ 1e-8 and F'''' h^2 / 12 ~ 1e-12 with h = 1 ft; F'' rounding
    # eps F / h^2 ~ 2e-13.
    np.testing.assert_allclose(d1, fd1, rtol=0, atol=1e-8)
    np.testing.assert_allclose(d2, fd2, rtol=0, atol=1e-9)


def test_float_and_array_paths_agree(default, ridges):
    x = np.array([-100.0, 0.0, 3999.0, 10000.0, 24000.0, 33333.3, 64999.0, 65000.0, 70000.0])
    for terrain in (default, ridges):
        arrays = terrain.profile_ft(x)
        for i, xi in enumerate(x):
            scalars = terrain.profile_ft(float(xi))
            assert all(isinstance(v, float) for v in scalars)
            for scalar, array in zip(scalars, arrays, strict=True):
                assert scalar == pytest.approx(array[i], rel=1e-13, abs=1e-18)


def test_arrays_broadcast(default):
    grid = np.linspace(0.0, 65000.0, 12).reshape(3, 4)
    f, d1, d2 = default.profile_ft(grid)
    assert f.shape == d1.shape == d2.shape == (3, 4)
    assert f[1, 2] == default.profile_ft(float(grid[1, 2]))[0]


def test_dimensionless_scaling(default, ridges):
    length = units.LENGTH_SCALE_FT
    x_ft = np.array([1234.0, 20000.0, 47000.0])
    for terrain in (default, ridges):
        f_ft, d1, d2 = terrain.profile_ft(x_ft)
        f, f_x, f_xx = terrain.profile(x_ft / length)
        np.testing.assert_allclose(f * length, f_ft, rtol=1e-14)
        np.testing.assert_allclose(f_x, d1, rtol=1e-12)
        np.testing.assert_allclose(f_xx / length, d2, rtol=1e-12)
    # NOTES.md: x_f = 65,000 ft <-> X_f = 1.6824; F(X_f) = 640 ft / L.
    assert 65000.0 / length == pytest.approx(1.6824, abs=1e-4)
    assert default.profile(65000.0 / length)[0] == pytest.approx(640.0 / length, rel=1e-12)


def test_both_kinds_satisfy_protocol(default, ridges):
    assert isinstance(default, Terrain)
    assert isinstance(ridges, Terrain)


def test_profile_array_path_equals_scalar_path(default, ridges):
    # The array path (the batch and the plots) and the scalar path (a node's step) are one equation
    # evaluated on two kinds of argument; their speed is measured in benchmarks/bench_terrain.py.
    X = np.linspace(0.0, 65000.0 / units.LENGTH_SCALE_FT, 1701)
    for terrain in (default, ridges):
        arrays = terrain.profile(X)
        for i in range(0, len(X), 50):
            scalars = terrain.profile(float(X[i]))
            for a, s in zip(arrays, scalars, strict=True):
                assert a[i] == pytest.approx(s, rel=1e-12, abs=1e-15)


# ---------------------------------------------------------------- sampled terrain


def check_limits_and_ground(terrain: SampledTerrain) -> None:
    x = np.linspace(terrain.downrange_ft[0], terrain.downrange_ft[-1], 200001)
    f, d1, d2 = terrain.profile_ft(x)
    slope_deg = np.degrees(np.arctan(np.abs(d1).max()))
    assert slope_deg <= terrain.max_slope_deg * (1 + 1e-12)
    assert np.abs(d2).max() <= terrain.max_curvature_per_ft * (1 + 1e-12)
    # The reported extremes are exact on the pieces, so a dense grid comes up to them but not over.
    assert slope_deg <= terrain.achieved_max_slope_deg + 1e-9
    assert slope_deg == pytest.approx(terrain.achieved_max_slope_deg, abs=1e-3)
    assert np.abs(d2).max() <= terrain.achieved_max_curvature_per_ft * (1 + 1e-12)
    samples = terrain.profile_ft(terrain.downrange_ft)[0]
    assert np.all(samples - terrain.clearance_ft >= terrain.elevation_ft - 1e-9)
    assert terrain.achieved_min_clearance_ft >= terrain.clearance_ft - 1e-9
    # Not below the straight lines between samples either.
    chords = np.interp(x, terrain.downrange_ft, terrain.elevation_ft)
    assert np.all(f - terrain.clearance_ft >= chords - 1e-9)


def test_ridges_profile_within_limits_and_above_ground(ridges):
    check_limits_and_ground(ridges)
    # The limits bind for this profile (its 700 ft ridge alone has curvature ~2e-4 1/ft), so the
    # bisection ends close to the curvature limit.
    assert ridges.achieved_max_curvature_per_ft == pytest.approx(3.0e-5, rel=0.03)
    # Touches the ground somewhere: the lift is the smallest that clears it.
    assert ridges.achieved_min_clearance_ft == pytest.approx(200.0, abs=1e-6)


def test_envelope_passes_lower_the_profile():
    plain = SampledTerrain.from_csv(
        RIDGES_CSV,
        x_final_ft=65000.0,
        clearance_ft=200.0,
        max_slope_deg=8.0,
        max_curvature_per_ft=3.0e-5,
        envelope_iterations=0,
    )
    check_limits_and_ground(plain)
    # Plain least squares leaves residuals of mean ~0, so the mean extra clearance equals the lift.
    assert plain.mean_extra_clearance_ft == pytest.approx(plain.offset_ft, abs=1.0)
    enveloped = SampledTerrain.from_csv(
        RIDGES_CSV, x_final_ft=65000.0, clearance_ft=200.0, max_slope_deg=8.0, max_curvature_per_ft=3.0e-5
    )
    assert enveloped.offset_ft < 0.5 * plain.offset_ft
    assert enveloped.mean_extra_clearance_ft < plain.mean_extra_clearance_ft - 30.0


def test_second_derivative_is_continuous_across_knots(ridges):
    x = ridges.downrange_ft
    inner = (x[1:-1] > 0.0) & (x[1:-1] < 65000.0)
    knots = x[1:-1][inner]
    h_min = np.minimum(np.diff(x)[:-1], np.diff(x)[1:])[inner]
    eps = 1e-6  # ft
    left = ridges.profile_ft(knots - eps)
    right = ridges.profile_ft(knots + eps)
    slope_max = math.tan(math.radians(ridges.achieved_max_slope_deg))
    kappa = ridges.achieved_max_curvature_per_ft
    # A continuous F^(k) changes by at most 2 eps max|F^(k+1)| across the knot; F''' is bounded by
    # 2 kappa / h on a piece (F'' is linear there with |F''| <= kappa). A jump in F'' would be ~kappa.
    assert np.all(np.abs(right[0] - left[0]) <= 2 * eps * slope_max + 1e-10)
    assert np.all(np.abs(right[1] - left[1]) <= 2 * eps * kappa + 1e-14)
    assert np.all(np.abs(right[2] - left[2]) <= 2 * eps * 2 * kappa / h_min + 1e-16)
    assert (2 * eps * 2 * kappa / h_min).max() < 1e-3 * kappa


def test_recovers_smooth_function_sampled_irregularly():
    rng = np.random.default_rng(7)
    x = np.unique(np.concatenate([[0.0, 40000.0], rng.uniform(0.0, 40000.0, 400)]))

    def ground(x):
        return 300.0 + 200.0 * np.sin(2 * np.pi * x / 30000.0)

    # True max slope 200 * 2 pi / 30000 = 0.0419 (2.40 deg), max curvature 8.77e-6 1/ft: inside the limits.
    terrain = SampledTerrain(
        x, ground(x), x_final_ft=40000.0, clearance_ft=150.0, max_slope_deg=5.0, max_curvature_per_ft=2e-5
    )
    check_limits_and_ground(terrain)
    grid = np.linspace(0.0, 40000.0, 4001)
    f, d1, d2 = terrain.profile_ft(grid)
    k = 2 * np.pi / 30000.0
    # Lifting onto the chords raises the convex stretches by up to the chord sag h^2 |F''| / 8.
    sag = (np.diff(x) ** 2).max() / 8 * 200.0 * k * k
    assert 0.05 < sag < 0.5
    np.testing.assert_allclose(f - 150.0, ground(grid), atol=sag + 0.02)
    # A natural spline has F'' = 0 at its ends, which bends the last ~1000 ft (the true F'' is not 0 there).
    inner = (grid > 2000.0) & (grid < 38000.0)
    np.testing.assert_allclose(d1[inner], 200.0 * k * np.cos(k * grid[inner]), atol=2e-5)
    np.testing.assert_allclose(d2[inner], -200.0 * k * k * np.sin(k * grid[inner]), atol=2e-7)


def test_binding_curvature_limit_is_met_closely():
    x = np.linspace(0.0, 40000.0, 201)
    z = 300.0 + 200.0 * np.sin(2 * np.pi * x / 30000.0)  # curvature up to 8.77e-6 1/ft
    terrain = SampledTerrain(
        x, z, x_final_ft=40000.0, clearance_ft=0.0, max_slope_deg=10.0, max_curvature_per_ft=5e-6
    )
    check_limits_and_ground(terrain)
    assert terrain.achieved_max_curvature_per_ft == pytest.approx(5e-6, rel=0.03)


def test_held_outside_for_sampled(ridges):
    f0 = ridges.profile_ft(0.0)[0]
    assert ridges.profile_ft(-500.0) == (f0, 0.0, 0.0)
    fe = ridges.profile_ft(65000.0)[0]
    f, d1, d2 = ridges.profile_ft(np.array([66000.0]))
    assert (f[0], d1[0], d2[0]) == (fe, 0.0, 0.0)


def test_infeasible_limits_raise():
    x = np.linspace(0.0, 10000.0, 11)
    z = 0.2 * x  # a straight 11.3 deg slope: no smoothing can make it shallower
    with pytest.raises(
        InputError, match=r"max_slope_deg: no smoothing meets the limits.*11\.310 deg.*\(0, 45\)"
    ):
        SampledTerrain(
            x, z, x_final_ft=10000.0, clearance_ft=0.0, max_slope_deg=8.0, max_curvature_per_ft=1e-4
        )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_slope_deg": 45.0}, r"max_slope_deg: 45.0 is outside the allowed range \(0, 45\)"),
        (
            {"max_curvature_per_ft": 0.0},
            r"max_curvature_per_ft: 0.0 is outside the allowed range \(0, 0.01\]",
        ),
        ({"clearance_ft": -1.0}, r"clearance_ft: -1.0 is outside the allowed range \[0, 100000\]"),
        ({"x_final_ft": 20000.0}, r"downrange_ft: samples span \[0, 10000\] ft but must cover \[0, 20000\]"),
        ({"envelope_iterations": 101}, r"envelope_iterations: 101 is outside the allowed range \[0, 100\]"),
    ],
)
def test_sampled_parameter_errors(kwargs, match):
    args = {"x_final_ft": 10000.0, "clearance_ft": 0.0, "max_slope_deg": 8.0, "max_curvature_per_ft": 1e-4}
    args.update(kwargs)
    x = np.linspace(0.0, 10000.0, 11)
    with pytest.raises(InputError, match=match):
        SampledTerrain(x, np.zeros_like(x), **args)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"x_final_ft": 0.0}, r"x_final_ft: 0.0 is outside the allowed range \(0, 1e\+07\]"),
        (
            {"bumps": [(100.0, 200.0, 1.0)]},
            r"bumps\[0\].half_width_ft: 200.0 is outside the allowed range \(0, 100\]",
        ),
        (
            {"bumps": [(70000.0, 1.0, 1.0)]},
            r"bumps\[0\].center_ft: 70000.0 is outside the allowed range \[0, 65000\]",
        ),
        ({"rise_ft": math.nan}, r"rise_ft: nan is not a finite number"),
    ],
)
def test_analytic_parameter_errors(kwargs, match):
    with pytest.raises(InputError, match=match):
        AnalyticTerrain(**kwargs)


# ---------------------------------------------------------------- CSV and configuration

GOOD_ROWS = "downrange_ft,elevation_ft\n0,10\n100,12\n250,11\n300,13\n500,12\n"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("x,y\n0,1\n", r"line 1: header is 'x,y'; expected 'downrange_ft,elevation_ft'"),
        (GOOD_ROWS + "400,1\n", r"line 7, downrange_ft: 400 must be > 500, the previous downrange"),
        (GOOD_ROWS + "500,1\n", r"line 7, downrange_ft: 500 must be > 500"),
        (GOOD_ROWS + "600,nan\n", r"line 7, elevation_ft: nan is not finite"),
        (GOOD_ROWS + "inf,3\n", r"line 7, downrange_ft: inf is not finite"),
        (GOOD_ROWS + "600,abc\n", r"line 7, elevation_ft: 'abc' is not a number"),
        (GOOD_ROWS + "600,1,2\n", r"line 7: expected 2 columns"),
        ("downrange_ft,elevation_ft\n0,1\n1,2\n2,3\n3,4\n", r"line 5: 4 samples; at least 5 are required"),
        ("# only a comment\n", r"no header 'downrange_ft,elevation_ft' found"),
    ],
)
def test_csv_errors_name_file_line_and_range(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as info:
        read_profile_csv(path)
    assert str(path) in str(info.value)


def test_csv_comments_and_blank_lines_are_skipped(tmp_path):
    path = tmp_path / "ok.csv"
    path.write_text("# made by hand\n\n" + GOOD_ROWS.replace("250,11", "# dropped\n250,11"))
    x, z = read_profile_csv(path)
    np.testing.assert_array_equal(x, [0.0, 100.0, 250.0, 300.0, 500.0])
    np.testing.assert_array_equal(z, [10.0, 12.0, 11.0, 13.0, 12.0])


def test_ridges_csv_is_irregular_and_covers_the_range():
    x, z = read_profile_csv(RIDGES_CSV)
    assert len(x) == 300
    assert x[0] == 0.0 and x[-1] == 65000.0
    steps = np.diff(x)
    assert steps.min() < 10.0 and steps.max() > 1000.0  # irregular spacing


def test_shipped_config_is_the_notes_default():
    terrain = load_terrain(CONFIG)
    assert isinstance(terrain, AnalyticTerrain)
    reference = AnalyticTerrain()
    x = np.linspace(-1000.0, 66000.0, 1001)
    for got, want in zip(terrain.profile_ft(x), reference.profile_ft(x), strict=True):
        np.testing.assert_array_equal(got, want)


def test_shipped_config_sampled_kind(tmp_path, ridges):
    data = yaml.safe_load(CONFIG.read_text())
    data["kind"] = "sampled"
    terrain = terrain_from_section(Section(data, "terrain.yaml"), CONFIG.parent)
    assert isinstance(terrain, SampledTerrain)
    assert terrain.max_curvature_per_ft == 3.0e-5 and terrain.envelope_iterations == 10
    np.testing.assert_array_equal(
        terrain.profile_ft(np.array([1.0, 30000.0]))[0], ridges.profile_ft(np.array([1.0, 30000.0]))[0]
    )


def _config(**changes):
    data = yaml.safe_load(CONFIG.read_text())
    for dotted, value in changes.items():
        *parents, key = dotted.split("__")
        node = data
        for p in parents:
            node = node[int(p)] if p.isdigit() else node[p]
        if value is KeyError:
            del node[int(key) if key.isdigit() else key]
        else:
            node[int(key) if key.isdigit() else key] = value
    return data


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"kind": "spline"}, r"t\.yaml: kind: 'spline' is not one of 'analytic', 'sampled'"),
        ({"x_final_ft": 0.0}, r"x_final_ft: 0 is outside the allowed range \(0, 1e\+07\]"),
        ({"clearance_ft": -5.0}, r"clearance_ft: -5 is outside the allowed range \[0, 100000\]"),
        ({"clearance_ft": math.inf}, r"clearance_ft: inf is not finite"),
        ({"x_final_ft": KeyError}, r"x_final_ft: missing required key"),
        ({"colour": "red"}, r"colour: unknown key"),
        ({"analytic__rise_ft": KeyError}, r"analytic.rise_ft: missing required key"),
        ({"analytic__bumps": 3}, r"analytic.bumps: expected a list of mappings"),
        (
            {"analytic__bumps__0__half_width_ft": 15000.0},
            r"analytic.bumps\[0\].half_width_ft: 15000 is outside the allowed range \(0, 14000\]",
        ),
        (
            {"analytic__bumps__1__center_ft": 70000.0},
            r"analytic.bumps\[1\].center_ft: 70000 is outside the allowed range \[0, 65000\]",
        ),
        ({"analytic__bumps__2__width": 1.0}, r"analytic.bumps\[2\].width: unknown key"),
        (
            {"sampled__max_slope_deg": 45.0},
            r"sampled.max_slope_deg: 45 is outside the allowed range \(0, 45\)",
        ),
        (
            {"sampled__max_curvature_per_ft": 0.0},
            r"sampled.max_curvature_per_ft: 0 is outside the allowed range \(0, 0.01\]",
        ),
        ({"sampled__envelope_iterations": 1.5}, r"sampled.envelope_iterations: expected an integer"),
        ({"sampled__csv": ""}, r"sampled.csv: expected a file name"),
    ],
)
def test_config_errors_name_field_and_range(changes, match):
    with pytest.raises(ConfigError, match=match):
        terrain_from_section(Section(_config(**changes), "t.yaml"), CONFIG.parent)


def test_config_sampled_errors_name_the_csv(tmp_path):
    flat = tmp_path / "steep.csv"
    flat.write_text(
        "downrange_ft,elevation_ft\n" + "".join(f"{x},{0.2 * x}\n" for x in range(0, 70000, 5000))
    )
    data = _config(kind="sampled", sampled__csv=str(flat))
    with pytest.raises(ConfigError, match=r"steep.csv: max_slope_deg: no smoothing meets the limits"):
        terrain_from_section(Section(data, "t.yaml"), tmp_path)
    data = _config(kind="sampled", sampled__csv="missing.csv")
    with pytest.raises(ConfigError, match=r"missing.csv: <file>: cannot read the profile"):
        terrain_from_section(Section(data, "t.yaml"), tmp_path)


def test_load_terrain_rejects_bad_yaml(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("kind: [analytic\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: <root>: not valid YAML"):
        load_terrain(path)
    path.write_text("- just a list\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: <root>: expected a mapping"):
        load_terrain(path)
