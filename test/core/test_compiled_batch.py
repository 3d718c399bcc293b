"""A batch's periods in C equal numpy's (tf_core.compiled_batch; issue 13).

The C runs the numpy period's operations in its order on the numpy path's own thrust cell, and the
flights it leaves (a cell left during the period, a landing on x_f) go through the one flight's loop
on the cells-form step, which has the float path's bits. numpy's ``exp``/``sin``/``cos`` are the C
library's on a CPU without AVX-512 (this one), and may round otherwise where numpy vectorises them;
so the comparison is ``==`` where numpy and ``math`` agree on a probe of arguments, else within
1e-12 relative (:func:`_same`), and the test says which it checked. A fuzz (hypothesis) draws any
states in and beyond the envelope and the thrust table, with actuators, model error and wind.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tf_core.campaign.spec import campaign_from_section
from tf_core.campaign.wind import TURBULENCE_COMPONENTS, DispersedWind, dryden_components
from tf_core.compiled_batch import CompiledBatch, select_batch
from tf_core.compiled_plant import PlantCompileError
from tf_core.config import load_aircraft, load_terrain
from tf_core.errors import ConfigError
from tf_core.schema import Section
from tf_core.simulation import PlantState
from tf_core.stepper import Actuators, ActuatorState, FlightPlant, PlantModel, SampledBatch
from tf_core.units import LENGTH_SCALE_FT, TIME_SCALE_S

SUBSTEPS = 10
DT_S = 0.01
X_FINAL = 3.0
N = 400


def _numpy_is_libm() -> bool:
    """Whether numpy's elementary functions give math's bits here (a probe over the model's ranges)."""
    x = np.random.default_rng(7).uniform(-3.0, 3.0, 20_000)
    return all(
        np.array_equal(f(x), np.array([g(v) for v in x.tolist()]))
        for f, g in ((np.exp, math.exp), (np.sin, math.sin), (np.cos, math.cos), (np.tan, math.tan))
    )


EXACT = _numpy_is_libm()


def _same(a: np.ndarray, b: np.ndarray) -> None:
    if EXACT:
        np.testing.assert_array_equal(a, b)
    else:
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=0.0)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("batch-cache")


def _plant(n: int, rng, *, scaled=True, wind=True, actuators=False, turbulence=False) -> FlightPlant:
    ac = load_aircraft()
    ones = np.ones(n)
    kt, kw = (rng.uniform(0.8, 1.2, n), rng.uniform(0.9, 1.1, n)) if scaled else (ones, ones)
    model = PlantModel(ac, rng.uniform(0.7, 1.3, n), rng.uniform(0.8, 2.0, n), kt, kw)
    turb, phases = None, None
    if turbulence:  # the campaigns' Dryden field: per-flight sigma, scale length and phases
        parts = [
            dryden_components(sg, ln, None)
            for sg, ln in zip(rng.uniform(2, 10, n), rng.uniform(500, 2500, n), strict=True)
        ]
        turb = (np.array([a for a, _ in parts]), np.array([k for _, k in parts]))
        phases = rng.uniform(0.0, 2 * np.pi, (n, TURBULENCE_COMPONENTS))
    w = DispersedWind(
        rng.uniform(0.0, 60.0, n), rng.uniform(2_000.0, 20_000.0, n), rng.uniform(0, 6.28, n), turb, phases
    )
    act = None
    if actuators:
        # an inner loop on most flights, an engine lag on some, rate limits on all: flags that differ
        wn = np.where(rng.uniform(size=n) < 0.8, rng.uniform(6.0, 12.0, n), 0.0)
        lag = np.where(rng.uniform(size=n) < 0.6, rng.uniform(0.3, 1.0, n), 0.0)
        act = Actuators(wn, rng.uniform(0.5, 0.9, n), lag, np.full(n, 0.5), np.full(n, 0.8))
    return FlightPlant(model, w if wind else None, act)


def _act_state(n: int, rng, eta, alpha) -> ActuatorState:
    return ActuatorState(
        alpha + rng.uniform(-0.02, 0.02, n), rng.uniform(-0.01, 0.01, n), eta * 0.9, eta, alpha
    )


def _states(n: int, rng) -> tuple[PlantState, np.ndarray, np.ndarray]:
    """States across the envelope; a quarter next to a thrust-cell edge (Mach 0.8, 5,000 ft), some
    within one period of x_f, one outside the table (clamped) and one that diverges."""
    X = rng.uniform(0.0, X_FINAL, n)
    h = rng.uniform(100.0, 12_000.0, n) / LENGTH_SCALE_FT
    V = rng.uniform(0.4, 1.7, n)
    g = rng.uniform(-0.3, 0.3, n)
    q = n // 4
    V[:q] = 0.8 + rng.uniform(-2e-4, 2e-4, q)  # speed changes across Mach 0.8 within the period
    h[q : 2 * q] = (5_000.0 + rng.uniform(-3.0, 3.0, q)) / LENGTH_SCALE_FT
    X[2 * q : 2 * q + 20] = X_FINAL - rng.uniform(0.0, 1e-5, 20)  # lands on x_f
    V[-2], h[-2] = 1.85, 0.01  # beyond the table's last Mach: clamped
    V[-1] = 0.0  # outside the model's domain: the rates divide by V
    eta = rng.uniform(0.0, 1.0, n)
    alpha = rng.uniform(-0.17, 0.34, n)
    return PlantState(X, h, V, g, rng.uniform(0.0, 60.0, n)), eta, alpha


def _batch(plant, initial, code, cache=None) -> SampledBatch:
    start = PlantState(*initial[:2], np.maximum(initial.V, 0.5), *initial[3:])  # a valid start; the
    # periods are then taken from the states given (_advance), the diverging one among them
    b = SampledBatch(plant, load_terrain(), start, X_FINAL, 1.0 / DT_S, SUBSTEPS, False, 600.0, "python")
    if code == "compiled":
        b.compiled = CompiledBatch(plant, SUBSTEPS, DT_S, X_FINAL, cache)
    return b


@pytest.mark.parametrize("actuators", [False, True], ids=["no actuators", "actuators"])
@pytest.mark.parametrize("scaled", [True, False], ids=["thrust-weight scaled", "unscaled"])
@pytest.mark.parametrize("wind", ["turbulent", "wind", "calm"])
def test_a_period_equals_numpys(cache, scaled, wind, actuators):
    rng = np.random.default_rng(3)
    plant = _plant(
        N, rng, scaled=scaled, wind=wind != "calm", actuators=actuators, turbulence=wind == "turbulent"
    )
    s, eta, alpha = _states(N, rng)
    act = _act_state(N, rng, eta, alpha) if actuators else None
    py = _batch(plant, s, "python")
    c = _batch(plant, s, "compiled", cache)
    with np.errstate(all="ignore"):
        want, want_act = py._advance(s, act, eta, alpha)
        got, got_act = c._advance(s, act, eta, alpha)
        # what the C alone left to numpy: the non-finite flight only
        applied = plant.limit(act, eta, alpha, DT_S) if actuators else (eta, alpha)
        _, _, numpy_left = c.compiled.period(plant, s, act, *applied)
    finite = np.isfinite(np.column_stack(want)).all(axis=1)
    assert finite[:-1].all() and not finite[-1], "the diverging flight is the last one only"
    pairs = list(zip(got, want, strict=True))
    if actuators:
        pairs += list(zip(got_act, want_act, strict=True))
    else:
        assert got_act is None and want_act is None
    for a, b in pairs:
        _same(a[finite], b[finite])
        assert np.array_equal(np.isfinite(a), np.isfinite(b))
    assert numpy_left[-1] and not numpy_left[:-1].any()
    landed = np.abs(got.X - X_FINAL) < 1e-9
    assert landed.sum() >= 20 and not (got.X[finite] > X_FINAL + 1e-9).any()


def test_the_redone_flights_are_the_cell_crossings_and_the_landings(cache):
    """The C's own flag marks exactly the flights whose period left its cell or reached x_f."""
    rng = np.random.default_rng(5)
    plant = _plant(N, rng)
    s, eta, alpha = _states(N, rng)
    cb = CompiledBatch(plant, SUBSTEPS, DT_S, X_FINAL, cache)
    thrust = plant.model.aircraft.thrust
    thrust._lookup_array(s.V, s.h * LENGTH_SCALE_FT)
    redone = []
    cb._flight_period = lambda j, orig=cb._flight_period: redone.append(j) or orig(j)
    with np.errstate(all="ignore"):
        cb.period(plant, s, None, eta, alpha)
    q = N // 4
    assert len(redone) > 20
    assert set(range(2 * q, 2 * q + 20)) <= set(redone)  # every landing
    assert len(redone) < N // 2  # a cell crossing is the exception, even next to an edge
    assert N - 2 in redone  # the clamped flight: outside every cell


def test_a_flight_does_not_depend_on_its_batch(cache):
    rng = np.random.default_rng(11)
    plant = _plant(64, rng)
    s, eta, alpha = _states(64, rng)
    whole, _ = _batch(plant, s, "compiled", cache)._advance(s, None, eta, alpha)
    for j in (0, 17, 40, 62):
        one_plant = plant.take(np.array([j]))
        one = PlantState(*(v[j : j + 1] for v in s))
        alone, _ = _batch(one_plant, one, "compiled", cache)._advance(
            one, None, eta[j : j + 1], alpha[j : j + 1]
        )
        assert tuple(v[0] for v in alone) == tuple(v[j] for v in whole)


def test_whole_campaign_flights_equal_numpys():
    """Case-1 dispersions with model error, wind, turbulence and actuators, through fly_chunk both ways."""
    from tf_core.campaign.run import World, fly_chunk
    from tf_core.config import load_reference_problem
    from tf_core.reference import ReferenceGenerator

    ac, terrain = load_aircraft(), load_terrain()
    world = World(ac, terrain, ReferenceGenerator(ac, terrain, load_reference_problem()).generate())
    doc = {
        "name": "compiled_vs_numpy",
        "scenario": "case1",
        "flights": 12,
        "seed": 4,
        "max_flight_time_s": 12.0,
        "initial": {"altitude_ft": {"dist": "normal", "mean": 0.0, "std": 150.0}},
        "plant": {
            "cl_alpha_factor": {"dist": "uniform", "low": 0.8, "high": 1.2},
            "thrust_factor": {"dist": "uniform", "low": 0.9, "high": 1.1},
        },
        "wind": {"amplitude_fps": {"dist": "uniform", "low": 0.0, "high": 40.0}},
        "turbulence": {"sigma_fps": {"dist": "uniform", "low": 0.0, "high": 8.0}},
        "actuators": {
            "alpha_frequency_rad_s": {"dist": "uniform", "low": 6.0, "high": 12.0},
            "engine_lag_s": {"dist": "uniform", "low": 0.3, "high": 1.0},
        },
    }
    cols = {}
    for code in ("python", "compiled"):
        spec = campaign_from_section(Section({**doc, "model_code": code}, "test"))
        cols[code] = fly_chunk(spec, world, 0, 12)["columns"]
    assert set(cols["compiled"]["plant_code"]) == {"compiled"} and set(cols["python"]["plant_code"]) == {
        "python"
    }
    for key, want in cols["python"].items():
        if key == "plant_code":
            continue
        got = cols["compiled"][key]
        if np.asarray(want).dtype.kind == "f":
            _same(np.asarray(got, float), np.asarray(want, float))
        else:
            assert list(got) == list(want), key


def test_what_is_not_covered_runs_on_numpy_with_the_reason(cache):
    rng = np.random.default_rng(2)
    n = 8
    model = PlantModel(load_aircraft(), np.ones(n), np.ones(n), np.ones(n), np.ones(n))
    other = FlightPlant(model, _OtherWind(), None)
    fast, report = select_batch(other, SUBSTEPS, DT_S, X_FINAL, "auto", cache)
    assert fast is None and "a wind of type _OtherWind is not covered" in report
    with pytest.raises(PlantCompileError, match="_OtherWind"):
        select_batch(other, SUBSTEPS, DT_S, X_FINAL, "compiled", cache)
    assert select_batch(_plant(n, rng), SUBSTEPS, DT_S, X_FINAL, "python", cache) == (None, "python")
    for kind in ({}, {"actuators": True}, {"turbulence": True}):
        fast, report = select_batch(_plant(n, rng, **kind), SUBSTEPS, DT_S, X_FINAL, "auto", cache)
        assert isinstance(fast, CompiledBatch) and report.startswith("compiled ("), kind
    with pytest.raises(ValueError, match="allowed auto, compiled, python"):
        select_batch(_plant(n, rng), SUBSTEPS, DT_S, X_FINAL, "fast", cache)


class _OtherWind:
    """A wind the compiled batch does not know."""

    def __call__(self, X):
        return 0.0 * X, 0.0 * X

    def take(self, idx):
        return self


def test_a_campaign_file_names_a_bad_model_code():
    with pytest.raises(ConfigError, match="model_code"):
        campaign_from_section(Section({"name": "x", "flights": 1, "seed": 1, "model_code": "fast"}, "f.yaml"))


def test_dtau_is_the_periods():
    """The rows' sub-step is the batch's (dt / substeps in units of tau)."""
    rng = np.random.default_rng(1)
    cb = CompiledBatch(_plant(4, rng), SUBSTEPS, DT_S, X_FINAL)
    assert np.all(cb.rows[:, cb.layout.slices["dtau"]] == DT_S / TIME_SCALE_S / SUBSTEPS)


_STATES = st.tuples(
    st.floats(0.0, X_FINAL),  # X
    st.floats(-2_000.0, 80_000.0),  # altitude ft: below the table's first altitude, past its last
    st.floats(0.05, 2.5),  # Mach: past the table's last
    st.floats(-1.4, 1.4),  # gamma rad
    st.floats(0.0, 1.0),  # eta
    st.floats(-0.3, 0.5),  # alpha rad
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(flights=st.lists(_STATES, min_size=1, max_size=12), seed=st.integers(0, 2**31 - 1))
def test_fuzz_any_states_give_numpys_period(flights, seed):
    """Fuzz: any states in and beyond the envelope (and the table), with model error, wind and
    actuators drawn per flight, give the numpy period's states, finite or not alike."""
    n = len(flights)
    rng = np.random.default_rng(seed)
    plant = _plant(n, rng, actuators=True)
    cols = np.array(flights, float).T
    s = PlantState(cols[0], cols[1] / LENGTH_SCALE_FT, cols[2], cols[3], np.zeros(n))
    eta, alpha = cols[4], cols[5]
    act = _act_state(n, rng, eta, alpha)
    py = _batch(plant, s, "python")
    c = _batch(plant, s, "compiled")
    with np.errstate(all="ignore"):
        want, want_act = py._advance(s, act, eta, alpha)
        got, got_act = c._advance(s, act, eta, alpha)
    for a, b in zip((*got, *got_act), (*want, *want_act), strict=True):
        ok = np.isfinite(b)
        assert np.array_equal(np.isfinite(a), ok)
        _same(a[ok], b[ok])


def test_a_batch_of_one_model_for_every_flight(cache):
    """Float factors (the same model and wind for every flight) with array states: each flight gets
    its row, as numpy broadcasts the floats."""
    rng = np.random.default_rng(9)
    n = 100
    plant = FlightPlant(
        PlantModel(load_aircraft(), 0.9, 1.4, 1.05, 0.97), DispersedWind(30.0, 6_000.0, 0.3), None
    )
    s, eta, alpha = _states(n, rng)
    s = PlantState(*(v[: n - 1] for v in s))  # not the diverging one
    eta, alpha = eta[: n - 1], alpha[: n - 1]
    py = _batch(plant, s, "python")
    c = SampledBatch(plant, load_terrain(), s, X_FINAL, 1.0 / DT_S, SUBSTEPS, False, 600.0, "compiled")
    assert c.compiled.rows.shape[0] == n - 1
    with np.errstate(all="ignore"):
        want, _ = py._advance(s, None, eta, alpha)
        got, _ = c._advance(s, None, eta, alpha)
    for a, b in zip(got, want, strict=True):
        _same(a, b)
