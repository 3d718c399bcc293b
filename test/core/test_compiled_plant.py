"""The compiled plant and fly-up prediction give the Python steps' bits (tf_core.compiled_plant; issue 16).

The claim is exact equality, not closeness: the generated C performs the Python step's operations in
its order, so every test here compares with ``==`` on the floats. Checked on random states across and
beyond the envelope (thrust table edges, both clamps), with model error and both wind kinds, at the
landing on x_f, on the paths that end a diverging flight (an ArithmeticError or a non-finite state),
and over whole flights (every sample of the log); and the fly-up monitor's recovery compiled gives
the nodes of its float fast path, so a protected flight decides alike in every period.
"""

from __future__ import annotations

import math
import os
import pathlib
import tempfile

import numpy as np
import pytest

from tf_core import compiled_plant as cp
from tf_core.aircraft import ThrustTable
from tf_core.campaign.wind import DispersedWind
from tf_core.protection import FlyUpMonitor, FlyUpParameters
from tf_core.scenarios import load_scenario
from tf_core.simulation import ControllerCore, Plant, PlantState, simulate_sampled
from tf_core.stepper import Actuators, FlightPlant, PlantModel
from tf_core.tf_law import LawParameters, TerrainFollowingLaw
from tf_core.units import LENGTH_SCALE_FT, TIME_SCALE_S
from tf_core.wind import SinusoidalVerticalWind

SUBSTEPS = 10
DT_S = 0.01


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("plant-cache")


def _plants(aircraft):
    turbulent = DispersedWind(
        40.0,
        3_000.0,
        0.4,
        (np.array([3.0, 1.5]), np.array([2.0e-3, 5.0e-3])),
        np.array([0.1, 2.0]),
    )
    return {
        "nominal": Plant(aircraft),
        "model error": Plant(aircraft.with_model_error(0.7, 2.0)),
        "wind": Plant(aircraft, SinusoidalVerticalWind(60.0)),
        "campaign wind": Plant(aircraft, turbulent),
        "thrust and weight factors": FlightPlant(PlantModel(aircraft, 0.9, 1.3, 0.85, 1.1), None, None),
    }


KINDS = ("nominal", "model error", "wind", "campaign wind", "thrust and weight factors")


def _random_states(reference, n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = float(rng.uniform(reference.X[0], reference.X[-1]))
        r = reference.at(x)
        # wide: below sea level and above the table's top, Mach 0.05 to past its last row
        h = r.h * (1.0 + 0.6 * rng.standard_normal())
        v = max(0.05, r.V * (1.0 + 0.4 * rng.standard_normal()))
        yield (
            PlantState(x, h, v, r.gamma + 0.3 * rng.standard_normal(), float(rng.uniform(0.0, 100.0))),
            float(rng.uniform(0.0, 1.0)),
            float(rng.uniform(-0.2, 0.4)),
        )


def test_the_cells_form_of_the_thrust_table_gives_the_scalar_lookups_bits():
    import casadi

    table = ThrustTable(symbolic_form="cells")
    m, y = casadi.SX.sym("m"), casadi.SX.sym("y")
    sample = table(m, y)
    f = casadi.Function("thrust", [m, y], [sample.thrust_lbf, sample.clamped])
    rng = np.random.default_rng(7)
    points = [
        (float(a), float(b))
        for a, b in zip(rng.uniform(-0.3, 2.1, 400), rng.uniform(-5e3, 8e4, 400), strict=True)
    ]
    points += [(mm, yy) for mm in table.mach for yy in table.altitude_ft]  # on the grid: cell edges
    clamped_seen = 0
    for mach, alt in points:
        want = table(mach, alt)
        got, clamped = (float(v) for v in f(mach, alt))
        assert got == want.thrust_lbf, (mach, alt)
        assert bool(clamped) == want.clamped, (mach, alt)
        clamped_seen += want.clamped
    assert 50 < clamped_seen < len(points) - 50  # both sides of the clamp were exercised
    with pytest.raises(Exception, match="symbolic_form"):
        ThrustTable(symbolic_form="spline")
    assert table == ThrustTable()  # the same table: the form is how it is traced, not its data


@pytest.mark.parametrize("kind", KINDS)
def test_steps_and_periods_are_the_python_plants_bits(kind, aircraft, reference_table, cache):
    plant = _plants(aircraft)[kind]
    fast = cp.CompiledPlant(cp.base_plant(plant), SUBSTEPS, cache)
    plant = cp.base_plant(plant)  # a FlightPlant without actuators advances this one
    dtau = DT_S / TIME_SCALE_S / SUBSTEPS
    landings = 0
    for s, eta, alpha in _random_states(reference_table, 400, seed=KINDS.index(kind)):
        assert tuple(fast.step(s, dtau, eta, alpha)) == tuple(plant._rk4(s, dtau, eta, alpha))
        want = plant.advance(s, DT_S, eta, alpha, SUBSTEPS)
        assert tuple(fast.advance(s, DT_S, eta, alpha, SUBSTEPS)) == tuple(want)
        # x_f inside the period: the landing sub-step of simulation.land_on, from the same state
        x_stop = s.X + 0.37 * (want.X - s.X)
        landed = plant.advance(s, DT_S, eta, alpha, SUBSTEPS, x_stop)
        assert tuple(fast.advance(s, DT_S, eta, alpha, SUBSTEPS, x_stop)) == tuple(landed)
        landings += landed.X == x_stop
    assert landings > 300  # the landing ended on x_f itself, not merely near it
    # another sub-step count than the library's: the Python steps
    assert tuple(fast.advance(s, DT_S, eta, alpha, 3)) == tuple(plant.advance(s, DT_S, eta, alpha, 3))


def test_a_diverging_period_ends_as_the_python_plant_does(aircraft, cache):
    plant = Plant(aircraft)
    fast = cp.CompiledPlant(plant, SUBSTEPS, cache)
    # V = 0: the Python step divides by zero; the C step makes a non-finite state, recomputed in Python
    with pytest.raises(ZeroDivisionError):
        plant.advance(PlantState(1.0, 0.05, 0.0, 0.0, 0.0), DT_S, 0.5, 0.05, SUBSTEPS)
    with pytest.raises(ZeroDivisionError):
        fast.advance(PlantState(1.0, 0.05, 0.0, 0.0, 0.0), DT_S, 0.5, 0.05, SUBSTEPS)
    # far below sea level the density overflows: math.exp raises where C returns inf
    deep = PlantState(1.0, -2.0e7 / LENGTH_SCALE_FT, 0.9, 0.0, 0.0)
    with pytest.raises(OverflowError):
        plant.advance(deep, DT_S, 0.5, 0.05, SUBSTEPS)
    with pytest.raises(OverflowError):
        fast.advance(deep, DT_S, 0.5, 0.05, SUBSTEPS)
    # a state already not finite stays so, as in Python
    nan = PlantState(1.0, math.nan, 0.9, 0.0, 0.0)
    got, want = fast.advance(nan, DT_S, 0.5, 0.05, SUBSTEPS), plant.advance(nan, DT_S, 0.5, 0.05, SUBSTEPS)
    assert [math.isnan(v) for v in got] == [math.isnan(v) for v in want]


@pytest.mark.parametrize("name", ["case1", "wind600"])
def test_whole_flights_are_the_same_in_every_sample(name, aircraft, terrain, reference_table, cache):
    sc = load_scenario(name)
    law = TerrainFollowingLaw(aircraft, LawParameters())
    logs = []
    for plant in (sc.plant(aircraft), cp.CompiledPlant(sc.plant(aircraft), SUBSTEPS, cache)):
        logs.append(
            simulate_sampled(
                plant, ControllerCore(law, reference_table), terrain, sc.initial_state(reference_table)
            )
        )
    py, fast = logs
    assert py.ended == fast.ended == "x_final"
    for field in ("X", "t_s", "h", "V", "gamma", "eta", "alpha"):
        assert getattr(fast, field) == getattr(py, field), field
    assert py.X[-1] == reference_table.x_final  # landed on x_f, in both


def test_the_library_is_built_once_then_loaded(aircraft, tmp_path):
    first = cp.CompiledPlant(Plant(aircraft), 4, tmp_path)
    again = cp.CompiledPlant(Plant(aircraft), 4, tmp_path)
    other = cp.CompiledPlant(Plant(aircraft.with_model_error(0.9, 1.1)), 4, tmp_path)
    assert not first.build_info.cached and again.build_info.cached
    assert again.build_info.library == first.build_info.library != other.build_info.library
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        {first.build_info.library.rsplit("/", 1)[1], other.build_info.library.rsplit("/", 1)[1]}
    )  # no build directory left behind


def test_select_reports_what_runs(aircraft, monkeypatch, tmp_path):
    plant = Plant(aircraft)
    same, report = cp.select(plant, SUBSTEPS, "python")
    assert same is plant and report == "python"
    fast, report = cp.select(plant, SUBSTEPS, "auto", tmp_path)
    assert isinstance(fast, cp.CompiledPlant) and report.startswith("compiled (built in")
    # a plant kind not covered: auto flies the Python steps and says why; compiled refuses
    lagged = FlightPlant(PlantModel(aircraft), None, Actuators(engine_tau_s=0.5))
    same, report = cp.select(lagged, SUBSTEPS, "auto", tmp_path)
    assert same is lagged
    assert (
        report
        == "python (not compiled: a plant with actuator dynamics (inner loop, engine lag) is not covered)"
    )
    with pytest.raises(cp.PlantCompileError, match="actuator"):
        cp.select(lagged, SUBSTEPS, "compiled", tmp_path)
    # a FlightPlant without actuators: a copy whose own plant is compiled, the original untouched
    plain = FlightPlant(PlantModel(aircraft), None, None)
    copy, report = cp.select(plain, SUBSTEPS, "compiled", tmp_path)
    assert isinstance(copy._plant, cp.CompiledPlant) and not isinstance(plain._plant, cp.CompiledPlant)
    # no compiler: the reason, named
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    other = Plant(aircraft.with_model_error(0.8, 1.2))
    same, report = cp.select(other, SUBSTEPS, "auto", tmp_path)
    assert (
        same is other
        and report == f"python (not compiled: the C compiler CC = '{tmp_path}/no-such-cc' was not found)"
    )
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(cp.PlantCompileError, match=r"no C compiler found \(set CC, or install gcc\)"):
        cp.select(other, SUBSTEPS, "compiled", tmp_path)
    with pytest.raises(ValueError, match="allowed auto, compiled, python"):
        cp.select(plant, SUBSTEPS, "fast")


def test_a_batchs_plant_is_not_covered(aircraft):
    model = PlantModel(aircraft, np.array([0.9, 1.1]), np.array([1.0, 1.2]), np.array([0.9, 1.0]))
    with pytest.raises(cp.PlantCompileError, match="arrays of per-flight factors"):
        cp.base_plant(FlightPlant(model, None, None))
    wind = DispersedWind(np.array([10.0, 20.0]), np.array([3e3, 4e3]), np.array([0.0, 1.0]))
    with pytest.raises(cp.PlantCompileError, match="arrays of per-flight values"):
        cp.base_plant(Plant(aircraft, wind))


RECOVERY_CONFIGS = [
    ({}, None),
    ({"alpha_lag_s": 0.23, "engine_lag_s": 1.0}, None),
    ({}, SinusoidalVerticalWind(60.0, 3500.0)),
]


@pytest.mark.parametrize(("kw", "wind"), RECOVERY_CONFIGS)
def test_the_compiled_recovery_is_the_float_paths_nodes(kw, wind, aircraft, terrain, reference_table, cache):
    mon = FlyUpMonitor(aircraft, terrain, FlyUpParameters(**kw), wind=wind)
    assert cp.select_recovery(mon, "compiled", cache).startswith("compiled (")
    ended_early = 0
    for s, eta, alpha in _random_states(reference_table, 150, seed=11):
        args = (s.X, s.h, s.V, s.gamma, eta, alpha)
        for steps in (mon._steps, mon._release_steps):  # the reaction delay's hold, the hand-back's
            want = mon._path_floats(*args, steps)
            assert mon.compiled.path(*args, steps) == want
            ended_early += len(want[0]) < len(steps) + 1
    assert ended_early > 0 or wind is not None  # calm air: the early end was taken


def _outcome(path, *args):
    """The nodes as text (a NaN equals a NaN), or the exception's type."""
    try:
        return repr(path(*args))
    except (ArithmeticError, ValueError) as exc:
        return type(exc)


def test_a_recovery_that_leaves_the_floats_is_the_python_paths_own(aircraft, terrain, cache):
    """A path whose node is not finite is handed to the Python steps, which decide what it does
    (here: the same nodes, or the same exception); nothing of the C path's half-way nodes is kept."""
    mon = FlyUpMonitor(aircraft, terrain)
    assert cp.select_recovery(mon, "compiled", cache).startswith("compiled (")
    extreme = [
        (0.5, 0.05, 1e-160, 0.0),
        (0.5, 0.05, 1e154, 0.1),
        (0.5, -40.0, 0.9, 1.5),
        (0.5, 0.05, 0.9, 0.0),
    ]
    for X, h, V, gamma in extreme:
        for steps in (mon._steps, mon._release_steps):
            args = (X, h, V, gamma, 1.0, 0.3, steps)
            assert _outcome(mon.compiled.path, *args) == _outcome(mon._path_floats, *args), (V, gamma)


def test_a_protected_flight_decides_alike_with_the_compiled_recovery(
    aircraft, terrain, reference_table, cache
):
    sc = load_scenario("case2")
    logs = []
    for code in ("python", "compiled"):
        mon = FlyUpMonitor(aircraft, terrain)
        cp.select_recovery(mon, code, cache)
        logs.append(
            simulate_sampled(
                sc.plant(aircraft),
                sc.controller(aircraft, reference_table),
                terrain,
                sc.initial_state(reference_table),
                100.0,
                2,
                False,
                16.0,
                protection=mon,
            )
        )
    py, fast = logs
    assert py.protection["fly_ups"] >= 1
    assert fast.protection == py.protection
    a, b = py.arrays(), fast.arrays()
    for key, column in a.items():
        assert np.array_equal(column, b[key]), key


def test_select_recovery_reports_and_refuses(aircraft, terrain, monkeypatch, tmp_path):
    mon = FlyUpMonitor(aircraft, terrain)
    assert cp.select_recovery(mon, "python") == "python" and mon.compiled is None
    monkeypatch.setenv("CC", "/nonexistent/cc")
    other = FlyUpMonitor(aircraft, terrain, FlyUpParameters(climb_gain=2.0))
    assert cp.select_recovery(other, "auto", tmp_path) == (
        "python (not compiled: the C compiler CC = '/nonexistent/cc' was not found)"
    )
    assert other.compiled is None
    with pytest.raises(cp.PlantCompileError, match="was not found"):
        cp.select_recovery(other, "compiled", tmp_path)
    with pytest.raises(ValueError, match="allowed auto, compiled, python"):
        cp.select_recovery(other, "fast")


def test_the_cache_is_private_and_an_unusable_default_falls_back_to_the_temporary_directory(
    aircraft, monkeypatch, tmp_path
):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    # the user's cache directory can not be made (a file in the way): a private one in the temporary
    # directory, made with mode 0700
    monkeypatch.delenv("TF_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    fast = cp.CompiledPlant(Plant(aircraft), 2)
    made = pathlib.Path(fast.build_info.library).parent
    assert made == tmp_path / "tmp" / f"tf_core-{os.getuid()}"
    assert made.stat().st_mode & 0o777 == 0o700
    # TF_CACHE_DIR, like a directory given explicitly, is used or refused, never replaced
    monkeypatch.setenv("TF_CACHE_DIR", str(blocker / "cache"))
    with pytest.raises(cp.PlantCompileError, match="can not be created or written, or is not private"):
        cp.CompiledPlant(Plant(aircraft), 2)
    # a directory others may write to is not trusted: what is found there would be run
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    with pytest.raises(cp.PlantCompileError, match="is not private"):
        cp.CompiledPlant(Plant(aircraft), 2, shared)


def test_a_damaged_library_in_the_cache_is_built_again(aircraft, tmp_path):
    # built, never loaded here (a library this process has mapped is never rewritten: the cache only
    # ever renames a finished build into place, which the damage below imitates)
    lib, cached = cp.build(cp.generate_source(Plant(aircraft), 3), tmp_path)
    assert not cached
    damaged = tmp_path / "damaged"
    damaged.write_bytes(b"\x7fELF but not really")
    os.replace(damaged, lib)
    with pytest.raises(cp.PlantCompileError, match="loading .*tf_plant_"):
        cp.load(lib)
    fast = cp.CompiledPlant(Plant(aircraft), 3, tmp_path)
    assert fast.build_info.library == str(lib) and not fast.build_info.cached
    s = PlantState(1.0, 0.05, 0.9, 0.01, 0.0)
    assert tuple(fast.advance(s, DT_S, 0.5, 0.05, 3)) == tuple(Plant(aircraft).advance(s, DT_S, 0.5, 0.05, 3))


def test_the_landing_on_x_f_at_every_sub_step_and_at_the_edges(aircraft, cache):
    plant = Plant(aircraft)
    fast = cp.CompiledPlant(plant, SUBSTEPS, cache)
    s = PlantState(1.0, 0.05, 0.9, 0.01, 0.0)
    nodes = [s]
    for _ in range(SUBSTEPS):
        nodes.append(plant._rk4(nodes[-1], DT_S / TIME_SCALE_S / SUBSTEPS, 0.5, 0.05))
    xs = [n.X for n in nodes]
    stops = [
        s.X,  # already there: the first sub-step lands at once
        s.X - 1e-3,  # behind the state
        math.nextafter(s.X, math.inf),  # just past the state: the first sub-step
        *xs[1:],  # exactly on each node
        *(0.5 * (a + b) for a, b in zip(xs[:-1], xs[1:], strict=True)),  # inside each sub-step
        math.nextafter(xs[-1], -math.inf),  # just before the period's end: the last sub-step
        xs[-1] + 1e-3,  # beyond the period: no landing
    ]
    for x_stop in stops:
        want = plant.advance(s, DT_S, 0.5, 0.05, SUBSTEPS, x_stop)
        assert tuple(fast.advance(s, DT_S, 0.5, 0.05, SUBSTEPS, x_stop)) == tuple(want), x_stop


def test_signed_zeros_and_a_calm_dispersed_wind(aircraft, cache):
    """CasADi's selections turn -0.0 into +0.0 and fold 0 * x to 0; every such value meets a non-zero
    term before it reaches a state, so the bits still agree."""
    calm = Plant(aircraft, DispersedWind(0.0, 3_000.0, 0.0))
    for plant in (Plant(aircraft), calm):
        fast = cp.CompiledPlant(plant, SUBSTEPS, cache)
        for s, eta, alpha in (
            (PlantState(0.0, -0.0, 0.9, -0.0, 0.0), 0.0, -0.0),
            (PlantState(-0.0, 0.0, 0.9, 0.0, -0.0), -0.0, 0.0),
            (PlantState(1.0, -0.0, 1.2, -0.0, 2.0), 1.0, -0.0),
        ):
            want = plant.advance(s, DT_S, eta, alpha, SUBSTEPS)
            assert tuple(fast.advance(s, DT_S, eta, alpha, SUBSTEPS)) == tuple(want)
