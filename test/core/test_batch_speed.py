"""The batch path's speed machinery gives the same bits as the code it replaces (issue #13).

Each piece is checked against an independent evaluation: the thrust table's kept cells against the
scalar look-up (``bisect``) at every point, the held trig against numpy's functions, the law's
iteration on the still-iterating flights against every flight iterating to the last one's end.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tf_core.aircraft import ThrustTable
from tf_core.dynamics import time_rates
from tf_core.held_ops import HeldOps
from tf_core.reference import ReferencePoint
from tf_core.tf_law import LawParameters, LawResult, TerrainFollowingLaw
from tf_core.units import LENGTH_SCALE_FT

# The law's former ``_solve_masked``, its code unchanged, kept here as the reference: every element
# iterating in place to the last one's end, which the batch path (compacted, ravelled) must equal.


def _every_element_iterating(law, terms, h, V, gamma, ref, eta, alpha) -> LawResult:
    """Every element iterates in place (any broadcast shape) until all have converged or failed."""
    ac = law.aircraft
    p = law.params
    shape = eta.shape
    iterations = np.zeros(shape, dtype=int)
    converged = np.zeros(shape, dtype=bool)
    failed = np.zeros(shape, dtype=bool)
    sat_e = np.zeros(shape, dtype=bool)
    sat_a = np.zeros(shape, dtype=bool)
    for k in range(1, p.max_iterations + 1):
        e_raw, a_raw, _ = law.rho(terms, h, V, gamma, ref, eta, alpha)
        active = ~(converged | failed)
        finite = np.isfinite(e_raw) & np.isfinite(a_raw)
        failed |= active & ~finite  # NaN: the flight keeps its last iterate, flagged not converged
        update = active & finite
        e_new = np.clip(e_raw, ac.eta_min, ac.eta_max)
        a_new = np.clip(a_raw, ac.alpha_min_rad, ac.alpha_max_rad)
        small = (np.abs(e_new - eta) < p.tolerance) & (np.abs(a_new - alpha) < p.tolerance)
        sat_e = np.where(update, (e_raw < ac.eta_min) | (e_raw > ac.eta_max), sat_e)
        sat_a = np.where(update, (a_raw < ac.alpha_min_rad) | (a_raw > ac.alpha_max_rad), sat_a)
        eta = np.where(update, e_new, eta)
        alpha = np.where(update, a_new, alpha)
        iterations = np.where(active, k, iterations)
        converged |= update & small
        if (converged | failed).all():
            break
    return LawResult(eta, alpha, iterations, converged, sat_e, sat_a)


def _scalar_lookup(table, mach, alt):
    out = [table._lookup_scalar(float(m), float(y)) for m, y in zip(mach, alt, strict=True)]
    return np.array([o.thrust_lbf for o in out]), np.array([o.clamped for o in out])


def test_thrust_cells_kept_between_calls_give_the_scalar_lookup_bit_for_bit():
    table = ThrustTable()
    rng = np.random.default_rng(13)
    ms, ys = np.array(table.mach), np.array(table.altitude_ft)
    hits = 0
    for trial in range(60):
        inside = trial % 3 != 0
        mach = rng.uniform(0.0, 1.8, 500) if inside else rng.uniform(-0.4, 2.2, 500)
        alt = rng.uniform(0.0, 70_000.0, 500) if inside else rng.uniform(-2_000.0, 80_000.0, 500)
        if trial % 5 == 0:  # the grid lines and the table's corners themselves
            mach[:6] = [ms[0], ms[3], ms[-1], ms[-1], ms[-2], ms[1]]
            alt[:6] = [ys[0], ys[-1], ys[-1], ys[4], ys[-2], ys[1]]
        # a sequence of small moves (the RK4 stages), some across a cell edge, then a jump
        for step in (0.0, 1e-12, 1e-6, 1e-3, 0.05, 0.0):
            m = np.minimum(mach + step, 1.8) if inside else mach + step
            y = np.minimum(alt + 1e4 * step, 70_000.0) if inside else alt + 1e4 * step
            before = table._cell
            got = table._lookup_array(m, y)
            hits += table._cell is before
            want, clamped = _scalar_lookup(table, m, y)
            assert np.array_equal(got.thrust_lbf, want)
            assert np.array_equal(got.clamped, clamped)
    assert hits >= 60  # the kept cells were used (small moves inside the table), not only rebuilt


def test_thrust_cells_refuse_nan_and_other_shapes():
    table = ThrustTable()
    a = table._lookup_array(np.array([0.9, 1.1]), np.array([1000.0, 2000.0]))
    b = table._lookup_array(np.array([0.9, np.nan]), np.array([1000.0, 2000.0]))
    assert b.thrust_lbf[0] == a.thrust_lbf[0] and math.isnan(b.thrust_lbf[1])
    c = table._lookup_array(np.array([0.9, 1.1, 1.3]), np.array([1000.0, 2000.0, 3000.0]))
    want, _ = _scalar_lookup(table, [0.9, 1.1, 1.3], [1000.0, 2000.0, 3000.0])
    assert np.array_equal(c.thrust_lbf, want)


def test_held_ops_evaluate_held_arrays_once_with_numpy_bits():
    x = np.linspace(-1.0, 1.0, 101)
    other = x + 0.5
    ops = HeldOps(x)
    assert ops.cos(x) is ops.cos(x)  # computed once, the same object back
    assert np.array_equal(ops.cos(x), np.cos(x))
    assert np.array_equal(ops.sin(x), np.sin(x))
    assert np.array_equal(ops.tan(x), np.tan(x))
    assert ops.sin(other) is not ops.sin(other)  # not held: evaluated each call
    assert np.array_equal(ops.sin(other), np.sin(other))


def test_time_rates_with_held_ops_equal_the_dispatching_call(aircraft):
    rng = np.random.default_rng(1)
    n = 64
    X, h = rng.uniform(0, 1.0, n), rng.uniform(0.001, 0.02, n)
    V, g = rng.uniform(0.6, 1.2, n), rng.uniform(-0.3, 0.3, n)
    eta, alpha = rng.uniform(0, 1, n), rng.uniform(-0.1, 0.3, n)
    want = time_rates(aircraft, X, h, V, g, eta, alpha)
    ops = HeldOps(alpha)
    for _ in range(2):
        got = time_rates(aircraft, X, h, V, g, eta, alpha, None, ops)
        for a, b in zip(got, want, strict=True):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("tolerance", [1e-4, 1e-9])
def test_law_iterating_only_unconverged_flights_equals_every_flight_iterating(aircraft, tolerance):
    law = TerrainFollowingLaw(aircraft, LawParameters(tolerance=tolerance, max_iterations=12))
    h, V, gamma, ref = _grid_states(np.random.default_rng(7), 300)
    V[:3] = [np.nan, 1e-300, np.inf]  # failures: keep their last iterate, not converged
    terms = aircraft.state_terms(h, V)
    eta0 = np.clip(ref.eta, aircraft.eta_min, aircraft.eta_max)
    alpha0 = np.clip(ref.alpha, aircraft.alpha_min_rad, aircraft.alpha_max_rad)
    with np.errstate(all="ignore"):
        fast = law._solve_batch(terms, h, V, gamma, ref, ref.eta, ref.alpha)
        full = _every_element_iterating(law, terms, h, V, gamma, ref, eta0, alpha0)
    for a, b in zip(fast, full, strict=True):
        assert np.array_equal(a, b, equal_nan=True)
    its = np.asarray(fast.iterations)
    assert its.min() < its.max()  # flights left the iteration at different counts
    assert not np.all(fast.converged) and np.any(fast.converged)


def _grid_states(rng, shape):
    h = rng.uniform(0.005, 0.02, shape)
    V = rng.uniform(0.5, 1.3, shape)
    gamma = rng.uniform(-0.4, 0.4, shape)
    ref = ReferencePoint(
        h + rng.normal(0, 0.002, shape),
        V + rng.normal(0, 0.05, shape),
        gamma + rng.normal(0, 0.05, shape),
        rng.uniform(0, 1, shape),
        rng.uniform(-0.05, 0.2, shape),
        rng.normal(0, 0.1, shape),
        rng.normal(0, 0.1, shape),
        rng.normal(0, 1.0, shape),
        rng.normal(0, 1.0, shape),
    )
    return h, V, gamma, ref


@pytest.mark.parametrize("shape", [(), (1,), (7, 9), (3, 4, 5), (0, 3)])
def test_law_on_any_shape_equals_every_element_iterating(aircraft, shape):
    """A shape other than (n,) is solved as a batch of its elements: the same bits as in place."""
    law = TerrainFollowingLaw(aircraft, LawParameters(max_iterations=12))
    rng = np.random.default_rng(11)
    h, V, gamma, ref = _grid_states(rng, shape)
    if h.size > 3:
        V.flat[:3] = [np.nan, 1e-300, np.inf]  # failures, as above
    with np.errstate(all="ignore"):
        got = law.solve(h, V, gamma, ref)
        terms = aircraft.state_terms(h, V)
        eta0 = np.clip(np.broadcast_to(ref.eta, shape), aircraft.eta_min, aircraft.eta_max)
        alpha0 = np.clip(np.broadcast_to(ref.alpha, shape), aircraft.alpha_min_rad, aircraft.alpha_max_rad)
        want = _every_element_iterating(law, terms, h, V, gamma, ref, eta0, alpha0)
    for a, b in zip(got, want, strict=True):
        assert isinstance(a, np.ndarray) and a.shape == shape and a.dtype == b.dtype
        assert np.array_equal(a, b, equal_nan=True)


def test_law_on_a_broadcast_grid_equals_every_element_iterating(aircraft, reference_table):
    """States on a grid (h down a column, gamma along a row) against one reference point of floats."""
    law = TerrainFollowingLaw(aircraft)
    r = reference_table.at(0.4)
    h = r.h + np.linspace(-600.0, 600.0, 13)[:, None] / LENGTH_SCALE_FT  # +-600 ft
    V = np.float64(r.V) + np.zeros((1, 1))
    gamma = r.gamma + np.radians(np.linspace(-10.0, 10.0, 11))[None, :]
    warm = (0.5, 0.02)
    got = law.solve(h, V, gamma, r, warm)
    shape = (13, 11)
    terms = aircraft.state_terms(h, V)
    eta0 = np.clip(np.broadcast_to(warm[0], shape), aircraft.eta_min, aircraft.eta_max)
    alpha0 = np.clip(np.broadcast_to(warm[1], shape), aircraft.alpha_min_rad, aircraft.alpha_max_rad)
    want = _every_element_iterating(law, terms, h, V, gamma, r, eta0, alpha0)
    for a, b in zip(got, want, strict=True):
        assert a.shape == shape and np.array_equal(a, b)
    its = np.asarray(got.iterations)
    assert its.min() < its.max() and np.all(got.converged)
