"""The sampled loop written once (tf_core.stepper): a batch of flights against each flight flown alone.

A flight of a batch runs the same equations as ``simulate_sampled`` on arrays instead of floats; only
numpy's vectorised elementary functions may differ from ``math``'s in the last bit. Where no
fixed-point stop flips (the same iteration count at every solve) every sample must agree to 1e-12
relative; where one flips, the difference is bounded by its effect on the flight: lowest height above
the reference and terminal errors within 1e-6 ft.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tf_core.campaign.wind import DispersedWind, dryden_components
from tf_core.events import FlightEvent
from tf_core.simulation import ControllerCore, Dispersion, Plant, PlantState, simulate_sampled
from tf_core.stepper import (
    END_ORDER,
    Actuators,
    FlightPlant,
    PlantModel,
    SensorErrors,
    end_of_flight,
    simulate_batch,
)
from tf_core.tf_law import TerrainFollowingLaw
from tf_core.units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS

COLUMNS = ("X", "h", "V", "gamma", "eta", "alpha")


def _fly_batch(plant, law, reference, terrain, initial, stop, max_time_s, sensors=None):
    rows: dict[int, list] = {}

    def observe(idx, s, res, k):
        for j, i in enumerate(idx):
            rows.setdefault(int(i), []).append(
                (s.X[j], s.h[j], s.V[j], s.gamma[j], res.eta[j], res.alpha[j], res.iterations[j])
            )

    out = simulate_batch(
        plant, ControllerCore(law, reference), terrain, initial, 100.0, 10, stop, max_time_s, sensors, observe
    )
    return out, {i: np.array(r) for i, r in rows.items()}


def _compare(batch_rows, log, reference):
    """(relative difference of every column, whether every solve took the same iterations, ft bounds)."""
    b = np.column_stack([getattr(log, c) for c in COLUMNS] + [log.solve_iterations])
    a = batch_rows
    assert a.shape == b.shape, "the batch flight and the flight alone have different sample counts"
    scale = np.maximum(np.abs(b[:, :6]).max(0), 1e-300)
    rel = float((np.abs(a[:, :6] - b[:, :6]).max(0) / scale).max())
    same_iterations = bool(np.array_equal(a[:, 6], b[:, 6]))

    def dh_ft(rows):
        return (rows[:, 1] - reference.at(rows[:, 0]).h) * LENGTH_SCALE_FT

    min_dh = abs(dh_ft(a).min() - dh_ft(b).min())
    terminal = max(abs(dh_ft(a)[-1] - dh_ft(b)[-1]), abs(a[-1, 2] - b[-1, 2]) * SPEED_OF_SOUND_FTPS)
    return rel, same_iterations, max(min_dh, terminal)


def _stack(states):
    return PlantState(*(np.array([s[k] for s in states]) for k in range(5)))


def test_batch_flights_equal_each_flight_alone(aircraft, terrain, reference_table):
    ref = reference_table
    n = 5
    disp = [(0.0, 0.0, 0.0), (150.0, -20.0, 0.3), (-80.0, 30.0, -0.4), (600.0, 0.0, 0.0), (40.0, 5.0, 0.1)]
    initial = _stack([Dispersion(*d).initial_state(ref) for d in disp])
    cla = np.array([1.0, 0.8, 1.1, 1.0, 0.9])
    cd0 = np.array([1.0, 1.5, 0.9, 1.0, 1.2])
    thrust = np.array([1.0, 0.95, 1.05, 1.0, 1.0])
    weight = np.array([1.0, 1.05, 0.97, 1.0, 1.0])
    amp = np.array([0.0, 40.0, 20.0, 0.0, 10.0])
    phase = np.array([0.0, 1.0, 2.5, 0.0, 0.3])
    seeds = [np.random.SeedSequence(7, spawn_key=(i,)) for i in range(n)]
    turb_a = np.zeros((n, 12))
    turb_k = np.ones((n, 12))
    a, k = dryden_components(6.0, 1750.0, np.zeros(12))
    turb_a[4], turb_k[4] = a, k
    phases = np.random.default_rng(3).uniform(0, 2 * np.pi, (n, 12))
    wind = DispersedWind(amp, np.full(n, 3500.0), phase, (turb_a, turb_k), phases)
    act = Actuators(
        np.array([0.0, 0.0, 8.0, 0.0, 0.0]),
        np.full(n, 0.7),
        np.array([0.0, 0.0, 0.5, 0.0, 0.0]),
        np.array([0.0, 0.0, 0.5, 0.0, 0.0]),
        np.array([0.0, 0.0, 0.4, 0.0, 0.0]),
    )
    plant = FlightPlant(PlantModel(aircraft, cla, cd0, thrust, weight), wind, act)
    sensors = SensorErrors(
        (np.array([0, 0, 0, 0, 5.0]) / LENGTH_SCALE_FT, np.zeros(n), np.zeros(n)),
        (np.array([0, 0, 0, 0, 2.0]) / LENGTH_SCALE_FT, np.zeros(n), np.array([0, 0, 0, 0, 1e-3])),
        seeds,
    )
    law = TerrainFollowingLaw(aircraft)
    out, rows = _fly_batch(plant, law, ref, terrain, initial, True, 8.0, sensors)
    exact = 0
    for i in range(n):
        one = PlantState(*(float(v[i]) for v in initial))
        log = simulate_sampled(
            plant.item(i),
            ControllerCore(law, ref),
            terrain,
            one,
            100.0,
            10,
            True,
            8.0,
            sensors=sensors.item(i),
        )
        assert out.ended[i] == log.ended
        assert (out.contact[i] is None) == (log.ground_contact is None)
        rel, same, bound_ft = _compare(rows[i], log, ref)
        if same:
            assert rel <= 1e-12, f"flight {i}: {rel:.3g} relative with the same fixed-point iterations"
            exact += 1
        else:
            assert bound_ft <= 1e-6, f"flight {i}: min dh / terminal differ by {bound_ft:.3g} ft"
    assert exact >= 3  # the flip is the exception: most flights compare at the 1e-12 level
    assert out.ended[3] == "ground_contact" or out.ended[3] == FlightEvent.TIME_LIMIT
    assert out.ended[0] == FlightEvent.TIME_LIMIT


def test_batch_lands_each_flight_on_x_final(aircraft, terrain, reference_table):
    """Flights started near x_f end exactly there, as the flight alone does (the secant landing)."""
    ref = reference_table
    starts = []
    for i, dx_ft in enumerate((1500.0, 1234.5, 900.0)):
        X = ref.x_final - dx_ft / LENGTH_SCALE_FT
        r = ref.at(X)
        starts.append(PlantState(X, r.h + (10.0 * i) / LENGTH_SCALE_FT, r.V, r.gamma, 60.0))
    plant = FlightPlant(PlantModel(aircraft, np.array([1.0, 0.9, 1.1])))
    law = TerrainFollowingLaw(aircraft)
    out, rows = _fly_batch(plant, law, ref, terrain, _stack(starts), False, 600.0)
    for i, s in enumerate(starts):
        log = simulate_sampled(plant.item(i), ControllerCore(law, ref), terrain, s, 100.0, 10)
        assert out.ended[i] == log.ended == "x_final"
        assert out.final_state[i].X == log.X[-1] == ref.x_final
        rel, same, bound_ft = _compare(rows[i], log, ref)
        assert rel <= 1e-12 if same else bound_ft <= 1e-6


def test_default_flight_plant_is_the_scenario_plant_bit_for_bit(aircraft, terrain, reference_table):
    """No factors, no wind, no actuators: FlightPlant flies today's Plant exactly (and case 1's model
    error through PlantModel is Aircraft.with_model_error exactly)."""
    ref = reference_table
    s0 = Dispersion(100.0, 10.0, 0.2).initial_state(ref)
    law = TerrainFollowingLaw(aircraft)
    for old, new in (
        (Plant(aircraft), FlightPlant(PlantModel(aircraft))),
        (
            Plant(aircraft.with_model_error(0.7, 2.0), DispersedWind(60.0, 3500.0)),
            FlightPlant(PlantModel(aircraft, 0.7, 2.0), DispersedWind(60.0, 3500.0)),
        ),
    ):
        a = simulate_sampled(old, ControllerCore(law, ref), terrain, s0, 100.0, 10, max_time_s=3.0).arrays()
        b = simulate_sampled(new, ControllerCore(law, ref), terrain, s0, 100.0, 10, max_time_s=3.0).arrays()
        for key in a:
            assert np.array_equal(a[key], b[key]), key


def test_time_limit_has_one_name(aircraft, terrain, reference_table):
    ref = reference_table
    law = TerrainFollowingLaw(aircraft)
    log = simulate_sampled(
        Plant(aircraft), ControllerCore(law, ref), terrain, Dispersion().initial_state(ref), max_time_s=0.5
    )
    assert log.ended == FlightEvent.TIME_LIMIT == "time_limit"
    assert log.t_s[-1] > 0.5 and len(log.X) == 51  # samples at 0, 0.01, ..., 0.5 (+ rounding)


@pytest.mark.parametrize(
    "bad", [{"cl_alpha_factor": 0.0}, {"weight_factor": -1.0}, {"thrust_factor": float("nan")}]
)
def test_plant_model_rejects_bad_factors(aircraft, bad):
    from tf_core.errors import InputError

    with pytest.raises(InputError, match=next(iter(bad))):
        PlantModel(aircraft, **bad)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.booleans(),
            st.floats(0.0, 2.0, allow_nan=False),
            st.floats(0.0, 200.0, allow_nan=False),
        ),
        min_size=1,
        max_size=12,
    ),
    st.booleans(),
)
def test_end_rules_are_one_set_for_a_flight_and_a_batch(flights, stop):
    """end_of_flight on floats (one flight) and on arrays (a batch): the same verdict per flight, in
    the documented order (contact when stopping on it, then x_f, then the time limit), at most one."""
    x_final, max_time_s = 1.0, 100.0
    touched = np.array([f[0] for f in flights])
    X = np.array([f[1] for f in flights])
    t = np.array([f[2] for f in flights])
    masks = end_of_flight(touched, X, t, x_final, max_time_s, stop)
    for i, (tch, x, ts) in enumerate(flights):
        one = end_of_flight(tch, x, ts, x_final, max_time_s, stop)
        assert [bool(m) for m in one] == [bool(m[i]) for m in masks]
        if stop and tch:
            expected = FlightEvent.GROUND_CONTACT
        elif x >= x_final:
            expected = FlightEvent.X_FINAL
        elif ts > max_time_s:
            expected = FlightEvent.TIME_LIMIT
        else:
            expected = None
        got = [e for e, m in zip(END_ORDER, one, strict=True) if m]
        assert got == ([expected] if expected else [])


def test_one_loop_flies_a_flight_and_a_batch(aircraft, terrain, reference_table, monkeypatch):
    """simulate_sampled and simulate_batch both run stepper.fly_sampled, on their own stepper."""
    import tf_core.stepper as stepper

    seen = []
    real = stepper.fly_sampled

    def spy(flight, *args, **kw):
        seen.append(type(flight).__name__)
        return real(flight, *args, **kw)

    monkeypatch.setattr(stepper, "fly_sampled", spy)
    law = TerrainFollowingLaw(aircraft)
    r0 = reference_table.at(0.0)
    one = PlantState(0.0, r0.h, r0.V, r0.gamma, 0.0)
    log = simulate_sampled(
        Plant(aircraft), ControllerCore(law, reference_table), terrain, one, 100.0, 10, False, 0.5
    )
    many = PlantState(*(np.full(3, v) for v in one))
    out = simulate_batch(
        FlightPlant(PlantModel(aircraft)),
        ControllerCore(law, reference_table),
        terrain,
        many,
        100.0,
        10,
        False,
        0.5,
    )
    assert seen == ["SampledFlight", "SampledBatch"]
    assert log.ended == FlightEvent.TIME_LIMIT and out.ended == [FlightEvent.TIME_LIMIT] * 3
    assert len(log.X) == out.steps
