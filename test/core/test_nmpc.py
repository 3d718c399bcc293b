"""The NMPC peer (tf_core.nmpc): the core's model; it tracks, keeps the clearance and holds failures.

* the CasADi model is the core's equations called with symbols: it equals the float path to rounding
  at random states (inside and outside the thrust table), downrange and time forms;
* nominal flight: a solve from a state on the reference plans the reference (errors within the RK4
  discretisation of the plan, computed here independently), and the closed loop at 100 Hz tracks it
  with every solve successful;
* case 2 (start 1400 ft high) with a clearance margin the unconstrained NMPC violates: with the
  constraint every sample keeps the margin over the ground (the test prints by how much);
* a failed solve (iteration cap) and a late one (time budget) are held and counted, and the held
  command is the previous plan's control at that X.
"""

from __future__ import annotations

import math

import casadi
import numpy as np
import pytest

from tf_core.dynamics import downrange_rates, time_rates
from tf_core.errors import InputError
from tf_core.nmpc import H_SCALE, NmpcController, NmpcParameters, NmpcProblem
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled
from tf_core.units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS


def test_symbolic_model_is_the_core_model(aircraft):
    x = casadi.SX.sym("x", 4)
    u = casadi.SX.sym("u", 2)
    down = casadi.Function(
        "d", [x, u], [casadi.vertcat(*downrange_rates(aircraft, *casadi.vertsplit(x), u[0], u[1]))]
    )
    timef = casadi.Function(
        "t", [x, u], [casadi.vertcat(*time_rates(aircraft, *casadi.vertsplit(x), u[0], u[1]))]
    )
    rng = np.random.default_rng(15)
    worst = 0.0
    outside = 0
    for _ in range(400):
        # Altitude -2,000 to 85,000 ft and Mach 0-2.1: inside and outside the thrust table.
        X, h, V = rng.uniform(0, 1.7), rng.uniform(-0.05, 2.2), rng.uniform(0.05, 2.1)
        g, e, a = rng.uniform(-1.2, 1.2), rng.uniform(0, 1), rng.uniform(-0.17, 0.35)
        outside += bool(aircraft.state_terms(h, V).thrust_clamped)
        for f, num in ((down, downrange_rates), (timef, time_rates)):
            want = np.array(num(aircraft, X, h, V, g, e, a))
            got = np.array(f([X, h, V, g], [e, a])).ravel()
            worst = max(worst, float(np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want)))))
    assert outside > 50  # the clamped edges were exercised too
    assert worst < 1e-13


def test_parameters_are_validated():
    with pytest.raises(InputError, match=r"nmpc horizon_steps = 0: allowed range \[1, 500\]"):
        NmpcParameters(horizon_steps=0)
    with pytest.raises(InputError, match=r"nmpc solver = 'cplex': allowed one of sqp, ipopt"):
        NmpcParameters(solver="cplex")
    with pytest.raises(InputError, match=r"nmpc step = -0.01: allowed range \(0, 0.1\]"):
        NmpcParameters(step=-0.01)


def _rk4_reference_errors(aircraft, reference, params):
    """RK4 over the plan's intervals with the reference's midpoint controls, against the reference.

    The NMPC's model is this discretisation, so on the reference its best plan can differ from the
    reference by about this much (and no more than the tolerance beyond it).
    """
    r0 = reference.at(0.0)
    h, V, g = r0.h, r0.V, r0.gamma
    errs = []
    for k in range(params.horizon_steps):
        X = k * params.step
        um = reference.at(X + 0.5 * params.step)
        sub = params.step / params.substeps
        for j in range(params.substeps):
            Xs = X + j * sub

            def f(Xa, s, um=um):
                return downrange_rates(aircraft, Xa, s[0], s[1], s[2], um.eta, um.alpha)

            s = (h, V, g)
            k1 = f(Xs, s)
            k2 = f(Xs + sub / 2, [s[i] + sub / 2 * k1[i] for i in range(3)])
            k3 = f(Xs + sub / 2, [s[i] + sub / 2 * k2[i] for i in range(3)])
            k4 = f(Xs + sub, [s[i] + sub * k3[i] for i in range(3)])
            h, V, g = (s[i] + sub / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(3))
        r = reference.at(X + params.step)
        errs.append((abs(h - r.h) * LENGTH_SCALE_FT, abs(V - r.V) * SPEED_OF_SOUND_FTPS, abs(g - r.gamma)))
    return np.max(np.array(errs), axis=0)


@pytest.mark.parametrize("solver", ["sqp", "ipopt"])
def test_nominal_solve_plans_the_reference(aircraft, terrain, reference_table, solver):
    params = NmpcParameters(solver=solver)
    problem = NmpcProblem(aircraft, params, terrain)
    r = reference_table.at(0.0)
    sol = problem.solve((0.0, r.h, r.V, r.gamma), reference_table)
    assert sol.success, sol.status
    disc = _rk4_reference_errors(aircraft, reference_table, params)
    ref_nodes = np.array([reference_table.at(x)[:3] for x in sol.plan.X])
    dh = np.abs(sol.plan.states[:, 0] - ref_nodes[:, 0]).max() * LENGTH_SCALE_FT
    dv = np.abs(sol.plan.states[:, 1] - ref_nodes[:, 1]).max() * SPEED_OF_SOUND_FTPS
    print(f"{solver}: plan vs reference dh {dh:.2e} ft, dv {dv:.2e} ft/s; RK4 of u* alone {disc}")
    # The plan departs from the reference by no more than flying u* through the same RK4 does,
    # plus what the solver tolerance allows (1e-6 on a cost of order q_h dh^2 ~ 1e-6 ft scale).
    assert dh <= disc[0] + 0.01
    assert dv <= disc[1] + 0.01
    assert abs(sol.eta - r.eta) < 0.01 and abs(sol.alpha - r.alpha) < math.radians(0.1)


def _fly(aircraft, terrain, reference, scenario, params, max_time_s, **kw):
    sc = load_scenario(scenario)
    ctl = NmpcController(NmpcProblem(aircraft, params, terrain), reference, **kw)
    log = simulate_sampled(
        sc.plant(aircraft),
        ctl,
        terrain,
        sc.initial_state(reference),
        rate_hz=100.0,
        substeps=10,
        max_time_s=max_time_s,
    )
    return ctl, log, log.arrays()


def test_nominal_flight_tracks_the_reference(aircraft, terrain, reference_table):
    ctl, log, a = _fly(aircraft, terrain, reference_table, "nominal", NmpcParameters(), 8.0)
    r = reference_table.at(a["X"])
    dh = np.abs(a["h"] - r.h).max() * LENGTH_SCALE_FT
    dv = np.abs(a["V"] - r.V).max() * SPEED_OF_SOUND_FTPS
    dg = math.degrees(np.abs(a["gamma"] - r.gamma).max())
    stats = ctl.statistics()
    print(f"nominal 8 s: max |dh| {dh:.3f} ft, |dv| {dv:.3f} ft/s, |dgamma| {dg:.4f} deg; {stats}")
    assert stats["failures"] == 0 and stats["held"] == 0 and stats["solves"] == len(a["X"])
    # Bounds of the plan's own discretisation: flying u* (held per 386 ft interval) through its RK4
    # departs 0.4 ft, 0.02 ft/s from the reference (test above); the closed loop stays within that.
    assert dh < 0.5 and dv < 0.5 and dg < 0.05


def test_case2_clearance_constraint_keeps_the_margin(aircraft, terrain, reference_table):
    # A margin that the unconstrained NMPC violates on case 2 (its lowest point is ~184 ft above the
    # ground), so the constraint has work to do.
    margin = 195.0
    free = NmpcParameters(clearance=False, clearance_margin_ft=margin)
    held = NmpcParameters(clearance=True, clearance_margin_ft=margin)
    clearances = {}
    for name, params in (("free", free), ("constrained", held)):
        ctl, log, a = _fly(aircraft, terrain, reference_table, "case2", params, 10.0)
        cl = a["h"] * LENGTH_SCALE_FT - terrain.ground_ft(a["X"] * LENGTH_SCALE_FT)
        clearances[name] = float(cl.min())
        assert ctl.statistics()["failures"] == 0
        print(
            f"case 2, {name}: min clearance over the ground {cl.min():.2f} ft "
            f"at x = {a['X'][cl.argmin()] * LENGTH_SCALE_FT:.0f} ft; {ctl.statistics()}"
        )
    assert clearances["free"] < margin - 5.0  # the margin binds
    shortfall = margin - clearances["constrained"]
    print(f"constrained: shortfall below the {margin} ft margin {max(shortfall, 0.0):.3f} ft")
    assert clearances["constrained"] >= margin, (
        f"the constrained NMPC went {shortfall:.3f} ft below the {margin} ft margin: the plan holds the "
        "floor at its nodes and midpoints, and the flown path departs from the plan by more than the "
        "back-off"
    )


def test_failed_and_late_solves_are_held_and_counted(aircraft, terrain, reference_table):
    good = NmpcProblem(aircraft, NmpcParameters(), terrain)
    capped = NmpcProblem(aircraft, NmpcParameters(max_iterations=1), terrain)
    ctl = NmpcController(good, reference_table)
    r = reference_table.at(0.0)
    state = (0.0, r.h + 600.0 / LENGTH_SCALE_FT, r.V, r.gamma + math.radians(10.0))  # case 1's start
    first = ctl.solve(*state)
    assert first.converged and not first.held
    plan = ctl.plan
    # One iteration cannot solve case 1's transient from the state 0.003 further on: a real failure.
    X1 = 0.003
    ctl.problem = capped
    res = ctl.solve(X1, state[1] - 0.00005, state[2], state[3])
    assert res.held and not res.converged and not res.late
    assert ctl.failures == 1 and ctl.held == 1 and ctl.solves == 2
    k = int(X1 / good.params.step)
    assert (res.eta, res.alpha) == (float(plan.controls[k, 0]), float(plan.controls[k, 1]))
    assert ctl.plan is plan  # a failed solve is never a warm start nor a plan to hold
    # With no plan at all the held command is the reference control.
    fresh = NmpcController(capped, reference_table)
    res = fresh.solve(*state)
    assert res.held and (res.eta, res.alpha) == (r.eta, r.alpha)
    # A solve over its time budget is late: held and counted even though it succeeded.
    late = NmpcController(good, reference_table, time_budget_s=1e-9)
    res = late.solve(*state)
    assert res.held and res.late and late.late == 1 and late.failures == 0 and late.held == 1
    with pytest.raises(InputError, match="time_budget_s"):
        NmpcController(good, reference_table, time_budget_s=0.0)


def test_clearance_floor_is_the_highest_ground_near_each_node(aircraft, terrain):
    params = NmpcParameters(clearance=True, clearance_margin_ft=150.0)
    problem = NmpcProblem(aircraft, params, terrain)
    X0 = 10_000.0 / LENGTH_SCALE_FT
    floor_kft = problem.floor(X0)
    assert len(floor_kft) == 2 * params.horizon_steps  # interval midpoints and nodes
    for j, f in enumerate(floor_kft, start=1):
        xc = X0 + 0.5 * j * params.step
        x = np.linspace(xc - 0.25 * params.step, xc + 0.25 * params.step, 101) * LENGTH_SCALE_FT
        highest = float(np.max(terrain.ground_ft(x)))
        assert 1000.0 * f - 150.0 - params.clearance_backoff_ft == pytest.approx(highest, abs=2.0)  # 5 vs 101
    assert H_SCALE * 1000.0 == pytest.approx(1000.0 / LENGTH_SCALE_FT * 1000.0)
    with pytest.raises(InputError, match="needs a terrain"):
        NmpcProblem(aircraft, params, None)


def test_jit_without_a_compiler_falls_back_once_to_the_same_problem(
    aircraft, terrain, reference_table, monkeypatch
):
    import tf_core.nmpc as nmpc_module

    # No compiler on this "machine": the JIT problem is built interpreted, says why once, solves the same.
    monkeypatch.setattr(nmpc_module.shutil, "which", lambda name: None)
    monkeypatch.setattr(nmpc_module, "_JIT_REPORTED", False)
    with pytest.warns(UserWarning, match="nmpc jit: no C compiler") as record:
        jit = NmpcProblem(aircraft, NmpcParameters(jit=True), terrain)
        again = NmpcProblem(aircraft, NmpcParameters(jit=True), terrain)
    assert len([w for w in record if "nmpc jit" in str(w.message)]) == 1  # reported once per process
    assert not jit.jit_active and not again.jit_active and "no C compiler" in nmpc_module.JIT_FALLBACK
    plain = NmpcProblem(aircraft, NmpcParameters(), terrain)
    r = reference_table.at(0.0)
    state = (0.0, r.h + 600.0 / LENGTH_SCALE_FT, r.V, r.gamma + math.radians(10.0))
    a, b = jit.solve(state, reference_table), plain.solve(state, reference_table)
    assert a.success and b.success and (a.eta, a.alpha, a.iterations) == (b.eta, b.alpha, b.iterations)
    with pytest.raises(InputError, match=r"nmpc jit = 1: allowed true or false"):
        NmpcParameters(jit=1)
