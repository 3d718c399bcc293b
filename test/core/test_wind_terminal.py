"""How a flight meets x_f (tf_core.metrics.terminal_crossing), and what the wind cases' terminal
errors are: one point of the oscillation the wind drives, which Eq. 56 ties to the path angle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tf_core.dynamics import path_wind_terms
from tf_core.metrics import flight_metrics, terminal_crossing
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled
from tf_core.units import LENGTH_SCALE_FT, TIME_SCALE_S
from tf_core.wind import altitude_holding_dgamma


def _sampled(name, aircraft, terrain, table, substeps=2):
    sc = load_scenario(name)
    log = simulate_sampled(
        sc.plant(aircraft), sc.controller(aircraft, table), terrain, sc.initial_state(table), 100.0, substeps
    )
    return sc, log.arrays(), flight_metrics(log.arrays(), table, terrain, log.ended, log.ground_contact)


def test_a_straight_crossing_is_read_from_the_samples(reference_table):
    # Samples ending inside the flight, on a climb of the reference (its path angle there is not 0, so
    # the reference's own slope enters the path angle error), with one repeated last sample.
    X = np.linspace(0.25, 0.3, 501)
    r = reference_table.at(X)
    assert abs(r.gamma[-1]) > 0.05
    slope, offset = -0.02, 3.0 / LENGTH_SCALE_FT  # Δh = offset + slope (X - X_end): 3 ft at the end
    h = r.h + offset + slope * (X - X[-1])
    t_s = (X - X[0]) * 1.1 * TIME_SCALE_S  # dX/dtau = 1/1.1
    gamma = r.gamma + 0.01
    arrays = {k: np.append(v, v[-1]) for k, v in {"X": X, "h": h, "t_s": t_s, "gamma": gamma}.items()}
    c = terminal_crossing(arrays, reference_table, window_fraction=0.501)
    dX = X[-1] - X[-2]
    assert c["dy_rate_f_fps"] == pytest.approx(slope * LENGTH_SCALE_FT / (1.1 * TIME_SCALE_S), rel=1e-9)
    ref_slope = (r.h[-1] - r.h[-2]) / dX
    assert math.degrees(math.atan(ref_slope)) > 3.0
    expected = math.degrees(math.atan(ref_slope + slope) - math.atan(ref_slope))
    assert c["dpath_f_deg"] == pytest.approx(expected, rel=1e-9)
    # the window's edge lies between two samples: from the sample 0.025 before the end, Δy runs from
    # 3 ft - slope * 0.025 * L down to 3 ft
    assert c["max_abs_dh_end_ft"] == pytest.approx(3.0 - slope * 0.025 * LENGTH_SCALE_FT, rel=1e-9)
    assert c["max_abs_dgamma_end_deg"] == pytest.approx(math.degrees(0.01), rel=1e-9)
    with pytest.raises(ValueError, match="increasing in X"):
        terminal_crossing({k: v[:1] for k, v in arrays.items()}, reference_table)
    stale = dict(arrays, t_s=np.append(t_s[:-1], [t_s[-2], t_s[-2]]))  # the last X stamped as the one before
    with pytest.raises(ValueError, match="t_s does not increase"):
        terminal_crossing(stale, reference_table)


def test_in_calm_air_the_path_error_at_x_f_is_the_flight_path_error(aircraft, terrain, reference_table):
    _, arrays, m = _sampled("case1", aircraft, terrain, reference_table)
    c = terminal_crossing(arrays, reference_table)
    assert c["dpath_f_deg"] == pytest.approx(m["dgamma_f_deg"], abs=1e-6)
    assert abs(c["dy_rate_f_fps"]) < 0.01  # case 1 has settled: it meets x_f on the reference


def test_the_angle_that_holds_the_altitude_makes_the_ground_path_the_references():
    # Eq. 56: dh/dX = tan(gamma) + W / (V cos gamma) equals tan(gamma*) at gamma* + the holding error.
    for w, V, g_ref in ((-26.0 / 1116.4, 0.98, 0.0), (0.03, 0.8, 0.2), (-0.05, 1.2, -0.3)):
        g = g_ref + altitude_holding_dgamma(w, V, g_ref)
        assert math.tan(g) + path_wind_terms(V, g, w, 0.0)[0] == pytest.approx(math.tan(g_ref), abs=1e-15)


def test_the_paper_gains_meet_x_f_crossing_the_reference_in_the_wind(aircraft, terrain, reference_table):
    """The paper's wind gains end 0.62 ft from the reference: not settled there, but passing through it.

    At x_f the wind is W = -26 ft/s, so holding the altitude takes Δγ = +1.36° (Eq. 56): with
    Δγ_f ≈ 0 the ground path lies 1.5° below the reference's and the flight sinks through it.
    """
    sc, arrays, m = _sampled("wind0", aircraft, terrain, reference_table)
    c = terminal_crossing(arrays, reference_table)
    X, V, g = arrays["X"][-1], arrays["V"][-1], arrays["gamma"][-1]
    w = sc.wind(X)[0]
    r = reference_table.at(X)
    eq56 = math.degrees(math.atan(math.tan(g) + path_wind_terms(V, g, w, 0.0)[0]) - r.gamma)
    assert c["dpath_f_deg"] == pytest.approx(eq56, abs=0.01)  # the samples obey Eq. 56
    assert abs(m["dy_f_ft"]) < 1.0 and abs(m["dgamma_f_deg"]) < 0.2  # the paper gains' terminal errors
    assert c["dy_rate_f_fps"] < -20.0  # ... at a crossing
    assert c["max_abs_dh_end_ft"] > 10.0 and c["max_abs_dgamma_end_deg"] > 2.0
    assert math.degrees(altitude_holding_dgamma(w, V, r.gamma)) == pytest.approx(1.36, abs=0.02)
