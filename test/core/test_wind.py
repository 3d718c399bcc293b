"""The wind's terms of Eqs. 56-58, written once (tf_core.wind.eqs56_58) for the path and time forms.

* per unit X they are Eqs. 56-58 as NOTES.md restates them: W / (V cos gamma), W_X sin gamma and
  W_X cos gamma / V;
* per unit tau they are those times dX/dtau = V cos gamma (the time form is the path form times it);
* both forms of :mod:`tf_core.dynamics` add exactly these terms, for floats and arrays, and the time
  form's are the operations of the former separate copy (the same bits);
* dimensionally, dy/dt gains w and dgamma/dt loses (dw/dt) cos(gamma) / v (the air moving up under a
  climbing wing turns its relative velocity): checked in ft and s against the dimensionless terms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tf_core.dynamics import downrange_rates, path_wind_terms, time_rates
from tf_core.units import G_FTPS2, LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS, TIME_SCALE_S
from tf_core.wind import SinusoidalVerticalWind, eqs56_58

WIND = SinusoidalVerticalWind(60.0, 3500.0)  # Eq. 59
STATES = [(0.0123, 0.01, 0.8, 4.0), (0.3, 0.02, 0.6, -8.0), (1.1, 0.015, 1.0, 30.0), (0.7, 0.012, 0.9, 0.0)]


@pytest.mark.parametrize(("X", "h", "V", "gamma_deg"), STATES)
def test_path_and_time_terms(X, h, V, gamma_deg):
    g = math.radians(gamma_deg)
    w, w_x = WIND(X)
    cg, sg = math.cos(g), math.sin(g)
    per_x = eqs56_58(w, w_x, cg, sg, 1.0, V * cg)
    assert per_x == pytest.approx((w / (V * cg), w_x * sg, w_x * cg / V), rel=1e-15, abs=0.0)  # Eqs. 56-58
    per_tau = eqs56_58(w, w_x, cg, sg, V * cg)
    assert per_tau == pytest.approx([t * V * cg for t in per_x], rel=1e-15, abs=0.0)  # dX/dtau = V cos gamma
    # the former time-form copy's operations
    assert per_tau == (w, V * cg * w_x * sg, w_x * cg * cg)
    assert path_wind_terms(V, g, w, w_x) == (per_x[0], -per_x[1], -per_x[2])


@pytest.mark.parametrize(("X", "h", "V", "gamma_deg"), STATES)
def test_dynamics_adds_exactly_these_terms(aircraft, X, h, V, gamma_deg):
    g, eta, alpha = math.radians(gamma_deg), 0.6, math.radians(3.0)
    w, w_x = WIND(X)
    cg, sg = math.cos(g), math.sin(g)
    calm_t, wind_t = (
        time_rates(aircraft, X, h, V, g, eta, alpha),
        time_rates(aircraft, X, h, V, g, eta, alpha, WIND),
    )
    t_h, t_v, t_g = eqs56_58(w, w_x, cg, sg, V * cg)
    assert wind_t == (calm_t.dx, calm_t.dh + t_h, calm_t.dv - t_v, calm_t.dgamma - t_g)
    calm_p, wind_p = (
        downrange_rates(aircraft, X, h, V, g, eta, alpha),
        downrange_rates(aircraft, X, h, V, g, eta, alpha, WIND),
    )
    p_h, p_v, p_g = eqs56_58(w, w_x, cg, sg, 1.0, V * cg)
    assert wind_p == (calm_p.dh + p_h, calm_p.dv - p_v, calm_p.dgamma - p_g)
    # arrays: the same numbers element by element
    arr = [np.array([v, v]) for v in (X, h, V, g, eta, alpha)]
    ta, pa = time_rates(aircraft, *arr, WIND), downrange_rates(aircraft, *arr, WIND)
    assert [float(c[1]) for c in ta] == list(wind_t)
    assert [float(c[0]) for c in pa] == pytest.approx(list(wind_p), rel=1e-15, abs=1e-18)


def test_time_terms_in_feet_and_seconds():
    """dy/dt += w, dv/dt -= (dw/dt) sin(gamma), dgamma/dt -= (dw/dt) cos(gamma) / v, with the wind seen by
    the aircraft changing at dw/dt = (dw/dx) v cos(gamma)."""
    x_ft, v_fps, gamma = 1234.0, 900.0, math.radians(6.0)
    lam, w0 = 3500.0, 60.0
    w_fps = w0 * math.sin(2 * math.pi * x_ft / lam)
    dwdx = w0 * 2 * math.pi / lam * math.cos(2 * math.pi * x_ft / lam)  # (ft/s) per ft
    dwdt = dwdx * v_fps * math.cos(gamma)
    W, W_X = WIND(x_ft / LENGTH_SCALE_FT)
    V, cg, sg = v_fps / SPEED_OF_SOUND_FTPS, math.cos(gamma), math.sin(gamma)
    t_h, t_v, t_g = eqs56_58(W, W_X, cg, sg, V * cg)
    # h = g y / v_s^2, tau = g t / v_s: dh/dtau = (dy/dt) / v_s, dV/dtau = (dv/dt) / g,
    # dgamma/dtau = (dgamma/dt) v_s / g
    assert t_h * SPEED_OF_SOUND_FTPS == pytest.approx(w_fps, rel=1e-13)
    assert t_v * G_FTPS2 == pytest.approx(dwdt * sg, rel=1e-13)
    assert t_g / TIME_SCALE_S == pytest.approx(dwdt * cg / v_fps, rel=1e-13)
