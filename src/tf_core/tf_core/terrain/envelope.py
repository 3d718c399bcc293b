r"""The lowest safe profile F(x) over a raw ground profile: a linear programme, then exact C^2.

Terrain following exists to fly low, so F is the *lowest* curve that

* keeps at least the set clearance ``c`` over the raw ground g everywhere: ``F >= g + c``;
* respects the slope limit ``|F'| <= tan(max_slope)``;
* respects separate pull-up and push-over curvature limits ``-k_push <= F'' <= k_pull``. From
  load-factor limits at a flight speed v (:meth:`ProfileLimits.from_load_factors`), a climb or dive
  of curvature k needs a normal load factor ``n = cos(gamma) + v^2 k / g``, so with ``cos(gamma) <= 1``
  the bounds ``k_pull = (n_pull - 1) g / v^2`` and ``k_push = (1 - n_push) g / v^2`` keep the
  manoeuvre inside the load factors; and since the path's true curvature is
  ``F'' / (1 + F'^2)^{3/2} <= |F''|``, a bound on F'' bounds it too.

**Construction** (:class:`EnvelopeTerrain`). F is a uniform cubic B-spline with knot spacing
``knot_spacing_ft`` (C^2 everywhere, which the inverse-dynamics reference needs: it takes
gamma*' from F''). Its properties are linear in the control points P_j, and exact for the whole curve,
not only at grid points:

* ``F'`` is the quadratic B-spline with coefficients ``(P_{j+1} - P_j) / h``, so by the convex-hull
  property ``|F'| <= max |P_{j+1} - P_j| / h``;
* ``F''`` is the linear B-spline with coefficients ``(P_{j-1} - 2 P_j + P_{j+1}) / h^2`` (its values
  at the knots), so the curvature bounds on those coefficients hold everywhere;
* ``F(x)`` at a sample or a knot is a fixed combination of four control points.

The control points minimise the mean of F at the knots (the mean height; :func:`scipy.optimize.linprog`,
HiGHS) subject to F >= g + c at every raw sample and every knot and the slope and curvature bounds.
Between constraint points F could sag below the chords of the raw ground by up to ``k_pull d^2 / 8``
(d the spacing), so each constraint carries that margin (0.003 ft for 20 ft spacing); the largest
deficit is then checked exactly (cubic minus chord on every interval) and, should rounding leave one,
F lifted by it, so ``F >= g + c`` holds for the piecewise-linear ground everywhere.

**Independent check** (:func:`lp_optimum`): the same limits posed on point values on a fine uniform
grid with finite differences, the classical discretisation; its optimum bounds what any profile with
those limits can reach. The tests and ``benchmarks/bench_terrain.py`` compare the two.

A local feature affects the profile only locally: a spike of height H rises and falls again within
about ``2 (H / tan(max_slope) + tan(max_slope) / k_push)`` of it, and the LP has no reason to move
F anywhere else (lowering is always preferred and the constraints are local).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import sparse
from scipy.interpolate import BSpline, PPoly
from scipy.optimize import linprog

from ..errors import InputError
from ..parameters import TERRAIN
from ..units import G_FTPS2
from .base import _ARRAY, FloatOrArray, _PiecewiseCubic, _TerrainBase, held_outside
from .ground import RawGround
from .validation import _FieldError, _range_error

DEFAULT_KNOT_SPACING_FT: float = TERRAIN["knot_spacing_ft"].default
"""Knot spacing of the profile's B-spline, ft (the LP has one unknown per knot)."""

BIND_TOLERANCE: float = 1e-6
"""Relative tolerance for "the limit binds here" (slope or curvature at its bound)."""


@dataclass(frozen=True)
class ProfileLimits:
    """Clearance, slope and curvature limits of a terrain-following profile (ft units).

    Attributes
    ----------
    clearance_ft : float
        Set clearance over the raw ground, ft, >= 0.
    max_slope_deg : float
        ``|atan F'|`` limit, deg, in (0, 45).
    pull_up_curvature_per_ft : float
        Largest ``F''`` (climbing out of a valley, pull-up), 1/ft, > 0.
    push_over_curvature_per_ft : float
        Largest ``-F''`` (over a crest, push-over), 1/ft, > 0.
    """

    clearance_ft: float
    max_slope_deg: float
    pull_up_curvature_per_ft: float
    push_over_curvature_per_ft: float
    curvature_rate_per_ft2: float | None = None
    """Optional limit on ``|F^(3)|``, 1/ft^2 (a load-factor rate at the flight speed, ``n' g / v^3``):
    keeps the curvature from switching between its bounds every few samples, which the lowest profile
    otherwise does over rough ground. None: no limit."""

    def __post_init__(self) -> None:
        for name in (
            "clearance_ft",
            "max_slope_deg",
            "pull_up_curvature_per_ft",
            "push_over_curvature_per_ft",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise _FieldError(name, f"{value!r} is not a finite number")
        # ranges: tf_core.parameters.TERRAIN (config/terrain.yaml's profile.* keys)
        for name, key in (
            ("clearance_ft", "clearance_ft"),
            ("max_slope_deg", "max_slope_deg"),
            ("pull_up_curvature_per_ft", "pull_up_per_ft"),
            ("push_over_curvature_per_ft", "push_over_per_ft"),
        ):
            err = _range_error(key, getattr(self, name), f"{getattr(self, name):g}", name)
            if err is not None:
                raise err
        rate = self.curvature_rate_per_ft2
        err = (
            None
            if rate is None
            else _range_error("rate_per_ft2", rate, f"{rate!r}", "curvature_rate_per_ft2")
        )
        if err is not None:
            raise err

    @classmethod
    def from_load_factors(
        cls,
        *,
        clearance_ft: float,
        max_slope_deg: float,
        speed_fps: float,
        pull_up_load_factor: float,
        push_over_load_factor: float,
        load_factor_rate_g_per_s: float | None = None,
    ) -> ProfileLimits:
        """Curvature limits from normal load factors at ``speed_fps``: ``(n - 1) g / v^2`` (see module);
        with a load-factor rate ``n'`` (g/s) also ``|F^(3)| <= n' g / v^3`` (d/dt = v d/dx)."""
        # ranges: tf_core.parameters.TERRAIN (config/terrain.yaml's profile.load_factors.* keys)
        for name, key, value in (
            ("speed_fps", "speed_fps", speed_fps),
            ("pull_up_load_factor", "pull_up_g", pull_up_load_factor),
            ("push_over_load_factor", "push_over_g", push_over_load_factor),
            ("load_factor_rate_g_per_s", "rate_g_per_s", load_factor_rate_g_per_s),
        ):
            err = None if value is None else _range_error(key, value, f"{value!r}", name)
            if err is not None:
                raise err
        rate = None
        if load_factor_rate_g_per_s is not None:
            rate = load_factor_rate_g_per_s * G_FTPS2 / speed_fps**3
        scale = G_FTPS2 / (speed_fps * speed_fps)
        return cls(
            clearance_ft=clearance_ft,
            max_slope_deg=max_slope_deg,
            pull_up_curvature_per_ft=(pull_up_load_factor - 1.0) * scale,
            push_over_curvature_per_ft=(1.0 - push_over_load_factor) * scale,
            curvature_rate_per_ft2=rate,
        )


def _second_difference(n: int) -> sparse.csr_matrix:
    return sparse.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(n - 2, n), format="csr")


def _first_difference(n: int) -> sparse.csr_matrix:
    return sparse.diags([-1.0, 1.0], [0, 1], shape=(n - 1, n), format="csr")


def _solve(c, a_ub, b_ub, what: str) -> npt.NDArray[np.float64]:
    res = linprog(
        c,
        A_ub=a_ub,
        b_ub=b_ub,
        bounds=(None, None),
        method="highs",
        options={"primal_feasibility_tolerance": 1e-9, "dual_feasibility_tolerance": 1e-9},
    )
    if res.status != 0:
        raise InputError(f"{what}: the linear programme failed ({res.message})")
    return res.x


def _limit_rows(n: int, h: float, limits: ProfileLimits):
    """Slope, curvature (and curvature-rate) rows ``A x <= b`` on n equally spaced unknowns (values or
    B-spline control points: for a uniform cubic B-spline the k-th differences of the control points
    over h^k are the coefficients of the k-th derivative, so the bounds hold everywhere)."""
    d1 = _first_difference(n)
    d2 = _second_difference(n)
    s = h * math.tan(math.radians(limits.max_slope_deg))
    rows = [d1, -d1, d2, -d2]
    b = [
        np.full(n - 1, s),
        np.full(n - 1, s),
        np.full(n - 2, limits.pull_up_curvature_per_ft * h * h),
        np.full(n - 2, limits.push_over_curvature_per_ft * h * h),
    ]
    if limits.curvature_rate_per_ft2 is not None:
        d3 = sparse.diags([-1.0, 3.0, -3.0, 1.0], [0, 1, 2, 3], shape=(n - 3, n), format="csr")
        rows += [d3, -d3]
        b += [np.full(n - 3, limits.curvature_rate_per_ft2 * h**3)] * 2
    return sparse.vstack(rows, format="csr"), np.concatenate(b)


def lp_optimum(
    ground: RawGround, limits: ProfileLimits, x_final_ft: float, grid_step_ft: float = 10.0
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The optimum of the same limits as a linear programme on point values (the independent check).

    Unknowns F_i on a uniform grid over ``[0, x_final_ft]`` with spacing at most ``grid_step_ft``;
    minimise ``sum F_i`` subject to ``F_i >= g(x_i) + c``, ``|F_{i+1} - F_i| <= h tan(max_slope)`` and
    ``-k_push h^2 <= F_{i-1} - 2 F_i + F_{i+1} <= k_pull h^2``. Returns (x_ft, F_ft).
    """
    n = max(3, math.ceil(x_final_ft / grid_step_ft) + 1)
    x = np.linspace(0.0, x_final_ft, n)
    h = x[1] - x[0]
    a, b = _limit_rows(n, h, limits)
    floor = ground(x) + limits.clearance_ft
    a = sparse.vstack([a, -sparse.identity(n, format="csr")], format="csr")
    b = np.concatenate([b, -floor])
    return x, _solve(np.full(n, 1.0 / n), a, b, "lowest-profile reference LP")


class EnvelopeTerrain(_PiecewiseCubic, _TerrainBase):
    """The lowest safe profile over a raw ground (see the module docstring), as a :class:`Terrain`.

    Parameters
    ----------
    ground : RawGround
        The raw ground samples; they must cover ``[0, x_final_ft]``.
    limits : ProfileLimits
    x_final_ft : float, optional
        End of the profile, ft (default: the last sample).
    knot_spacing_ft : float, optional
        Largest knot spacing of the B-spline, ft, in [1, 1000] (default 50).

    Attributes
    ----------
    ground : RawGround
        What :meth:`ground_ft` returns: the raw ground, not F minus the clearance.
    lift_ft : float
        Constant lift applied after the LP so F clears the chords between constraint points, ft.
    build_time_s : float
        Wall time of the construction (LP and checks), s.
    """

    def __init__(
        self,
        ground: RawGround,
        limits: ProfileLimits,
        x_final_ft: float | None = None,
        knot_spacing_ft: float = DEFAULT_KNOT_SPACING_FT,
    ) -> None:
        started = time.perf_counter()
        xs = ground.downrange_ft
        if x_final_ft is None:
            x_final_ft = float(xs[-1])
        err = _range_error("x_final_ft", x_final_ft, f"{x_final_ft!r}")
        if err is not None:
            raise err
        if xs[0] > 0.0 or xs[-1] < x_final_ft:
            raise _FieldError(
                "downrange_ft",
                f"samples span [{xs[0]:g}, {xs[-1]:g}] ft but must cover [0, {x_final_ft:g}] ft "
                "(first downrange_ft <= 0, last >= x_final_ft)",
            )
        err = _range_error("knot_spacing_ft", knot_spacing_ft, f"{knot_spacing_ft!r}")
        if err is not None:
            raise err
        self.ground = ground
        self.limits = limits
        self.x_final_ft = float(x_final_ft)
        self.clearance_ft = float(limits.clearance_ft)
        spans = max(3, math.ceil(self.x_final_ft / knot_spacing_ft))
        h = self.x_final_ft / spans
        self.knot_spacing_ft = h
        # Uniform knots extended by three on each side: spans + 3 control points, knot j at j h.
        t = h * np.arange(-3, spans + 4, dtype=float)
        n = spans + 3
        knots_x = h * np.arange(spans + 1, dtype=float)
        inside = (xs > 0.0) & (xs < self.x_final_ft)
        points = np.union1d(knots_x, xs[inside])
        basis = BSpline.design_matrix(points, t, 3).tocsr()
        a_lim, b_lim = _limit_rows(n, h, limits)
        # Between two constraint points F - chord has second derivative <= k_pull, so it sags below
        # the line through its end values by at most k_pull d^2 / 8 (d the longer neighbouring
        # interval): that margin keeps F above the chords in between.
        gaps = np.diff(points)
        d = np.maximum(np.append(gaps, 0.0), np.insert(gaps, 0, 0.0))
        floor = ground(points) + limits.clearance_ft + limits.pull_up_curvature_per_ft * d * d / 8.0
        a = sparse.vstack([a_lim, -basis], format="csr")
        b = np.concatenate([b_lim, -floor])
        knot_basis = BSpline.design_matrix(knots_x, t, 3)
        objective = np.asarray(knot_basis.sum(axis=0)).ravel() / len(knots_x)
        control = _solve(objective, a, b, "lowest safe profile")
        spline = BSpline(t, control, 3, extrapolate=False)
        pp = PPoly.from_spline(spline)
        # Pieces on [0, x_final_ft] only (from_spline keeps the padding intervals too).
        keep = slice(3, 3 + spans)
        breaks = pp.x[:-1][keep]
        coeffs = pp.c[:, keep]
        # Local form a0 + a1 d + a2 d^2 + a3 d^3 (PPoly stores the highest power first).
        a3, a2, a1, a0 = (np.array(c) for c in coeffs)
        self._breaks = breaks.copy()
        self._coeffs = (a0, a1, a2, a3)
        self.lift_ft = max(0.0, self._deficit_below_chords())
        a0 = a0 + self.lift_ft
        self._coeffs = (a0, a1, a2, a3)
        self._breaks_list = self._breaks.tolist()
        self._coeffs_lists = tuple(c.tolist() for c in self._coeffs)
        self._n_pieces = len(self._breaks_list)
        self.build_time_s = time.perf_counter() - started

    def __repr__(self) -> str:
        return (
            f"EnvelopeTerrain({self.ground!r}, {self.limits!r}, x_final_ft={self.x_final_ft!r}, "
            f"knot_spacing_ft={self.knot_spacing_ft!r})"
        )

    # -- evaluation: the piecewise cubic of SampledTerrain (_PiecewiseCubic._evaluate) -------------
    def profile_ft(self, x_ft: FloatOrArray) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        """F (ft), dF/dx and d2F/dx2 (1/ft); held with zero slope and curvature outside [0, x_f]."""
        return held_outside(self._evaluate, x_ft, self.x_final_ft)

    def ground_ft(self, x_ft: FloatOrArray) -> FloatOrArray:
        """The raw ground (ft) at ``x_ft``: linear between the samples, not ``F - clearance``."""
        return self.ground(x_ft)

    def _deficit_below_chords(self) -> float:
        """Largest ``g + c - F`` over [0, x_f] for the piecewise-linear g, found exactly per interval."""
        xs = self.ground.downrange_ft
        inside = xs[(xs > 0.0) & (xs < self.x_final_ft)]
        edges = np.union1d(np.append(self._breaks, self.x_final_ft), inside)
        left = edges[:-1]
        f, d1, d2 = self._evaluate(_ARRAY, left)
        i = np.clip(np.searchsorted(self._breaks, left, side="right") - 1, 0, len(self._breaks) - 1)
        d3 = 6.0 * self._coeffs[3][i]
        g = self.ground(edges) + self.clearance_ft
        chord = np.diff(g) / np.diff(edges)
        diff = PPoly(np.vstack([d3 / 6.0, d2 / 2.0, d1 - chord, f - g[:-1]]), edges)
        critical = diff.derivative().roots(extrapolate=False)
        candidates = np.concatenate([edges, critical[np.isfinite(critical)]])
        return float(-np.min(diff(candidates)))

    # -- what smoothing costs ---------------------------------------------------------------------
    def smoothing_cost(self, step_ft: float = 5.0) -> dict:
        """Extra height over ground + clearance and where the limits bind, on a uniform grid.

        Returns a JSON-ready mapping: ``mean_extra_ft`` and ``max_extra_ft`` (with its ``_x_ft``) of
        ``F - (g + c)``; ``min_clearance_ft`` (lowest ``F - g``, >= c); ``max_slope_deg``,
        ``max_pull_up_curvature_per_ft``, ``max_push_over_curvature_per_ft`` reached; and
        ``binding_ft``: downrange intervals [[x0, x1], ...] where the slope, pull-up or push-over
        limit is active, and the share of the track where F rides on ground + clearance (within 1 ft).
        """
        from ..metrics import intervals

        n = max(2, math.ceil(self.x_final_ft / step_ft) + 1)
        x = np.linspace(0.0, self.x_final_ft, n)
        f, d1, d2 = self.profile_ft(x)
        extra = f - self.ground(x) - self.clearance_ft
        lim = self.limits
        slope_lim = math.tan(math.radians(lim.max_slope_deg))
        tol = 1e-3  # a limit counts as binding within 0.1 % of it
        return {
            "mean_extra_ft": float(extra.mean()),
            "max_extra_ft": float(extra.max()),
            "max_extra_x_ft": float(x[int(np.argmax(extra))]),
            "min_clearance_ft": float((extra + self.clearance_ft).min()),
            "max_slope_deg": math.degrees(math.atan(float(np.abs(d1).max()))),
            "max_pull_up_curvature_per_ft": float(max(d2.max(), 0.0)),
            "max_push_over_curvature_per_ft": float(max(-d2.min(), 0.0)),
            "on_ground_share": float(np.mean(extra < 1.0)),
            "binding_ft": {
                "slope": intervals(x, np.abs(d1) >= slope_lim * (1 - tol)),
                "pull_up": intervals(x, d2 >= lim.pull_up_curvature_per_ft * (1 - tol)),
                "push_over": intervals(x, -d2 >= lim.push_over_curvature_per_ft * (1 - tol)),
            },
            "lift_ft": self.lift_ft,
            "knot_spacing_ft": self.knot_spacing_ft,
            "build_time_s": self.build_time_s,
        }

    def content_hash(self) -> str:
        """Hash of what defines the profile: the ground samples, the limits, x_f and the knots."""
        import hashlib

        digest = hashlib.sha256(self.ground.content_hash().encode())
        digest.update(repr((self.limits, self.x_final_ft, self.knot_spacing_ft)).encode())
        return digest.hexdigest()


def mean_extra_ft(
    x: npt.NDArray[np.float64], f: npt.NDArray[np.float64], ground: RawGround, clearance_ft: float
) -> float:
    """Mean of ``F - (g + c)`` over the points ``x`` (ft): the height smoothing costs."""
    return float(np.mean(f - ground(x) - clearance_ft))
