"""The fly-up monitor's fast paths change no decision (tf_core.protection.FlyUpMonitor.fast_path).

* one flight's recovery in fewer Python operations (``_path_floats``) gives the generic path's nodes
  bit for bit, over random states, with and without lags, wind and the hand-back's longer hold;
* the early-out (``need``: a lower bound of the clearance from the recovery's lowest node and the
  running-max table of the ground) only answers where the bound already reaches ``need``, and the
  bound is never above the exact clearance; the table bounds the ground over any interval;
* a batch's recovery ending per flight (``_path_batch``) equals each flight's scalar recovery, and
  never sees less of the ground than before (the generic batch integrated every flight until the last
  one climbed away);
* a protected flight (case 2: one fly-up and its hand-back) flown with the fast paths equals the flight
  on the generic path in every sample (the reported predicted clearance aside, which the early-out may
  give as its bound, never below the minimum), and so do a campaign chunk's decisions per flight.
"""

from __future__ import annotations

import numpy as np
import pytest

from tf_core.protection import FlyUpMonitor, FlyUpParameters
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled
from tf_core.wind import SinusoidalVerticalWind

CONFIGS = [
    ({}, None),
    ({"alpha_lag_s": 0.23, "engine_lag_s": 1.0}, None),
    ({"engine_lag_s": 0.5}, None),
    ({}, SinusoidalVerticalWind(60.0, 3500.0)),
]


def _states(reference, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x = float(rng.uniform(0.0, 0.95 * reference.x_final))
        r = reference.at(x)
        out.append(
            (
                x,
                float(r.h + rng.normal(0.0, 0.02)),
                float(r.V * rng.uniform(0.7, 1.4)),
                float(r.gamma + rng.normal(0.0, 0.2)),
                float(rng.uniform(0.0, 1.0)),
                float(rng.uniform(-0.17, 0.35)),
            )
        )
    return out


@pytest.mark.parametrize(("kw", "wind"), CONFIGS)
def test_fast_scalar_recovery_is_the_generic_one_bit_for_bit(kw, wind, aircraft, terrain, reference_table):
    mon = FlyUpMonitor(aircraft, terrain, FlyUpParameters(**kw), wind=wind)
    for s in _states(reference_table, 60, 3):
        for release in (False, True):
            mon.fast_path = True
            fast = mon.predict(*s, release=release)
            mon.fast_path = False
            generic = mon.predict(*s, release=release)
            assert fast.min_clearance_ft == generic.min_clearance_ft, (s, release)
            assert fast.min_x_ft == generic.min_x_ft, (s, release)


@pytest.mark.parametrize(("kw", "wind"), CONFIGS)
def test_early_out_decides_as_the_exact_clearance(kw, wind, aircraft, terrain, reference_table):
    mon = FlyUpMonitor(aircraft, terrain, FlyUpParameters(**kw), wind=wind)
    bounded = 0
    for s in _states(reference_table, 60, 7):
        for need in (50.0, 100.0, 400.0):
            exact = mon.predict(*s)
            quick = mon.predict(*s, need=need)
            assert (quick.min_clearance_ft >= need) == (exact.min_clearance_ft >= need), (s, need)
            if np.isnan(quick.min_x_ft):
                bounded += 1
                assert need <= quick.min_clearance_ft <= exact.min_clearance_ft
            else:
                assert quick == exact
    assert bounded > 0  # the early-out does answer on such states


def test_ground_table_bounds_the_ground_on_any_interval(terrain):
    from tf_core.protection import _RangeMax

    table = _RangeMax(terrain)
    rng = np.random.default_rng(0)
    for _ in range(300):
        a = float(rng.uniform(-500.0, terrain.x_final_ft + 500.0))
        b = a + float(rng.uniform(0.0, 8000.0))
        top = float(np.max(terrain.ground_ft(np.linspace(a, b, 2001))))
        assert top <= table(a, b) <= top + 60.0  # a bound, and not a useless one
    lo = rng.uniform(0.0, terrain.x_final_ft, 20)
    assert np.array_equal(table(lo, lo + 3000.0), [table(float(x), float(x) + 3000.0) for x in lo])


@pytest.mark.parametrize(("kw", "wind"), CONFIGS[:2])
def test_batch_recovery_ends_per_flight_as_the_scalar_one(kw, wind, aircraft, terrain, reference_table):
    mon = FlyUpMonitor(aircraft, terrain, FlyUpParameters(**kw), wind=wind)
    states = _states(reference_table, 40, 5)
    cols = [np.array(c) for c in zip(*states, strict=True)]
    batch = mon.predict(*cols)
    mon.fast_path = False
    before = mon.predict(*cols)
    mon.fast_path = True
    for i, s in enumerate(states):
        one = mon.predict(*s)
        assert batch.min_clearance_ft[i] == pytest.approx(one.min_clearance_ft, abs=1e-9)
        assert batch.min_x_ft[i] == pytest.approx(one.min_x_ft, abs=1e-6)
    # The generic batch integrated on past each flight's early end: it can only have seen lower ground.
    assert np.all(before.min_clearance_ft <= batch.min_clearance_ft + 1e-9)


def _fly(aircraft, terrain, reference, fast):
    FlyUpMonitor.fast_path = fast
    try:
        sc = load_scenario("case2")
        mon = FlyUpMonitor(aircraft, terrain)
        log = simulate_sampled(
            sc.plant(aircraft),
            sc.controller(aircraft, reference),
            terrain,
            sc.initial_state(reference),
            100.0,
            1,
            False,
            16.0,
            protection=mon,
        )
    finally:
        FlyUpMonitor.fast_path = True
    return log


@pytest.mark.slow
def test_protected_flight_with_the_fast_path_equals_the_generic_one_in_every_sample(
    aircraft, terrain, reference_table
):
    fast = _fly(aircraft, terrain, reference_table, True)
    generic = _fly(aircraft, terrain, reference_table, False)
    assert fast.protection["fly_ups"] >= 1 and fast.protection["events"][0]["end_x_ft"] is not None
    for key in ("fly_ups", "engaged_periods", "periods"):
        assert fast.protection[key] == generic.protection[key], key
    for e, g in zip(fast.protection["events"], generic.protection["events"], strict=True):
        assert (e["start_t_s"], e["end_t_s"]) == (g["start_t_s"], g["end_t_s"])
    a, b = fast.arrays(), generic.arrays()
    for key, column in a.items():
        if key != "predicted_clearance_ft":
            assert np.array_equal(column, b[key]), key
    qa, qb = np.asarray(a["predicted_clearance_ft"]), np.asarray(b["predicted_clearance_ft"])
    differ = qa != qb
    assert differ.any()  # the early-out answered in some periods ...
    assert np.all(qa[differ] <= qb[differ]) and np.all(qa[differ] >= FlyUpParameters().min_clearance_ft)


@pytest.mark.slow
def test_campaign_chunk_rows_with_the_fast_batch_path(aircraft, terrain, reference_table):
    """A protected chunk (case-2-like dives, campaign lags): the fast batch path and the generic one
    decide alike (the same fly-up counts and engaged periods per flight, commands within 1e-9)."""
    from tf_core.campaign.run import World, fly_chunk, with_options
    from tf_core.campaign.spec import campaign_from_section
    from tf_core.schema import Section

    doc = {
        "name": "t",
        "scenario": "case2",
        "flights": 3,
        "seed": 5,
        "batch_size": 3,
        "max_flight_time_s": 8.0,
        "initial": {"altitude_ft": {"dist": "uniform", "low": 1200.0, "high": 1400.0}},
        "actuators": {"alpha_frequency_rad_s": 8.0, "engine_lag_s": 0.5},
    }
    spec = with_options(campaign_from_section(Section(doc, "t.yaml")), fly_up=True)
    world = World(aircraft, terrain, reference_table)
    fast = fly_chunk(spec, world, 0, 3)["columns"]
    FlyUpMonitor.fast_path = False
    try:
        generic = fly_chunk(spec, world, 0, 3)["columns"]
    finally:
        FlyUpMonitor.fast_path = True
    assert fast["fly_ups"].sum() >= 1
    assert np.array_equal(fast["fly_ups"], generic["fly_ups"])
    assert np.array_equal(fast["fly_up_samples"], generic["fly_up_samples"])
    for key in ("min_dh_ft", "min_clearance_ft"):
        assert np.allclose(fast[key], generic[key], atol=1e-6), key


def test_the_ground_tables_float_path_is_its_array_path(terrain):
    """One flight's look-up (Python integers) gives the array path's entries, on cell edges, across
    the table's ends and beyond them too."""
    from tf_core.protection import _RangeMax

    table = _RangeMax(terrain)
    rng = np.random.default_rng(4)
    lo = np.concatenate(
        [rng.uniform(-3000.0, terrain.x_final_ft + 3000.0, 3000), np.arange(-100.0, 2000.0, 50.0)]
    )
    hi = lo + np.concatenate([rng.uniform(-200.0, 30000.0, 3000), np.full(42, 50.0)])
    # and past int64 once divided by the cell: both clip to the table's last cell
    lo = np.concatenate([lo, [5e20, -5e20, 1e300, -1e300]])
    hi = np.concatenate([hi, [5e20, 5e20, 1e300, 1e300]])
    arrays = table(lo, hi)
    assert arrays[-4] == arrays[-2] == table(terrain.x_final_ft, terrain.x_final_ft)
    floats = [table(float(a), float(b)) for a, b in zip(lo, hi, strict=True)]
    assert all(type(v) is float for v in floats)
    assert np.array_equal(arrays, floats)
