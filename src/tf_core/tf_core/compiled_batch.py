"""A batch's control period as machine code, generated from the core's own equations (issue 13).

A campaign's batch (:class:`tf_core.stepper.SampledBatch`) advances its flights by ``substeps`` RK4
steps of :func:`tf_core.dynamics.time_rates` (Eqs. 17-23, the wind of Eqs. 56-59, the model error of
Eq. 55) per control period, 40 evaluations of the model as numpy calls on arrays: about 60 % of a
batch's time, most of it numpy's cost per call at a worker's few hundred flights. Here the period of
one flight is traced once with CasADi symbols through :meth:`tf_core.simulation.Plant._rk4` (nothing
writes the equations again), CasADi generates its C, a loop over the flights is added, and the
system C compiler builds it (:func:`tf_core.compiled_plant.build`: the same flags, cache and checks).

**What each flight brings.** A flight's row holds its state, its held command, the sub-step, x_f,
its own model (the C_Lalpha and C_D0 coefficients times its Eq. 55 factors, the thrust and weight
scales of :class:`tf_core.stepper.PlantModel`), its wind's Eq. 59 constants and turbulence
components, its actuators' state and constants (:meth:`tf_core.stepper.FlightPlant._act_constants`:
the inner loop's and the engine lag's on/off flags, picked by ``if_else`` as numpy's ``where`` picks
them; the rate limits are applied to the command before the period, by the numpy code), and the
thrust table's cell it starts the period in: the corners and axis values of the numpy path's own
cell (:meth:`tf_core.aircraft.ThrustTable._lookup_array`), on which the C evaluates the same
bilinear formula. The ``"cells"`` form of the table, which finds the cell by comparisons in the C
itself, costs about 500 operations per look-up and made a compiled batch slower than numpy
(``benchmarks/compiled_plant.py``); given the cell, a look-up is a dozen.

**When numpy does it instead.** The C reports a flight whose period left its starting cell at any
RK4 stage (or started outside the table, where numpy clamps), or reached x_f (where the period's last
sub-step is shortened to land on it: :func:`tf_core.simulation.land_on`), and the batch gives those
flights, and any whose compiled state is not finite (a diverging flight then ends exactly as it does
on numpy), to the numpy period. Every other flight gets the numpy period's operations in its order:
the compiler may neither contract a multiply and an add nor replace a library call
(:data:`tf_core.compiled_plant.CFLAGS`), and the elementary functions are the C library's. Where
numpy's vectorised ``exp``/``sin``/``cos`` round otherwise than the C library, a flight differs from
its numpy batch in the last bits, as a numpy batch already may from the one flight of
:func:`tf_core.simulation.simulate_sampled` (``test/core/test_campaign.py`` bounds that);
``test/core/test_compiled_batch.py`` compares both paths bit for bit on this machine, with model
error, wind, turbulence, actuators, cell changes, landings and divergence. What is not covered
(another thrust model or wind kind; :class:`tf_core.compiled_plant.PlantCompileError` names it)
runs on numpy.
"""

from __future__ import annotations

import copy
import ctypes
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .aircraft import ThrustSample, ThrustTable
from .compiled_plant import BuildInfo, PlantCompileError, _c_source, _Entry, _load_built, _traced_source
from .parameters import MODEL_CODES
from .simulation import Plant, PlantState, advance_held
from .stepper import ActuatorState
from .units import LENGTH_SCALE_FT
from .wind import SinusoidalVerticalWind

_STATE = len(PlantState._fields)  # X, h, V, gamma, t_s
_CELL = 10  # lo_m, hi_m, lo_y, hi_y, dm, dy, a, b - a, c - a, d - c - b + a (ThrustTable._lookup_array)
_ACT = 3  # the actuators' integrated state: alpha, its rate, eta (ActuatorState's first three)


class _GivenCell:
    """The thrust table inside the trace: the numpy path's cell formula on the cell given as symbols,
    and the condition that the look-up's point lies in that cell (the numpy path's own reuse test)."""

    def __init__(self, cell) -> None:
        self.cell = cell
        self.inside = []

    def __call__(self, mach, altitude_ft) -> ThrustSample:
        import casadi

        lo_m, hi_m, lo_y, hi_y, dm, dy, a, b_a, c_a, dcba = self.cell
        self.inside.append(
            casadi.logic_and(
                casadi.logic_and(mach >= lo_m, mach < hi_m),
                casadi.logic_and(altitude_ft >= lo_y, altitude_ft < hi_y),
            )
        )
        u = (mach - lo_m) / dm
        v = (altitude_ft - lo_y) / dy
        # ThrustTable._lookup_array's formula on its cell's terms (the scalar path's order)
        return ThrustSample(a + v * b_a + u * (c_a + v * dcba), 0.0)


class _Layout:
    """Where each quantity sits in a flight's row of doubles (the C function's one input)."""

    def __init__(
        self, n_cla: int, n_cd0: int, scaled: bool, wind: bool, actuators: bool, turbulence: int
    ) -> None:
        names = [("state", _STATE), ("command", 2), ("dtau", 1), ("x_final", 1), ("cell", _CELL)]
        names += [("cla", n_cla), ("cd0", n_cd0)]
        if scaled:
            names.append(("scale", 2))
        if wind:
            names.append(("wind", 3))  # Eq. 59's w0 / v_s, wavenumber per unit X, phase rad
        if turbulence:
            # DispersedWind's components in its units: amplitudes, wavenumbers, phases
            names += [("turb_a", turbulence), ("turb_k", turbulence), ("turb_p", turbulence)]
        if actuators:
            # alpha, its rate, eta at the period's start; FlightPlant._act_constants, per flight
            names += [("act", _ACT), ("act_const", 6)]
        self.slices, at = {}, 0
        for name, size in names:
            self.slices[name] = slice(at, at + size)
            at += size
        self.width = at
        self.actuators = actuators
        self.integrated = _STATE + (_ACT if actuators else 0)
        """Doubles of a flight's integrated state: PlantState, then the actuators' alpha, rate, eta."""
        self.out_width = self.integrated + 1  # then the flag "do this period again alone"


def _structure(plant):
    """(inner Plant, model, wind kind) of a batch FlightPlant; PlantCompileError for what is not covered."""
    from .campaign.wind import DispersedWind
    from .stepper import FlightPlant, PlantModel

    if not isinstance(plant, FlightPlant):
        raise PlantCompileError(f"a batch plant of type {type(plant).__name__} is not covered")
    model = plant.model
    if not isinstance(model, PlantModel):
        raise PlantCompileError(f"a plant model of type {type(model).__name__} is not covered")
    if type(model.aircraft.thrust) is not ThrustTable:
        raise PlantCompileError("a thrust model other than the table is not covered")
    wind = plant.wind
    if wind is None or isinstance(wind, SinusoidalVerticalWind):
        kind = "fixed"
    elif isinstance(wind, DispersedWind):
        kind = "dispersed"
    else:
        raise PlantCompileError(f"a wind of type {type(wind).__name__} is not covered")
    return plant._plant, model, kind


def _traced_plant(plant, layout: _Layout, row, thrust):
    """A copy of the batch FlightPlant with every per-flight quantity taken from the symbols of
    ``row`` and the thrust table ``thrust`` in its place (the trace's stand-in); and ``part(name)``,
    the symbols of one field of the row."""
    inner, model, kind = _structure(plant)

    def part(name):
        s = layout.slices[name]
        return [row[k] for k in range(s.start, s.stop)]

    ac = copy.copy(model.aircraft)
    object.__setattr__(ac, "_cla", tuple(part("cla")))
    object.__setattr__(ac, "_cd0", tuple(part("cd0")))
    object.__setattr__(ac, "thrust", thrust)
    # The batch's Plant steps the aircraft itself when unscaled, else the PlantModel: the same here.
    if "scale" in layout.slices:
        traced_model = copy.copy(model)
        traced_model.aircraft = ac
        traced_model._scale = tuple(part("scale"))
        ac = traced_model
    wind = inner.wind
    if kind == "dispersed":
        wind = copy.copy(wind)
        wind._w0, wind._k, wind.phase_rad = part("wind")
        if wind.turbulence is not None:
            for name in ("a", "k", "p"):
                symbols = part(f"turb_{name}")
                held = np.empty(len(symbols), object)  # filled one by one: numpy would unpack an SX
                for i, v in enumerate(symbols):
                    held[i] = v
                setattr(wind, f"_t{name}", held)
    traced = copy.copy(plant)
    traced._plant = Plant(ac, wind)
    traced.wind = wind
    if layout.actuators:
        traced._act_const = tuple(part("act_const"))  # the flags as 1.0 / 0.0: if_else picks
    return traced, part


def _step(traced, layout: _Layout, s, act, dtau, eta, alpha):
    """One RK4 step of the traced FlightPlant: (PlantState, actuator triple or ())."""
    if not layout.actuators:
        return traced.rk4(s, None, dtau, eta, alpha)[0], ()
    out, a = traced.rk4(s, ActuatorState(*act, eta, alpha), dtau, eta, alpha)
    return out, (a.alpha, a.alpha_rate, a.eta)


def generate_source(plant, substeps: int) -> tuple[str, _Layout]:
    """C source of the batch FlightPlant ``plant``'s two functions (rows: :class:`_Layout`).

    * ``tf_batch_period(n, rows, out)``: ``rows`` n x width doubles (row-major), ``out`` n x
      out_width: each flight's integrated state (PlantState's 5, then with actuators their alpha,
      rate and eta) after ``substeps`` RK4 steps of its held command on the thrust cell its row
      gives, then 1.0 where that will not do (its point left the cell at some stage, or X reached
      x_final), else 0.0;
    * ``tf_batch_step(row, state, dtau)``: one RK4 step of the flight of ``row`` from its integrated
      ``state`` by ``dtau``, the thrust table in its ``"cells"`` form (the cell found by comparisons,
      the float path's bits): for the periods the first function leaves.
    """
    import casadi

    _, model, kind = _structure(plant)
    ac = model.aircraft
    turbulence = 0 if kind != "dispersed" or plant.wind.turbulence is None else plant.wind._ta.shape[-1]
    layout = _Layout(
        len(ac._cla),
        len(ac._cd0),
        model._scale is not None,
        kind == "dispersed",
        plant.actuators is not None,
        turbulence,
    )
    row = casadi.SX.sym("row", layout.width)
    table = _GivenCell(None)
    traced, part = _traced_plant(plant, layout, row, table)
    table.cell = part("cell")
    eta, alpha = part("command")
    (dtau,) = part("dtau")
    (x_final,) = part("x_final")
    s = PlantState(*part("state"))
    act = tuple(part("act")) if layout.actuators else ()
    reached = casadi.SX(0.0)
    for _ in range(substeps):
        s, act = _step(traced, layout, s, act, dtau, eta, alpha)
        reached = casadi.logic_or(reached, s.X >= x_final)
    inside = table.inside[0]
    for c in table.inside[1:]:
        inside = casadi.logic_and(inside, c)
    redo = casadi.logic_or(reached, casadi.logic_not(inside))
    period = casadi.Function("tf_batch_one", [row], [casadi.vertcat(*s, *act, redo)], {"cse": True})
    cells, _ = _traced_plant(plant, layout, row, replace(ac.thrust, symbolic_form="cells"))
    x, d = casadi.SX.sym("x", layout.integrated), casadi.SX.sym("dtau")
    one, one_act = _step(
        cells,
        layout,
        PlantState(*(x[k] for k in range(_STATE))),
        [x[k] for k in range(_STATE, layout.integrated)],
        d,
        eta,
        alpha,
    )
    step = casadi.Function("tf_batch_step", [row, x, d], [casadi.vertcat(*one, *one_act)], {"cse": True})
    source = _c_source("tf_batch", period, step)
    # The loop over the flights: no equation, the generated function called on each row.
    source += f"""
int tf_batch_period(casadi_int n, const casadi_real* rows, casadi_real* out) {{
  const casadi_real* arg[{max(period.sz_arg(), 1)}];
  casadi_real* res[{max(period.sz_res(), 1)}];
  casadi_int iw[{max(period.sz_iw(), 1)}];
  casadi_real w[{max(period.sz_w(), 1)}];
  casadi_int i;
  for (i = 0; i < n; ++i) {{
    arg[0] = rows + i * {layout.width};
    res[0] = out + i * {layout.out_width};
    if (tf_batch_one(arg, res, iw, w, 0)) return 1;
  }}
  return 0;
}}
"""
    return source, layout


class CompiledBatch:
    """A batch's periods in C (module docstring): one row of doubles per active flight.

    Parameters
    ----------
    plant : FlightPlant
        The batch's plant (arrays of per-flight factors and wind; no actuators, no turbulence).
    substeps : int
        RK4 sub-steps per period.
    dt_s : float
        The control period, s.
    x_final : float
        End of the flight, dimensionless X.
    directory : Path, optional
        Library cache (:func:`tf_core.compiled_plant.cache_dir` by default).
    flights : int, optional
        Flights in the batch (default: the length of the model's per-flight factors; a batch whose
        factors are floats, the same for every flight, needs it).

    Raises PlantCompileError when the plant is not covered, there is no compiler or the build fails.
    """

    def __init__(
        self,
        plant,
        substeps: int,
        dt_s: float,
        x_final: float,
        directory: Path | None = None,
        flights: int | None = None,
    ) -> None:
        from .units import TIME_SCALE_S

        t0 = time.perf_counter()
        source, self.layout = _traced_source(generate_source, plant, substeps)
        lib, path, cached = _load_built(source, directory)
        self._fn = lib.tf_batch_period
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p]
        self._lib = lib  # keeps the library loaded while the function lives
        m = self.layout.integrated
        self._step = _Entry(lib, "tf_batch_step", (self.layout.width, m, 1), m)
        self.build_info = BuildInfo(str(path), cached, time.perf_counter() - t0)
        self.substeps = substeps
        self.rows = self._constant_rows(plant, dt_s / TIME_SCALE_S / substeps, x_final, flights)

    def _constant_rows(self, plant, dtau: float, x_final: float, flights: int | None) -> np.ndarray:
        """The rows' columns that hold over a flight: sub-step, x_f, model, wind, actuators."""
        _, model, kind = _structure(plant)
        ac = model.aircraft
        n = flights if flights is not None else max(np.size(f) for f in model.factors)
        sl = self.layout.slices
        rows = np.zeros((n, self.layout.width))
        rows[:, sl["dtau"]] = dtau
        rows[:, sl["x_final"]] = x_final
        for name, coeffs in (("cla", ac._cla), ("cd0", ac._cd0)):
            rows[:, sl[name]] = np.column_stack([np.broadcast_to(c, (n,)) for c in coeffs])
        if "scale" in sl:
            rows[:, sl["scale"]] = np.column_stack([np.broadcast_to(c, (n,)) for c in model._scale])
        if kind == "dispersed":
            w = plant.wind
            rows[:, sl["wind"]] = np.column_stack(
                [np.broadcast_to(np.asarray(v, float), (n,)) for v in (w._w0, w._k, w.phase_rad)]
            )
        if "turb_a" in sl:
            w = plant.wind
            for name, v in (("turb_a", w._ta), ("turb_k", w._tk), ("turb_p", w._tp)):
                rows[:, sl[name]] = np.broadcast_to(v, (n, v.shape[-1]))
        if self.layout.actuators:
            rows[:, sl["act_const"]] = np.column_stack(
                [np.broadcast_to(np.asarray(v, float), (n,)) for v in plant._act_constants()]
            )
        return rows

    def take(self, keep) -> CompiledBatch:
        """The same code for the flights ``keep`` selects (a mask or indices of the active ones)."""
        out = copy.copy(self)
        out.rows = self.rows[keep]
        return out

    def period(self, plant, s: PlantState, act, eta: np.ndarray, alpha: np.ndarray):
        """Every flight's state (and actuator state, else None) after one period of the applied
        command (rate limits done), and the mask of the flights numpy must redo instead (not finite).
        A flight whose point left its starting cell, or that reached x_f, is done again alone on the
        cells-form step (:meth:`_flight_period`)."""
        rows, lay = self.rows, self.layout
        sl = lay.slices
        n = len(s.X)
        if rows.shape[0] != n:
            raise ValueError(f"compiled batch: {rows.shape[0]} rows for {n} flights")
        # the numpy path's cell of each flight's start, as its own look-up leaves it
        thrust = plant.model.aircraft.thrust
        thrust._lookup_array(s.V, s.h * LENGTH_SCALE_FT)
        for k, v in enumerate(s):
            rows[:, sl["state"].start + k] = v
        if lay.actuators:
            for k, v in enumerate(act[:_ACT]):
                rows[:, sl["act"].start + k] = v
        rows[:, sl["command"].start] = eta
        rows[:, sl["command"].start + 1] = alpha
        at = sl["cell"].start
        for k, v in enumerate(thrust._cell):
            rows[:, at + k] = v
        out = np.empty((n, lay.out_width))
        if n and self._fn(n, rows.ctypes.data, out.ctypes.data) != 0:
            raise PlantCompileError("the compiled batch period returned an error")
        m = lay.integrated
        numpy = ~np.isfinite(out[:, :m]).all(axis=1)
        for j in np.nonzero((out[:, m] != 0.0) & ~numpy)[0]:
            again = self._flight_period(int(j))
            if again is None:
                numpy[j] = True
            else:
                out[j, :m] = again
        end = PlantState(*(out[:, k].copy() for k in range(_STATE)))
        if not lay.actuators:
            return end, None, numpy
        # FlightPlant._rk4_act's actuator state: the integrated three, then the command applied
        return (
            end,
            ActuatorState(*(out[:, k].copy() for k in range(_STATE, m)), eta.copy(), alpha.copy()),
            numpy,
        )

    def _flight_period(self, j: int) -> list[float] | None:
        """Flight ``j``'s integrated state after its period by the one flight's sub-step loop
        (:func:`~tf_core.simulation.advance_held`: the landing on x_f too) on the cells-form step;
        None if it is not finite (numpy decides)."""
        row, x, d = self._step.ins
        row[:] = self.rows[j].tolist()
        lay = self.layout
        sl = lay.slices

        def step(s, extra, dtau):
            x[:] = (*s, *extra)
            d[0] = dtau
            y = self._step()
            return PlantState(*y[:_STATE]), tuple(y[_STATE:])

        start = PlantState(*row[sl["state"]])
        extra = tuple(row[sl["act"]]) if lay.actuators else ()
        dtau, x_final = row[sl["dtau"].start], row[sl["x_final"].start]
        try:
            end, end_extra = advance_held(step, start, extra, dtau, self.substeps, x_final)
        except ArithmeticError:
            return None
        y = [*end, *end_extra]
        return y if all(math.isfinite(v) for v in y) else None


def select_batch(
    plant,
    substeps: int,
    dt_s: float,
    x_final: float,
    code: str,
    directory: Path | None = None,
    flights: int | None = None,
):
    """``(CompiledBatch or None, report)`` for ``code`` in :data:`~tf_core.parameters.MODEL_CODES`, as
    :func:`tf_core.compiled_plant.select` says it: ``compiled`` raises PlantCompileError when it can
    not be, ``auto`` falls back to numpy with the reason, ``python`` is numpy."""
    if code not in MODEL_CODES:
        raise ValueError(f"model code {code!r}: allowed {', '.join(MODEL_CODES)}")
    if code == "python":
        return None, "python"
    try:
        fast = CompiledBatch(plant, substeps, dt_s, x_final, directory, flights)
    except PlantCompileError as exc:
        if code == "compiled":
            raise
        return None, f"python (not compiled: {exc})"
    info = fast.build_info
    return fast, f"compiled ({'loaded' if info.cached else 'built'} in {info.seconds:.2f} s: {info.library})"
