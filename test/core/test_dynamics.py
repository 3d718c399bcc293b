"""Tests of tf_core.dynamics and tf_core.wind: Eqs. 17-23 and 56-59, downrange form against time form.

* the downrange rates against Eqs. 17-19 / 56-58 written out again here from NOTES.md;
* pointwise: time_rates / (dX/dtau) == downrange_rates, with and without wind;
* integrated: both forms integrated independently with scipy's DOP853 at tight tolerances under a
  smooth state feedback and the Eq. 59 wind, compared at the same downrange X;
* float (one flight) and array (many flights) paths agree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from tf_core import units
from tf_core.dynamics import (
    control_sensitivities,
    downrange_rates,
    forces,
    path_rates,
    specific_forces,
    time_rates,
)
from tf_core.elementary import MATH_OPS
from tf_core.wind import SinusoidalVerticalWind

WIND = SinusoidalVerticalWind(60.0, 3500.0)  # Eq. 59 with the paper's w0 = 60 ft/s, 3,500 ft


def _notes_rates(X, h, V, gamma, eta, alpha, wind=None):
    """Eqs. 17-19 (56-58 with wind) from NOTES.md, with the NOTES.md data, for y on a thrust grid line.

    Only valid where T_max is a grid value (y = 5,000 ft and M = 0.8 here), so no interpolation is
    needed: T_max(0.8, 5,000 ft) = 30.3 klbf.
    """
    y_ft = h * 1114.9**2 / 32.174
    assert abs(y_ft - 5000.0) < 1e-6 and abs(V - 0.8) < 1e-12
    v = V * 1114.9
    qs_w = 0.5 * 0.0023769 * math.exp(-y_ft / 23_800.0) * v * v * 530.0 / 34_000.0
    cla = 2.2371 + 0.34008 * V - 0.2615 * V**2 + 0.01085 * V**3
    cd0 = 0.0065 - 0.0022187 * V - 0.01649 * V**2 + 0.043848 * V**3 - 0.028402 * V**4 + 0.005493 * V**5
    a_t = eta * 30_300.0 / 34_000.0
    a_l = qs_w * cla * alpha
    a_d = qs_w * (cd0 + cla * alpha**2)
    dh = math.tan(gamma)
    dv = (a_t * math.cos(alpha) - a_d - math.sin(gamma)) / (V * math.cos(gamma))
    dg = (a_t * math.sin(alpha) + a_l - math.cos(gamma)) / (V**2 * math.cos(gamma))
    if wind is not None:
        w = 60.0 / 1114.9 * math.sin(2 * math.pi * X * 1114.9**2 / 32.174 / 3500.0)
        w_x = (
            60.0
            / 1114.9
            * 2
            * math.pi
            * 1114.9**2
            / 32.174
            / 3500.0
            * math.cos(2 * math.pi * X * 1114.9**2 / 32.174 / 3500.0)
        )
        dh += w / (V * math.cos(gamma))
        dv -= w_x * math.sin(gamma)
        dg -= w_x * math.cos(gamma) / V
    return dh, dv, dg


H_5000 = 5000.0 * 32.174 / 1114.9**2


@pytest.mark.parametrize("wind", [None, WIND], ids=["calm", "wind"])
@pytest.mark.parametrize(
    ("X", "gamma_deg", "eta", "alpha_deg"),
    [(0.0, 0.0, 0.5, 3.0), (0.0123, 4.0, 0.7, -2.0), (0.3, -8.0, 0.3, 12.0), (1.1, 30.0, 1.0, 20.0)],
)
def test_downrange_rates_against_notes_equations(aircraft, wind, X, gamma_deg, eta, alpha_deg):
    gamma, alpha = math.radians(gamma_deg), math.radians(alpha_deg)
    got = downrange_rates(aircraft, X, H_5000, 0.8, gamma, eta, alpha, wind)
    expected = _notes_rates(X, H_5000, 0.8, gamma, eta, alpha, wind)
    assert got == pytest.approx(expected, rel=1e-12, abs=1e-14)


def test_forces_eqs_21_23(aircraft):
    # A_D - C_D0 q S/W = q S C_Lalpha alpha^2 / W = A_L alpha (Eq. 40 over Eq. 39), A_T = eta A_Tmax.
    terms = aircraft.state_terms(H_5000, 0.8)
    a_t, a_l, a_d = forces(terms, 0.6, 0.1)
    assert a_t == pytest.approx(0.6 * 30_300.0 / 34_000.0, rel=1e-14)
    assert a_d - terms.qs_w * terms.cd0 == pytest.approx(a_l * 0.1, rel=1e-13)


def test_level_unaccelerated_flight_balances(aircraft):
    # With gamma = 0, f_gamma = 0 means lift + thrust sin(alpha) = weight; solve it and check that
    # the Eq. 19 right-hand side vanishes and Eq. 18 equals the specific excess thrust over V.
    terms = aircraft.state_terms(H_5000, 0.8)
    alpha = brentq(lambda a: path_rates(terms, 0.8, 0.0, 0.5, a).f_gamma, -0.2, 0.3, xtol=1e-15)
    a_t, _, a_d = forces(terms, 0.5, alpha)
    rates = path_rates(terms, 0.8, 0.0, 0.5, alpha)
    assert abs(rates.f_gamma) < 1e-12
    assert rates.f_v == pytest.approx((a_t * math.cos(alpha) - a_d) / 0.8, rel=1e-13)
    # Trim alpha of about 0.03 rad: C_L = W / (q S) ~ 0.07 at M 0.8, 5,000 ft, and C_Lalpha ~ 2.4.
    assert 0.02 < alpha < 0.04


def _random_states(n, seed):
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(0.0, 1.7, n),  # X
        rng.uniform(0.0, 0.05, n),  # h (0 .. 1,900 ft)
        rng.uniform(0.4, 1.3, n),  # V
        rng.uniform(-0.3, 0.3, n),  # gamma, rad
        rng.uniform(0.0, 1.0, n),  # eta
        rng.uniform(-0.17, 0.35, n),  # alpha, rad
    )


@pytest.mark.parametrize("wind", [None, WIND], ids=["calm", "wind"])
def test_time_form_over_dx_dtau_equals_downrange_form(aircraft, wind):
    states = _random_states(200, 11)
    X, h, V, gamma, eta, alpha = states
    d = downrange_rates(aircraft, *states, wind=wind)
    t = time_rates(aircraft, *states, wind=wind)
    np.testing.assert_allclose(t.dx, V * np.cos(gamma), rtol=1e-15)
    for time_rate, x_rate in zip(t[1:], d, strict=True):
        np.testing.assert_allclose(time_rate / t.dx, x_rate, rtol=1e-12, atol=1e-14)
    # and on the float path, one flight at a time
    for k in range(0, 200, 37):
        one = [float(c[k]) for c in states]
        dk = downrange_rates(aircraft, *one, wind=wind)
        tk = time_rates(aircraft, *one, wind=wind)
        assert [r / tk.dx for r in tk[1:]] == pytest.approx(list(dk), rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("wind", [None, WIND], ids=["calm", "wind"])
def test_float_and_array_paths_agree(aircraft, wind):
    states = _random_states(100, 5)
    d = downrange_rates(aircraft, *states, wind=wind)
    t = time_rates(aircraft, *states, wind=wind)
    for k in range(100):
        one = [float(c[k]) for c in states]
        dk = downrange_rates(aircraft, *one, wind=wind)
        tk = time_rates(aircraft, *one, wind=wind)
        assert all(type(v) is float for v in (*dk, *tk))
        assert list(dk) == pytest.approx([float(c[k]) for c in d], rel=1e-13, abs=1e-13)
        assert list(tk) == pytest.approx([float(c[k]) for c in t], rel=1e-13, abs=1e-13)


def test_wind_eq_59_values():
    # Eq. 59: w = 60 sin(2 pi x / 3500 ft); W = w / v_s; W_X = dW/dX = (L / v_s) dw/dx.
    quarter = units.ft_to_dimensionless(875.0)
    w, w_x = WIND(quarter)
    assert w == pytest.approx(60.0 / 1114.9, rel=1e-13)
    assert abs(w_x) < 1e-12
    w0, w_x0 = WIND(0.0)
    assert w0 == 0.0
    assert w_x0 == pytest.approx(60.0 / 1114.9 * 2 * math.pi * (1114.9**2 / 32.174) / 3500.0, rel=1e-13)
    # W_X is the derivative of W: central difference at a generic point.
    X, eps = 0.4321, 1e-6
    fd = (WIND(X + eps)[0] - WIND(X - eps)[0]) / (2 * eps)
    assert WIND(X)[1] == pytest.approx(fd, rel=1e-7)
    arr_w, arr_wx = WIND(np.array([quarter, X]))
    assert arr_w.tolist() == pytest.approx([w, WIND(X)[0]], rel=1e-14)
    assert arr_wx[1] == pytest.approx(WIND(X)[1], rel=1e-14)


# ---------------------------------------------------------------------------------------------------
# Integrated comparison of the two forms
# ---------------------------------------------------------------------------------------------------

H_REF = units.ft_to_dimensionless(1000.0)


def _controls(h, V, gamma):
    """A smooth state feedback (same in both forms): hold about 1,000 ft and M 0.8."""
    eta = 0.5 + 0.4 * math.tanh(4.0 * (0.8 - V))
    alpha = 0.03 + 0.1 * math.tanh(-2.0 * gamma - 150.0 * (h - H_REF))
    return eta, alpha


def _integrate_both(aircraft, wind, X_end, y0):
    def f_downrange(X, s):
        h, V, gamma, _tau = s
        eta, alpha = _controls(h, V, gamma)
        dh, dv, dg = downrange_rates(aircraft, X, h, V, gamma, eta, alpha, wind)
        return [dh, dv, dg, 1.0 / (V * math.cos(gamma))]

    def f_time(_tau, s):
        X, h, V, gamma = s
        eta, alpha = _controls(h, V, gamma)
        return list(time_rates(aircraft, X, h, V, gamma, eta, alpha, wind))

    tol = dict(method="DOP853", rtol=1e-12, atol=1e-14)
    h0, V0, g0 = y0
    down = solve_ivp(f_downrange, (0.0, X_end), [h0, V0, g0, 0.0], dense_output=True, **tol)
    # time form: run to the time the downrange form needed (plus margin), find tau at each X by root.
    tau_end = 1.05 * down.y[3, -1]
    reach = lambda _t, s: s[0] - X_end  # noqa: E731
    reach.terminal = True
    timed = solve_ivp(f_time, (0.0, tau_end), [0.0, h0, V0, g0], dense_output=True, events=reach, **tol)
    assert down.success and timed.success
    assert timed.t_events[0].size == 1
    return down, timed


@pytest.mark.parametrize("wind", [None, WIND], ids=["calm", "wind"])
def test_integrated_forms_agree_at_same_downrange(aircraft, wind):
    X_end = 0.25  # 9,660 ft, 2.8 wind wavelengths
    y0 = (units.ft_to_dimensionless(1300.0), 0.65, math.radians(3.0))
    down, timed = _integrate_both(aircraft, wind, X_end, y0)
    targets = np.linspace(0.0, X_end, 26)[1:]
    tau_hi = timed.t_events[0][0]
    worst = 0.0
    for X in targets.tolist():
        tau = brentq(lambda t, X=X: timed.sol(t)[0] - X, 0.0, tau_hi, xtol=1e-15, rtol=1e-15)
        _, h_t, V_t, g_t = timed.sol(tau)
        h_x, V_x, g_x, tau_x = down.sol(X)
        worst = max(worst, abs(h_t - h_x), abs(V_t - V_x), abs(g_t - g_x), abs(tau - tau_x))
    # Both integrations are accurate to ~1e-11; the forms must agree far beyond any modelling
    # difference (a missing wind term gives differences of order 1e-3 here).
    assert worst < 1e-10  # measured 2.7e-13 calm, 3.6e-13 with wind
    # The run is not trivial: the state actually moved (and with wind, gamma oscillates).
    h_all, V_all, g_all = down.y[0], down.y[1], down.y[2]
    assert V_all.max() - V_all.min() > 0.1
    assert np.ptp(h_all) * units.LENGTH_SCALE_FT > 100.0
    if wind is not None:
        assert np.ptp(g_all) > math.radians(2.0)


def test_integration_detects_a_wrong_wind_term(aircraft):
    # Sensitivity check of the test above: dropping the W_X sin(gamma) term of Eq. 57 in the
    # downrange form moves V at X_end by much more than the 1e-10 tolerance (measured 6.3e-3).
    class NoGradient:
        def __call__(self, X):
            w, _ = WIND(X)
            return w, 0.0 * w

    X_end = 0.25
    y0 = (units.ft_to_dimensionless(1300.0), 0.65, math.radians(3.0))
    with_wind, _ = _integrate_both(aircraft, WIND, X_end, y0)
    without_gradient, _ = _integrate_both(aircraft, NoGradient(), X_end, y0)
    assert abs(with_wind.sol(X_end)[1] - without_gradient.sol(X_end)[1]) > 1e-4


def test_control_sensitivities_eqs_50_51_against_central_differences(aircraft):
    """G = d(f_V, f_gamma)/d(eta, alpha) of Eqs. 50-51 against differences of Eqs. 18-19 (path_rates)."""
    rng = np.random.default_rng(50)
    for _ in range(40):
        h, V = float(rng.uniform(0.002, 0.03)), float(rng.uniform(0.5, 1.6))
        g, eta, alpha = (
            float(rng.uniform(-0.5, 0.5)),
            float(rng.uniform(0, 1)),
            float(rng.uniform(-0.17, 0.35)),
        )
        terms = aircraft.state_terms(h, V)
        a_t, _, _, ca, sa, cg, _, _, _ = specific_forces(terms, g, eta, alpha, MATH_OPS)
        G = np.array(control_sensitivities(terms, alpha, a_t, ca, sa, V * cg, V * V * cg)).reshape(2, 2)
        num = np.empty((2, 2))
        for j, step in enumerate((1e-6, 1e-7)):
            du = np.zeros(2)
            du[j] = step
            hi = path_rates(terms, V, g, eta + du[0], alpha + du[1])
            lo = path_rates(terms, V, g, eta - du[0], alpha - du[1])
            num[:, j] = (np.array(hi) - np.array(lo)) / (2 * step)
        np.testing.assert_allclose(G, num, rtol=1e-6, atol=1e-8 * np.abs(G).max())
