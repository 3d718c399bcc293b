"""The plant's control period as machine code, generated from the core's own equations (issue 16).

The sim node advances the plant once per control period: ``substeps`` RK4 steps of
:func:`tf_core.dynamics.time_rates` (Eqs. 17-23, with the wind of Eqs. 56-59), 40 evaluations of
the model in Python, about 40 % of a lock-step step (``benchmarks/profile_lockstep.py``). Nothing
here writes those equations again: :meth:`tf_core.simulation.Plant._rk4` is called once with CasADi
symbols (the argument kind of :mod:`tf_core.symbolic`), CasADi generates C for that step and for a
period of them (``mapaccum``), the system C compiler builds it into a cached shared library, and
:class:`CompiledPlant` calls it through ``ctypes`` with buffers it keeps.

**The same bits.** The C code performs the Python step's operations in the Python step's order: the
thrust table is traced in its ``"cells"`` form (the numeric paths' cell formula on the cell picked by
comparisons, :class:`tf_core.aircraft.ThrustTable`), the elementary functions are the C library's,
which Python's ``math`` calls too, and the compiler may neither contract a multiply and an add into
one rounding (``-ffp-contract=off``) nor replace a library call by its own (``-fno-builtin``).
``test/core/test_compiled_plant.py`` checks the bits on random states across the envelope, with wind and
model error, at the landing on x_f, and over a whole flight. A period whose compiled result is not
finite is recomputed by the Python steps, so a diverging flight ends exactly as it does there (an
``ArithmeticError`` or the same non-finite state).

One compiled RK4 step, called from Python, costs about 4.5 us and a period of ten about 17 us,
against 194-232 us for the Python steps (one run, 2026-12-24; ``benchmarks/compiled_plant.py`` prints
both). CasADi's own ``Function`` call costs 68-117 us from Python before any work, which is why the
library is called through ``ctypes``.

Libraries are cached under ``TF_CACHE_DIR`` (used or refused), else ``$XDG_CACHE_HOME/tf_core`` or
``~/.cache/tf_core``, else a private ``tf_core-<uid>`` in the temporary directory; a directory must be
this user's and not writable by others, since what is found there is run. A library is named by a
hash of the generated source, the compiler (resolved path, version, target), the machine and the
flags, so the compiler is needed to find a cached one too. The first build of a plant takes 1-2 s,
later ones load the file; a cached library that will not load is built again. After loading, a
few steps are compared with the Python steps bit for bit, and a mismatch refuses the library.
"""

from __future__ import annotations

import copy
import ctypes
import hashlib
import math
import os
import platform
import shutil
import stat
import subprocess
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

from .aircraft import Aircraft
from .parameters import MODEL_CODES
from .simulation import Plant, PlantState, check_hold, land_on
from .units import TIME_SCALE_S
from .wind import SinusoidalVerticalWind

CFLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-builtin", "-fno-fast-math")
"""The compiler's flags: optimised, but every rounding and library call the Python step's."""

_STATE = len(PlantState._fields)  # X, h, V, gamma, t_s


class PlantCompileError(RuntimeError):
    """The plant can not be compiled here; the message says why (no compiler, a plant kind not
    covered, a failed build)."""


@dataclass(frozen=True)
class BuildInfo:
    """Where a compiled plant's library came from."""

    library: str
    """Path of the shared library."""
    cached: bool
    """True if an earlier build was loaded, False if it was built now."""
    seconds: float
    """Wall time of tracing, generating and (if not cached) compiling, s."""


def cache_dir() -> Path:
    """The user's cache directory for compiled code (``TF_CACHE_DIR`` aside: module docstring)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tf_core"


def find_compiler() -> str:
    """The C compiler: ``$CC`` if set, else ``cc`` or ``gcc`` on PATH (PlantCompileError if none)."""
    chosen = os.environ.get("CC")
    if chosen:
        if shutil.which(chosen) is None:
            raise PlantCompileError(f"the C compiler CC = {chosen!r} was not found")
        return shutil.which(chosen)
    for name in ("cc", "gcc"):
        if shutil.which(name):
            return shutil.which(name)
    raise PlantCompileError("no C compiler found (set CC, or install gcc)")


def base_plant(plant) -> Plant:
    """The :class:`~tf_core.simulation.Plant` whose steps ``plant`` advances (a FlightPlant without
    actuators advances its own); PlantCompileError for a plant kind this module does not cover."""
    from .campaign.wind import DispersedWind
    from .stepper import FlightPlant, PlantModel

    if isinstance(plant, FlightPlant):
        if plant.actuators is not None:
            raise PlantCompileError("a plant with actuator dynamics (inner loop, engine lag) is not covered")
        plant = plant._plant
    if type(plant) is not Plant:
        raise PlantCompileError(f"a plant of type {type(plant).__name__} is not covered")
    ac = plant.aircraft
    if isinstance(ac, PlantModel) and any(not isinstance(f, float) for f in ac.factors):
        raise PlantCompileError("a batch's aircraft (arrays of per-flight factors) is not covered")
    if type(ac) is not Aircraft and not isinstance(ac, PlantModel):
        raise PlantCompileError(f"an aircraft of type {type(ac).__name__} is not covered")
    wind = plant.wind
    if wind is not None and not isinstance(wind, (SinusoidalVerticalWind, DispersedWind)):
        raise PlantCompileError(f"a wind of type {type(wind).__name__} is not covered")
    if isinstance(wind, DispersedWind) and any(
        not isinstance(v, float) for v in (wind.amplitude_fps, wind.wavelength_ft, wind.phase_rad)
    ):
        raise PlantCompileError("a batch's wind (arrays of per-flight values) is not covered")
    return plant


def traceable(plant) -> Plant:
    """:func:`base_plant` with its thrust table in the ``"cells"`` form, to be called with symbols."""
    from .stepper import PlantModel

    base = base_plant(plant)
    ac = base.aircraft
    if isinstance(ac, PlantModel):  # thrust and weight factors over the nominal aircraft
        return Plant(PlantModel(_cells(ac.base), *ac.factors), base.wind)
    return Plant(_cells(ac), base.wind)


def _cells(aircraft: Aircraft) -> Aircraft:
    """``aircraft`` with its thrust table traced in the ``"cells"`` form (the float path's bits)."""
    return replace(aircraft, thrust=replace(aircraft.thrust, symbolic_form="cells"))


_C_INT = ("long long int", ctypes.c_longlong)
"""CasADi's integer type in the generated C, and the ctypes type of the work buffers it takes."""


def _c_source(name: str, *functions) -> str:
    """The C source of CasADi ``functions``, in a file named ``name``."""
    import casadi

    cg = casadi.CodeGenerator(name, {"with_header": False, "casadi_int": _C_INT[0]})
    for f in functions:
        cg.add(f)
    return cg.dump()


def compiled(plant, substeps: int, directory: Path | None = None):
    """``plant`` with its periods compiled: a :class:`CompiledPlant` for a Plant; for a FlightPlant
    without actuators a copy whose own plant is one. PlantCompileError as :class:`CompiledPlant`."""
    from .stepper import FlightPlant

    fast = CompiledPlant(base_plant(plant), substeps, directory)
    if isinstance(plant, FlightPlant):
        out = copy.copy(plant)
        out._plant = fast
        return out
    return fast


def generate_source(plant, substeps: int) -> str:
    """C source of ``tf_plant_step`` (one RK4 step) and ``tf_plant_period`` (``substeps`` of them).

    Both take ``(state[5], (eta, alpha), dtau)``, dtau the dimensionless sub-step; the step returns the
    next state, the period the ``substeps`` states after each step as the columns of a 5 x substeps
    matrix (column-major). The period takes the command and dtau once per sub-step (2 x substeps and
    1 x substeps, column-major; :class:`CompiledPlant` fills them).
    """
    import casadi

    traced = traceable(plant)
    x, u, dtau = casadi.SX.sym("x", _STATE), casadi.SX.sym("u", 2), casadi.SX.sym("dtau")
    s = traced._rk4(PlantState(*(x[i] for i in range(_STATE))), dtau, u[0], u[1])
    step = casadi.Function("tf_plant_step", [x, u, dtau], [casadi.vertcat(*s)])
    # a loop in C over the step; named by a call node, as CasADi may name a mapaccum its own way
    loop = step.mapaccum(f"tf_plant_loop{substeps}", substeps)
    xs, us, ds = (
        casadi.MX.sym("x0", _STATE),
        casadi.MX.sym("u", 2, substeps),
        casadi.MX.sym("dtau", 1, substeps),
    )
    period = casadi.Function("tf_plant_period", [xs, us, ds], [loop(xs, us, ds)])
    return _c_source("tf_plant", step, period)


COMPILE_TIMEOUT_S = 300.0
"""The longest a compiler call may take, s (a first build takes 1-2 s here)."""


def _compiler_identity(cc: str) -> list[str]:
    """What names the compiler's output: its resolved path, first ``--version`` line and target."""
    out = [os.path.realpath(cc), platform.machine()]
    for flag in ("--version", "-dumpmachine"):
        done = _run([cc, flag], 30.0)
        text = (done.stdout or done.stderr).strip()
        out.append(text.splitlines()[0] if text else "")
    return out


def _run(argv: list[str], timeout_s: float) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(argv, capture_output=True, text=True, check=False, timeout=timeout_s)
    except (OSError, subprocess.SubprocessError) as exc:
        raise PlantCompileError(f"running {argv[0]}: {exc}") from exc


def _private_dir(directory: Path) -> bool:
    """Whether ``directory`` exists or was made (mode 0700), is ours, and nobody else may write to it:
    a library found there is loaded and run."""
    try:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = directory.lstat()
    except OSError:
        return False
    return (
        stat.S_ISDIR(st.st_mode)
        and st.st_uid == os.getuid()
        and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
        and os.access(directory, os.W_OK | os.X_OK)
    )


def _cache_for(directory: Path | None) -> Path:
    """The directory to cache in: ``directory`` or ``$TF_CACHE_DIR`` if given (used or refused);
    else the user's cache directory, or if that can not be used a private one in the temporary
    directory."""
    if directory is None and os.environ.get("TF_CACHE_DIR"):
        directory = Path(os.environ["TF_CACHE_DIR"])
    if directory is not None:
        if not _private_dir(directory):
            raise PlantCompileError(
                f"cache directory {directory}: can not be created or written, or is not private "
                "(owned by this user, not writable by group or others)"
            )
        return directory
    for candidate in (cache_dir(), Path(tempfile.gettempdir()) / f"tf_core-{os.getuid()}"):
        if _private_dir(candidate):
            return candidate
    raise PlantCompileError(f"no private cache directory: {cache_dir()} and the temporary directory refused")


def load(path: Path) -> ctypes.CDLL:
    """The shared library at ``path`` (PlantCompileError if it can not be loaded)."""
    try:
        return ctypes.CDLL(str(path))
    except OSError as exc:
        raise PlantCompileError(f"loading {path}: {exc}") from exc


def build(source: str, directory: Path | None = None, rebuild: bool = False) -> tuple[Path, bool]:
    """The shared library of ``source``: found in the cache, or compiled into it (atomically, so
    processes building the same plant at once never load a half-written file, and a library a
    process has loaded is never rewritten). ``rebuild``: compile even if found. Returns ``(path,
    cached)``."""
    cc = find_compiler()  # also for a cached library: the compiler is part of its name
    key = hashlib.sha256("\0".join([source, *_compiler_identity(cc), *CFLAGS]).encode()).hexdigest()[:24]
    directory = _cache_for(directory)
    lib = directory / f"tf_plant_{key}.so"
    if lib.exists() and not rebuild:
        return lib, True
    try:
        with tempfile.TemporaryDirectory(dir=directory, prefix=".build-") as tmp:
            src = Path(tmp) / "tf_plant.c"
            src.write_text(source)
            out = Path(tmp) / "tf_plant.so"
            done = _run([cc, *CFLAGS, "-o", str(out), str(src), "-lm"], COMPILE_TIMEOUT_S)
            if done.returncode != 0:
                raise PlantCompileError(f"{cc} failed ({done.returncode}): {done.stderr.strip()[-2000:]}")
            os.replace(out, lib)
    except OSError as exc:
        raise PlantCompileError(f"building in {directory}: {exc}") from exc
    return lib, False


def _load_built(source: str, directory: Path | None) -> tuple[ctypes.CDLL, Path, bool]:
    """:func:`build` then :func:`load`; a cached library that does not load is built again, once."""
    path, cached = build(source, directory)
    try:
        return load(path), path, cached
    except PlantCompileError:
        if not cached:
            raise
    path, cached = build(source, directory, rebuild=True)
    return load(path), path, cached


def _traced_source(generate, *args) -> str:
    try:
        return generate(*args)
    except ImportError as exc:
        raise PlantCompileError(f"CasADi is not available: {exc}") from exc
    except (RuntimeError, TypeError, NotImplementedError) as exc:  # the equations met a symbol they refuse
        raise PlantCompileError(f"the model could not be traced: {exc}") from exc


class _Entry:
    """One generated function of the library, with the argument, result and work buffers it needs.

    ``in_sizes``: the number of doubles of each input (dense, column-major); fill :attr:`ins`, then
    call: the result is the output's ``out_size`` doubles, as a list.
    """

    def __init__(self, lib: ctypes.CDLL, name: str, in_sizes: tuple[int, ...], out_size: int) -> None:
        sizes = [_C_INT[1]() for _ in range(4)]
        work = getattr(lib, f"{name}_work")
        work.restype = ctypes.c_int
        work(*(ctypes.byref(v) for v in sizes))
        n_arg, n_res, n_iw, n_w = (max(v.value, 1) for v in sizes)
        self.ins = [(ctypes.c_double * n)() for n in in_sizes]
        self.out = (ctypes.c_double * out_size)()
        self._arg = (ctypes.c_void_p * max(n_arg, len(in_sizes)))()
        for k, buf in enumerate(self.ins):
            self._arg[k] = ctypes.addressof(buf)
        self._res = (ctypes.c_void_p * max(n_res, 1))()
        self._res[0] = ctypes.addressof(self.out)
        self._iw = (_C_INT[1] * n_iw)()
        self._w = (ctypes.c_double * n_w)()
        fn = getattr(lib, name)
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        self._call = (fn, self._arg, self._res, self._iw, self._w, 0)

    def __call__(self) -> list[float]:
        fn, arg, res, iw, w, mem = self._call
        if fn(arg, res, iw, w, mem) != 0:
            raise PlantCompileError(f"the compiled function {fn.__name__} returned an error")
        return self.out[:]


_CHECK_STATES = (
    (PlantState(0.5, 0.05, 0.9, 0.02, 0.0), 0.7, 0.05),
    (PlantState(1.2, 0.4, 1.95, -0.1, 3.0), 1.0, -0.05),  # above and past the thrust table's edges
    (PlantState(2.0, -0.01, 0.3, 0.3, 7.5), 0.0, 0.3),
)
"""States (paper units), throttle and alpha the compiled code is checked on after loading."""


class CompiledPlant(Plant):
    """:class:`~tf_core.simulation.Plant` whose :meth:`advance` runs compiled code (module docstring).

    Parameters
    ----------
    plant : Plant
        The plant to reproduce (its aircraft and wind; :func:`base_plant` says what is covered; a
        FlightPlant goes through :func:`compiled`).
    substeps : int
        RK4 sub-steps per control period the period function is built for; a call of :meth:`advance`
        with another count runs the Python steps.
    directory : Path, optional
        Library cache (default :func:`cache_dir`).

    Raises PlantCompileError when the plant is not covered, there is no compiler or the build fails.
    One instance keeps one set of buffers: use it from one thread at a time.
    """

    def __init__(self, plant: Plant, substeps: int, directory: Path | None = None) -> None:
        t0 = time.perf_counter()
        base = base_plant(plant)
        source = _traced_source(generate_source, base, substeps)
        self._lib, path, cached = _load_built(source, directory)
        super().__init__(base.aircraft, base.wind)
        self.substeps = substeps
        self._step = _Entry(self._lib, "tf_plant_step", (_STATE, 2, 1), _STATE)
        self._period = _Entry(
            self._lib, "tf_plant_period", (_STATE, 2 * substeps, substeps), _STATE * substeps
        )
        self.build_info = BuildInfo(str(path), cached, time.perf_counter() - t0)
        self._self_check()

    def _self_check(self) -> None:
        """A few steps and a period against the Python steps, bit for bit: a compiler or platform
        that rounds otherwise (x87 excess precision, fast-math defaults) is found here, not in flight."""
        dt_s = 0.01
        for s, eta, alpha in _CHECK_STATES:
            dtau = dt_s / TIME_SCALE_S / self.substeps
            same = tuple(self.step(s, dtau, eta, alpha)) == tuple(Plant._rk4(self, s, dtau, eta, alpha))
            period = tuple(self.advance(s, dt_s, eta, alpha, self.substeps))
            if not same or period != tuple(Plant.advance(self, s, dt_s, eta, alpha, self.substeps)):
                raise PlantCompileError(
                    f"the compiled steps ({self.build_info.library}) do not give the Python steps' bits "
                    f"at {s}: not used"
                )

    def step(self, s: PlantState, dtau: float, eta: float, alpha: float) -> PlantState:
        """One compiled RK4 step (:meth:`Plant._rk4`'s bits; not finite where that would not be)."""
        x, u, d = self._step.ins
        x[:] = s
        u[0], u[1] = eta, alpha
        d[0] = dtau
        return PlantState(*self._step())

    def advance(
        self,
        state: PlantState,
        dt_s: float,
        eta: float,
        alpha: float,
        substeps: int,
        x_stop: float | None = None,
    ) -> PlantState:
        """:meth:`Plant.advance`, compiled: the same sub-steps, the same landing on ``x_stop``."""
        if substeps != self.substeps:
            return super().advance(state, dt_s, eta, alpha, substeps, x_stop)
        check_hold(dt_s, substeps)
        dtau = dt_s / TIME_SCALE_S / substeps
        x, u, d = self._period.ins
        x[:] = state
        u[:] = (eta, alpha) * substeps
        d[:] = (dtau,) * substeps
        out = self._period()
        end = PlantState(*out[-_STATE:])
        if not math.isfinite(sum(end)):  # a state once not finite stays so: the last column tells
            return super().advance(state, dt_s, eta, alpha, substeps, x_stop)
        if x_stop is None or all(out[k] < x_stop for k in range(0, len(out), _STATE)):
            return end
        # simulation.advance_held: the first sub-step that reaches x_stop is replaced by the landing
        k = next(k for k in range(substeps) if out[k * _STATE] >= x_stop)
        prev = state if k == 0 else PlantState(*out[(k - 1) * _STATE : k * _STATE])

        def step(s, _extra, dt):
            return self.step(s, dt, eta, alpha), None

        landed = land_on(step, prev, None, x_stop, dtau)[0]
        if not math.isfinite(sum(landed)):
            return super().advance(state, dt_s, eta, alpha, substeps, x_stop)
        return landed


def select(plant, substeps: int, code: str, directory: Path | None = None):
    """``(plant to fly, report)`` for ``code`` in :data:`~tf_core.parameters.MODEL_CODES`: ``compiled``
    (PlantCompileError if it can not be), ``python`` (the core's steps), ``auto`` (compiled where it
    can be, else the core's steps).

    The report says what runs: ``"compiled (built|loaded in <s> s: <library>)"``, ``"python"``, or
    under ``auto`` ``"python (not compiled: <reason>)"``. PlantCompileError under ``compiled`` when
    it can not be; ValueError for an unknown ``code``.
    """
    if code not in MODEL_CODES:
        raise ValueError(f"model code {code!r}: allowed {', '.join(MODEL_CODES)}")
    if code == "python":
        return plant, "python"
    try:
        fast = compiled(plant, substeps, directory)
    except PlantCompileError as exc:
        if code == "compiled":
            raise
        return plant, f"python (not compiled: {exc})"
    info = (fast if isinstance(fast, CompiledPlant) else fast._plant).build_info
    how = "loaded" if info.cached else "built"
    return fast, f"compiled ({how} in {info.seconds:.2f} s: {info.library})"


RECOVERY_STEPS_MAX = 4096
"""Most RK4 steps a compiled recovery schedule may have (its node buffers are this long)."""

_RECOVERY_STATE = 6  # X, h, V, gamma and the lagged alpha, eta


def generate_recovery_source(monitor) -> str:
    """C source of one fly-up prediction's path in one call.

    * ``tf_recovery_step(st[6], c[3], dtau, held)``: one RK4 step of
      :meth:`tf_core.protection.FlyUpMonitor.recovery_step` from st = (X, h, V, gamma, alpha, eta)
      with c = (alpha, eta, alpha_hold), the command held (held 1) or the pull-up (0);
    * ``tf_recovery_hold(hv[2])``: :meth:`~tf_core.protection.FlyUpMonitor.alpha_hold` at (h, V);
    * ``tf_recovery_path(st0, cmd, dtau, held, n, exit_gamma, use_exit, xs, ys)`` (written here, no
      equation in it): the hold at st0's (h, V), then the n steps of the schedule from st0 with
      cmd = (alpha, eta), each node's X and h into xs and ys, ending after the first pull-up step whose
      gamma reaches ``exit_gamma`` when ``use_exit`` is 1 (the Python path's early end). Returns the
      nodes written, or -1 at the first node that is not finite (the caller then lets the Python steps
      decide what such a path does), -2 if a generated function failed.
    """
    import casadi

    from .elementary import ops_for

    tracer = copy.copy(monitor)
    tracer.recovery_aircraft = _cells(monitor.recovery_aircraft)
    n = _RECOVERY_STATE
    st, c = casadi.SX.sym("st", n), casadi.SX.sym("c", 3)
    dtau, held = casadi.SX.sym("dtau"), casadi.SX.sym("held")
    nxt = tracer.recovery_step([st[i] for i in range(n)], dtau, held, c[0], c[1], c[2], ops_for(st))
    step = casadi.Function("tf_recovery_step", [st, c, dtau, held], [casadi.vertcat(*nxt)])
    hv = casadi.SX.sym("hv", 2)
    hold = casadi.Function("tf_recovery_hold", [hv], [tracer.alpha_hold(hv[0], hv[1], ops_for(hv))])
    work = {
        f: (max(f.sz_arg(), 4), max(f.sz_res(), 1), max(f.sz_iw(), 1), max(f.sz_w(), 1)) for f in (step, hold)
    }
    (sa, sr, si, sw), (ha, hr, hi, hw) = work[step], work[hold]
    return (
        _c_source("tf_recovery", step, hold)
        + f"""
#include <math.h>
int tf_recovery_path(const casadi_real* st0, const casadi_real* cmd, const casadi_real* dtau,
                     const casadi_real* held, casadi_int n, casadi_real exit_gamma, casadi_int use_exit,
                     casadi_real* xs, casadi_real* ys) {{
  const casadi_real* arg[{max(sa, ha)}];
  casadi_real* res[{max(sr, hr)}];
  casadi_int iw[{max(si, hi)}];
  casadi_real w[{max(sw, hw)}];
  casadi_real hv[2], c[3], a[{n}], b[{n}], sum;
  casadi_int k, j;
  hv[0] = st0[1];
  hv[1] = st0[2];
  arg[0] = hv;
  res[0] = c + 2;
  if (tf_recovery_hold(arg, res, iw, w, 0)) return -2;
  c[0] = cmd[0];
  c[1] = cmd[1];
  for (j = 0; j < {n}; ++j) a[j] = st0[j];
  for (k = 0; k < n; ++k) {{
    arg[0] = a;
    arg[1] = c;
    arg[2] = dtau + k;
    arg[3] = held + k;
    res[0] = b;
    if (tf_recovery_step(arg, res, iw, w, 0)) return -2;
    /* the Python path's test, math.isfinite(sum(node)), in its order */
    sum = b[0];
    for (j = 1; j < {n}; ++j) sum += b[j];
    if (!isfinite(sum)) return -1;
    xs[k] = b[0];
    ys[k] = b[1];
    if (use_exit && held[k] == 0.0 && b[3] >= exit_gamma) return k + 1;
    for (j = 0; j < {n}; ++j) a[j] = b[j];
  }}
  return n;
}}
"""
    )


class CompiledRecovery:
    """A :class:`~tf_core.protection.FlyUpMonitor`'s one-flight recovery path, compiled.

    :meth:`path` is the monitor's ``_path_floats`` (its nodes, bit for bit; the early end at the same
    node), in one call of ``tf_recovery_path``. The monitor flies it where its float fast path would
    (``monitor.compiled``), through :func:`select_recovery`. PlantCompileError as :class:`CompiledPlant`.
    """

    def __init__(self, monitor, directory: Path | None = None) -> None:
        from .wind import SinusoidalVerticalWind

        t0 = time.perf_counter()
        if monitor.wind is not None and not isinstance(monitor.wind, SinusoidalVerticalWind):
            raise PlantCompileError(f"a known wind of type {type(monitor.wind).__name__} is not covered")
        source = _traced_source(generate_recovery_source, monitor)
        self._lib, path, cached = _load_built(source, directory)
        self.monitor = monitor
        fn = self._lib.tf_recovery_path
        fn.restype = ctypes.c_int
        ptr = ctypes.c_void_p
        fn.argtypes = [ptr, ptr, ptr, ptr, _C_INT[1], ctypes.c_double, _C_INT[1], ptr, ptr]
        self._st = (ctypes.c_double * _RECOVERY_STATE)()
        self._cmd = (ctypes.c_double * 2)()
        self._xs = (ctypes.c_double * RECOVERY_STEPS_MAX)()
        self._ys = (ctypes.c_double * RECOVERY_STEPS_MAX)()
        exit_gamma = monitor._exit_gamma
        at = ctypes.addressof  # ctypes passes an int as a pointer faster than it converts an array
        self._call = (fn, at(self._st), at(self._cmd), exit_gamma or 0.0, int(exit_gamma is not None))
        self._out = (at(self._xs), at(self._ys))
        self._plans: dict[int, tuple] = {}
        self.build_info = BuildInfo(str(path), cached, time.perf_counter() - t0)
        for s, eta, alpha in _CHECK_STATES:  # as CompiledPlant._self_check, on the recovery's nodes
            for steps in (monitor._steps, monitor._release_steps):
                args = (s.X, s.h, s.V, s.gamma, eta, alpha, steps)
                if self.path(*args) != monitor._path_floats(*args):
                    raise PlantCompileError(
                        f"the compiled recovery ({path}) does not give the Python path's nodes at {s}: "
                        "not used"
                    )

    def path(self, X, h, V, gamma, eta, alpha, steps):
        """The recovery's RK4 nodes (lists of X and h), as ``FlyUpMonitor._path_floats`` gives them."""
        fn, st, cmd, exit_gamma, use_exit = self._call
        dts, helds, n = self._plan(steps)
        self._st[:] = (X, h, V, gamma, alpha, eta)
        self._cmd[:] = (alpha, eta)
        k = fn(st, cmd, dts, helds, n, exit_gamma, use_exit, *self._out)
        xs, ys = self._xs, self._ys
        if k < 0:
            if k == -2:
                raise PlantCompileError("the compiled recovery returned an error")
            return self.monitor._path_floats(X, h, V, gamma, eta, alpha, steps)
        return [X, *xs[:k]], [h, *ys[:k]]

    def _plan(self, steps) -> tuple:
        """A schedule ``[(dtau, held), ...]`` as the C function takes it (dtau and held arrays and the
        step count), kept for the monitor's schedules, which are fixed."""
        key = id(steps)
        kept = self._plans.get(key)
        if kept is not None and kept[0] is steps:
            return kept[1]
        n = len(steps)
        if n > RECOVERY_STEPS_MAX:
            raise PlantCompileError(f"a recovery of {n} steps: at most {RECOVERY_STEPS_MAX} are compiled")
        dts = (ctypes.c_double * n)(*(dt for dt, _ in steps))
        helds = (ctypes.c_double * n)(*(1.0 if held else 0.0 for _, held in steps))
        plan = (ctypes.addressof(dts), ctypes.addressof(helds), n)
        self._plans[key] = (steps, plan, (dts, helds))  # the arrays live as long as their addresses
        return plan


def select_recovery(monitor, code: str, directory: Path | None = None) -> str:
    """Set ``monitor.compiled`` for ``code`` in :data:`~tf_core.parameters.MODEL_CODES`; returns the
    report, as :func:`select` does."""
    if code not in MODEL_CODES:
        raise ValueError(f"model code {code!r}: allowed {', '.join(MODEL_CODES)}")
    monitor.compiled = None
    if code == "python":
        return "python"
    try:
        monitor.compiled = CompiledRecovery(monitor, directory)
    except PlantCompileError as exc:
        if code == "compiled":
            raise
        return f"python (not compiled: {exc})"
    info = monitor.compiled.build_info
    return f"compiled ({'loaded' if info.cached else 'built'} in {info.seconds:.2f} s: {info.library})"
