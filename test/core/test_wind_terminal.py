"""How a flight meets x_f (tf_core.metrics.terminal_crossing), and what the wind cases' terminal
errors are: one point of the oscillation the wind drives, which Eq. 56 ties to the path angle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tf_core.metrics import flight_metrics, terminal_crossing
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled
from tf_core.units import LENGTH_SCALE_FT, TIME_SCALE_S


def _sampled(name, aircraft, terrain, table, substeps=2):
    sc = load_scenario(name)
    log = simulate_sampled(
        sc.plant(aircraft), sc.controller(aircraft, table), terrain, sc.initial_state(table), 100.0, substeps
    )
    return sc, log.arrays(), flight_metrics(log.arrays(), table, terrain, log.ended, log.ground_contact)


def test_a_straight_crossing_is_read_from_the_samples(reference_table):
    xf = reference_table.x_final
    X = np.linspace(xf - 0.05, xf, 501)
    r = reference_table.at(X)
    slope, offset = -0.02, 3.0 / LENGTH_SCALE_FT  # Δh = offset + slope (X - x_f): 3 ft at x_f
    h = r.h + offset + slope * (X - xf)
    t_s = (X - X[0]) * 1.1 * TIME_SCALE_S  # dX/dtau = 1/1.1
    gamma = r.gamma + 0.01
    c = terminal_crossing({"X": X, "h": h, "t_s": t_s, "gamma": gamma}, reference_table, window_fraction=0.5)
    dX = X[-1] - X[-2]
    assert c["dy_rate_f_fps"] == pytest.approx(slope * LENGTH_SCALE_FT / (1.1 * TIME_SCALE_S), rel=1e-9)
    ref_slope = (r.h[-1] - r.h[-2]) / dX
    expected = math.degrees(math.atan(ref_slope + slope) - math.atan(ref_slope))
    assert c["dpath_f_deg"] == pytest.approx(expected, rel=1e-9)
    # over the last half of the samples' span Δy runs from 3 ft + 0.02 * 0.025 * L down to 3 ft
    assert c["end_max_abs_dy_ft"] == pytest.approx(3.0 - slope * 0.025 * LENGTH_SCALE_FT, rel=1e-6)
    assert c["end_max_abs_dgamma_deg"] == pytest.approx(math.degrees(0.01), rel=1e-9)
    with pytest.raises(ValueError, match="two samples"):
        terminal_crossing({"X": X[:1], "h": h[:1], "t_s": t_s[:1], "gamma": gamma[:1]}, reference_table)


def test_in_calm_air_the_path_error_at_x_f_is_the_flight_path_error(aircraft, terrain, reference_table):
    _, arrays, m = _sampled("case1", aircraft, terrain, reference_table)
    c = terminal_crossing(arrays, reference_table)
    assert c["dpath_f_deg"] == pytest.approx(m["dgamma_f_deg"], abs=1e-6)
    assert abs(c["dy_rate_f_fps"]) < 0.01  # case 1 has settled: it meets x_f on the reference


def test_the_paper_gains_meet_x_f_crossing_the_reference_in_the_wind(aircraft, terrain, reference_table):
    """The paper's wind gains end 0.62 ft from the reference: not settled there, but passing through it.

    Eq. 56: tan(γ* + Δpath) = tan γ + W / (V cos γ). At x_f the wind is W = -26 ft/s, so Δγ_f ≈ 0 puts
    the ground path 1.36° + 0.15° below the reference's: the flight sinks through it at about 29 ft/s, and
    its error over the last 10 % of x_f is 15 ft. A flight that holds the altitude there (Δpath = 0)
    has Δγ_f ≈ +1.36° instead: Δy_f and Δγ_f can not both be small while the wind blows at x_f.
    """
    sc, arrays, m = _sampled("wind0", aircraft, terrain, reference_table)
    c = terminal_crossing(arrays, reference_table)
    X, V, g = arrays["X"][-1], arrays["V"][-1], arrays["gamma"][-1]
    w = sc.wind(X)[0]
    r = reference_table.at(X)
    eq56 = math.degrees(math.atan(math.tan(g) + w / (V * math.cos(g))) - r.gamma)
    assert c["dpath_f_deg"] == pytest.approx(eq56, abs=0.01)  # the samples obey Eq. 56
    assert abs(m["dy_f_ft"]) < 1.0 and abs(m["dgamma_f_deg"]) < 0.2  # the paper gains' terminal errors
    assert c["dy_rate_f_fps"] < -20.0  # ... at a crossing
    assert c["end_max_abs_dy_ft"] > 10.0 and c["end_max_abs_dgamma_deg"] > 2.0
    hold = -math.degrees(math.atan(w / (V * math.cos(g))))
    assert hold == pytest.approx(1.36, abs=0.02)
