"""The aircraft law (tf_core.tf_law, NOTES.md restatement of Eqs. 47-52) against the general machinery.

The general controller of Sec. II is built here for x = (h, V, gamma), u = (eta, alpha): f1 = tan gamma,
f2 = 0, g2 = (f_V, f_gamma) of Eqs. 18-19 (the whole right-hand side, nonlinear in u), with the
Jacobians written out again from Eqs. 50-51 (analytic) or left to central differences (numerical).
The law's predicted errors and rho must equal the general ones to 1e-12 relative (analytic) at random
states; the fixed-point solutions agree; the batch path equals the scalar path; non-convergence, NaN
and saturation are flags, never exceptions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tf_core.dynamics import path_rates
from tf_core.errors import InputError
from tf_core.predictive import PredictiveController, PredictiveSystem, ReferenceSample
from tf_core.reference import ReferencePoint
from tf_core.tf_law import LawParameters, TerrainFollowingLaw, critical_q_h
from tf_core.units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS


def _general(aircraft, params: LawParameters, analytic: bool) -> PredictiveController:
    def f1(x):
        return np.array([math.tan(x[2])])

    def F1(x):
        return np.array([[0.0, 0.0, 1.0 / math.cos(x[2]) ** 2]])

    def f2(x):
        return np.zeros(2)

    def g2(x, u):
        terms = aircraft.state_terms(float(x[0]), float(x[1]))
        return np.array(path_rates(terms, float(x[1]), float(x[2]), float(u[0]), float(u[1])))

    def G2(x, u):
        # Eqs. 50-51, written out from the model: d(f_V, f_gamma)/d(eta, alpha)
        h, V, g = (float(v) for v in x)
        eta, a = float(u[0]), float(u[1])
        t = aircraft.state_terms(h, V)
        qs_cla = t.qs_w * t.cl_alpha
        vc = V * math.cos(g)
        return np.array(
            [
                [t.a_tmax * math.cos(a) / vc, (-eta * t.a_tmax * math.sin(a) - 2 * qs_cla * a) / vc],
                [t.a_tmax * math.sin(a) / (V * vc), (eta * t.a_tmax * math.cos(a) + qs_cla) / (V * vc)],
            ]
        )

    system = PredictiveSystem(1, 2, 2, f1, f2, g2, F1=F1 if analytic else None, G2=G2 if analytic else None)
    return PredictiveController(
        system,
        params.delta,
        [[params.q_h]],
        np.diag([params.q_v, params.q_gamma]),
        np.diag([params.r_eta, params.r_alpha]),
        lower=aircraft.control_lower,
        upper=aircraft.control_upper,
        tolerance=params.tolerance,
        max_iterations=params.max_iterations,
    )


def _sample(r: ReferencePoint) -> ReferenceSample:
    """Reference of the general system: x* = (h*, V*, g*), x*' = (tan g*, V*', g*'), h*'' = g*'/cos^2 g*."""
    return ReferenceSample(
        np.array([r.h, r.V, r.gamma]),
        np.array([math.tan(r.gamma), r.dV, r.dgamma]),
        np.array([r.dgamma / math.cos(r.gamma) ** 2]),
        np.array([r.eta, r.alpha]),
    )


def _states(reference_table, rng, n, dy_ft=200.0, dv_fps=30.0, dg_deg=3.0):
    for X in rng.uniform(0.0, 1.68, n):
        r = reference_table.at(float(X))
        yield (
            r,
            r.h + rng.normal(0, dy_ft) / LENGTH_SCALE_FT,
            r.V + rng.normal(0, dv_fps) / SPEED_OF_SOUND_FTPS,
            r.gamma + math.radians(rng.normal(0, dg_deg)),
            (float(rng.uniform(0, 1)), math.radians(float(rng.uniform(-10, 20)))),
        )


PARAMS = [LawParameters(), LawParameters(delta=0.0025, q_h=500_000.0, q_gamma=2.0)]


@pytest.mark.parametrize("params", PARAMS, ids=["eq52", "wind"])
def test_rho_and_predicted_errors_equal_general_machinery(aircraft, reference_table, params):
    law = TerrainFollowingLaw(aircraft, params)
    ana = _general(aircraft, params, analytic=True)
    num = _general(aircraft, params, analytic=False)
    rng = np.random.default_rng(21)
    for r, h, V, g, (eta, alpha) in _states(reference_table, rng, 60):
        terms = aircraft.state_terms(h, V)
        e_new, a_new, errs = law.rho(terms, h, V, g, r, eta, alpha)
        x, u, ref = np.array([h, V, g]), np.array([eta, alpha]), _sample(r)
        e1, e2 = ana.predicted_errors(x, ref, u)
        got = np.array([errs.e_h, errs.e_v, errs.e_gamma])
        want = np.concatenate([e1, e2])
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))
        want_rho = ana.rho(x, ref, u)
        np.testing.assert_allclose([e_new, a_new], want_rho, rtol=1e-12, atol=1e-14)
        # numerical Jacobians: central differences with relative step 1e-6 carry ~1e-10 relative
        # rounding into G, which the law multiplies by delta / R and the errors: ~1e-9 relative in rho
        np.testing.assert_allclose([e_new, a_new], num.rho(x, ref, u), rtol=1e-8, atol=1e-8)


def test_fixed_point_solutions_agree(aircraft, reference_table):
    params = LawParameters()
    law = TerrainFollowingLaw(aircraft, params)
    gen = _general(aircraft, params, analytic=True)
    rng = np.random.default_rng(22)
    iterations = []
    for r, h, V, g, _ in _states(reference_table, rng, 40):
        mine = law.solve(h, V, g, r)
        theirs = gen.solve(np.array([h, V, g]), _sample(r))
        assert mine.converged == theirs.converged
        assert mine.iterations == theirs.iterations
        np.testing.assert_allclose([mine.eta, mine.alpha], theirs.u, rtol=1e-11, atol=1e-13)
        assert (mine.eta_saturated, mine.alpha_saturated) == tuple(theirs.saturated)
        iterations.append(mine.iterations)
    assert max(iterations) > 1  # the sample exercises the iteration, not only one step


def test_batch_equals_scalar(aircraft, reference_table):
    law = TerrainFollowingLaw(aircraft)
    rng = np.random.default_rng(23)
    cases = list(_states(reference_table, rng, 50))
    h = np.array([c[1] for c in cases])
    V = np.array([c[2] for c in cases])
    g = np.array([c[3] for c in cases])
    ref = ReferencePoint(*(np.array(col) for col in zip(*(c[0] for c in cases), strict=True)))
    warm = (np.array([c[4][0] for c in cases]), np.array([c[4][1] for c in cases]))
    batch = law.solve(h, V, g, ref, warm)
    for i, (r, hi, Vi, gi, wi) in enumerate(cases):
        one = law.solve(hi, Vi, gi, r, wi)
        assert batch.iterations[i] == one.iterations
        assert batch.converged[i] == one.converged
        assert batch.eta_saturated[i] == one.eta_saturated and batch.alpha_saturated[i] == one.alpha_saturated
        # numpy and math elementary functions may differ in the last bit
        assert batch.eta[i] == pytest.approx(one.eta, abs=1e-12)
        assert batch.alpha[i] == pytest.approx(one.alpha, abs=1e-12)


def test_non_convergence_returns_last_iterate(aircraft, reference_table):
    r = reference_table.at(0.0)
    h, V, g = r.h + 600 / LENGTH_SCALE_FT, r.V + 557.5 / SPEED_OF_SOUND_FTPS, r.gamma + math.radians(10)
    full = TerrainFollowingLaw(aircraft).solve(h, V, g, r)
    assert full.converged and full.iterations == 2
    capped_law = TerrainFollowingLaw(aircraft, LawParameters(max_iterations=1))
    capped = capped_law.solve(h, V, g, r)
    assert not capped.converged and capped.iterations == 1
    # the first iterate of u = sat(rho(u)) from r*, by hand
    terms = aircraft.state_terms(h, V)
    u = (r.eta, r.alpha)
    for _ in range(1):
        e, a, _ = capped_law.rho(terms, h, V, g, r, *u)
        u = (min(max(e, 0.0), 1.0), min(max(a, aircraft.alpha_min_rad), aircraft.alpha_max_rad))
    assert (capped.eta, capped.alpha) == u


def test_nan_is_flagged_not_raised(aircraft, reference_table):
    law = TerrainFollowingLaw(aircraft)
    r = reference_table.at(0.5)
    res = law.solve(float("nan"), r.V, r.gamma, r, (0.4, 0.01))
    assert not res.converged and (res.eta, res.alpha) == (0.4, 0.01)
    # batch: only the NaN flight is flagged
    h = np.array([r.h, np.nan, r.h])
    ref = ReferencePoint(*(np.full(3, v) for v in r))
    res = law.solve(h, np.full(3, r.V), np.full(3, r.gamma), ref)
    np.testing.assert_array_equal(res.converged, [True, False, True])
    assert np.all(np.isfinite(res.eta)) and np.all(np.isfinite(res.alpha))


def test_on_reference_one_iteration_and_exact(aircraft, reference_table):
    """On the reference the predicted errors vanish at u = r*, so rho(r*) = r* (Theorem 1's u^0)."""
    law = TerrainFollowingLaw(aircraft)
    for X in np.linspace(0.01, 1.67, 9):
        r = reference_table.at(float(X))
        res = law.solve(r.h, r.V, r.gamma, r)
        assert res.iterations == 1 and res.converged
        assert abs(res.eta - r.eta) < 1e-9 and abs(res.alpha - r.alpha) < 1e-9


def test_case1_start_saturates_both_controls(aircraft, reference_table):
    """Sec. IV: with Eq. 53's errors both controls saturate at first (climbing 600 ft high at M 1.0)."""
    r = reference_table.at(0.0)
    res = TerrainFollowingLaw(aircraft).solve(
        r.h + 600 / LENGTH_SCALE_FT, r.V + 557.5 / SPEED_OF_SOUND_FTPS, r.gamma + math.radians(10), r
    )
    assert res.eta_saturated and res.alpha_saturated
    assert res.eta == aircraft.eta_min and res.alpha == aircraft.alpha_min_rad


@pytest.mark.parametrize(
    "field,value,match",
    [
        ("delta", 0.0, r"controller delta = 0.0: allowed range \(0, 1\]"),
        ("q_h", -1.0, r"controller q_h = -1.0: allowed range \[0, 1e\+12\]"),
        ("r_alpha", 0.0, r"controller r_alpha = 0.0: allowed range \(0, 1e\+12\]"),
        ("tolerance", float("nan"), r"controller tolerance = nan: allowed range \(0, 1\]"),
        ("max_iterations", 0, r"controller max_iterations = 0: allowed range \[1, 10000\]"),
    ],
)
def test_parameters_are_validated(field, value, match):
    with pytest.raises(InputError, match=match):
        LawParameters(**{field: value})


def test_critical_q_h_eq38():
    assert critical_q_h(0.005, 1.0) == pytest.approx(2 * (math.sqrt(2) - 1) / 0.005**2, rel=1e-15)
    assert round(critical_q_h(0.005, 1.0)) == 33_137  # Sec. IV
