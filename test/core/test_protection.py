"""Fly-up protection (tf_core.protection): the predicted recovery, no nuisance fly-ups, no ground contact.

* the predicted recovery is checked against an independent integration (scipy's adaptive RK45 of the
  same model with the same recovery command) and the batch path against the scalar one;
* flights that stay clear are bit-for-bit the flights without protection (nominal, case 1);
* the scenarios that hit the ground with the paper's law (case 2, model error, wind with a 600 ft start)
  do not with protection, and the hand-back to the law has no jump in the command;
* on a sampled terrain (config/terrain_profiles/ridges.csv), case 2 hits the ground without protection
  and not with it.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import re

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from tf_core.config import load_terrain
from tf_core.dynamics import time_rates
from tf_core.errors import InputError
from tf_core.metrics import flight_metrics
from tf_core.protection import FlyUpMonitor, FlyUpParameters
from tf_core.reference import ReferenceGenerator
from tf_core.scenarios import load_scenario
from tf_core.simulation import PlantState, ground_clearance_ft, simulate_sampled
from tf_core.tf_law import LawResult, TerrainFollowingLaw
from tf_core.units import LENGTH_SCALE_FT, TIME_SCALE_S


def _fly(name, aircraft, terrain, reference, monitor):
    sc = load_scenario(name)
    return simulate_sampled(
        sc.plant(aircraft),
        sc.controller(aircraft, reference),
        terrain,
        sc.initial_state(reference),
        protection=monitor,
    )


@pytest.mark.parametrize(
    ("field", "value", "allowed"),
    [
        ("min_clearance_ft", -1.0, "[0, 5000]"),
        ("reaction_delay_s", 6.0, "[0, 5]"),
        ("look_ahead_s", 0.0, "(0, 60]"),
        ("climb_gamma_deg", 60.0, "(0, 60)"),
        ("step_s", float("nan"), "(0, 1]"),
        ("release_time_s", 61.0, "[0, 60]"),
    ],
)
def test_parameters_out_of_range_name_the_field_and_range(field, value, allowed):
    with pytest.raises(InputError, match=rf"fly_up {field} = .*allowed range {re.escape(allowed)}"):
        FlyUpParameters(**{field: value})


def test_predicted_recovery_matches_an_independent_integration(aircraft, terrain):
    """A dive at -20 deg with the dive command held for the delay, then the pull-up: the lowest point
    of the predicted recovery against scipy's RK45 (tight tolerances) of time_rates with the same
    command, within 2 ft."""
    p = FlyUpParameters(reaction_delay_s=0.5, step_s=0.05, look_ahead_s=8.0)
    mon = FlyUpMonitor(aircraft, terrain, p)
    X0, h0, V0, g0 = 20_000.0 / LENGTH_SCALE_FT, 1500.0 / LENGTH_SCALE_FT, 0.8, math.radians(-20.0)
    eta0, a0 = 0.5, math.radians(-5.0)
    pred = mon.predict(X0, h0, V0, g0, eta0, a0)
    gc = math.radians(p.climb_gamma_deg)
    t_delay = p.reaction_delay_s / TIME_SCALE_S

    def rhs(tau, s):
        X, h, V, g = s
        if tau < t_delay:
            eta, alpha = eta0, a0
        else:
            terms = aircraft.state_terms(h0, V0)
            hold = math.cos(gc) / (terms.a_tmax * aircraft.eta_max + terms.qs_w * terms.cl_alpha)
            alpha = min(max(hold + p.climb_gain * (gc - g), aircraft.alpha_min_rad), aircraft.alpha_max_rad)
            eta = aircraft.eta_max
        return list(time_rates(aircraft, X, h, V, g, eta, alpha))

    # the recovery is predicted for the pessimistic aircraft (lift 0.7, drag 2 of the model's)
    aircraft = aircraft.with_model_error(p.lift_factor, p.drag_factor)

    tau_end = p.look_ahead_s / TIME_SCALE_S
    sol = solve_ivp(
        rhs,
        (0.0, tau_end),
        [X0, h0, V0, g0],
        rtol=1e-10,
        atol=1e-12,
        dense_output=True,
        max_step=0.01 / TIME_SCALE_S,
    )
    tau = np.linspace(0.0, tau_end, 20_001)
    X, h = sol.sol(tau)[:2]
    clearance = h * LENGTH_SCALE_FT - terrain.ground_ft(X * LENGTH_SCALE_FT)
    # The prediction may end early once it climbs steeper than any terrain: compare up to there.
    assert pred.min_clearance_ft == pytest.approx(float(clearance.min()), abs=2.0)
    assert pred.min_clearance_ft < 1500.0 - 200.0  # the dive really loses height before the pull-up
    assert pred.min_x_ft == pytest.approx(float(X[np.argmin(clearance)] * LENGTH_SCALE_FT), abs=150.0)


def test_batch_prediction_equals_scalar(aircraft, terrain):
    mon = FlyUpMonitor(aircraft, terrain)
    states = [
        (0.1, 600.0 / LENGTH_SCALE_FT, 0.6, -0.3, 0.3, -0.17),
        (0.5, 900.0 / LENGTH_SCALE_FT, 0.9, 0.05, 0.7, 0.05),
        (1.0, 1200.0 / LENGTH_SCALE_FT, 1.0, -0.1, 0.5, 0.0),
    ]
    batch = mon.predict(*(np.array(c) for c in zip(*states, strict=True)))
    for i, s in enumerate(states):
        one = mon.predict(*s)
        # The batch runs until its last recovery has climbed away, so it sees at least as far.
        assert batch.min_clearance_ft[i] == pytest.approx(one.min_clearance_ft, abs=1e-9)


def test_lags_slow_the_recovery(aircraft, terrain):
    """An alpha inner loop and an engine lag (as a plant may have) deepen the predicted dive."""
    s = (0.5, 1000.0 / LENGTH_SCALE_FT, 0.7, math.radians(-15.0), 0.3, math.radians(-8.0))
    quick = FlyUpMonitor(aircraft, terrain).predict(*s).min_clearance_ft
    lagged = FlyUpMonitor(aircraft, terrain, FlyUpParameters(alpha_lag_s=0.5, engine_lag_s=2.0)).predict(*s)
    assert lagged.min_clearance_ft < quick - 5.0


def test_engage_and_hand_back_without_a_jump(aircraft, terrain, reference_table):
    """Step the monitor by hand: a dive below the clearance engages at once (full recovery command),
    and the hand-back lowers the blend by dt / release_time per period, never in one jump."""
    p = FlyUpParameters()
    mon = FlyUpMonitor(aircraft, terrain, p)
    law = LawResult(0.3, aircraft.alpha_min_rad, 1, True, False, True)
    ground = terrain.ground_ft(10_000.0)
    low = PlantState(
        10_000.0 / LENGTH_SCALE_FT, (ground + 150.0) / LENGTH_SCALE_FT, 0.7, math.radians(-20.0), 5.0
    )
    res, cmd = mon.step(low.X, low.h, low.V, low.gamma, low.t_s, law, 0.01)
    assert cmd.event == "fly_up" and cmd.blend == 1.0 and cmd.predicted_clearance_ft < p.min_clearance_ft
    assert res.eta == aircraft.eta_max and res.alpha == aircraft.alpha_max_rad
    # Now high and climbing: the recovery is no longer needed, and the blend runs down.
    safe = PlantState(
        12_000.0 / LENGTH_SCALE_FT,
        (terrain.ground_ft(12_000.0) + 800.0) / LENGTH_SCALE_FT,
        0.7,
        math.radians(8.0),
        7.0,
    )
    law2 = LawResult(0.5, 0.02, 1, True, False, False)
    blends, alphas = [], []
    for k in range(200):
        res, cmd = mon.step(safe.X, safe.h, safe.V, safe.gamma, safe.t_s + 0.01 * k, law2, 0.01)
        blends.append(cmd.blend)
        alphas.append(res.alpha)
        if cmd.event == "fly_up_end":
            break
    assert cmd.event == "fly_up_end" and res is law2
    assert len(blends) == round(p.release_time_s / 0.01)
    assert np.max(np.abs(np.diff(blends))) <= 0.01 / p.release_time_s + 1e-12
    assert np.max(np.abs(np.diff(alphas))) < math.radians(0.5)
    rep = mon.report()
    assert rep["fly_ups"] == 1 and rep["events"][0]["end_t_s"] is not None


@pytest.mark.slow
@pytest.mark.parametrize("name", ["nominal", "case1"])
def test_flights_that_stay_clear_are_bit_for_bit_unchanged(name, aircraft, terrain, reference_table):
    plain = _fly(name, aircraft, terrain, reference_table, None)
    guarded = _fly(name, aircraft, terrain, reference_table, FlyUpMonitor(aircraft, terrain))
    assert guarded.protection["fly_ups"] == 0 and not any(guarded.fly_up)
    a, b = plain.arrays(), guarded.arrays()
    for key, column in a.items():
        assert np.array_equal(column, b[key]), key
    # and not by a margin of nothing: the closest predicted recovery is well inside the look-ahead
    assert guarded.protection["min_predicted_clearance_ft"] > FlyUpParameters().min_clearance_ft


@pytest.mark.slow
@pytest.mark.parametrize("name", ["case2", "model_error", "wind600"])
def test_scenarios_that_hit_the_ground_do_not_with_protection(name, aircraft, terrain, reference_table):
    plain = _fly(name, aircraft, terrain, reference_table, None)
    assert plain.ground_contact is not None  # the paper's law alone (README results)
    log = _fly(name, aircraft, terrain, reference_table, FlyUpMonitor(aircraft, terrain))
    m = flight_metrics(log.arrays(), reference_table, terrain, log.ended, log.ground_contact)
    assert log.ground_contact is None and m["min_ground_clearance_ft"] > 0.0
    assert log.ended == "x_final" and m["dy_f_ft"] is not None
    rep = log.protection
    assert rep["fly_ups"] >= 1 and all(e["end_x_ft"] is not None for e in rep["events"])
    # The hand-back: no jump in alpha between periods larger than the law's own largest step before
    # the fly-up (the law starts saturated, so that is the scale of its own command changes).
    alpha = np.asarray(log.alpha)
    fly = np.asarray(log.fly_up)
    ends = np.nonzero(fly[:-1] & ~fly[1:])[0]
    for i in ends:
        assert abs(alpha[i + 1] - alpha[i]) < math.radians(1.0)


@pytest.fixture(scope="module")
def sampled_world(aircraft, problem, tmp_path_factory):
    cfg = pathlib.Path(__file__).resolve().parents[2] / "config"
    doc = yaml.safe_load((cfg / "terrain.yaml").read_text(encoding="utf-8"))
    doc["kind"] = "sampled"
    doc["sampled"]["csv"] = str(cfg / "terrain_profiles" / "ridges.csv")
    path = tmp_path_factory.mktemp("terrain") / "terrain.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    terrain = load_terrain(path)
    # The reference starts and ends on this terrain's F (h* = F at both ends).
    (f0, s0, _), (f1, s1, _) = terrain.profile_ft(0.0), terrain.profile_ft(terrain.x_final_ft)
    ends = dataclasses.replace(
        problem,
        initial_altitude_ft=float(f0),
        final_altitude_ft=float(f1),
        initial_gamma_deg=math.degrees(math.atan(s0)),
        final_gamma_deg=math.degrees(math.atan(s1)),
    )
    return terrain, ReferenceGenerator(aircraft, terrain, ends).generate()


@pytest.mark.slow
def test_sampled_terrain_case2_clear_with_protection(aircraft, sampled_world):
    terrain, reference = sampled_world
    # Clearance over the raw ground (the CSV samples), which lies below the smoothed profile's
    # F - clearance: the unprotected dive misses it (by 8.6 ft here) but passes well inside the
    # monitor's minimum clearance; the fly-up keeps that minimum.
    monitor = FlyUpMonitor(aircraft, terrain)
    plain = _fly("case2", aircraft, terrain, reference, None)
    log = _fly("case2", aircraft, terrain, reference, monitor)

    def lowest(flight):
        a = flight.arrays()
        return float(np.min(ground_clearance_ft(terrain, a["X"], a["h"])))

    assert lowest(plain) < monitor.params.min_clearance_ft
    assert log.ground_contact is None and log.protection["fly_ups"] >= 1
    assert lowest(log) >= monitor.params.min_clearance_ft


def test_batch_monitor_decides_as_the_scalar_one(aircraft, terrain, reference_table):
    """tf_core.protection_batch.ProtectedController on arrays against FlyUpMonitor.step flight by flight,
    over a scripted sequence of states (a dive to near the ground, then a climb away): the same
    commands, blends and fly-up counts; a flight dropped from the batch (take) keeps the others'."""
    from tf_core.protection_batch import ProtectedController
    from tf_core.simulation import ControllerCore

    n = 3
    dt = 0.01
    core = ControllerCore(TerrainFollowingLaw(aircraft), reference_table)
    batch = ProtectedController(core, FlyUpMonitor(aircraft, terrain), n, dt)
    scalars = [FlyUpMonitor(aircraft, terrain) for _ in range(n)]
    cores = [ControllerCore(TerrainFollowingLaw(aircraft), reference_table) for _ in range(n)]
    X0 = np.array([0.05, 0.2, 0.4])
    ids = np.arange(n)
    for k in range(260):
        t = k * dt
        # clearance falls from 400 ft to 60 ft in a -20 deg dive, then climbs at +8 deg
        c = np.where(t < 1.3, 400.0 - 260.0 * t, 62.0 + 100.0 * (t - 1.3)) + np.array([0.0, 40.0, -10.0])
        g = np.radians(np.where(t < 1.3, -20.0, 8.0)) + 0.0 * X0
        X = X0 + 0.02 * t
        h = (terrain.ground_ft(X * LENGTH_SCALE_FT) + c) / LENGTH_SCALE_FT
        V = np.full(n, 0.7)
        if k == 150:  # flight 1 leaves the batch
            keep = np.array([True, False, True])
            batch.take(keep)
            ids = ids[keep]
        res = batch.solve(X[ids], h[ids], V[ids], g[ids])
        for j, i in enumerate(ids):
            law = cores[i].solve(float(X[i]), float(h[i]), float(V[i]), float(g[i]))
            one, _ = scalars[i].step(float(X[i]), float(h[i]), float(V[i]), float(g[i]), t, law, dt)
            assert res.alpha[j] == pytest.approx(one.alpha, abs=1e-12), (k, i)
            assert res.eta[j] == pytest.approx(one.eta, abs=1e-12), (k, i)
    for i in range(n):
        assert batch.fly_ups[i] == scalars[i].report()["fly_ups"]
    assert batch.fly_ups.sum() >= 2
