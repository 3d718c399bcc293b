"""Theorem 2 (Sec. III, Eqs. 28-38): the R = 0 law, its recovery of (eta, alpha), its error dynamics.

* Eqs. 33-34 as written out in tf_core.theorem2 equal Eq. 11 from the general machinery
  (PredictiveController.solve_affine on Eqs. 30-32 with R = 0) to 1e-12 at random states;
* the Newton recovery reproduces (u1, u2) through Eqs. 28-29, and an infeasible pair is reported
  (error naming the control and its range) or flagged;
* the closed form of Eq. 37 equals the matrix exponential of its companion matrix (scipy);
* in closed loop (physical plant, RK4 in X, step 1e-4) Delta V follows Eq. 35 and Delta h Eq. 37 to
  within the RK4 truncation error, which is computed independently from RK4's amplification matrix;
* Eq. 38: the double root, 33,137 for delta = 0.005, damping ratio of Q_h = 30,000 vs 33,137, and
  overshoot only below critical damping.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from tf_core.dynamics import forces
from tf_core.errors import InputError
from tf_core.theorem2 import (
    InfeasibleControlError,
    Theorem2Law,
    Theorem2Parameters,
    altitude_error,
    altitude_error_coefficients,
    characteristic_roots,
    critical_q_h,
    damping_ratio,
    recover_controls,
    simulate_theorem2,
    speed_error,
)
from tf_core.units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS

DELTA = 0.005  # Eq. 52
STEP = 1e-4  # the paper's RK4 step


def _random_states(reference_table, rng, n):
    """States near the reference at random X (errors of tens of ft, a few ft/s, a fraction of a deg)."""
    for X in rng.uniform(0.01, 1.6, n):
        r = reference_table.at(float(X))
        yield (
            float(X),
            r,
            r.h + rng.normal(0, 50) / LENGTH_SCALE_FT,
            r.V + rng.normal(0, 5) / SPEED_OF_SOUND_FTPS,
            r.gamma + math.radians(rng.normal(0, 1)),
        )


@pytest.mark.parametrize("q_h,q_gamma", [(30_000.0, 1.0), (500_000.0, 2.0), (1_000.0, 5.0)])
def test_explicit_law_equals_general_machinery(aircraft, reference_table, q_h, q_gamma):
    law = Theorem2Law(aircraft, Theorem2Parameters(DELTA, q_h, 1.0, q_gamma))
    rng = np.random.default_rng(7)
    for _, r, h, V, g in _random_states(reference_table, rng, 40):
        u1, u2 = law.fictitious_controls(h, V, g, r)
        v1, v2 = law.fictitious_controls_general(h, V, g, r)
        assert u1 == pytest.approx(v1, rel=1e-12, abs=1e-14)
        assert u2 == pytest.approx(v2, rel=1e-12, abs=1e-14)


def test_explicit_law_zeroes_the_predicted_speed_error_and_is_stationary(aircraft, reference_table):
    """Eq. 33 makes e_V(X + delta) = 0; Eq. 34 makes dJ/du2 = 0 (J of Eq. 9 by central differences)."""
    law = Theorem2Law(aircraft)
    ctl = law.controller
    rng = np.random.default_rng(11)
    from tf_core.theorem2 import reference_sample

    for _, r, h, V, g in _random_states(reference_table, rng, 10):
        u = np.array(law.fictitious_controls(h, V, g, r))
        x = np.array([h, V, math.tan(g)])
        ref = reference_sample(r)
        e1, e2 = ctl.predicted_errors(x, ref, u)
        assert abs(e2[0]) < 1e-14

        def J(uu, x=x, ref=ref):
            a, b = ctl.predicted_errors(x, ref, uu)
            return 0.5 * (ctl.Q1 @ a) @ a + 0.5 * (ctl.Q2 @ b) @ b

        def dJ(uu, J=J):
            du = 0.1  # central differences are exact on a quadratic: du only sets the rounding
            return (J(uu + [0, du]) - J(uu - [0, du])) / (2 * du)

        # J is quadratic in u2: the gradient at the minimiser is zero, while 1 away from it the
        # gradient is the curvature itself; rounding of J limits the difference to far below 1e-6 of that.
        assert abs(dJ(u)) <= 1e-6 * abs(dJ(u + [0, 1.0]))


def test_recovery_reproduces_the_fictitious_controls(aircraft, reference_table):
    law = Theorem2Law(aircraft)
    rng = np.random.default_rng(3)
    for _, r, h, V, g in _random_states(reference_table, rng, 30):
        res = law.solve(h, V, g, r)
        terms = aircraft.state_terms(h, V)
        a_t, a_l, a_d = forces(terms, res.eta, res.alpha)
        if res.eta_saturated or res.alpha_saturated:
            continue
        assert res.converged and res.iterations <= 8
        assert a_t * math.cos(res.alpha) - a_d == pytest.approx(res.u1, abs=1e-13)  # Eq. 28
        assert a_t * math.sin(res.alpha) + a_l == pytest.approx(res.u2, abs=1e-13)  # Eq. 29


def test_infeasible_controls_are_reported(aircraft, reference_table):
    r = reference_table.at(0.2)
    terms = aircraft.state_terms(r.h, r.V)
    # A longitudinal specific force beyond full throttle at trim alpha: eta > 1 needed.
    u1 = 1.5 * terms.a_tmax
    u2 = math.cos(r.gamma)
    with pytest.raises(InfeasibleControlError, match=r"eta = [0-9.]+ outside the allowed range \[0, 1\]"):
        recover_controls(aircraft, terms, u1, u2, (r.eta, r.alpha), strict=True)
    rec = recover_controls(aircraft, terms, u1, u2, (r.eta, r.alpha))
    assert rec.converged and rec.eta_saturated and not rec.alpha_saturated
    assert rec.eta == 1.0 and rec.eta_raw > 1.0
    # Forces made by eta = 0.5, alpha = 25 deg (beyond the 20 deg bound, Eq. 43): recovered, then refused.
    a_t, a_l, a_d = forces(terms, 0.5, math.radians(25.0))
    u1_25 = a_t * math.cos(math.radians(25.0)) - a_d
    u2_25 = a_t * math.sin(math.radians(25.0)) + a_l
    rec = recover_controls(aircraft, terms, u1_25, u2_25, (r.eta, r.alpha))
    assert rec.converged and rec.alpha_saturated and not rec.eta_saturated
    assert math.degrees(rec.alpha_raw) == pytest.approx(25.0, abs=1e-10)
    assert rec.eta_raw == pytest.approx(0.5, abs=1e-12) and rec.alpha == aircraft.alpha_max_rad
    with pytest.raises(
        InfeasibleControlError, match=r"alpha = 25 deg outside the allowed range \[-10, 20\] deg"
    ):
        recover_controls(aircraft, terms, u1_25, u2_25, (r.eta, r.alpha), strict=True)
    # NaN state: flagged, not raised
    res = Theorem2Law(aircraft).solve(float("nan"), r.V, r.gamma, r)
    assert not res.converged


@pytest.mark.parametrize(
    "field,value", [("delta", 0.0), ("q_h", -1.0), ("q_gamma", float("inf")), ("q_v", 0.0)]
)
def test_parameters_are_validated(field, value):
    with pytest.raises(InputError, match=rf"Theorem 2 {field} = .*allowed range \(0, "):
        Theorem2Parameters(**{field: value})


@pytest.mark.parametrize("q_h", [30_000.0, critical_q_h(DELTA, 1.0), 60_000.0, 2.0e5])
def test_closed_form_of_eq37_equals_matrix_exponential(q_h):
    a, b, c = altitude_error_coefficients(DELTA, q_h, 1.0)
    A = np.array([[0.0, 1.0], [-c / a, -b / a]])  # companion matrix of Eq. 37
    x0 = np.array([1.3e-3, -0.02])
    X = np.linspace(0.0, 0.06, 61)
    value, rate = altitude_error(X, x0[0], x0[1], DELTA, q_h, 1.0)
    want = np.array([expm(A * x) @ x0 for x in X])
    np.testing.assert_allclose(value, want[:, 0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(rate, want[:, 1], rtol=0, atol=1e-12)


def test_eq38_critical_damping():
    q_crit = critical_q_h(DELTA, 1.0)
    assert q_crit == pytest.approx(33_137.085, abs=1e-3)  # Sec. IV: "Eq. (38) gives Q_h = 33137"
    assert round(q_crit) == 33_137
    # the discriminant of Eq. 37 vanishes: a double root (no oscillation, no overshoot)
    a, b, c = altitude_error_coefficients(DELTA, q_crit, 1.0)
    assert b * b - 4 * a * c == pytest.approx(0.0, abs=1e-9 * b * b)
    roots = characteristic_roots(DELTA, q_crit, 1.0)
    assert abs(roots[0] - roots[1]) < 1e-6 * abs(roots[0])
    assert roots[0].real == pytest.approx(-b / (2 * a), rel=1e-9)
    assert damping_ratio(DELTA, q_crit, 1.0) == pytest.approx(1.0, abs=1e-12)
    # Eq. 52's Q_h = 30,000 sits just below critical: overdamped. Written out again from Eq. 37:
    zeta_30k = (0.5 * DELTA * 30_000 + 1 / DELTA) / (2 * math.sqrt((0.25 * DELTA**2 * 30_000 + 1) * 15_000))
    assert damping_ratio(DELTA, 30_000.0, 1.0) == pytest.approx(zeta_30k, rel=1e-14)
    assert zeta_30k == pytest.approx(1.0302, abs=1e-4)
    # and the rule scales: Q_gamma = 2 doubles Q_h; delta halved quadruples it
    assert critical_q_h(DELTA, 2.0) == pytest.approx(2 * q_crit, rel=1e-15)
    assert critical_q_h(DELTA / 2, 1.0) == pytest.approx(4 * q_crit, rel=1e-15)


def _rk4_linear(A, x0, n, s):
    """RK4 applied to x' = A x: its one-step matrix is the degree-4 Taylor polynomial of exp(sA)."""
    Z = s * A
    M = np.eye(len(x0)) + Z + Z @ Z / 2 + Z @ Z @ Z / 6 + Z @ Z @ Z @ Z / 24
    out = [np.asarray(x0, float)]
    for _ in range(n):
        out.append(M @ out[-1])
    return np.array(out)


def _fly(aircraft, reference_table, q_h, X0=0.05, dy_ft=20.0, dv_fps=2.0, dgamma_deg=0.3, length=0.05):
    law = Theorem2Law(aircraft, Theorem2Parameters(DELTA, q_h, 1.0, 1.0))
    r0 = reference_table.at(X0)
    state0 = (
        r0.h + dy_ft / LENGTH_SCALE_FT,
        r0.V + dv_fps / SPEED_OF_SOUND_FTPS,
        r0.gamma + math.radians(dgamma_deg),
    )
    flight = simulate_theorem2(aircraft, law, reference_table.at, X0, state0, X0 + length, STEP)
    R = reference_table.at(flight.X)
    return flight, flight.X - X0, flight.h - R.h, flight.V - R.V, math.tan(state0[2]) - r0.dh


@pytest.mark.parametrize("q_h", [30_000.0, critical_q_h(DELTA, 1.0), 60_000.0])
def test_closed_loop_follows_eqs_35_and_37(aircraft, reference_table, q_h):
    """Small errors, no saturation: the whole chain (Eqs. 33-34, Newton, Eqs. 17-19, RK4) obeys Theorem 2.

    Tolerance: the closed loop is linear in the errors, so RK4 differs from the exact solution only
    by its truncation error. RK4's one-step matrix on x' = A x is P(sA), the degree-4 Taylor
    polynomial of exp(sA); its error after n steps, |P(sA)^n x0 - exp(n s A) x0|, is computed here
    independently. For Delta V (A = -1/delta, z = s/delta = 0.02) it peaks at about
    z^4/(120 e) |dV0| = 4.9e-10 |dV0|. The simulated errors must lie within twice that bound of the
    analytic solution, and must equal the RK4 recursion itself to 1e-11 relative (the reference
    enters only through its interpolant, whose own quadrature error is far smaller), up to the
    rounding of the states themselves (V ~ 0.6 and h ~ 0.01 carried over 500 steps: ~1e-13).
    """
    flight, x, dh, dv, dT0 = _fly(aircraft, reference_table, q_h)
    assert not flight.saturated.any() and flight.recovery_converged
    n = len(x) - 1
    steps = np.diff(x)
    assert np.allclose(steps, STEP, rtol=1e-6)
    # Eq. 35
    want_v = speed_error(x, dv[0], DELTA)
    rk4_v = _rk4_linear(np.array([[-1.0 / DELTA]]), [dv[0]], n, STEP)[:, 0]
    bound_v = np.max(np.abs(rk4_v - want_v))
    assert bound_v == pytest.approx((STEP / DELTA) ** 4 / (120 * math.e) * abs(dv[0]), rel=0.05)
    assert np.max(np.abs(dv - want_v)) <= 2.0 * bound_v
    assert np.max(np.abs(dv - rk4_v)) <= 1e-11 * abs(dv[0]) + 2e-13
    # Eq. 37
    a, b, c = altitude_error_coefficients(DELTA, q_h, 1.0)
    A = np.array([[0.0, 1.0], [-c / a, -b / a]])
    want_h, _ = altitude_error(x, dh[0], dT0, DELTA, q_h, 1.0)
    rk4_h = _rk4_linear(A, [dh[0], dT0], n, STEP)[:, 0]
    bound_h = np.max(np.abs(rk4_h - want_h))
    assert bound_h < 1e-9 * abs(dh[0])
    assert np.max(np.abs(dh - want_h)) <= 2.0 * bound_h
    assert np.max(np.abs(dh - rk4_h)) <= 1e-11 * abs(dh[0]) + 2e-13
    # after 10 time constants of Eq. 35 the speed error is gone
    assert abs(dv[-1]) < 1e-4 * abs(dv[0])


def test_overshoot_only_below_critical_damping(aircraft, reference_table):
    """Start high and level (Dh' ~ 0): critically or over-damped Eq. 37 never crosses the reference."""
    for q_h, overshoots in ((30_000.0, False), (critical_q_h(DELTA, 1.0), False), (60_000.0, True)):
        flight, x, dh, _, dT0 = _fly(aircraft, reference_table, q_h, dgamma_deg=0.0, length=0.08)
        assert not flight.saturated.any()
        want, _ = altitude_error(x, dh[0], dT0, DELTA, q_h, 1.0)
        assert bool(np.min(want) < 0.0) is overshoots
        assert bool(np.min(dh) < 0.0) is overshoots
        if not overshoots:
            assert np.min(dh) > 0.0
