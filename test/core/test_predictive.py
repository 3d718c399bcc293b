"""The general predictive controller of Sec. II (tf_core.predictive, Eqs. 1-16).

A small control-affine test system (n1 = n2 = m = 2, mildly nonlinear) is used throughout:

* solve_affine with R = 0 equals Eqs. 11-12 written out here independently (with the 1/delta^3 on
  the x2 term that dimensional consistency and Theorem 2's Eq. 33 require; the OCR copy prints
  1/delta^2 there);
* with R > 0, the closed form satisfies dJ/du = 0 (J of Eq. 9 by central differences);
* the fixed-point solve of Eq. 16 converges to the same u (unconstrained), satisfies u = s(rho(u))
  with the saturated controls flagged when bounds bite, reports non-convergence and non-finite input
  as flags instead of raising;
* analytic and numerical Jacobians give the same law;
* bad input is rejected with the field and its allowed range.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tf_core.errors import InputError
from tf_core.predictive import PredictiveController, PredictiveSystem, ReferenceSample, numerical_jacobian


def _f1(x):
    return np.array([x[2] + 0.1 * math.sin(x[0]), x[3] - 0.2 * x[1] * x[2]])


def _F1(x):
    return np.array([[0.1 * math.cos(x[0]), 0.0, 1.0, 0.0], [0.0, -0.2 * x[2], -0.2 * x[1], 1.0]])


def _f2(x):
    return np.array([-x[0] - 0.3 * x[2] ** 2, math.sin(x[1]) - 0.5 * x[3]])


def _B2(x):
    return np.array([[1.0 + 0.1 * x[0] ** 2, 0.2], [0.3 * math.cos(x[1]), 2.0]])


def _g2(x, u):
    return _B2(x) @ np.asarray(u, float)


def _system(analytic=True):
    if analytic:
        return PredictiveSystem(2, 2, 2, _f1, _f2, _g2, F1=_F1, G2=lambda x, u: _B2(x), B2=_B2)
    return PredictiveSystem(2, 2, 2, _f1, _f2, _g2)


def _case(rng):
    x = rng.normal(0.0, 0.5, 4)
    ref = ReferenceSample(
        rng.normal(0, 0.5, 4), rng.normal(0, 0.5, 4), rng.normal(0, 0.5, 2), rng.normal(0, 0.3, 2)
    )
    return x, ref


Q1 = np.array([[30.0, 2.0], [2.0, 10.0]])
Q2 = np.diag([1.0, 3.0])


def _eq11(x, ref, delta):
    """Eqs. 11-12, written out from the paper, with 1/delta^3 on the x2 term (see module docstring)."""
    f1, f2, F1, B = _f1(x), _f2(x), _F1(x), _B2(x)
    F11, F12 = F1[:, :2], F1[:, 2:]
    e1 = x[:2] - ref.x[:2]
    e1_rate = f1 - ref.dx[:2]
    e2 = x[2:] - ref.x[2:]
    FB = F12 @ B
    P = 0.25 * FB.T @ Q1 @ FB + (1.0 / delta**2) * B.T @ Q2 @ B  # Eq. 12
    rhs = (1.0 / (2.0 * delta**2)) * FB.T @ Q1 @ (
        e1 + delta * e1_rate + 0.5 * delta**2 * (F11 @ f1 + F12 @ f2 - ref.d2x1)
    ) + (1.0 / delta**3) * B.T @ Q2 @ (e2 + delta * (f2 - ref.dx[2:]))
    return -np.linalg.solve(P, rhs)  # Eq. 11


def _J(ctl, x, ref, u):
    e1, e2 = ctl.predicted_errors(x, ref, u)
    du = np.asarray(u) - ref.r
    return 0.5 * e1 @ ctl.Q1 @ e1 + 0.5 * e2 @ ctl.Q2 @ e2 + 0.5 * du @ ctl.R @ du


@pytest.mark.parametrize("delta", [0.005, 0.1, 0.5])
def test_solve_affine_with_r_zero_is_eq11(delta):
    ctl = PredictiveController(_system(), delta, Q1, Q2, np.zeros((2, 2)))
    rng = np.random.default_rng(1)
    for _ in range(25):
        x, ref = _case(rng)
        res = ctl.solve_affine(x, ref)
        want = _eq11(x, ref, delta)
        np.testing.assert_allclose(res.u, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))
        assert res.converged and res.iterations == 1 and not res.saturated.any()


def test_solve_affine_with_r_positive_is_stationary():
    R = np.array([[0.5, 0.1], [0.1, 0.2]])
    ctl = PredictiveController(_system(), 0.2, Q1, Q2, R)
    rng = np.random.default_rng(2)
    for _ in range(20):
        x, ref = _case(rng)
        u = ctl.solve_affine(x, ref).u
        step = 1e-3  # J is quadratic in u: central differences are exact up to rounding
        grad = np.array(
            [(_J(ctl, x, ref, u + step * e) - _J(ctl, x, ref, u - step * e)) / (2 * step) for e in np.eye(2)]
        )
        grad_away = np.array(
            [
                (_J(ctl, x, ref, u + 1 + step * e) - _J(ctl, x, ref, u + 1 - step * e)) / (2 * step)
                for e in np.eye(2)
            ]
        )
        assert np.max(np.abs(grad)) <= 1e-8 * np.max(np.abs(grad_away))
        # and it is the minimum: J grows in every direction
        for d in rng.normal(size=(5, 2)):
            assert _J(ctl, x, ref, u + 1e-2 * d) > _J(ctl, x, ref, u)


@pytest.mark.parametrize("analytic", [True, False])
def test_fixed_point_converges_to_the_closed_form(analytic):
    """Unconstrained and control-affine, Eq. 15 has Eq. 11's stationary point (with R) as its solution."""
    R = np.diag([2.0, 1.0])
    # numerical dg2/du is re-differenced at every iterate, so its rounding (~1e-10) limits the tolerance
    tol = 1e-13 if analytic else 1e-9
    ctl = PredictiveController(_system(analytic), 0.1, Q1, Q2, R, tolerance=tol, max_iterations=200)
    exact = PredictiveController(_system(True), 0.1, Q1, Q2, R)
    rng = np.random.default_rng(3)
    for _ in range(15):
        x, ref = _case(rng)
        res = ctl.solve(x, ref)
        assert res.converged and res.step < tol
        want = exact.solve_affine(x, ref).u
        # analytic: limited by the fixed-point tolerance; numerical Jacobians: by central differences
        # (relative step 1e-6: truncation ~1e-12, rounding ~1e-10 of the entries)
        np.testing.assert_allclose(res.u, want, atol=1e-11 if analytic else 1e-8)


def test_numerical_jacobians_match_analytic_ones():
    rng = np.random.default_rng(4)
    ana, num = _system(True), _system(False)
    for _ in range(10):
        x = rng.normal(0, 0.5, 4)
        u = rng.normal(0, 0.5, 2)
        np.testing.assert_allclose(num.jac_f1(x), ana.jac_f1(x), atol=1e-9)
        np.testing.assert_allclose(num.jac_g2(x, u), ana.jac_g2(x, u), atol=1e-9)
    # the helper itself on a function with a known Jacobian
    A = rng.normal(size=(3, 4))
    np.testing.assert_allclose(numerical_jacobian(lambda v: A @ v, rng.normal(size=4)), A, atol=1e-9)


def test_saturated_fixed_point_satisfies_eq15_and_flags():
    R = np.diag([1.0, 1.0])
    lower, upper = np.array([-0.05, -0.05]), np.array([0.05, 0.05])
    ctl = PredictiveController(_system(), 0.1, Q1, Q2, R, lower, upper, tolerance=1e-12, max_iterations=200)
    rng = np.random.default_rng(5)
    seen = 0
    for _ in range(30):
        x, ref = _case(rng)
        ref = ref._replace(r=np.zeros(2))
        res = ctl.solve(x, ref)
        assert res.converged
        raw = ctl.rho(x, ref, res.u)
        np.testing.assert_allclose(res.u, np.clip(raw, lower, upper), atol=1e-11)  # Eq. 15
        np.testing.assert_array_equal(res.saturated, (raw < lower) | (raw > upper))
        assert np.all(res.u >= lower) and np.all(res.u <= upper)
        seen += int(res.saturated.any())
    assert seen >= 5  # the bounds did bite in this sample


def test_non_convergence_and_nan_are_flagged_not_raised():
    ctl = PredictiveController(_system(), 0.1, Q1, Q2, np.eye(2), tolerance=1e-14, max_iterations=2)
    x, ref = _case(np.random.default_rng(6))
    res = ctl.solve(x, ref)
    assert not res.converged and res.iterations == 2
    # the last iterate: two applications of the map from r*
    u1 = ctl.rho(x, ref, ref.r)
    np.testing.assert_allclose(res.u, ctl.rho(x, ref, u1), rtol=1e-15)
    bad = x.copy()
    bad[1] = np.nan
    res = ctl.solve(bad, ref, warm_start=np.array([0.1, -0.1]))
    assert not res.converged and math.isnan(res.step)
    np.testing.assert_array_equal(res.u, [0.1, -0.1])


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"delta": 0.0}, r"delta = 0.0: allowed range \(0, inf\)"),
        ({"Q1": np.eye(3)}, r"Q1: shape \(3, 3\), expected \(2, 2\)"),
        ({"Q2": -np.eye(2)}, r"Q2: must be finite and positive semidefinite"),
        ({"lower": [1.0, 0.0], "upper": [0.0, 1.0]}, r"control bounds: need lower < upper"),
        ({"tolerance": 0.0}, r"tolerance = 0.0: allowed range \(0, inf\)"),
        ({"max_iterations": 0}, r"max_iterations = 0: allowed range \[1, inf\)"),
    ],
)
def test_bad_input_is_rejected(kwargs, match):
    args = {"delta": 0.1, "Q1": Q1, "Q2": Q2, "R": np.eye(2)}
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        PredictiveController(_system(), **args)


def test_rho_needs_positive_definite_r_and_affine_needs_b2():
    ctl = PredictiveController(_system(), 0.1, Q1, Q2, np.zeros((2, 2)))
    x, ref = _case(np.random.default_rng(7))
    with pytest.raises(InputError, match="R must be positive definite"):
        ctl.rho(x, ref, ref.r)
    plain = PredictiveController(PredictiveSystem(2, 2, 2, _f1, _f2, _g2), 0.1, Q1, Q2, np.eye(2))
    with pytest.raises(InputError, match="control-affine"):
        plain.solve_affine(x, ref)
