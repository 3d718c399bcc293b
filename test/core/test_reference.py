"""Tests of tf_core.reference on the default data: the inverse-dynamics reference of Sec. III.

What must hold (issue 2, NOTES.md "Reference trajectory"):

* boundary conditions of Eqs. 45-46, flight time near 70 s, one switch 0.7 -> 0.3 near 13,800 ft,
  alpha* inside Eq. 43, h* = F, the table satisfying Eqs. 17-19;
* an *independent* forward re-integration (scipy DOP853 on dV/dX, alpha from a brentq trim of Eq. 19,
  the aircraft data read straight from config/aircraft.yaml with PyYAML and a scipy bilinear thrust
  interpolant, not through tf_core) lands on M 1.0 at x_f and reproduces the switch point;
* the bang-bang structure beats the alternatives in J of Eq. 27;
* the interpolation API and the file format.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from scipy.interpolate import RegularGridInterpolator
from scipy.optimize import brentq

from tf_core.errors import InputError
from tf_core.reference import TABLE_COLUMNS, ReferenceTable, direct_piecewise_optimum

CONFIG_DIR = pathlib.Path(__file__).resolve().parents[2] / "config"
L_FT = 1114.9**2 / 32.174  # v_s^2 / g, ft (Eq. 20), retyped
T_S = 1114.9 / 32.174  # v_s / g, s
X_F = 65_000.0 / L_FT
V0 = 557.5 / 1114.9  # Eq. 45: v(0) = 557.5 ft/s


# ---------------------------------------------------------------------------------------------------
# Independent model: NOTES.md equations, data read from the YAML file without tf_core.config
# ---------------------------------------------------------------------------------------------------


class IndependentModel:
    """Eq. 18 along h = F with alpha from Eq. 19 (brentq), for a scalar ODE in X."""

    def __init__(self, terrain) -> None:
        doc = yaml.safe_load((CONFIG_DIR / "aircraft.yaml").read_text(encoding="utf-8"))
        th = doc["thrust"]
        self.thrust = RegularGridInterpolator(
            (th["mach"], th["altitude_ft"]), 1000.0 * np.array(th["max_thrust_klbf"]), method="linear"
        )
        self.cla = doc["aerodynamics"]["cl_alpha_per_rad_coeffs"]
        self.cd0 = doc["aerodynamics"]["cd0_coeffs"]
        self.W = doc["weight_lbf"]
        self.S = doc["reference_area_ft2"]
        self.rho0 = doc["atmosphere"]["sea_level_density_slug_ft3"]
        self.H = doc["atmosphere"]["scale_height_ft"]
        self.terrain = terrain  # F, dF/dx, d2F/dx2 in ft (tested in test_terrain.py)

    @staticmethod
    def _poly(c, x):
        return sum(ci * x**i for i, ci in enumerate(c))

    def trim(self, X: float, V: float, eta: float):
        """(alpha, gamma, force terms) with gamma = atan F' and gamma' = F_XX / (1 + F'^2)."""
        y, fx, fxx = self.terrain.profile_ft(X * L_FT)
        gamma = math.atan(fx)
        gamma_rate = L_FT * fxx / (1.0 + fx * fx)
        a_tmax = float(self.thrust([[V, y]])[0]) / self.W
        qs_w = 0.5 * self.rho0 * math.exp(-y / self.H) * (V * 1114.9) ** 2 * self.S / self.W
        cla, cd0 = self._poly(self.cla, V), self._poly(self.cd0, V)

        def eq19(a):
            return eta * a_tmax * math.sin(a) + qs_w * cla * a - math.cos(gamma) * (1.0 + V * V * gamma_rate)

        alpha = brentq(eq19, math.radians(-10.0), math.radians(20.0), xtol=1e-15, rtol=1e-15)
        return alpha, gamma, a_tmax, qs_w, cla, cd0

    def rhs(self, X, s, eta):
        """d(V, tau)/dX (Eq. 18 and dtau/dX = 1 / (V cos gamma))."""
        V = s[0]
        alpha, gamma, a_tmax, qs_w, cla, cd0 = self.trim(X, V, eta)
        cg = math.cos(gamma)
        f_v = (eta * a_tmax * math.cos(alpha) - qs_w * (cd0 + cla * alpha * alpha) - math.sin(gamma)) / (
            V * cg
        )
        return [f_v, 1.0 / (V * cg)]

    def arc(self, X0, X1, V, tau, eta, tol=1e-10):
        sol = solve_ivp(
            self.rhs,
            (X0, X1),
            [V, tau],
            args=(eta,),
            method="DOP853",
            rtol=tol,
            atol=1e-2 * tol,
            dense_output=True,
        )
        assert sol.success, sol.message
        return sol


def _crossings(a, b, lo, hi):
    """X in (lo, hi) where the speeds of two dense arcs are equal."""
    grid = np.linspace(lo, hi, 300)
    d = a.sol(grid)[0] - b.sol(grid)[0]
    idx = np.nonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0]
    return [brentq(lambda x: a.sol(x)[0] - b.sol(x)[0], grid[k], grid[k + 1], xtol=1e-14) for k in idx]


@pytest.fixture(scope="module")
def model(terrain):
    return IndependentModel(terrain)


@pytest.fixture(scope="module")
def switch_row(reference_table):
    """Index i of the left row of the (single) switch: rows i and i + 1 share X."""
    (idx,) = np.nonzero(np.diff(reference_table.X) == 0.0)
    assert len(idx) == 1
    return int(idx[0])


# ---------------------------------------------------------------------------------------------------
# The reference on the default data
# ---------------------------------------------------------------------------------------------------


def test_boundary_conditions(reference_table):
    t = reference_table
    # Eqs. 45-46 (NOTES.md): y(0) = 200 ft, y(x_f) = 640 ft, gamma = 0 at both ends, v(0) = 557.5 ft/s,
    # x_f = 65,000 ft, M(x_f) = 1.0 (to 1e-6 by the issue).
    assert t.X[0] == 0.0
    assert t.X[-1] * L_FT == pytest.approx(65_000.0, abs=1e-9)
    assert t.h[0] * L_FT == pytest.approx(200.0, abs=1e-9)
    assert t.h[-1] * L_FT == pytest.approx(640.0, abs=1e-9)
    assert abs(t.gamma[0]) < 1e-12 and abs(t.gamma[-1]) < 1e-12
    assert t.V[0] * 1114.9 == pytest.approx(557.5, abs=1e-9)
    assert abs(t.V[-1] - 1.0) <= 1e-6
    assert t.t_s[0] == 0.0


def test_flight_time_near_70_s(reference_table):
    # Issue 2 / NOTES.md: about 70 s with the substitute data, within 2 % (the paper: 70.7 s).
    assert reference_table.flight_time_s == pytest.approx(70.0, rel=0.02)  # measured 70.178 s
    # dt/dX = 1 / (V cos gamma): the time column against a trapezoid sum of the table's own rows.
    t = reference_table
    integrand = 1.0 / (t.V * np.cos(t.gamma))
    tau = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t.X) * (integrand[1:] + integrand[:-1]))])
    np.testing.assert_allclose(t.t_s, tau * T_S, atol=1e-5)


def test_one_switch_from_high_to_low_near_13800_ft(reference_table, switch_row):
    t = reference_table
    # NOTES.md: one switch 0.7 -> 0.3 near x ~ 13,800 ft (issue: within 300 ft). Measured 13,793.1 ft.
    assert t.switch_points.shape == (1,)
    assert t.switch_points[0] * L_FT == pytest.approx(13_800.0, abs=300.0)
    i = switch_row
    assert set(np.unique(t.eta).tolist()) == {0.3, 0.7}
    assert np.all(t.eta[: i + 1] == 0.7) and np.all(t.eta[i + 1 :] == 0.3)
    assert t.metadata["throttle_levels"] == [0.7, 0.3]
    # V is continuous through the switch; V' jumps by (0.7 - 0.3) A_Tmax cos(alpha) / (V cos gamma) > 0.
    assert t.V[i] == t.V[i + 1]
    assert t.dV[i] - t.dV[i + 1] > 0.4


def test_alpha_inside_bounds(reference_table):
    # Eq. 43: -10 deg <= alpha <= 20 deg. Measured 0.043 .. 4.097 deg.
    alpha_deg = np.degrees(reference_table.alpha)
    assert alpha_deg.min() >= -10.0 and alpha_deg.max() <= 20.0
    assert 0.0 < alpha_deg.min() < alpha_deg.max() < 5.0  # a sanity band for this gentle terrain


def test_reference_altitude_equals_terrain(reference_table, terrain):
    # h* = F exactly (Sec. III), at the rows and at interpolated segment midpoints, to 1e-9 ft.
    t = reference_table
    F_rows, fx_rows, fxx_rows = terrain.profile(t.X)
    assert np.max(np.abs(t.h - F_rows)) * L_FT <= 1e-9
    seg = np.diff(t.X) > 0.0
    mid = 0.5 * (t.X[:-1] + t.X[1:])[seg]
    F_mid, _, _ = terrain.profile(mid)
    assert np.max(np.abs(t.at(mid).h - F_mid)) * L_FT <= 1e-9  # measured 1.2e-12 ft
    # gamma* = atan F' and gamma*' = F_XX / (1 + F_X^2) (NOTES.md), at the rows.
    np.testing.assert_allclose(t.gamma, np.arctan(fx_rows), rtol=0, atol=1e-15)
    np.testing.assert_allclose(t.dgamma, fxx_rows / (1.0 + fx_rows**2), rtol=1e-13, atol=1e-15)


def test_table_dynamics_residual(reference_table, aircraft):
    # Eqs. 17-19 with residual <= 1e-8 (issue 2). Measured 3.0e-10.
    assert reference_table.dynamics_residual(aircraft) <= 1e-8


def test_dynamics_residual_detects_a_corrupted_row(reference_table, aircraft):
    # The residual is not vacuous: a 1e-6 error in one V value shows up at that size.
    t = reference_table
    V = t.V.copy()
    V[5000] += 1e-6
    bad = ReferenceTable(t.X, t.t_s, t.h, V, t.gamma, t.eta, t.alpha, t.dV, t.dgamma)
    assert bad.dynamics_residual(aircraft) > 5e-7


def test_forward_reintegration_reaches_mach_one(reference_table, model, switch_row):
    # Independent: integrate Eq. 18 forward from V(0) = 557.5 / 1114.9 with the table's throttle
    # (0.7 then 0.3 from its switch point) and alpha from the brentq trim of Eq. 19.
    t = reference_table
    xs = float(t.switch_points[0])
    first = model.arc(0.0, xs, V0, 0.0, 0.7, tol=1e-11)
    second = model.arc(xs, t.x_final, *first.y[:, -1], 0.3, tol=1e-11)
    V_f, tau_f = second.y[:, -1]
    assert abs(V_f - 1.0) <= 1e-6  # measured 2e-10
    assert tau_f * T_S == pytest.approx(t.flight_time_s, abs=1e-6)  # measured 5e-8 s
    # Sensitivity of this check: moving the switch by 1 ft moves V(x_f) by ~3.6e-5, so 1e-6 pins the
    # switch to ~0.03 ft. The whole speed profile agrees too.
    left = t.X < xs
    assert np.max(np.abs(first.sol(t.X[left])[0] - t.V[left])) < 1e-8
    assert np.max(np.abs(second.sol(t.X[~left])[0] - t.V[~left])) < 1e-8
    # and alpha* at a few rows against the independent trim
    for k in (10, switch_row + 1, 9000, len(t.X) - 1):
        assert model.trim(float(t.X[k]), float(t.V[k]), float(t.eta[k]))[0] == pytest.approx(
            t.alpha[k], abs=1e-11
        )


def test_independent_switch_point(reference_table, model):
    # Independent search: forward arc at 0.7 from V(0), backward arc at 0.3 from V(x_f) = 1.0; their
    # speed crossing is the switch. Measured 13,793.0996 ft against the table's 13,793.0992 ft.
    fwd = model.arc(0.0, X_F, V0, 0.0, 0.7)
    bwd = model.arc(X_F, 0.0, 1.0, 0.0, 0.3)
    (xs,) = _crossings(fwd, bwd, 0.0, X_F)
    assert xs * L_FT == pytest.approx(reference_table.switch_points[0] * L_FT, abs=0.05)
    t_f = (fwd.sol(xs)[1] - bwd.sol(xs)[1]) * T_S
    assert t_f == pytest.approx(reference_table.flight_time_s, abs=1e-6)


# ---------------------------------------------------------------------------------------------------
# The switching structure beats the alternatives in J of Eq. 27
# ---------------------------------------------------------------------------------------------------


def test_cost_is_phi_times_flight_time(reference_table, problem):
    # With h = F the second term of Eq. 27 vanishes: J = phi tau_f = 0.5 * 70.178 / 34.652 = 1.0126.
    assert reference_table.metadata["cost_J"] == pytest.approx(
        problem.phi * reference_table.flight_time_s / T_S, rel=1e-14
    )
    assert reference_table.metadata["cost_J"] == pytest.approx(1.0126, abs=1e-4)


def test_other_one_switch_structure_costs_more(generator, reference_table):
    # candidates(): the low -> high structure also meets both speeds (switch near 55,430 ft), but
    # takes ~83.6 s (J 1.206 against 1.013).
    cands, _ = generator.candidates(np.linspace(0.0, generator.x_final, 1684))
    by_levels = {c.levels: c for c in cands}
    assert set(by_levels) == {(0.7, 0.3), (0.3, 0.7)}
    best, other = by_levels[(0.7, 0.3)], by_levels[(0.3, 0.7)]
    assert other.cost_J > best.cost_J + 0.1
    assert other.flight_time_s == pytest.approx(83.6, abs=0.1)
    assert best.cost_J == pytest.approx(reference_table.metadata["cost_J"], abs=1e-6)


def test_direct_piecewise_optimum_does_not_beat_bang_bang(generator, reference_table):
    # SLSQP over 6 equal-length throttle pieces in [0.3, 0.7] with V(x_f) = 1 (coarse 1200-step RK4).
    # It can only approximate a switch at 13,793 ft (pieces are 10,833 ft long): measured 70.399 s
    # with levels [0.7, 0.41, 0.3, 0.3, 0.3, 0.3]. The coarse grid's time error is < 1e-3 s.
    levels, t_direct, V_f = direct_piecewise_optimum(generator, n_pieces=6, n_steps=1200)
    assert V_f == pytest.approx(1.0, abs=1e-6)
    assert t_direct >= reference_table.flight_time_s - 1e-3
    assert levels[0] == pytest.approx(0.7, abs=1e-6) and np.all(levels[2:] == pytest.approx(0.3, abs=1e-6))


@pytest.mark.parametrize("x2_ft", [58_000.0, 61_000.0, 63_500.0])
def test_two_switch_high_low_high_is_slower(model, reference_table, x2_ft):
    # 0.7 -> 0.3 at x1 -> 0.7 at x2 (x2 given, x1 solved for V(x_f) = 1.0 by a speed crossing).
    # Measured: x1 = 3,118 / 7,331 / 11,264 ft, t_f = 79.00 / 74.65 / 71.70 s.
    fwd = model.arc(0.0, X_F, V0, 0.0, 0.7)
    x2 = x2_ft / L_FT
    tail = model.arc(X_F, x2, 1.0, 0.0, 0.7)
    middle = model.arc(x2, 0.0, *tail.y[:, -1], 0.3)
    (x1,) = _crossings(fwd, middle, 0.0, x2)
    t_f = (fwd.sol(x1)[1] - middle.sol(x1)[1]) * T_S
    assert 0.0 < x1 < reference_table.switch_points[0]
    assert t_f > reference_table.flight_time_s + 1.0


@pytest.mark.parametrize("x1_ft", [500.0, 2000.0, 5000.0])
def test_two_switch_low_high_low_is_slower(model, reference_table, x1_ft):
    # 0.3 -> 0.7 at x1 -> 0.3 at x2 (x1 given, x2 solved). Measured: t_f = 70.41 / 71.09 / 72.37 s.
    x1 = x1_ft / L_FT
    head = model.arc(0.0, x1, V0, 0.0, 0.3)
    middle = model.arc(x1, X_F, *head.y[:, -1], 0.7)
    tail = model.arc(X_F, x1, 1.0, 0.0, 0.3)
    (x2,) = _crossings(middle, tail, x1, X_F)
    t_f = (middle.sol(x2)[1] - tail.sol(x2)[1]) * T_S
    assert x2 > reference_table.switch_points[0]
    assert t_f > reference_table.flight_time_s + 0.2


# ---------------------------------------------------------------------------------------------------
# Interpolation API
# ---------------------------------------------------------------------------------------------------


def _expected_at_nodes(t, i):
    """Table columns with the left switch row replaced by the right one (at() returns right values)."""
    cols = {name: getattr(t, name).copy() for name in ("h", "V", "gamma", "eta", "alpha", "dV", "dgamma")}
    for c in cols.values():
        c[i] = c[i + 1]
    return cols


def test_at_nodes_reproduces_table(reference_table, switch_row):
    t = reference_table
    exp = _expected_at_nodes(t, switch_row)
    got = t.at(t.X)
    for name in ("h", "V", "gamma", "eta", "alpha"):
        np.testing.assert_array_equal(getattr(got, name), exp[name], err_msg=name)
    np.testing.assert_allclose(got.dV, exp["dV"], rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(got.dgamma, exp["dgamma"], rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(got.dh, np.tan(exp["gamma"]), rtol=1e-14, atol=1e-17)
    # scalar path at a sample of nodes, including the first and the last
    for k in (0, 1, 777, switch_row + 1, switch_row + 2, len(t.X) - 2, len(t.X) - 1):
        p = t.at(float(t.X[k]))
        assert (p.h, p.V, p.gamma, p.eta) == pytest.approx(
            (exp["h"][k], exp["V"][k], exp["gamma"][k], exp["eta"][k]), rel=1e-15, abs=1e-18
        )


def test_at_right_hand_value_at_switch(reference_table, switch_row):
    t, i = reference_table, switch_row
    xs = float(t.switch_points[0])
    for p in (t.at(xs), t.at(np.array([xs]))):
        assert float(np.asarray(p.eta).ravel()[0]) == 0.3
        assert float(np.asarray(p.alpha).ravel()[0]) == t.alpha[i + 1]
        assert float(np.asarray(p.dV).ravel()[0]) == pytest.approx(t.dV[i + 1], rel=1e-14)
    # just left of the switch: the high-throttle arc, and V continuous through it
    left = t.at(xs - 1e-12)
    assert left.eta == pytest.approx(0.7, abs=1e-6)
    assert left.dV == pytest.approx(t.dV[i], rel=1e-6)
    assert left.V == pytest.approx(t.at(xs).V, abs=1e-12)


def test_at_derivatives_match_finite_differences(reference_table):
    t = reference_table
    rng = np.random.default_rng(3)
    X = rng.uniform(1e-5, t.x_final - 1e-5, 300)
    X = X[np.abs(X - t.switch_points[0]) > 1e-5]
    eps = 1e-7
    p, lo, hi = t.at(X), t.at(X - eps), t.at(X + eps)
    # Central differences: truncation ~ eps^2 |y'''|, rounding ~ 1e-16 / eps ~ 1e-9; an FD straddling a
    # node sees the jump of the next-higher derivative (Hermite pieces): ~ eps |jump|. Measured maxima:
    # V' 1.4e-9, gamma' 6.7e-10, h' 7.0e-11, h'' 6.0e-7 (h''' jumps at nodes of the quintic).
    np.testing.assert_allclose(p.dV, (hi.V - lo.V) / (2 * eps), rtol=0, atol=1e-8)
    np.testing.assert_allclose(p.dgamma, (hi.gamma - lo.gamma) / (2 * eps), rtol=0, atol=1e-8)
    np.testing.assert_allclose(p.dh, (hi.h - lo.h) / (2 * eps), rtol=0, atol=1e-9)
    np.testing.assert_allclose(p.d2h, (hi.dh - lo.dh) / (2 * eps), rtol=0, atol=2e-6)
    # The interpolated h' stays tan(gamma) (Eq. 17) between nodes, to interpolation accuracy (3.6e-13).
    np.testing.assert_allclose(p.dh, np.tan(p.gamma), rtol=0, atol=1e-11)


def test_at_scalar_and_array_paths_agree(reference_table):
    t = reference_table
    X = np.concatenate([np.random.default_rng(9).uniform(-0.1, t.x_final + 0.1, 60), t.switch_points])
    arr = t.at(X)
    for k, x in enumerate(X.tolist()):
        one = t.at(x)
        for name, value in zip(one._fields, one, strict=True):
            assert value == pytest.approx(float(getattr(arr, name)[k]), rel=1e-13, abs=1e-16), (name, x)


def test_at_clamps_outside_the_table(reference_table):
    t = reference_table
    for outside, edge in ((-0.5, 0.0), (-1e-9, 0.0), (t.x_final + 1e-9, t.x_final), (10.0, t.x_final)):
        assert tuple(t.at(outside)) == pytest.approx(tuple(t.at(edge)), rel=1e-15, abs=1e-18)
    arr = t.at(np.array([-3.0, 0.0, t.x_final, 3.0]))
    assert arr.V[0] == arr.V[1] == t.V[0]
    assert arr.V[2] == pytest.approx(arr.V[3], rel=1e-15)
    assert arr.V[3] == pytest.approx(t.V[-1], rel=1e-15)
    assert arr.h[3] * L_FT == pytest.approx(640.0, abs=1e-9)


# ---------------------------------------------------------------------------------------------------
# File format
# ---------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def saved(reference_table, tmp_path_factory):
    return reference_table.save(tmp_path_factory.mktemp("table") / "reference.csv")


def test_save_load_round_trip_is_bit_exact(reference_table, saved, tmp_path):
    loaded = ReferenceTable.load(saved)
    for name in ("X", "t_s", "h", "V", "gamma", "eta", "alpha", "dV", "dgamma"):
        a, b = getattr(reference_table, name), getattr(loaded, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    for key, value in reference_table.metadata.items():
        assert loaded.metadata[key] == value, key
    assert loaded.metadata["length_scale_ft"] == L_FT
    # and a second save writes the same bytes
    again = loaded.save(tmp_path / "again.csv")
    assert again.read_bytes() == saved.read_bytes()
    lines = saved.read_text().splitlines()
    assert lines[1] == ",".join(TABLE_COLUMNS)
    assert len(lines) == 2 + len(reference_table.X)


def _corrupt(saved, tmp_path, edit):
    lines = saved.read_text(encoding="utf-8").splitlines()
    edit(lines)
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _set(index, text):
    def edit(lines):
        lines[index] = text

    return edit


def _replace_value(index, column, text):
    def edit(lines):
        parts = lines[index].split(",")
        parts[column] = text
        lines[index] = ",".join(parts)

    return edit


def _drop_values(index, keep):
    def edit(lines):
        lines[index] = ",".join(lines[index].split(",")[:keep])

    return edit


def _truncate(n_lines):
    def edit(lines):
        del lines[n_lines:]

    return edit


LOAD_ERRORS = [
    pytest.param(_drop_values(-1, 4), r"line 16830: 4 values, expected 9", id="truncated-mid-row"),
    pytest.param(_truncate(2), r"line 3: 0 rows, but the header says 16828", id="truncated-after-header"),
    pytest.param(_set(0, "X,t_s,h"), r"line 1: expected '# ' and a JSON header", id="no-header"),
    pytest.param(_set(0, "# {not json"), r"line 1: header is not valid JSON", id="header-not-json"),
    pytest.param(
        _set(0, '# {"format": "tf-reference-table/0"}'),
        r"line 1: format 'tf-reference-table/0', expected 'tf-reference-table/1'",
        id="header-format",
    ),
    pytest.param(
        _set(1, "X,t_s,h,V,gamma,eta,alpha,dV_dX"),
        r"line 2: columns must be X,t_s,h,V,gamma,eta,alpha,"
        r"dV_dX,dgamma_dX",
        id="bad-column-names",
    ),
    pytest.param(_drop_values(4, 8), r"line 5: 8 values, expected 9", id="too-few-columns"),
    pytest.param(
        lambda lines: lines.__setitem__(6, lines[6] + ",0.0"),
        r"line 7: 10 values, expected 9",
        id="too-many-columns",
    ),
    pytest.param(
        _replace_value(9, 3, "fast"), r"line 10: could not convert string to float: 'fast'", id="non-numeric"
    ),
    pytest.param(
        _replace_value(11, 0, ""), r"line 12: could not convert string to float: ''", id="empty-value"
    ),
]


@pytest.mark.parametrize(("edit", "message"), LOAD_ERRORS)
def test_load_errors_name_the_file_and_line(saved, tmp_path, edit, message):
    path = _corrupt(saved, tmp_path, edit)
    with pytest.raises(InputError, match=f"^{path}: " + message):
        ReferenceTable.load(path)


def test_load_rejects_a_file_truncated_at_a_row_boundary(saved, tmp_path):
    path = _corrupt(saved, tmp_path, _truncate(10_000))
    with pytest.raises(InputError, match=f"^{path}: "):
        ReferenceTable.load(path)


def test_load_missing_file(tmp_path):
    path = tmp_path / "absent.csv"
    with pytest.raises(InputError, match=f"^{path}: cannot read reference table"):
        ReferenceTable.load(path)
