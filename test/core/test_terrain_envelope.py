"""The lowest safe profile (tf_core.terrain.envelope) against its limits and an independent LP optimum."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tf_core.config import load_terrain
from tf_core.errors import ConfigError, InputError
from tf_core.terrain import EnvelopeTerrain, ProfileLimits, RawGround, lp_optimum

LIMITS = ProfileLimits(
    clearance_ft=200.0, max_slope_deg=8.0, pull_up_curvature_per_ft=5.0e-5, push_over_curvature_per_ft=2.6e-5
)


def analytic_ground(x):
    """Ridges and valleys of known shape, ft (sharper than the limits allow, so they bind)."""
    return (
        300.0
        + 0.004 * x
        + 700.0 * np.exp(-(((x - 6000.0) / 1500.0) ** 2))
        + 400.0 * np.exp(-(((x - 13000.0) / 900.0) ** 2))
        - 150.0 * np.exp(-(((x - 17000.0) / 1200.0) ** 2))
    )


@pytest.fixture(scope="module")
def ground() -> RawGround:
    x = np.arange(0.0, 20000.0 + 1e-9, 20.0)
    return RawGround(x, analytic_ground(x))


@pytest.fixture(scope="module")
def envelope(ground) -> EnvelopeTerrain:
    return EnvelopeTerrain(ground, LIMITS)


def test_limits_hold_everywhere_and_the_ground_is_cleared(envelope, ground):
    x = np.linspace(0.0, envelope.x_final_ft, 400001)
    f, d1, d2 = envelope.profile_ft(x)
    # Clearance over the piecewise-linear raw ground, everywhere (not only at samples).
    assert np.min(f - ground(x)) >= LIMITS.clearance_ft - 1e-7
    assert np.min(f - ground(x)) == pytest.approx(LIMITS.clearance_ft, abs=5e-3)  # it touches: lowest
    assert np.abs(d1).max() <= math.tan(math.radians(LIMITS.max_slope_deg)) * (1 + 1e-7)
    assert d2.max() <= LIMITS.pull_up_curvature_per_ft * (1 + 1e-6)
    assert -d2.min() <= LIMITS.push_over_curvature_per_ft * (1 + 1e-6)
    # The limits bind for this ground: each is reached.
    assert d2.max() == pytest.approx(LIMITS.pull_up_curvature_per_ft, rel=1e-3)
    assert -d2.min() == pytest.approx(LIMITS.push_over_curvature_per_ft, rel=1e-3)
    # ground_ft is the raw ground itself, not F - clearance.
    assert np.array_equal(envelope.ground_ft(ground.downrange_ft), ground.elevation_ft)


def test_c2_across_knots(envelope):
    knots = envelope.knot_spacing_ft * np.arange(
        1, int(round(envelope.x_final_ft / envelope.knot_spacing_ft))
    )
    eps = 1e-6
    left = envelope.profile_ft(knots - eps)
    right = envelope.profile_ft(knots + eps)
    k = max(LIMITS.pull_up_curvature_per_ft, LIMITS.push_over_curvature_per_ft)
    assert np.abs(right[0] - left[0]).max() < 1e-6
    assert np.abs(right[1] - left[1]).max() < 4 * eps * k + 1e-12
    # F''' is bounded by 2 k / h on a span, so a continuous F'' changes by at most 2 eps 2 k / h.
    assert np.abs(right[2] - left[2]).max() <= 4 * eps * 2 * k / envelope.knot_spacing_ft + 1e-15


def test_within_five_percent_of_the_lp_optimum(envelope, ground):
    x, f_lp = lp_optimum(ground, LIMITS, envelope.x_final_ft, grid_step_ft=5.0)
    lp_extra = float(np.mean(f_lp - ground(x) - LIMITS.clearance_ft))
    ours = float(np.mean(envelope.profile_ft(x)[0] - ground(x) - LIMITS.clearance_ft))
    # The point-value LP checks its limits only on its grid, so it may sit a little below any
    # profile that keeps them everywhere; the profile is within 5 % of it above.
    assert lp_extra > 10.0  # the limits cost real height here
    assert 0.99 * lp_extra <= ours <= 1.05 * lp_extra
    # The LP's own solution obeys its discrete limits (a check of the check).
    h = x[1] - x[0]
    assert np.all(f_lp >= ground(x) + LIMITS.clearance_ft - 1e-6)
    assert np.abs(np.diff(f_lp)).max() <= h * math.tan(math.radians(8.0)) + 1e-6
    cost = envelope.smoothing_cost()
    assert cost["mean_extra_ft"] == pytest.approx(ours, rel=0.01)
    assert cost["max_extra_ft"] > cost["mean_extra_ft"] > 0.0
    assert cost["binding_ft"]["push_over"] and cost["binding_ft"]["pull_up"]


def test_load_factor_rate_limit_smooths_the_curvature_at_little_cost(ground, envelope):
    rated = ProfileLimits.from_load_factors(
        clearance_ft=200.0,
        max_slope_deg=8.0,
        speed_fps=1114.9,
        pull_up_load_factor=3.0,
        push_over_load_factor=0.0,
        load_factor_rate_g_per_s=2.0,
    )
    assert rated.curvature_rate_per_ft2 == pytest.approx(2.0 * 32.174 / 1114.9**3, rel=1e-12)
    smooth = EnvelopeTerrain(ground, rated)
    x = np.linspace(0.0, 20000.0, 200001)
    f, _, d2 = smooth.profile_ft(x)
    # F'' is piecewise linear, so its slope between grid points is the third derivative on that span.
    assert np.abs(np.diff(d2) / np.diff(x)).max() <= rated.curvature_rate_per_ft2 * (1 + 1e-6)
    assert np.min(f - ground(x)) >= 200.0 - 1e-7
    # Against the optimum without the rate limit: it costs little height.
    unrated = ProfileLimits(200.0, 8.0, rated.pull_up_curvature_per_ft, rated.push_over_curvature_per_ft)
    xl, f_lp = lp_optimum(ground, unrated, 20000.0, grid_step_ft=5.0)
    lp_extra = float(np.mean(f_lp - ground(xl) - 200.0))
    assert float(np.mean(smooth.profile_ft(xl)[0] - ground(xl) - 200.0)) <= 1.05 * lp_extra


def test_a_local_spike_changes_the_profile_only_locally():
    x = np.arange(0.0, 30000.0 + 1e-9, 20.0)
    z = 100.0 + 0.002 * x + 20.0 * np.sin(x / 700.0)
    plain = EnvelopeTerrain(RawGround(x, z), LIMITS)
    i = int(np.searchsorted(x, 15000.0))
    spike_ft = 100.0
    z[i] += spike_ft  # one sample: a mast or a bad pixel
    spiked = EnvelopeTerrain(RawGround(x, z), LIMITS)
    probe = np.linspace(0.0, 30000.0, 30001)
    diff = np.abs(spiked.profile_ft(probe)[0] - plain.profile_ft(probe)[0])
    # The cap over the spike: curvature-limited arcs on each side (sqrt(2 H / k) each) and at most
    # H / tan(slope) of straight climb; beyond twice that nothing may move.
    s = math.tan(math.radians(LIMITS.max_slope_deg))
    reach = (
        2.0
        * (
            math.sqrt(2 * spike_ft / LIMITS.push_over_curvature_per_ft)
            + math.sqrt(2 * spike_ft / LIMITS.pull_up_curvature_per_ft)
        )
        + 2.0 * spike_ft / s
    )
    far = np.abs(probe - x[i]) > reach
    assert far.sum() > 5000
    assert diff[~far].max() > 0.9 * spike_ft  # the spike is cleared ...
    # ... and beyond its reach nothing moves by more than 1e-4 of it (what is left are ties of the LP
    # between equally low profiles across the bridged valleys next to the cap, measured 5e-3 ft).
    assert diff[far].max() < 1e-4 * spike_ft
    assert spiked.profile_ft(x[i])[0] >= z[i] + LIMITS.clearance_ft - 1e-7


def test_absurd_elevation_is_refused_naming_the_sample(ground):
    z = ground.elevation_ft.copy()
    z[7] = 1.0e6
    with pytest.raises(
        InputError, match=r"elevation_ft\[7\]: 1e\+06 ft at downrange 140 ft is not an elevation"
    ):
        RawGround(ground.downrange_ft, z)
    z[7] = -32768.0 / 0.3048 * 10  # an undeclared nodata value read as metres, given as feet
    with pytest.raises(InputError, match=r"elevation_ft\[7\]"):
        RawGround(ground.downrange_ft, z)


def test_load_factor_limits():
    lim = ProfileLimits.from_load_factors(
        clearance_ft=200.0,
        max_slope_deg=8.0,
        speed_fps=1114.9,
        pull_up_load_factor=3.0,
        push_over_load_factor=0.0,
    )
    g_v2 = 32.174 / 1114.9**2
    assert lim.pull_up_curvature_per_ft == pytest.approx(2.0 * g_v2, rel=1e-12)
    assert lim.push_over_curvature_per_ft == pytest.approx(1.0 * g_v2, rel=1e-12)
    with pytest.raises(InputError, match=r"pull_up_load_factor: 0.5 is outside the allowed range \(1, 15\]"):
        ProfileLimits.from_load_factors(
            clearance_ft=200.0,
            max_slope_deg=8.0,
            speed_fps=1000.0,
            pull_up_load_factor=0.5,
            push_over_load_factor=0.0,
        )


def _write_profile(tmp_path, x, z, unit="ft"):
    csv = tmp_path / "ground.csv"
    lines = [f"downrange_{unit},elevation_{unit}"] + [
        f"{a!r},{b!r}" for a, b in zip(x.tolist(), z.tolist(), strict=True)
    ]
    csv.write_text("\n".join(lines) + "\n")
    return csv


def test_config_kind_profile(tmp_path, ground):
    x, z = ground.downrange_ft, ground.elevation_ft
    _write_profile(tmp_path, x * 0.3048, z * 0.3048, unit="m")
    (tmp_path / "t.yaml").write_text(
        "kind: profile\nclearance_ft: 200.0\nprofile:\n  csv: ground.csv\n  max_slope_deg: 8.0\n"
        "  curvature: {pull_up_per_ft: 5.0e-5, push_over_per_ft: 2.6e-5}\n"
    )
    terrain = load_terrain(tmp_path / "t.yaml")
    assert isinstance(terrain, EnvelopeTerrain)
    assert terrain.x_final_ft == pytest.approx(20000.0, rel=1e-12)
    assert terrain.ground_ft(x) == pytest.approx(z, abs=1e-9)  # metres read back into feet
    (tmp_path / "bad.yaml").write_text(
        "kind: profile\nclearance_ft: 200.0\nprofile:\n  csv: ground.csv\n  max_slope_deg: 8.0\n"
        "  load_factors: {speed_fps: 1114.9, pull_up_g: 0.9, push_over_g: 0.0}\n"
    )
    with pytest.raises(ConfigError, match=r"bad.yaml: profile.load_factors.pull_up_g: 0.9 is outside"):
        load_terrain(tmp_path / "bad.yaml")
    (tmp_path / "both.yaml").write_text(
        "kind: profile\nclearance_ft: 200.0\nprofile:\n  csv: ground.csv\n  max_slope_deg: 8.0\n"
    )
    with pytest.raises(ConfigError, match=r"both.yaml: profile.curvature: give exactly one of"):
        load_terrain(tmp_path / "both.yaml")
