"""Model-error-aware prediction (tf_core.model_error_aware): the estimate of the rates the nominal model
misses, its place in the law's prediction, and the feedforward that makes the reference the closed
loop's equilibrium again.

Numbers: the estimate against the rates the plant's model error adds (analysis: f_plant - f_nominal);
the feedforward's equilibrium (the predicted errors at the reference, first order in b); Sec. IV's
model-error case, whose terminal offset (README: -6.94 ft, -30.7 ft/s with the paper's gains) the
estimate removes; the paper's nominal flight, which it leaves as it is.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from batch_support import assert_batch_flight_is_the_flight_alone

from tf_core.dynamics import path_rates
from tf_core.metrics import flight_metrics
from tf_core.model_error_aware import RateBias
from tf_core.scenarios import load_scenario
from tf_core.simulation import ControllerCore, Plant, PlantState, simulate_sampled
from tf_core.stepper import FlightPlant, PlantModel, simulate_batch
from tf_core.tf_law import LawParameters, TerrainFollowingLaw
from tf_core.units import LENGTH_SCALE_FT


def test_off_by_default_and_range_checked():
    assert LawParameters().bias_time_constant_s == 0.0
    with pytest.raises(ValueError, match=r"bias_time_constant_s = -1.0: allowed range \[0, 10000\]"):
        LawParameters(bias_time_constant_s=-1.0)


def test_the_estimate_is_the_rates_the_model_error_adds(aircraft):
    """With the command held, b -> f_plant(x, u) - f_nominal(x, u) along the flight (Eqs. 18-19, 55)."""
    plant_ac = aircraft.with_model_error(0.7, 2.0)  # Sec. IV's model error
    plant = Plant(plant_ac)
    s = PlantState(0.1, 800.0 / LENGTH_SCALE_FT, 0.85, 0.01, 0.0)
    est = RateBias()
    eta, alpha = 0.8, 0.04
    for _ in range(60):
        est.update(aircraft, s.X, s.h, s.V, s.gamma, 1e-4)  # tau far below the period: no lag
        est.solved(s.X, s.h, s.V, s.gamma, eta, alpha)
        s_prev, s = s, plant.advance(s, 0.01, eta, alpha, 10)
    est.update(aircraft, s.X, s.h, s.V, s.gamma, 1e-4)
    hm, Vm, gm = 0.5 * (s.h + s_prev.h), 0.5 * (s.V + s_prev.V), 0.5 * (s.gamma + s_prev.gamma)
    true = [
        p - n
        for p, n in zip(
            path_rates(plant_ac.state_terms(hm, Vm), Vm, gm, eta, alpha),
            path_rates(aircraft.state_terms(hm, Vm), Vm, gm, eta, alpha),
            strict=True,
        )
    ]
    assert est.b[0] == pytest.approx(true[0], rel=1e-3)
    assert est.b[1] == pytest.approx(true[1], rel=1e-3)


def test_the_feedforward_makes_the_reference_an_equilibrium(aircraft, reference_table):
    """On the reference, with the plant's rates f + b: the law's predicted errors (which carry b) at
    its solution are second order in b (their share of the errors without the feedforward halves
    with b), and the solution is the fed-forward control."""
    law = TerrainFollowingLaw(aircraft, LawParameters())
    r = reference_table.at(0.4)
    shares = []
    for scale in (0.1, 0.05):
        est = RateBias()
        est.b = (0.3 * scale, -0.5 * scale)  # f_V = 0.29, f_gamma = -0.84 here
        shifted = est.shifted(law, r)
        res = law.solve(r.h, r.V, r.gamma, shifted)
        e = law.predicted_errors(r.h, r.V, r.gamma, shifted, res.eta, res.alpha)
        no_ff = shifted._replace(eta=r.eta, alpha=r.alpha)
        res0 = law.solve(r.h, r.V, r.gamma, no_ff)
        e0 = law.predicted_errors(r.h, r.V, r.gamma, no_ff, res0.eta, res0.alpha)
        shares.append(np.abs(np.array(e) / np.array(e0)))
        assert res.converged
        assert res.eta == pytest.approx(shifted.eta, abs=1e-4)
        assert res.alpha == pytest.approx(shifted.alpha, abs=1e-5)
    assert shares[0].max() < 0.002  # measured 0.0013 (e_V), 0.0006 (e_h, e_gamma)
    assert np.all((shares[1] / shares[0] > 0.4) & (shares[1] / shares[0] < 0.6))


def test_a_fly_up_command_is_the_one_estimated_with():
    est = RateBias()
    est.solved(0.1, 0.02, 0.9, 0.0, 0.5, 0.03)
    est.applied(1.0, 0.2)
    assert est._u == (1.0, 0.2)


def _fly(name, aircraft, terrain, reference_table, tau_s):
    sc = load_scenario(name)
    sc = dataclasses.replace(sc, law=dataclasses.replace(sc.law, bias_time_constant_s=tau_s))
    s = sc.simulation
    log = simulate_sampled(
        sc.plant(aircraft), sc.controller(aircraft, reference_table), terrain,
        sc.initial_state(reference_table), s.rate_hz, s.substeps,
    )  # fmt: skip
    return flight_metrics(log.arrays(), reference_table, terrain, log.ended, log.ground_contact)


@pytest.mark.slow
def test_the_model_error_terminal_offset_goes(aircraft, terrain, reference_table):
    """Sec. IV's model error (0.7 C_Lalpha, 2 C_D0), the paper's gains, 100 Hz: measured -0.010 ft and
    -0.65 ft/s at x_f with tau = 0.1 s, from -6.94 ft and -30.7 ft/s without (README)."""
    off = _fly("model_error", aircraft, terrain, reference_table, 0.0)
    on = _fly("model_error", aircraft, terrain, reference_table, 0.1)
    assert off["dy_f_ft"] == pytest.approx(-6.94, abs=0.01) and off["dv_f_fps"] == pytest.approx(
        -30.7, abs=0.1
    )
    assert abs(on["dy_f_ft"]) < 0.05 and abs(on["dv_f_fps"]) < 1.0
    assert abs(on["dgamma_f_deg"]) < abs(off["dgamma_f_deg"])


@pytest.mark.slow
def test_without_model_error_the_flight_is_the_papers(aircraft, terrain, reference_table):
    """Nominal: the estimate is only the RK4 step's O(dt^2) difference from the mid-point rate."""
    off = _fly("nominal", aircraft, terrain, reference_table, 0.0)
    on = _fly("nominal", aircraft, terrain, reference_table, 0.1)
    for key, tol in (("dy_f_ft", 1e-5), ("dv_f_fps", 1e-4), ("dgamma_f_deg", 1e-5), ("min_dh_ft", 0.05)):
        assert on[key] == pytest.approx(off[key], abs=tol), key


def test_a_batch_flies_the_estimate_as_each_flight_alone(aircraft, terrain, reference_table):
    """Flights of a batch (arrays) against each alone (floats): the same estimate, to the batch's bounds
    (1e-12 relative where the fixed-point stops agree; test_stepper)."""
    ref = reference_table
    law = TerrainFollowingLaw(aircraft, LawParameters(bias_time_constant_s=0.1))
    cla, cd0 = np.array([0.7, 1.0, 0.85]), np.array([2.0, 1.0, 1.3])
    ones = np.ones(3)
    plant = FlightPlant(PlantModel(aircraft, cla, cd0, ones, ones))
    # The third flight starts 0.02 (770 ft) before x_f and ends first: the estimate drops it (take).
    x0 = np.array([0.0, 0.0, ref.x_final - 0.02])
    r0 = ref.at(x0)
    initial = PlantState(
        x0, r0.h + np.array([0.0, 200.0, -100.0]) / LENGTH_SCALE_FT, r0.V, r0.gamma, np.zeros(3)
    )
    rows: dict[int, list] = {}

    def observe(idx, s, res, k):
        for j, i in enumerate(idx):
            rows.setdefault(int(i), []).append((s.h[j], s.V[j], res.eta[j], res.alpha[j], res.iterations[j]))

    out = simulate_batch(
        plant, ControllerCore(law, ref), terrain, initial, 100.0, 10, False, 3.0, None, observe
    )
    assert out.ended[2] == "x_final" and len(rows[2]) < len(rows[0])
    for i in range(3):
        one = PlantState(*(float(v[i]) for v in initial))
        log = simulate_sampled(plant.item(i), ControllerCore(law, ref), terrain, one, 100.0, 10, False, 3.0)
        assert_batch_flight_is_the_flight_alone(rows[i], log, i)
    assert math.isfinite(float(np.array(rows[0])[-1, 0]))


def test_paper_mode_refuses_the_estimate_rather_than_ignore_it(aircraft, terrain, reference_table):
    from tf_core.errors import InputError
    from tf_core.simulation import simulate_paper

    law = TerrainFollowingLaw(aircraft, LawParameters(bias_time_constant_s=0.1))
    initial = load_scenario("nominal").initial_state(reference_table)
    with pytest.raises(InputError, match="bias_time_constant_s = 0.1: .* paper mode"):
        simulate_paper(aircraft, law, reference_table, terrain, initial)


def _recording(ctl):
    """Record the command the estimate takes for each period (RateBias._u at each update)."""
    seen = []
    update = ctl.bias.update

    def spy(*args):
        if ctl.bias._u is not None:
            seen.append(tuple(np.atleast_1d(v).copy() for v in ctl.bias._u))
        update(*args)

    ctl.bias.update = spy
    return seen


def test_the_estimate_takes_the_fly_ups_command_where_it_flew(aircraft, terrain, reference_table):
    """Case 2 with the fly-up (one flight, then a batch): each period's estimate uses the command that
    was applied over the period, the recovery's where the monitor flew, not the law's."""
    from tf_core.protection import FlyUpMonitor, FlyUpParameters
    from tf_core.protection_batch import ProtectedController

    sc = load_scenario("case2")
    law = TerrainFollowingLaw(aircraft, LawParameters(bias_time_constant_s=0.1))
    initial = sc.initial_state(reference_table)
    ctl = ControllerCore(law, reference_table)
    used = _recording(ctl)
    monitor = FlyUpMonitor(aircraft, terrain, FlyUpParameters())
    log = simulate_sampled(
        sc.plant(aircraft), ctl, terrain, initial, 100.0, 2, False, 8.0, protection=monitor
    )
    assert any(log.fly_up)  # the recovery flew
    applied = list(zip(log.eta, log.alpha, strict=True))
    assert len(used) == len(applied) - 1
    for k, u in enumerate(used):
        assert (float(u[0][0]), float(u[1][0])) == applied[k], k

    core = ControllerCore(law, reference_table)
    used = _recording(core)
    batch = PlantState(*(np.array([v, v]) for v in initial))
    ones = np.ones(2)
    plant = FlightPlant(PlantModel(aircraft, ones, ones, ones, ones))
    rows = []

    def observe(idx, s, res, k):
        rows.append((np.array(res.eta, float).copy(), np.array(res.alpha, float).copy()))

    pc = ProtectedController(core, FlyUpMonitor(aircraft, terrain, FlyUpParameters()), 2, 0.01)
    simulate_batch(plant, pc, terrain, batch, 100.0, 2, False, 8.0, None, observe)
    assert pc.fly_ups.sum() >= 2
    assert len(used) == len(rows) - 1
    for k, u in enumerate(used):
        assert np.array_equal(u[0], rows[k][0]) and np.array_equal(u[1], rows[k][1]), k


def test_the_wind_aware_controller_refuses_the_estimate_beside_a_wind_source(aircraft, reference_table):
    from tf_core.wind_aware import WindAwareController

    law = TerrainFollowingLaw(aircraft, LawParameters(bias_time_constant_s=0.1))
    with pytest.raises(ValueError, match="the model-error estimate already follows the wind"):
        WindAwareController(law, reference_table, "estimate")
    WindAwareController(law, reference_table, "none")  # the estimate alone
