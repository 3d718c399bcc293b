"""Point-mass aircraft data: aerodynamics (Eqs. 39-42), thrust (Eq. 22), control bounds (Eqs. 43-44).

The paper's aircraft is Bryson-Desai-Hoffman's "airplane 2" (Ref. 15). The paper gives C_Lalpha(M)
and C_D0(M) as polynomials, the weight (34,000 lb) and the bounds; it omits the reference area and the
maximum-thrust table. NOTES.md supplies *substitutes* for both (S = 530 ft^2 and the 1969 T_max
table); they are marked as such in ``config/aircraft.yaml``.

Everything here evaluates either one flight (Python floats: the fast path of a control loop) or many
flights at once (numpy arrays that broadcast), with a single copy of each formula: see
:func:`tf_core.elementary.ops_for`. CasADi expressions are the third kind of argument
(:mod:`tf_core.symbolic`): the same formulas, and the thrust table's one copy of its data, then build
the NMPC peer's symbolic model.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .atmosphere import ExponentialAtmosphere
from .elementary import NUMPY_OPS
from .errors import InputError
from .parameters import AIRCRAFT, PLANT_ERROR, in_range
from .symbolic import casadi_ops, is_symbolic
from .units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS

BDH_1969_MACH = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8)
BDH_1969_ALTITUDE_FT = (0.0, 5e3, 10e3, 15e3, 20e3, 25e3, 30e3, 40e3, 50e3, 70e3)
# Substitute T_max(M, y), thousands of lbf (NOTES.md: Bryson-Desai-Hoffman 1969); rows Mach, columns y.
BDH_1969_THRUST_KLBF = (
    (24.2, 24.0, 20.3, 17.3, 14.5, 12.2, 10.2, 5.7, 3.4, 0.1),
    (28.0, 24.6, 21.1, 18.1, 15.2, 12.8, 10.7, 6.5, 3.9, 0.2),
    (28.3, 25.2, 21.9, 18.7, 15.9, 13.4, 11.2, 7.3, 4.4, 0.4),
    (30.8, 27.2, 23.8, 20.5, 17.3, 14.7, 12.3, 8.1, 4.9, 0.8),
    (34.5, 30.3, 26.6, 23.2, 19.8, 16.8, 14.1, 9.4, 5.6, 1.1),
    (37.9, 34.3, 30.4, 26.8, 23.3, 19.8, 16.8, 11.2, 6.8, 1.4),
    (36.1, 38.0, 34.9, 31.3, 27.3, 23.6, 20.1, 13.4, 8.3, 1.7),
    (34.3, 36.6, 38.5, 36.1, 31.6, 28.1, 24.2, 16.2, 10.0, 2.2),
    (32.5, 35.2, 42.1, 38.7, 35.7, 32.0, 28.1, 19.3, 11.9, 2.9),
    (30.7, 33.8, 45.7, 41.3, 39.8, 34.6, 31.1, 21.7, 13.3, 3.1),
)

CL_ALPHA_COEFFS_PER_RAD = (2.2371, 0.34008, -0.2615, 0.01085)  # Eq. 41, powers M^0..M^3
CD0_COEFFS = (0.0065, -0.0022187, -0.01649, 0.043848, -0.028402, 0.005493)  # Eq. 42, M^0..M^5


def _check_finite(name: str, value: float, lo: float | None = None, lo_open: bool = False) -> None:
    if not math.isfinite(value):
        raise InputError(f"{name} = {value!r} is not finite")
    if not in_range(value, lo, None, lo_open):
        bracket = "(" if lo_open else "["
        raise InputError(f"{name} = {value!r}: allowed range {bracket}{lo:g}, inf)")


_ALPHA_BOUNDS = (AIRCRAFT["alpha_min_deg"].si(), AIRCRAFT["alpha_max_deg"].si())
"""The alpha bounds' fields in rad (``alpha_min_rad``, ``alpha_max_rad``: the registry's, converted)."""
_ETA_BOUNDS = (AIRCRAFT["eta_min"], AIRCRAFT["eta_max"])


def _outside(obj, fields) -> bool:
    """Whether any of ``fields`` on ``obj`` is outside its registry range."""
    return any(f.problem(getattr(obj, f.name)) is not None for f in fields)


def polyval(coeffs: tuple[float, ...], x):
    """Horner evaluation of ``sum(c_k x^k)`` (coefficients lowest power first); floats or arrays."""
    acc = coeffs[-1]
    for c in coeffs[-2::-1]:
        acc = acc * x + c
    return acc


def _hats(x, axis: tuple[float, ...]):
    """CasADi column of the piecewise-linear basis functions of ``axis`` at ``x`` (inside the axis)."""
    import casadi

    out = []
    for i in range(len(axis)):
        rise = (x - axis[i - 1]) / (axis[i] - axis[i - 1]) if i > 0 else None
        fall = (axis[i + 1] - x) / (axis[i + 1] - axis[i]) if i < len(axis) - 1 else None
        peak = fall if rise is None else (rise if fall is None else casadi.fmin(rise, fall))
        out.append(casadi.fmax(peak, 0.0))
    return casadi.vertcat(*out)


class ThrustSample(NamedTuple):
    """Result of a thrust-table look-up."""

    thrust_lbf: float | np.ndarray
    """Maximum thrust T_max(M, y), lbf."""
    clamped: bool | np.ndarray
    """True where (M, y) lay outside the table and was clamped to its edge."""


@dataclass(frozen=True)
class ThrustTable:
    """Maximum thrust T_max(M, y) by bilinear interpolation (Eq. 22; "linear interpolations" in Sec. IV).

    Outside the table the arguments are clamped to its edges (the thrust is held at the boundary value,
    never extrapolated, so it can not turn negative) and the look-up reports ``clamped=True``; the
    simulation counts such evaluations so that a run that left the data is visible in its report.

    Parameters
    ----------
    mach : tuple of float, shape (m,)
        Strictly increasing Mach numbers (rows).
    altitude_ft : tuple of float, shape (n,)
        Strictly increasing altitudes y, ft (columns).
    thrust_lbf : tuple of tuple of float, shape (m, n)
        T_max at the grid points, lbf (>= 0).
    symbolic_form : {"hats", "cells"}
        How a CasADi argument is looked up (the numeric paths are unaffected): ``"hats"``, the sum of
        the axes' piecewise-linear basis functions over the grid (the NMPC peer's: smooth to CasADi,
        exact first derivatives); ``"cells"``, the numeric paths' own arithmetic on the cell the point
        lies in, picked by comparisons, so that compiled code gives the float path's bits
        (:mod:`tf_core.compiled_plant`). Both are the same bilinear interpolation.
    """

    mach: tuple[float, ...] = BDH_1969_MACH
    altitude_ft: tuple[float, ...] = BDH_1969_ALTITUDE_FT
    thrust_lbf: tuple[tuple[float, ...], ...] = tuple(
        tuple(1000.0 * t for t in row) for row in BDH_1969_THRUST_KLBF
    )
    symbolic_form: str = field(default="hats", compare=False)
    _grid: np.ndarray = field(init=False, repr=False, compare=False)
    _bounds: tuple = field(init=False, repr=False, compare=False)
    _arrays: tuple = field(init=False, repr=False, compare=False)
    _cell: tuple | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.symbolic_form not in ("hats", "cells"):
            raise InputError(f"thrust table symbolic_form = {self.symbolic_form!r}: allowed 'hats', 'cells'")
        for name, axis in (("mach", self.mach), ("altitude_ft", self.altitude_ft)):
            if len(axis) < 2:
                raise InputError(f"thrust table {name}: needs at least 2 values, got {len(axis)}")
            for i, value in enumerate(axis):
                _check_finite(f"thrust table {name}[{i}]", value)
                if i and not value > axis[i - 1]:
                    raise InputError(
                        f"thrust table {name}[{i}] = {value:g}: axis values must be strictly increasing "
                        f"(previous {axis[i - 1]:g})"
                    )
        if len(self.thrust_lbf) != len(self.mach):
            raise InputError(
                f"thrust table thrust_lbf: {len(self.thrust_lbf)} rows, "
                f"expected one per Mach ({len(self.mach)})"
            )
        for i, row in enumerate(self.thrust_lbf):
            if len(row) != len(self.altitude_ft):
                raise InputError(
                    f"thrust table thrust_lbf[{i}]: {len(row)} values, expected one per altitude "
                    f"({len(self.altitude_ft)})"
                )
            for j, value in enumerate(row):
                _check_finite(f"thrust table thrust_lbf[{i}][{j}]", value, lo=0.0)
        object.__setattr__(self, "_grid", np.asarray(self.thrust_lbf, dtype=float))
        ms_a, ys_a = np.asarray(self.mach, float), np.asarray(self.altitude_ft, float)
        object.__setattr__(
            self,
            "_arrays",
            # axes, cell widths (each ms[i + 1] - ms[i] as the scalar path computes it), flat grid
            (ms_a, ys_a, ms_a[1:] - ms_a[:-1], ys_a[1:] - ys_a[:-1], self._grid.ravel(), len(ys_a)),
        )
        # Axis ends and last cell indices, looked up once for the scalar path.
        ms, ys = self.mach, self.altitude_ft
        object.__setattr__(self, "_bounds", (ms[0], ms[-1], ys[0], ys[-1], len(ms) - 2, len(ys) - 2))
        object.__setattr__(self, "_cell", None)

    def __call__(self, mach, altitude_ft) -> ThrustSample:
        """T_max(M, y) in lbf, floats or broadcasting numpy arrays."""
        if type(mach) is float and type(altitude_ft) is float:
            return self._lookup_scalar(mach, altitude_ft)
        if isinstance(mach, np.ndarray) or isinstance(altitude_ft, np.ndarray):
            return self._lookup_array(np.asarray(mach, float), np.asarray(altitude_ft, float))
        if is_symbolic(mach) or is_symbolic(altitude_ft):
            return self._lookup_symbolic(mach, altitude_ft)
        return self._lookup_scalar(float(mach), float(altitude_ft))

    def _lookup_symbolic(self, mach, altitude_ft) -> ThrustSample:
        # The same bilinear interpolation as one expression on this table's data (never copied into
        # the NMPC): T = phi(M)^T T_grid psi(y), phi and psi the piecewise-linear "hat" functions of
        # the two axes, which is exactly the cell formula of the numeric paths; the arguments are
        # clamped to the edges as there. Its first derivatives are exact (piecewise constant).
        # casadi.interpolant("linear") gives the same values, but as a call node that cost ~25 us per
        # evaluation here (80 per NMPC model pass), which made a solve about ten times slower.
        import casadi

        if self.symbolic_form == "cells":
            return self._lookup_symbolic_cells(mach, altitude_ft)
        m_lo, m_hi, y_lo, y_hi = self._bounds[:4]
        m = casadi.fmin(casadi.fmax(mach, m_lo), m_hi)
        y = casadi.fmin(casadi.fmax(altitude_ft, y_lo), y_hi)
        thrust = casadi.mtimes([_hats(m, self.mach).T, casadi.DM(self._grid), _hats(y, self.altitude_ft)])
        outside_m = casadi.logic_or(mach < m_lo, mach > m_hi)
        outside_y = casadi.logic_or(altitude_ft < y_lo, altitude_ft > y_hi)
        return ThrustSample(thrust, casadi.logic_or(outside_m, outside_y))

    def _lookup_symbolic_cells(self, mach, altitude_ft) -> ThrustSample:
        # The scalar path's steps as one expression: the clamp by comparisons (not fmin/fmax, which
        # would turn a NaN into the edge), the cell index as a count of the axis points at or below
        # the argument (bisect_right - 1, capped at the last cell), the cell's axis values and
        # corners picked by that index (a sum of one value and exact zeros: the value's bits), then
        # the scalar formula on them.
        import casadi

        def clamp(x, axis):
            return casadi.if_else(x < axis[0], axis[0], casadi.if_else(x > axis[-1], axis[-1], x))

        def pick(at, values):  # at: the cell's indicators, one per value
            return sum(casadi.if_else(hit, value, 0.0) for hit, value in zip(at, values, strict=True))

        ms, ys, grid = self.mach, self.altitude_ft, self.thrust_lbf
        m, y = clamp(mach, ms), clamp(altitude_ft, ys)
        i = sum(m >= ms[k] for k in range(1, len(ms) - 1))
        j = sum(y >= ys[k] for k in range(1, len(ys) - 1))
        at_i = [i == k for k in range(len(ms) - 1)]
        at_j = [j == k for k in range(len(ys) - 1)]
        m0, y0 = pick(at_i, ms[:-1]), pick(at_j, ys[:-1])
        u = (m - m0) / (pick(at_i, ms[1:]) - m0)
        v = (y - y0) / (pick(at_j, ys[1:]) - y0)
        row0 = [pick(at_i, [grid[r][col] for r in range(len(ms) - 1)]) for col in range(len(ys))]
        row1 = [pick(at_i, [grid[r + 1][col] for r in range(len(ms) - 1)]) for col in range(len(ys))]
        a, b = pick(at_j, row0[:-1]), pick(at_j, row0[1:])
        c, d = pick(at_j, row1[:-1]), pick(at_j, row1[1:])
        thrust = a + v * (b - a) + u * ((c - a) + v * (d - c - b + a))  # _lookup_scalar's formula
        clamped = casadi.logic_or(m != mach, y != altitude_ft)
        return ThrustSample(thrust, clamped)

    def _lookup_scalar(self, mach: float, altitude_ft: float) -> ThrustSample:
        """One point: hand-written over ``scipy.interpolate.RegularGridInterpolator`` (which clamps
        and interpolates the same way with ``fill_value=None`` inside the table), measured 65x faster
        for one point (timeit, one run): the plant and the law look the thrust up at every RK4 stage."""
        ms, ys = self.mach, self.altitude_ft
        clamped = False
        m, y = mach, altitude_ft
        m_lo, m_hi, y_lo, y_hi, i_max, j_max = self._bounds
        if m < m_lo or m > m_hi:
            m, clamped = (m_lo if m < m_lo else m_hi), True
        if y < y_lo or y > y_hi:
            y, clamped = (y_lo if y < y_lo else y_hi), True
        i = bisect.bisect_right(ms, m) - 1
        if i > i_max:
            i = i_max
        j = bisect.bisect_right(ys, y) - 1
        if j > j_max:
            j = j_max
        u = (m - ms[i]) / (ms[i + 1] - ms[i])
        v = (y - ys[j]) / (ys[j + 1] - ys[j])
        t0, t1 = self.thrust_lbf[i], self.thrust_lbf[i + 1]
        a, b = t0[j], t0[j + 1]
        c, d = t1[j], t1[j + 1]
        return ThrustSample(a + v * (b - a) + u * ((c - a) + v * (d - c - b + a)), clamped)

    def _lookup_array(self, mach: np.ndarray, altitude_ft: np.ndarray) -> ThrustSample:
        ms, ys, dms, dys, flat, ncol = self._arrays
        if mach.shape != altitude_ft.shape:
            mach, altitude_ft = np.broadcast_arrays(mach, altitude_ft)
        # A batch flies 40 look-ups per control period (RK4 stages), nearly always in the cells of the
        # previous one: the cells of the last call are kept and reused where every (M, y) still lies
        # in its cell (ms[i] <= M < ms[i + 1], the last cell closed above at the table's edge), which
        # is exactly where searchsorted would find them again, and inside the table, where clamping
        # changes nothing: the result is the same to the bit. The clamps, two searchsorted and ten
        # gathers become eight comparisons (the thrust look-up costs about 0.4x; bench_campaign.py).
        cell = self._cell
        if (
            cell is not None
            and cell[0].shape == mach.shape
            and ((mach >= cell[0]) & (mach < cell[1])).all()
            and ((altitude_ft >= cell[2]) & (altitude_ft < cell[3])).all()
        ):
            m, y = mach, altitude_ft
            clamped = np.zeros(m.shape, bool)
        else:
            # minimum/maximum rather than clip (same values, NaN propagates too)
            m = np.minimum(np.maximum(mach, ms[0]), ms[-1])
            y = np.minimum(np.maximum(altitude_ft, ys[0]), ys[-1])
            clamped = (m != mach) | (y != altitude_ft)
            i = np.minimum(np.maximum(np.searchsorted(ms, m, side="right") - 1, 0), len(ms) - 2)
            j = np.minimum(np.maximum(np.searchsorted(ys, y, side="right") - 1, 0), len(ys) - 2)
            k = i * ncol + j
            a, b, c, d = flat[k], flat[k + 1], flat[k + ncol], flat[k + ncol + 1]
            hi_m = np.where(i == len(ms) - 2, np.nextafter(ms[-1], np.inf), ms[i + 1])
            hi_y = np.where(j == len(ys) - 2, np.nextafter(ys[-1], np.inf), ys[j + 1])
            # (b - a), (c - a), (d - c - b + a): the sub-expressions of the formula below, as it
            # evaluates them
            cell = (ms[i], hi_m, ys[j], hi_y, dms[i], dys[j], a, b - a, c - a, d - c - b + a)
            object.__setattr__(self, "_cell", cell)
        lo_m, _, lo_y, _, dm, dy, a, b_a, c_a, dcba = cell
        u = (m - lo_m) / dm
        v = (y - lo_y) / dy
        # The scalar path's formula, so one flight and a batch of flights get the same bits:
        # a + v * (b - a) + u * ((c - a) + v * (d - c - b + a)).
        thrust = a + v * b_a + u * (c_a + v * dcba)
        return ThrustSample(thrust, clamped)


class StateTerms(NamedTuple):
    """Quantities that depend on the state only (not on the controls), in the paper's units.

    All are dimensionless ratios to the weight W; each is a float or an array over flights.
    """

    a_tmax: float | np.ndarray
    """A_Tmax = T_max(M, y) / W (Eq. 21 with eta = 1)."""
    qs_w: float | np.ndarray
    """q S / W, dynamic pressure times reference area over weight (Eq. 23)."""
    cl_alpha: float | np.ndarray
    """C_Lalpha(M), per rad (Eq. 41, times the model-error factor of Eq. 55)."""
    cd0: float | np.ndarray
    """C_D0(M) (Eq. 42, times the model-error factor of Eq. 55)."""
    thrust_clamped: bool | np.ndarray
    """True where the thrust table was left and clamped."""


@dataclass(frozen=True)
class Aircraft:
    """Point-mass fighter model of Sec. IV.

    Parameters
    ----------
    weight_lbf : float
        Weight W, lbf (constant; paper: 34,000 lb).
    reference_area_ft2 : float
        Wing reference area S, ft^2 (*substitute*: 530 ft^2, the paper gives none).
    atmosphere : ExponentialAtmosphere
        Density model (scale height 23,800 ft).
    thrust : ThrustTable
        T_max(M, y) (*substitute* table).
    cl_alpha_coeffs_per_rad, cd0_coeffs : tuple of float
        Polynomial coefficients in M, lowest power first (Eqs. 41-42).
    alpha_min_rad, alpha_max_rad : float
        Angle-of-attack bounds, rad (Eq. 43: -10 deg and 20 deg).
    eta_min, eta_max : float
        Throttle bounds, dimensionless in [0, 1] (Eq. 44).
    cl_alpha_factor, cd0_factor : float
        Multipliers on C_Lalpha and C_D0 for the model-error study (Eq. 55: 0.7 and 2.0); 1 nominally.
    """

    # defaults, units and ranges: tf_core.parameters.AIRCRAFT and PLANT_ERROR
    weight_lbf: float = AIRCRAFT["weight_lbf"].default
    reference_area_ft2: float = AIRCRAFT["reference_area_ft2"].default
    atmosphere: ExponentialAtmosphere = field(default_factory=ExponentialAtmosphere)
    thrust: ThrustTable = field(default_factory=ThrustTable)
    cl_alpha_coeffs_per_rad: tuple[float, ...] = CL_ALPHA_COEFFS_PER_RAD
    cd0_coeffs: tuple[float, ...] = CD0_COEFFS
    alpha_min_rad: float = math.radians(AIRCRAFT["alpha_min_deg"].default)
    alpha_max_rad: float = math.radians(AIRCRAFT["alpha_max_deg"].default)
    eta_min: float = AIRCRAFT["eta_min"].default
    eta_max: float = AIRCRAFT["eta_max"].default
    cl_alpha_factor: float = PLANT_ERROR["cl_alpha_factor"].default
    cd0_factor: float = PLANT_ERROR["cd0_factor"].default
    # Derived constants, computed once.
    _qs_w_coeff: float = field(init=False, repr=False, compare=False)
    _cla: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _cd0: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _last: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for f in (AIRCRAFT["weight_lbf"], AIRCRAFT["reference_area_ft2"], *PLANT_ERROR.values()):
            value = getattr(self, f.name)
            _check_finite(f.name, value)
            f.check(value)  # the registry's range, as config/aircraft.yaml's reader has it
        for name in ("alpha_min_rad", "alpha_max_rad", "eta_min", "eta_max"):
            _check_finite(name, getattr(self, name))
        # each bound inside the registry's range, then ordered (the one rule not in the registry)
        if _outside(self, _ALPHA_BOUNDS) or not self.alpha_min_rad < self.alpha_max_rad:
            raise InputError(
                f"alpha bounds [{self.alpha_min_rad:g}, {self.alpha_max_rad:g}] rad: need "
                "-pi/2 < alpha_min_rad < alpha_max_rad < pi/2"
            )
        if _outside(self, _ETA_BOUNDS) or not self.eta_min < self.eta_max:
            raise InputError(
                f"throttle bounds [{self.eta_min:g}, {self.eta_max:g}]: need 0 <= eta_min < eta_max <= 1"
            )
        # q S / W = (1/2) rho0 exp(-y/H) (V v_s)^2 S / W   (Eq. 23 over W, in the units of Eq. 20)
        coeff = (
            0.5
            * self.atmosphere.rho0_slug_ft3
            * SPEED_OF_SOUND_FTPS**2
            * self.reference_area_ft2
            / self.weight_lbf
        )
        object.__setattr__(self, "_qs_w_coeff", coeff)
        cla, cd0 = self.model_error_coefficients(self.cl_alpha_factor, self.cd0_factor)
        object.__setattr__(self, "_cla", cla)
        object.__setattr__(self, "_cd0", cd0)
        object.__setattr__(self, "_last", (math.nan, math.nan, None))

    @property
    def control_lower(self) -> tuple[float, float]:
        """Lower bounds (eta, alpha_rad) of Eqs. 43-44."""
        return (self.eta_min, self.alpha_min_rad)

    @property
    def control_upper(self) -> tuple[float, float]:
        """Upper bounds (eta, alpha_rad) of Eqs. 43-44."""
        return (self.eta_max, self.alpha_max_rad)

    def with_model_error(self, cl_alpha_factor: float, cd0_factor: float) -> Aircraft:
        """The same aircraft with C_Lalpha and C_D0 scaled (Eq. 55: 0.7 and 2.0)."""
        from dataclasses import replace

        return replace(self, cl_alpha_factor=cl_alpha_factor, cd0_factor=cd0_factor)

    def model_error_coefficients(self, cl_alpha_factor, cd0_factor) -> tuple[tuple, tuple]:
        """The one application of Eq. 55's factors: the coefficients of Eqs. 41-42 times them.

        Returns ``(C_Lalpha coefficients, C_D0 coefficients)``, lowest power first, from this aircraft's
        unscaled ones (its own factors are not applied). The factors are floats (this aircraft's, or
        :meth:`with_model_error`'s) or arrays of per-flight factors (a batch plant,
        :class:`tf_core.stepper.PlantModel`), so Horner's rule then runs the float path's arithmetic.
        """
        return (
            tuple(c * cl_alpha_factor for c in self.cl_alpha_coeffs_per_rad),
            tuple(c * cd0_factor for c in self.cd0_coeffs),
        )

    def cl_alpha(self, mach):
        """C_Lalpha(M) per rad, Eq. 41 (times ``cl_alpha_factor``)."""
        return polyval(self._cla, mach)

    def cd0(self, mach):
        """C_D0(M), Eq. 42 (times ``cd0_factor``)."""
        return polyval(self._cd0, mach)

    def state_terms(self, h, V) -> StateTerms:
        """Control-independent force terms at dimensionless altitude ``h`` and speed ``V`` (= Mach).

        Parameters
        ----------
        h, V : float or ndarray
            Dimensionless altitude g y / v_s^2 and speed v / v_s (Eq. 20), broadcasting.

        Returns
        -------
        StateTerms
            A_Tmax, qS/W, C_Lalpha, C_D0 and the thrust-clamp flag.

        Notes
        -----
        The density ratio exp(-y/H) is :meth:`ExponentialAtmosphere.density_ratio` for arrays and
        CasADi expressions; the float path writes it out, for speed: calling the method made a
        float evaluation 1.02-1.03x as long (timeit of 100 new states, three runs, each interleaved
        with the written-out form). test_aircraft.py checks that both give the same bits.
        """
        scalar = type(h) is float and type(V) is float
        if scalar:
            # The law and the plant evaluate the same state in turn (paper mode: every RK4 stage), so
            # one remembered entry halves the work. The entry is one tuple, replaced in a single
            # assignment, so concurrent callers (a multi-threaded executor) never see a torn entry.
            last = self._last
            if last[0] == h and last[1] == V:
                return last[2]
        altitude_ft = h * LENGTH_SCALE_FT
        if scalar:
            # The plant's and the law's hot path (40 calls per 10 ms plant step): straight to the
            # scalar look-up, and positional fields below, which build the tuples faster.
            thrust = self.thrust._lookup_scalar(V, altitude_ft)
            # ExponentialAtmosphere.density_ratio written out, for speed (docstring)
            density_ratio = math.exp(-altitude_ft / self.atmosphere.scale_height_ft)
        elif is_symbolic(h) or is_symbolic(V):
            thrust = self.thrust(V, altitude_ft)
            density_ratio = self.atmosphere.density_ratio(altitude_ft, casadi_ops())
        else:
            thrust = self.thrust(V, altitude_ft)
            density_ratio = self.atmosphere.density_ratio(altitude_ft, NUMPY_OPS)
        terms = StateTerms(
            thrust.thrust_lbf / self.weight_lbf,  # a_tmax
            self._qs_w_coeff * density_ratio * V * V,  # qs_w
            polyval(self._cla, V),  # cl_alpha
            polyval(self._cd0, V),  # cd0
            thrust.clamped,  # thrust_clamped
        )
        if scalar:
            object.__setattr__(self, "_last", (h, V, terms))
        return terms
