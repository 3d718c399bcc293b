"""Terrain-following reference trajectory by inverse dynamics (Sec. III, Eqs. 24-27, 45-46).

The reference follows the terrain-plus-clearance F(X) exactly (NOTES.md, "Reference trajectory"):

* h*(X) = F(X) and gamma*(X) = atan(F'(X)), so Eq. 17 holds identically;
* gamma*'(X) = F''(X) / (1 + F'(X)^2); given V, the angle of attack alpha* that makes Eq. 19 give
  gamma*' solves ``A_T sin(alpha) + A_L(alpha) = cos(gamma) (1 + V^2 gamma*')`` (Newton);
* V*(X) then follows from Eq. 18, a scalar ODE in X, integrated by RK4.

With h = F imposed, the second term of the cost of Eq. 27 vanishes and J = phi * tau_f (the
dimensionless flight time), so the time-optimal throttle is bang-bang in the band
[eta_low, eta_high] (Ref. 1). The switching point is found as a crossing of a forward pass from the
initial speed and a backward pass from the final speed (V(x_f) = 1.0 exactly, by construction); every
one-switch structure (high->low, low->high) and every crossing is a candidate, and the one of least J
is kept. :func:`direct_piecewise_optimum` is the independent check against a direct optimisation.
"""

from __future__ import annotations

import bisect
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .aircraft import Aircraft
from .dynamics import ops_for, path_rates
from .errors import InputError, TrajectoryError
from .terrain import Terrain
from .units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS, TIME_SCALE_S, ft_to_dimensionless

TABLE_COLUMNS = ("X", "t_s", "h", "V", "gamma", "eta", "alpha", "dV_dX", "dgamma_dX")
"""Columns of the reference table, in file order (see :meth:`ReferenceTable.save`)."""

TABLE_FORMAT = "tf-reference-table/1"


@dataclass(frozen=True)
class ReferenceProblem:
    """Boundary conditions and throttle band of the reference (Eqs. 24-27, 45-46).

    Parameters
    ----------
    initial_altitude_ft, final_altitude_ft : float
        y(0) and y(x_f), ft (paper: 200 and 640). Must equal F at the ends (h* = F).
    initial_gamma_deg, final_gamma_deg : float
        gamma(0) and gamma(x_f), deg (paper: 0 and 0). Must equal atan(F') at the ends.
    initial_speed_fps, final_speed_fps : float
        v(0) and v(x_f), ft/s (paper: 557.5, M 0.5, and 1114.9, M 1.0).
    eta_low, eta_high : float
        Throttle band of the reference (paper: 0.3 and 0.7).
    phi : float
        Weight of flight time in Eq. 27, in (0, 1) (paper: 0.5).
    step : float
        Largest dimensionless RK4 step in X (paper's integration step: 1e-4, about 3.9 ft).
    boundary_tolerance_ft : float
        Allowed mismatch between the boundary altitudes and F at the ends, ft.
    """

    initial_altitude_ft: float = 200.0
    final_altitude_ft: float = 640.0
    initial_gamma_deg: float = 0.0
    final_gamma_deg: float = 0.0
    initial_speed_fps: float = 557.5
    final_speed_fps: float = 1114.9
    eta_low: float = 0.3
    eta_high: float = 0.7
    phi: float = 0.5
    step: float = 1e-4
    boundary_tolerance_ft: float = 1e-6

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not math.isfinite(value):
                raise InputError(f"reference problem {name} = {value!r} is not finite")
        if not 0.0 <= self.eta_low < self.eta_high <= 1.0:
            raise InputError(
                f"reference throttle band [{self.eta_low:g}, {self.eta_high:g}]: "
                "need 0 <= eta_low < eta_high <= 1"
            )
        if not 0.0 < self.phi < 1.0:
            raise InputError(f"reference phi = {self.phi:g}: allowed range (0, 1) (Eq. 27)")
        if not 0.0 < self.step <= 0.01:
            raise InputError(f"reference step = {self.step:g}: allowed range (0, 0.01] (dimensionless X)")
        for name in ("initial_speed_fps", "final_speed_fps"):
            if getattr(self, name) <= 0.0:
                raise InputError(f"reference {name} = {getattr(self, name):g}: allowed range (0, inf) ft/s")
        for name in ("initial_gamma_deg", "final_gamma_deg"):
            if abs(getattr(self, name)) >= 90.0:
                raise InputError(f"reference {name} = {getattr(self, name):g}: allowed range (-90, 90) deg")
        if self.boundary_tolerance_ft <= 0.0:
            raise InputError(
                f"reference boundary_tolerance_ft = {self.boundary_tolerance_ft:g}: allowed range (0, inf)"
            )


def trim_alpha(terms, V, gamma, gamma_rate, eta, alpha0=0.0, tol=1e-14, max_iter=30):
    """Angle of attack that makes Eq. 19 produce ``gamma' = gamma_rate`` (rad), by Newton.

    Solves ``A_T sin(alpha) + A_L(alpha) = cos(gamma) (1 + V^2 gamma_rate)`` with
    ``A_T = eta A_Tmax`` and ``A_L = (qS/W) C_Lalpha alpha``. The left side is increasing in alpha on
    |alpha| < pi/2 for these data, so Newton from a nearby guess converges in a few steps.
    Floats or arrays (then iterated until every element has converged).
    """
    ops = ops_for(V, gamma, gamma_rate, eta, alpha0)
    a_t = eta * terms.a_tmax
    lift_slope = terms.qs_w * terms.cl_alpha
    target = ops.cos(gamma) * (1.0 + V * V * gamma_rate)
    alpha = alpha0 * 1.0
    for _ in range(max_iter):
        step = (a_t * ops.sin(alpha) + lift_slope * alpha - target) / (a_t * ops.cos(alpha) + lift_slope)
        alpha = alpha - step
        if (np.max(np.abs(step)) if isinstance(step, np.ndarray) else abs(step)) < tol:
            return alpha
    raise TrajectoryError(f"angle-of-attack trim did not converge in {max_iter} Newton steps (V={V!r})")


class _Pass(NamedTuple):
    """One RK4 pass of Eq. 18 along the terrain, in integration order."""

    X: np.ndarray
    V: np.ndarray
    tau: np.ndarray  # dimensionless time since the pass start, signed like the pass direction
    alpha: np.ndarray
    dV: np.ndarray


class ReferencePoint(NamedTuple):
    """The reference and its X-derivatives at one X (dimensionless; angles in rad)."""

    h: float | np.ndarray
    V: float | np.ndarray
    gamma: float | np.ndarray
    eta: float | np.ndarray
    alpha: float | np.ndarray
    dh: float | np.ndarray
    """h*' = tan(gamma*) (Eq. 17)."""
    dV: float | np.ndarray
    """V*' (Eq. 18)."""
    dgamma: float | np.ndarray
    """gamma*' (Eq. 19)."""
    d2h: float | np.ndarray
    """h*'' = gamma*' / cos^2(gamma*)."""


@dataclass(frozen=True)
class ReferenceTable:
    """Dense reference trajectory, one row per node in X (see :data:`TABLE_COLUMNS`).

    A throttle switch appears as two rows with the same X (left and right values), so interpolation
    never smears the bang-bang discontinuity. Columns are dimensionless (Eq. 20) except ``t_s``
    (seconds) ; angles in rad.

    Interpolation (:meth:`at`) is consistent with the derivative columns: V and gamma are cubic Hermite
    in their stored derivatives, h is quintic Hermite in (h, tan gamma, gamma'/cos^2 gamma), so the
    returned derivatives are the exact derivatives of the returned values; eta is linear (constant
    on each arc) and alpha cubic Hermite in a second-order difference slope taken within each arc.
    """

    X: np.ndarray
    t_s: np.ndarray
    h: np.ndarray
    V: np.ndarray
    gamma: np.ndarray
    eta: np.ndarray
    alpha: np.ndarray
    dV: np.ndarray
    dgamma: np.ndarray
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.X)
        for name in ("t_s", "h", "V", "gamma", "eta", "alpha", "dV", "dgamma"):
            if len(getattr(self, name)) != n:
                raise InputError(
                    f"reference table column {name}: {len(getattr(self, name))} rows, expected {n}"
                )
        if n < 2:
            raise InputError(f"reference table: needs at least 2 rows, got {n}")
        for name in ("X", "t_s", "h", "V", "gamma", "eta", "alpha", "dV", "dgamma"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise InputError(f"reference table column {name}: contains non-finite values")
        if np.any(np.diff(self.X) < 0.0):
            raise InputError("reference table column X: must be non-decreasing")
        # Segment tables for the interpolation fast path (zero-length switch segments are skipped by
        # bisect_right, which lands on the right-hand value exactly at a switch).
        d2h = self.dgamma / np.cos(self.gamma) ** 2
        object.__setattr__(self, "_x_list", self.X.tolist())
        object.__setattr__(
            self,
            "_cols",
            [
                c.tolist()
                for c in (
                    self.h,
                    np.tan(self.gamma),
                    d2h,
                    self.V,
                    self.dV,
                    self.gamma,
                    self.dgamma,
                    self.eta,
                    self.alpha,
                    _piecewise_gradient(self.alpha, self.X),
                )
            ],
        )
        # The same columns as arrays, for the batch path (converting the lists per call cost ms).
        object.__setattr__(self, "_cols_array", [np.asarray(c) for c in self._cols])

    @property
    def x_final(self) -> float:
        return float(self.X[-1])

    @property
    def flight_time_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def switch_points(self) -> np.ndarray:
        """Dimensionless X of the throttle switches (duplicate rows)."""
        return self.X[1:][np.diff(self.X) == 0.0]

    def at(self, X) -> ReferencePoint:
        """Reference and derivatives at dimensionless downrange ``X`` (float or array).

        ``X`` is clamped to the table range (the reference holds its end values).
        """
        if isinstance(X, np.ndarray):
            return self._at_array(X)
        return self._at_scalar(float(X))

    def _at_scalar(self, X: float) -> ReferencePoint:
        xs = self._x_list
        n = len(xs)
        if X <= xs[0]:
            X, k = xs[0], 0
        elif X >= xs[-1]:
            X, k = xs[-1], n - 2
        else:
            k = bisect.bisect_right(xs, X) - 1
        k = min(k, n - 2)
        if xs[k + 1] == xs[k]:  # only at the last row pair; step back to a real segment
            k -= 1
        h0 = xs[k + 1] - xs[k]
        s = (X - xs[k]) / h0
        return _hermite_point(s, h0, k, *self._cols)

    def _at_array(self, X: np.ndarray) -> ReferencePoint:
        X = np.clip(np.asarray(X, float), self.X[0], self.X[-1])
        seg_start = self.X[:-1]
        seg_len = np.diff(self.X)
        k = np.searchsorted(self.X, X, side="right") - 1
        k = np.clip(k, 0, len(self.X) - 2)
        k = np.where(seg_len[k] == 0.0, k - 1, k)
        h0 = seg_len[k]
        s = (X - seg_start[k]) / h0
        cols = self._cols_array
        return _hermite_point(s, h0, k, *cols)

    def dynamics_residual(self, aircraft: Aircraft) -> float:
        """Largest residual of Eqs. 17-19 over the table (dimensionless).

        The largest of (a) |dV_dX - f_V| and |dgamma_dX - f_gamma| at every row, with the row's
        controls (Eqs. 18-19), and (b) the integration defect of each state column against its
        derivative column over every segment, by the trapezoid rule,
        |y[k+1] - y[k] - (X[k+1] - X[k]) (y'[k] + y'[k+1]) / 2|, for y = h (y' = tan gamma, Eq. 17),
        V and gamma. For an exact solution that defect is step^3 |y'''| / 12, about 1e-11 here.
        """
        terms = aircraft.state_terms(self.h, self.V)
        f_v, f_gamma = path_rates(terms, self.V, self.gamma, self.eta, self.alpha)
        worst = max(float(np.max(np.abs(f_v - self.dV))), float(np.max(np.abs(f_gamma - self.dgamma))))
        dx = np.diff(self.X)
        for y, dy in ((self.h, np.tan(self.gamma)), (self.V, self.dV), (self.gamma, self.dgamma)):
            defect = np.diff(y) - 0.5 * dx * (dy[:-1] + dy[1:])
            worst = max(worst, float(np.max(np.abs(defect))))
        return worst

    # -- file format -----------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the table as CSV with a one-line JSON header.

        Format ``tf-reference-table/1``: line 1 is ``# `` followed by a JSON object (``format``,
        ``columns``, ``units`` and the generation summary); line 2 is the comma-separated column names
        of :data:`TABLE_COLUMNS`; each further line is one row, every value written with ``repr``
        (shortest round-trip float), so a load reproduces the table bit for bit.
        """
        path = Path(path)
        header = {
            "format": TABLE_FORMAT,
            "columns": list(TABLE_COLUMNS),
            "units": {
                "X": "g x / v_s^2 (Eq. 20)",
                "t_s": "s",
                "h": "g y / v_s^2",
                "V": "v / v_s (Mach)",
                "gamma": "rad",
                "eta": "1",
                "alpha": "rad",
                "dV_dX": "dV/dX",
                "dgamma_dX": "rad per unit X",
            },
            "rows": int(len(self.X)),
            "length_scale_ft": LENGTH_SCALE_FT,
            "speed_of_sound_fps": SPEED_OF_SOUND_FTPS,
            **self.metadata,
        }
        data = np.column_stack(
            [self.X, self.t_s, self.h, self.V, self.gamma, self.eta, self.alpha, self.dV, self.dgamma]
        )
        lines = ["# " + json.dumps(header, sort_keys=True), ",".join(TABLE_COLUMNS)]
        lines.extend(",".join(repr(v) for v in row) for row in data.tolist())
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return path

    @classmethod
    def load(cls, path: str | Path) -> ReferenceTable:
        """Read a table written by :meth:`save`; malformed files raise :class:`InputError` with the line."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise InputError(f"{path}: cannot read reference table ({exc.strerror})") from exc
        lines = text.splitlines()
        if not lines or not lines[0].startswith("# "):
            raise InputError(f"{path}: line 1: expected '# ' and a JSON header of format {TABLE_FORMAT}")
        try:
            header = json.loads(lines[0][2:])
        except json.JSONDecodeError as exc:
            raise InputError(f"{path}: line 1: header is not valid JSON ({exc.msg})") from exc
        if header.get("format") != TABLE_FORMAT:
            raise InputError(f"{path}: line 1: format {header.get('format')!r}, expected {TABLE_FORMAT!r}")
        if len(lines) < 2 or lines[1].split(",") != list(TABLE_COLUMNS):
            raise InputError(f"{path}: line 2: columns must be {','.join(TABLE_COLUMNS)}")
        rows = []
        for number, line in enumerate(lines[2:], start=3):
            parts = line.split(",")
            if len(parts) != len(TABLE_COLUMNS):
                raise InputError(f"{path}: line {number}: {len(parts)} values, expected {len(TABLE_COLUMNS)}")
            try:
                rows.append([float(p) for p in parts])
            except ValueError as exc:
                raise InputError(f"{path}: line {number}: {exc}") from exc
        expected = header.get("rows")
        if not isinstance(expected, int) or len(rows) != expected:
            raise InputError(
                f"{path}: line {len(lines) + 1}: {len(rows)} rows, but the header says {expected!r} "
                "(truncated or edited file)"
            )
        data = np.array(rows, dtype=float).reshape(-1, len(TABLE_COLUMNS)).T
        metadata = {k: v for k, v in header.items() if k not in ("format", "columns", "units", "rows")}
        try:
            return cls(*data, metadata=metadata)
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from exc


def _hermite_point(s, h0, k, hc, hd, hdd, vc, vd, gc, gd, ec, ac, ad) -> ReferencePoint:
    """Hermite interpolation on segment k at local coordinate s in [0, 1] (see ReferenceTable)."""
    k1 = k + 1
    s2 = s * s
    s3 = s2 * s
    # cubic Hermite basis and derivatives (d/ds)
    h00 = 2 * s3 - 3 * s2 + 1
    h10 = s3 - 2 * s2 + s
    h01 = -2 * s3 + 3 * s2
    h11 = s3 - s2
    d00 = (6 * s2 - 6 * s) / h0
    d10 = 3 * s2 - 4 * s + 1
    d01 = (-6 * s2 + 6 * s) / h0
    d11 = 3 * s2 - 2 * s
    V = h00 * vc[k] + h10 * h0 * vd[k] + h01 * vc[k1] + h11 * h0 * vd[k1]
    dV = d00 * vc[k] + d10 * vd[k] + d01 * vc[k1] + d11 * vd[k1]
    gamma = h00 * gc[k] + h10 * h0 * gd[k] + h01 * gc[k1] + h11 * h0 * gd[k1]
    dgamma = d00 * gc[k] + d10 * gd[k] + d01 * gc[k1] + d11 * gd[k1]
    # quintic Hermite for h with (h, h', h'') at both ends
    s4 = s3 * s
    s5 = s4 * s
    q0 = 1 - 10 * s3 + 15 * s4 - 6 * s5
    q1 = s - 6 * s3 + 8 * s4 - 3 * s5
    q2 = 0.5 * (s2 - 3 * s3 + 3 * s4 - s5)
    q3 = 10 * s3 - 15 * s4 + 6 * s5
    q4 = -4 * s3 + 7 * s4 - 3 * s5
    q5 = 0.5 * (s3 - 2 * s4 + s5)
    p0 = -30 * s2 + 60 * s3 - 30 * s4
    p1 = 1 - 18 * s2 + 32 * s3 - 15 * s4
    p2 = 0.5 * (2 * s - 9 * s2 + 12 * s3 - 5 * s4)
    p3 = 30 * s2 - 60 * s3 + 30 * s4
    p4 = -12 * s2 + 28 * s3 - 15 * s4
    p5 = 0.5 * (3 * s2 - 8 * s3 + 5 * s4)
    r0 = -60 * s + 180 * s2 - 120 * s3
    r1 = -36 * s + 96 * s2 - 60 * s3
    r2 = 0.5 * (2 - 18 * s + 36 * s2 - 20 * s3)
    r3 = 60 * s - 180 * s2 + 120 * s3
    r4 = -24 * s + 84 * s2 - 60 * s3
    r5 = 0.5 * (6 * s - 24 * s2 + 20 * s3)
    a0, a1, a2 = hc[k], hd[k] * h0, hdd[k] * h0 * h0
    b0, b1, b2 = hc[k1], hd[k1] * h0, hdd[k1] * h0 * h0
    h = q0 * a0 + q1 * a1 + q2 * a2 + q3 * b0 + q4 * b1 + q5 * b2
    dh = (p0 * a0 + p1 * a1 + p2 * a2 + p3 * b0 + p4 * b1 + p5 * b2) / h0
    d2h = (r0 * a0 + r1 * a1 + r2 * a2 + r3 * b0 + r4 * b1 + r5 * b2) / (h0 * h0)
    eta = (1 - s) * ec[k] + s * ec[k1]
    alpha = h00 * ac[k] + h10 * h0 * ad[k] + h01 * ac[k1] + h11 * h0 * ad[k1]
    return ReferencePoint(h, V, gamma, eta, alpha, dh, dV, dgamma, d2h)


@dataclass(frozen=True)
class Candidate:
    """One feasible bang-bang structure found by :class:`ReferenceGenerator`."""

    levels: tuple[float, float]
    """Throttle before and after the switch."""
    switch_X: float
    """Switch point, dimensionless X."""
    flight_time_s: float
    cost_J: float
    """Eq. 27 (= phi * tau_f with h = F)."""


class ReferenceGenerator:
    """Inverse-dynamics reference generation (a problem object: set up once, then :meth:`generate`).

    Parameters
    ----------
    aircraft : Aircraft
    terrain : Terrain
        Gives F, F', F'' in dimensionless units (``terrain.profile(X)``).
    problem : ReferenceProblem
    """

    def __init__(self, aircraft: Aircraft, terrain: Terrain, problem: ReferenceProblem | None = None) -> None:
        self.aircraft = aircraft
        self.terrain = terrain
        self.problem = problem or ReferenceProblem()
        p = self.problem
        self.x_final = ft_to_dimensionless(terrain.x_final_ft)
        self.n_steps = max(1, math.ceil(self.x_final / p.step - 1e-9))
        self.nodes = np.linspace(0.0, self.x_final, self.n_steps + 1)
        self._check_boundaries()
        self.V0 = p.initial_speed_fps / SPEED_OF_SOUND_FTPS
        self.Vf = p.final_speed_fps / SPEED_OF_SOUND_FTPS

    def _check_boundaries(self) -> None:
        p = self.problem
        ends = np.array([0.0, self.x_final])
        F, FX, _ = self.terrain.profile(ends)
        for label, value_ft, F_ft in (
            ("initial_altitude_ft", p.initial_altitude_ft, F[0] * LENGTH_SCALE_FT),
            ("final_altitude_ft", p.final_altitude_ft, F[1] * LENGTH_SCALE_FT),
        ):
            if abs(value_ft - F_ft) > p.boundary_tolerance_ft:
                raise TrajectoryError(
                    f"reference problem {label} = {value_ft:g} ft but the terrain-plus-clearance there is "
                    f"{F_ft:.6f} ft: the inverse-dynamics reference flies h* = F exactly (tolerance "
                    f"{p.boundary_tolerance_ft:g} ft)"
                )
        for label, value_deg, slope in (
            ("initial_gamma_deg", p.initial_gamma_deg, FX[0]),
            ("final_gamma_deg", p.final_gamma_deg, FX[1]),
        ):
            if abs(math.radians(value_deg) - math.atan(slope)) > 1e-9:
                raise TrajectoryError(
                    f"reference problem {label} = {value_deg:g} deg but the terrain slope there gives "
                    f"{math.degrees(math.atan(slope)):.6f} deg (gamma* = atan F')"
                )

    # -- integration --------------------------------------------------------------------------------
    def _terrain_at(self, X: np.ndarray):
        F, FX, FXX = self.terrain.profile(X)
        return F, np.arctan(FX), FXX / (1.0 + FX * FX)

    def _rate(self, h, gamma, gamma_rate, V, eta, alpha_guess):
        """(V', alpha, tau') at one point of the terrain for speed V (Eqs. 18-19 inverted)."""
        terms = self.aircraft.state_terms(h, V)
        alpha = trim_alpha(terms, V, gamma, gamma_rate, eta, alpha_guess)
        f_v, _ = path_rates(terms, V, gamma, eta, alpha)
        return f_v, alpha, 1.0 / (V * math.cos(gamma))

    def _integrate(self, X: np.ndarray, V_start: float, eta: float) -> _Pass:
        """RK4 of (V, tau) over the nodes ``X`` (increasing or decreasing), throttle ``eta``."""
        n = len(X)
        F, gam, grate = self._terrain_at(X)
        Xm = 0.5 * (X[:-1] + X[1:])
        Fm, gamm, gratem = self._terrain_at(Xm)
        F, gam, grate = F.tolist(), gam.tolist(), grate.tolist()
        Fm, gamm, gratem = Fm.tolist(), gamm.tolist(), gratem.tolist()
        xs = X.tolist()
        V_out = [0.0] * n
        tau_out = [0.0] * n
        a_out = [0.0] * n
        dv_out = [0.0] * n
        rate = self._rate
        V, tau, alpha = V_start, 0.0, 0.0
        for k in range(n - 1):
            s = xs[k + 1] - xs[k]
            k1v, alpha, k1t = rate(F[k], gam[k], grate[k], V, eta, alpha)
            V_out[k], tau_out[k], a_out[k], dv_out[k] = V, tau, alpha, k1v
            k2v, a2, k2t = rate(Fm[k], gamm[k], gratem[k], V + 0.5 * s * k1v, eta, alpha)
            k3v, _, k3t = rate(Fm[k], gamm[k], gratem[k], V + 0.5 * s * k2v, eta, a2)
            k4v, _, k4t = rate(F[k + 1], gam[k + 1], grate[k + 1], V + s * k3v, eta, a2)
            V += s / 6.0 * (k1v + 2.0 * (k2v + k3v) + k4v)
            tau += s / 6.0 * (k1t + 2.0 * (k2t + k3t) + k4t)
            if not (V > 0.0 and math.isfinite(V)):
                raise TrajectoryError(f"reference speed became {V!r} at X = {xs[k + 1]:.6f} with eta = {eta}")
        k1v, alpha, _ = rate(F[-1], gam[-1], grate[-1], V, eta, alpha)
        V_out[-1], tau_out[-1], a_out[-1], dv_out[-1] = V, tau, alpha, k1v
        return _Pass(X, np.array(V_out), np.array(tau_out), np.array(a_out), np.array(dv_out))

    # -- search ---------------------------------------------------------------------------------------
    def _crossings(self, fwd: _Pass, bwd_rev: _Pass) -> list[float]:
        """X where the forward and backward speed curves cross (cubic Hermite root on each segment)."""
        d = fwd.V - bwd_rev.V
        dd = fwd.dV - bwd_rev.dV
        roots = []
        X = fwd.X
        idx = np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) <= 0.0)[0]
        for k in idx.tolist():
            if d[k] == 0.0 and k > 0 and d[k - 1] == 0.0:
                continue
            h0 = X[k + 1] - X[k]
            lo, hi = 0.0, 1.0
            f_lo = d[k]
            for _ in range(60):  # bisection on the Hermite difference: robust and plenty fast
                mid = 0.5 * (lo + hi)
                f_mid = _hermite_scalar(mid, h0, d[k], dd[k], d[k + 1], dd[k + 1])
                if (f_mid <= 0.0) == (f_lo <= 0.0):
                    lo, f_lo = mid, f_mid
                else:
                    hi = mid
            roots.append(X[k] + 0.5 * (lo + hi) * h0)
        return sorted(set(roots))

    def candidates(self, nodes: np.ndarray | None = None) -> tuple[list[Candidate], dict]:
        """All one-switch bang-bang trajectories that meet both speed boundary conditions.

        Each structure (high->low and low->high) is a forward pass from V(0) with the first level and
        a backward pass from V(x_f) with the second; every crossing of the two speed curves is a
        switching point that meets both boundary conditions. ``nodes`` defaults to the fine grid.
        """
        p = self.problem
        nodes = self.nodes if nodes is None else nodes
        fwd = {eta: self._integrate(nodes, self.V0, eta) for eta in (p.eta_high, p.eta_low)}
        bwd = {eta: self._backward(nodes, eta) for eta in (p.eta_high, p.eta_low)}
        result = []
        for first, second in ((p.eta_high, p.eta_low), (p.eta_low, p.eta_high)):
            for xs in self._crossings(fwd[first], bwd[second]):
                table = self._assemble(fwd[first], bwd[second], first, second, xs)
                result.append(
                    Candidate(
                        (first, second), xs, table.flight_time_s, p.phi * table.flight_time_s / TIME_SCALE_S
                    )
                )
        return result, {"forward": fwd, "backward": bwd}

    def _backward(self, nodes: np.ndarray, eta: float) -> _Pass:
        b = self._integrate(nodes[::-1], self.Vf, eta)
        return _Pass(*(np.asarray(c)[::-1] for c in b))

    def _refine(self, coarse: Candidate, coarse_step: float) -> tuple[_Pass, _Pass, float]:
        """Fine passes around a coarse switch estimate, and the fine switch point."""
        first, second = coarse.levels
        nodes = self.nodes
        margin = 5.0 * coarse_step
        k_hi = int(min(len(nodes) - 1, np.searchsorted(nodes, coarse.switch_X + margin)))
        k_lo = int(max(0, np.searchsorted(nodes, coarse.switch_X - margin) - 1))
        f = self._integrate(nodes[: k_hi + 1], self.V0, first)
        b = self._backward(nodes[k_lo:], second)
        nan = np.full(len(nodes), np.nan)

        def widen(part: _Pass, sl: slice) -> _Pass:
            cols = []
            for c in part[1:]:
                full = nan.copy()
                full[sl] = c
                cols.append(full)
            return _Pass(nodes, *cols)

        fwd = widen(f, slice(0, k_hi + 1))
        bwd = widen(b, slice(k_lo, len(nodes)))
        overlap = slice(k_lo, k_hi + 1)
        local = self._crossings(_Pass(*(c[overlap] for c in fwd)), _Pass(*(c[overlap] for c in bwd)))
        if not local:
            raise TrajectoryError("switch point lost between the coarse and the fine pass; reduce step")
        xs = min(local, key=lambda x: abs(x - coarse.switch_X))
        return fwd, bwd, xs

    def _assemble(self, fwd: _Pass, bwd: _Pass, first: float, second: float, xs: float) -> ReferenceTable:
        X = fwd.X
        k = int(np.searchsorted(X, xs, side="right") - 1)
        k = min(max(k, 0), len(X) - 2)
        # partial RK4 steps to land exactly on the switch from both sides
        left = self._integrate(np.array([X[k], xs]), float(fwd.V[k]), first) if xs > X[k] else None
        right = (
            self._integrate(np.array([X[k + 1], xs]), float(bwd.V[k + 1]), second) if xs < X[k + 1] else None
        )
        V_left = float(left.V[-1]) if left else float(fwd.V[k])
        V_right = float(right.V[-1]) if right else float(bwd.V[k + 1])
        F_s, gam_s, grate_s = (float(c[0]) for c in self._terrain_at(np.array([xs])))
        dv_l, alpha_l, _ = self._rate(F_s, gam_s, grate_s, V_left, first, float(fwd.alpha[k]))
        dv_r, alpha_r, _ = self._rate(F_s, gam_s, grate_s, V_right, second, float(fwd.alpha[k]))
        tau_sw = float(fwd.tau[k]) + (float(left.tau[-1]) if left else 0.0)
        # backward pass tau runs negative from x_f; shift so it continues from the switch
        tau_b_at_sw = float(bwd.tau[k + 1]) + (float(right.tau[-1]) if right else 0.0)
        iL = slice(0, k + 1) if xs > X[k] else slice(0, k)
        iR = slice(k + 1, len(X)) if xs < X[k + 1] else slice(k + 2, len(X))
        cols_X = np.concatenate([X[iL], [xs, xs], X[iR]])
        V = np.concatenate([fwd.V[iL], [V_left, V_right], bwd.V[iR]])
        tau = np.concatenate([fwd.tau[iL], [tau_sw, tau_sw], tau_sw + (bwd.tau[iR] - tau_b_at_sw)])
        alpha = np.concatenate([fwd.alpha[iL], [alpha_l, alpha_r], bwd.alpha[iR]])
        dV = np.concatenate([fwd.dV[iL], [dv_l, dv_r], bwd.dV[iR]])
        eta = np.concatenate([np.full(len(X[iL]) + 1, first), np.full(len(X[iR]) + 1, second)])
        F, gam, grate = self._terrain_at(cols_X)
        return ReferenceTable(cols_X, tau * TIME_SCALE_S, F, V, gam, eta, alpha, dV, grate)

    def generate(self) -> ReferenceTable:
        """The least-J one-switch reference; raises :class:`TrajectoryError` if none is feasible.

        The structures are compared on a grid ten times coarser (J to about 1e-9), then the chosen
        one is recomputed on the fine grid around its switching point.
        """
        p = self.problem
        n_coarse = max(4, math.ceil(self.n_steps / 10))
        coarse_nodes = np.linspace(0.0, self.x_final, n_coarse + 1)
        cands, _ = self.candidates(coarse_nodes)
        if not cands:
            raise TrajectoryError(
                "no one-switch bang-bang throttle in the band "
                f"[{p.eta_low:g}, {p.eta_high:g}] reaches v(x_f) = {p.final_speed_fps:g} ft/s from "
                f"v(0) = {p.initial_speed_fps:g} ft/s over this terrain"
            )
        best = min(cands, key=lambda c: c.cost_J)
        fwd, bwd, xs = self._refine(best, self.x_final / n_coarse)
        table = self._assemble(fwd, bwd, best.levels[0], best.levels[1], xs)
        alpha_lo, alpha_hi = float(table.alpha.min()), float(table.alpha.max())
        if alpha_lo < self.aircraft.alpha_min_rad or alpha_hi > self.aircraft.alpha_max_rad:
            raise TrajectoryError(
                f"reference alpha* spans [{math.degrees(alpha_lo):.3f}, {math.degrees(alpha_hi):.3f}] deg, "
                f"outside the bounds [{math.degrees(self.aircraft.alpha_min_rad):g}, "
                f"{math.degrees(self.aircraft.alpha_max_rad):g}] deg (Eq. 43)"
            )
        metadata = {
            "flight_time_s": table.flight_time_s,
            "cost_J": p.phi * table.flight_time_s / TIME_SCALE_S,
            "switch_points_ft": [xs * LENGTH_SCALE_FT],
            "throttle_levels": list(best.levels),
            "final_mach": float(table.V[-1]),
            "candidates": [
                {
                    "levels": list(c.levels),
                    "switch_ft": c.switch_X * LENGTH_SCALE_FT,
                    "flight_time_s": c.flight_time_s,
                    "cost_J": c.cost_J,
                }
                for c in cands
            ],
            "problem": asdict(p),
        }
        return ReferenceTable(
            table.X,
            table.t_s,
            table.h,
            table.V,
            table.gamma,
            table.eta,
            table.alpha,
            table.dV,
            table.dgamma,
            metadata=metadata,
        )

    # -- independent check ------------------------------------------------------------------------
    def piecewise_flight(self, levels: Sequence[float], n_steps: int = 2000) -> tuple[float, float]:
        """Flight with a piecewise-constant throttle on equal downrange intervals (coarse RK4).

        Returns (final Mach, flight time s); used by :func:`direct_piecewise_optimum`.
        """
        levels = list(levels)
        edges = np.linspace(0.0, self.x_final, len(levels) + 1)
        per = max(1, n_steps // len(levels))
        V, tau = self.V0, 0.0
        for i, eta in enumerate(levels):
            seg = self._integrate(np.linspace(edges[i], edges[i + 1], per + 1), V, float(eta))
            V, tau = float(seg.V[-1]), tau + float(seg.tau[-1])
        return V, tau * TIME_SCALE_S


def _piecewise_gradient(y: np.ndarray, X: np.ndarray) -> np.ndarray:
    """dy/dX by second-order differences within each run of increasing X (a switch splits runs)."""
    out = np.zeros_like(y)
    cuts = np.concatenate([[0], np.nonzero(np.diff(X) == 0.0)[0] + 1, [len(X)]])
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        if b - a >= 3:
            out[a:b] = np.gradient(y[a:b], X[a:b], edge_order=2)
        elif b - a == 2:
            out[a:b] = (y[a + 1] - y[a]) / (X[a + 1] - X[a])
    return out


def _hermite_scalar(s, h0, y0, d0, y1, d1):
    s2 = s * s
    s3 = s2 * s
    return (
        (2 * s3 - 3 * s2 + 1) * y0
        + (s3 - 2 * s2 + s) * h0 * d0
        + (-2 * s3 + 3 * s2) * y1
        + (s3 - s2) * h0 * d1
    )


def direct_piecewise_optimum(generator: ReferenceGenerator, n_pieces: int = 6, n_steps: int = 1200):
    """Direct optimisation of a piecewise-constant throttle in the band (SLSQP), as an independent check.

    Minimises the flight time (J / phi of Eq. 27 with h = F) over ``n_pieces`` throttle levels on equal
    downrange intervals, subject to V(x_f) = V_f. Returns (levels, flight time s, final Mach).
    """
    from scipy.optimize import minimize

    p = generator.problem

    def run(z):
        return generator.piecewise_flight(z, n_steps)

    cache: dict[tuple, tuple[float, float]] = {}

    def cached(z):
        key = tuple(np.round(z, 12))
        if key not in cache:
            cache[key] = run(z)
        return cache[key]

    z0 = np.full(n_pieces, 0.5 * (p.eta_low + p.eta_high))
    res = minimize(
        lambda z: cached(z)[1],
        z0,
        method="SLSQP",
        bounds=[(p.eta_low, p.eta_high)] * n_pieces,
        constraints=[{"type": "eq", "fun": lambda z: cached(z)[0] - generator.Vf}],
        options={"maxiter": 60, "ftol": 1e-10},
    )
    V_f, t_f = run(res.x)
    return res.x, t_f, V_f
