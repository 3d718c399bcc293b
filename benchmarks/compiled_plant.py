"""The plant's RK4 step compiled from the core's own equations by CasADi, against the core's paths.

    python benchmarks/compiled_plant.py [--flights 500] [--repeats 200]

The question (issues 13 and 16): would the plant (40 model evaluations per flight and control period,
in a batch as in the sim node's lock-step step, ``profile_lockstep.py``) be cheaper compiled? CasADi
is already how the NMPC peer compiles the same equations (:mod:`tf_core.symbolic`:
:func:`tf_core.dynamics.time_rates` called with SX symbols), so this builds
:meth:`tf_core.simulation.Plant._rk4` that way, checks whether it gives the Python and numpy steps'
numbers to the bit, compiles it with the system C compiler (CasADi's JIT, ``-O2``) and times, in one run:

* one flight, one control period (what the sim node runs per command): the Python steps
  (``Plant.advance``) against :class:`tf_core.compiled_plant.CompiledPlant` (the same step generated
  as C, called through ctypes: what the sim node flies with ``model_code`` auto or compiled);
* one flight, one sub-step: the Python step against the CasADi function called from Python,
  interpreted and compiled, and a function of the same three arguments that only returns the first
  (what CasADi's call alone costs);
* ``--flights`` flights: the numpy step (what a campaign's batch runs) against the CasADi function
  mapped over the flights, interpreted and compiled.

Not a test: nothing is asserted; the agreement is printed.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time

import numpy as np

from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.held_ops import HeldOps
from tf_core.reference import ReferenceGenerator
from tf_core.simulation import Plant, PlantState
from tf_core.units import TIME_SCALE_S


def per_call(fn, repeats: int) -> float:
    """Seconds per call of ``fn()``, the best of three timings of ``repeats`` calls."""
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        best = min(best, (time.perf_counter() - t0) / repeats)
    return best


def main() -> None:
    import casadi

    ap = argparse.ArgumentParser()
    ap.add_argument("--flights", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    aircraft = load_aircraft()
    reference = ReferenceGenerator(aircraft, load_terrain(), load_reference_problem()).generate()
    plant = Plant(aircraft)
    dtau = 0.01 / 10 / TIME_SCALE_S  # one of the ten sub-steps of a 100 Hz period
    x_ref = float(reference.X[len(reference.X) // 3])
    r = reference.at(x_ref)
    state = PlantState(x_ref, r.h, r.V, r.gamma, 0.0)
    eta, alpha = float(r.eta), float(r.alpha)

    from tf_core.compiled_plant import CompiledPlant

    fast = CompiledPlant(plant, 10)
    print(
        f"CompiledPlant: {'loaded' if fast.build_info.cached else 'built'} in {fast.build_info.seconds:.2f} s"
    )
    period = (state, 0.01, eta, alpha, 10)
    same = tuple(fast.advance(*period)) == tuple(plant.advance(*period))
    t_py = per_call(lambda: plant.advance(*period), args.repeats)
    t_c = per_call(lambda: fast.advance(*period), args.repeats)
    print(
        f"one flight, one control period (10 RK4 sub-steps): Python {t_py * 1e6:.1f} us, "
        f"CompiledPlant {t_c * 1e6:.1f} us ({t_py / t_c:.1f}x); the Python steps' bits {same}"
    )

    x, u, dt = casadi.SX.sym("x", 4), casadi.SX.sym("u", 2), casadi.SX.sym("dt")
    s = plant._rk4(PlantState(x[0], x[1], x[2], x[3], 0.0), dt, u[0], u[1])
    out = [casadi.vertcat(s.X, s.h, s.V, s.gamma)]
    interpreted = casadi.Function("rk4", [x, u, dt], out)
    tmp = tempfile.mkdtemp(prefix="tf-plant-jit-")
    t0 = time.perf_counter()
    jit_opts = {"compiler": shutil.which("gcc") or "cc", "flags": ["-O2"], "directory": tmp + "/"}
    compiled = casadi.Function(
        "rk4", [x, u, dt], out, {"jit": True, "compiler": "shell", "jit_options": jit_opts}
    )
    build_s = time.perf_counter() - t0
    size = interpreted.n_instructions()
    print(f"RK4 step of the plant: {size} CasADi instructions; compiled in {build_s:.1f} s")

    want = np.array(plant._rk4(state, dtau, eta, alpha)[:4])
    xs = np.array(state[:4])
    for name, f in (("interpreted", interpreted), ("compiled", compiled)):
        got = np.array(f(xs, [eta, alpha], dtau)).ravel()
        print(f"  one flight, {name}: the Python step's bits {np.array_equal(got, want)}")

    t_py = per_call(lambda: plant._rk4(state, dtau, eta, alpha), args.repeats)
    print(f"one flight, one RK4 step: Python {t_py * 1e6:.1f} us", end="")
    for name, f in (("interpreted", interpreted), ("compiled", compiled)):
        t = per_call(lambda f=f: f(xs, [eta, alpha], dtau), args.repeats)
        print(f"; CasADi {name} {t * 1e6:.1f} us", end="")
    echo = casadi.Function("echo", [x, u, dt], [x])  # the call with these arguments, no work
    t = per_call(lambda: echo(xs, [eta, alpha], dtau), args.repeats)
    print(f"; a CasADi function that only returns x {t * 1e6:.1f} us")

    n = args.flights
    rng = np.random.default_rng(1)
    X = np.full(n, x_ref)
    h = r.h * (1.0 + 0.05 * rng.standard_normal(n))
    V = r.V * (1.0 + 0.02 * rng.standard_normal(n))
    g = r.gamma + 0.01 * rng.standard_normal(n)
    e, a = np.full(n, eta), np.full(n, alpha)
    batch = PlantState(X, h, V, g, 0.0)
    # as a batch's plant calls it: the held command's trigonometry once per period (tf_core.held_ops)
    t_np = per_call(lambda: plant._rk4(batch, dtau, e, a, HeldOps(a)), max(1, args.repeats // 10))
    print(f"{n} flights, one RK4 step, per flight: numpy {t_np / n * 1e9:.0f} ns", end="")
    xs_n, us_n = np.vstack([X, h, V, g]), np.vstack([e, a])
    want_n = np.vstack(plant._rk4(batch, dtau, e, a, HeldOps(a))[:4])
    same = []
    for name, f in (("interpreted", interpreted), ("compiled", compiled)):
        mapped = f.map(n)
        t = per_call(lambda m=mapped: m(xs_n, us_n, dtau), max(1, args.repeats // 10))
        print(f"; CasADi {name}, mapped {t / n * 1e9:.0f} ns", end="")
        same.append(f"{name} {np.array_equal(np.array(mapped(xs_n, us_n, dtau)), want_n)}")
    print(f"\n  {n} flights, the numpy step's bits: {', '.join(same)}")
    del compiled, mapped, f  # CasADi removes its own files when the compiled function goes
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
