"""A terrain from a sampled elevation profile: a smoothing spline fitted to slope and curvature limits.

:class:`SampledTerrain` fits a cubic smoothing spline to the samples (any spacing), raises its smoothing
until the slope and curvature limits hold (:meth:`SampledTerrain._fit_within_limits`, with the exact
extremes of the pieces from :func:`_slope_curvature_extremes`), rests it on the peaks by upper-envelope
passes, then lifts it so that it never passes below the piecewise-linear ground
(:func:`_largest_deficit_below_chords`). Outside ``[0, x_final_ft]`` F stays continuous but ``F'`` and
``F''`` jump at the ends to zero.

The other way to fly a raw ground is the lowest safe profile of :mod:`tf_core.terrain.envelope`.
Configuration (``kind: sampled``) is read by :func:`tf_core.config.load_terrain`
(:func:`tf_core.config.terrain_from_section`); see ``config/terrain.yaml``.
"""

from __future__ import annotations

import hashlib
import math
import pathlib

import numpy as np
import numpy.typing as npt
from scipy.interpolate import PPoly, make_smoothing_spline

from ..errors import ConfigError
from ..parameters import TERRAIN
from .base import _ARRAY, FloatOrArray, _PiecewiseCubic, _TerrainBase, held_outside
from .ground import RawGround
from .profile_csv import read_profile_csv
from .validation import _FieldError, _range_error, _require_finite

MAX_ENVELOPE_ITERATIONS: int = TERRAIN["envelope_iterations"].hi
"""Largest allowed number of upper-envelope passes of :class:`SampledTerrain`."""


class SampledTerrain(_PiecewiseCubic, _TerrainBase):
    r"""Terrain from a sampled elevation profile, smoothed to slope and curvature limits.

    Construction, given samples ``(x_i, z_i)`` (any spacing, strictly increasing ``x_i``):

    1. **Smoothing.** Fit the cubic smoothing spline (:func:`scipy.interpolate.make_smoothing_spline`)
       that minimises :math:`\sum_i (z_i - s(x_i))^2 + \lambda \int s''(u)^2\,du` with downrange
       rescaled to :math:`u \in [0, 1]` so that :math:`\lambda` does not depend on the profile's
       length. The result is a natural cubic spline with knots at the samples: C^2, with ``s''``
       continuous and piecewise linear.
    2. **Limits.** The largest ``|s'|`` (at a knot or where ``s''`` changes sign) and the largest
       ``|s''|`` (at a knot) are found exactly on the pieces. :math:`\lambda` is the smallest value, found
       by bracketing and bisection in :math:`\log_{10}\lambda` over ``[1e-15, 1e4]``, for which
       ``|s'| <= tan(max_slope_deg)`` and ``|s''| <= max_curvature_per_ft``, i.e. the least smoothing
       that meets both limits (as :math:`\lambda \to \infty` the spline tends to the least-squares
       straight line, so the limits can be met unless that line itself is too steep).
    3. **Upper envelope.** A smoothing spline is a least-squares fit, so it cuts through ridge tops and
       would need a large uniform lift. ``envelope_iterations`` times, the targets are raised to
       ``max(target_i, s(x_i))`` and step 2 is repeated: the curve then rests on the peaks instead of
       averaging them, and the lift of step 4 shrinks (on ``config/terrain_profiles/ridges.csv`` with
       8 deg and 3e-5 1/ft, from about 302 ft with none to about 72 ft with 10; each costs one
       bisection, about 0.05 s for 300 samples).
    4. **Never into the ground.** The spline is shifted by a constant ``offset_ft`` so that it touches,
       and nowhere passes below, the piecewise-linear ground through the samples (the largest deficit
       of each cubic piece below its chord is found exactly). A constant shift leaves slope and
       curvature unchanged. Then ``F = s + offset_ft + clearance_ft``.

    Parameters
    ----------
    downrange_ft, elevation_ft : array_like, shape (n,)
        Sample downrange (ft, finite, strictly increasing, ``n >= 5``) and ground elevation (ft, finite).
        The samples must cover ``[0, x_final_ft]``.
    x_final_ft : float
        End of the profile, ft, > 0.
    clearance_ft : float
        Set clearance, ft, >= 0.
    max_slope_deg : float
        Slope limit ``|atan(dF/dx)|``, deg, in (0, 45).
    max_curvature_per_ft : float
        Curvature limit ``|d2F/dx2|``, 1/ft, > 0.
    envelope_iterations : int, optional
        Upper-envelope passes of step 3, in [0, 100] (default 10; 0 gives plain smoothing and a lift).

    Attributes
    ----------
    smoothing_lambda : float
        The :math:`\lambda` chosen (with downrange scaled to [0, 1]).
    offset_ft : float
        Constant added to the smoothing spline so it does not pass below the ground, ft.
    achieved_min_clearance_ft : float
        ``min_i F(x_i) - z_i`` over the samples, ft (>= ``clearance_ft``).
    achieved_max_slope_deg : float
        Largest ``|atan(dF/dx)|`` over the samples' span, deg.
    achieved_max_curvature_per_ft : float
        Largest ``|d2F/dx2|`` over the samples' span, 1/ft.
    mean_extra_clearance_ft : float
        Mean over the samples of ``F(x_i) - clearance_ft - z_i``, ft: how much higher than the set
        clearance the profile runs on average, the price of the limits.

    Raises
    ------
    InputError
        Bad samples or parameters, or limits that no smoothing can meet (the message names the field
        and the allowed range).
    """

    # Above ~1e6, make_smoothing_spline loses accuracy (measured: a straight line's slope came back 0.5 %
    # off at 1e10); at 1e4 the spline is already practically straight (curvature ~1e-11 1/ft on 300 samples).
    _LOG10_LAMBDA_RANGE = (-15.0, 4.0)
    _LOG10_LAMBDA_TOL = 1e-2  # 2.3 % in lambda; the limits hold whatever the tolerance

    def __init__(
        self,
        downrange_ft: npt.ArrayLike,
        elevation_ft: npt.ArrayLike,
        *,
        x_final_ft: float,
        clearance_ft: float,
        max_slope_deg: float,
        max_curvature_per_ft: float,
        envelope_iterations: int = 10,
    ) -> None:
        # the one validation of the samples (shape, count, finite, increasing, elevations on Earth)
        ground = RawGround(downrange_ft, elevation_ft)
        x, z = ground.downrange_ft, ground.elevation_ft
        _require_finite("x_final_ft", x_final_ft)
        _require_finite("clearance_ft", clearance_ft)
        _require_finite("max_slope_deg", max_slope_deg)
        _require_finite("max_curvature_per_ft", max_curvature_per_ft)
        for name, value in (
            ("x_final_ft", x_final_ft),
            ("clearance_ft", clearance_ft),
            ("max_slope_deg", max_slope_deg),
            ("max_curvature_per_ft", max_curvature_per_ft),
        ):
            err = _range_error(name, value, f"{value}")
            if err is not None:
                raise err
        if isinstance(envelope_iterations, bool) or not isinstance(envelope_iterations, int):
            raise _FieldError("envelope_iterations", f"expected an integer, got {envelope_iterations!r}")
        err = _range_error("envelope_iterations", envelope_iterations, f"{envelope_iterations}")
        if err is not None:
            raise err
        if x[0] > 0.0 or x[-1] < x_final_ft:
            raise _FieldError(
                "downrange_ft",
                f"samples span [{x[0]:g}, {x[-1]:g}] ft but must cover [0, {x_final_ft:g}] ft "
                "(first downrange_ft <= 0, last >= x_final_ft)",
            )
        self.x_final_ft = float(x_final_ft)
        self.clearance_ft = float(clearance_ft)
        self.max_slope_deg = float(max_slope_deg)
        self.max_curvature_per_ft = float(max_curvature_per_ft)
        self.downrange_ft = x
        self.elevation_ft = z
        self.ground = ground

        self.envelope_iterations = envelope_iterations
        target = z
        log10_lam = None
        for pass_index in range(envelope_iterations + 1):
            coeffs, lam = self._fit_within_limits(x, target, log10_lam)
            log10_lam = math.log10(lam)
            if pass_index < envelope_iterations:
                target = np.maximum(target, _values_at_samples(x, coeffs))
        a0, a1, a2, a3 = coeffs
        offset = _largest_deficit_below_chords(x, z, coeffs)
        a0 = a0 + offset + self.clearance_ft
        self.smoothing_lambda = lam
        self.offset_ft = float(offset)
        # Pieces in local form F = a0 + a1 d + a2 d^2 + a3 d^3, d = x - x_i, for x in [x_i, x_{i+1}].
        self._breaks = x[:-1].copy()
        self._coeffs = (a0, a1, a2, a3)
        self._breaks_list = self._breaks.tolist()
        self._coeffs_lists = tuple(c.tolist() for c in self._coeffs)
        self._n_pieces = len(self._breaks_list)

        # The fitted curve itself (no hold), so samples outside [0, x_final_ft] count too.
        f_at_samples = self._evaluate(_ARRAY, x)[0]
        self.achieved_min_clearance_ft = float(np.min(f_at_samples - z))
        slope, curvature = _slope_curvature_extremes(x, coeffs)
        self.achieved_max_slope_deg = math.degrees(math.atan(slope))
        self.achieved_max_curvature_per_ft = curvature
        self.mean_extra_clearance_ft = float(np.mean(f_at_samples - self.clearance_ft - z))

    def __repr__(self) -> str:
        return (
            f"SampledTerrain(n={len(self.downrange_ft)}, x_final_ft={self.x_final_ft!r}, "
            f"clearance_ft={self.clearance_ft!r}, max_slope_deg={self.max_slope_deg!r}, "
            f"max_curvature_per_ft={self.max_curvature_per_ft!r}, "
            f"smoothing_lambda={self.smoothing_lambda:.3g})"
        )

    def content_hash(self) -> str:
        """SHA-256 (hex) of the ground samples and the smoothing parameters."""
        digest = hashlib.sha256(self.ground.content_hash().encode())
        digest.update(repr(self).encode())
        return digest.hexdigest()

    @classmethod
    def from_csv(
        cls,
        path: str | pathlib.Path,
        *,
        x_final_ft: float,
        clearance_ft: float,
        max_slope_deg: float,
        max_curvature_per_ft: float,
        envelope_iterations: int = 10,
    ) -> SampledTerrain:
        """Build from a CSV file read by :func:`read_profile_csv`; errors name the file.

        Raises
        ------
        ConfigError
            A malformed file (names the line and column), or samples and limits that do not fit
            together (names the offending quantity and its allowed range).
        """
        x, z = read_profile_csv(path)
        try:
            return cls(
                x,
                z,
                x_final_ft=x_final_ft,
                clearance_ft=clearance_ft,
                max_slope_deg=max_slope_deg,
                max_curvature_per_ft=max_curvature_per_ft,
                envelope_iterations=envelope_iterations,
            )
        except _FieldError as exc:
            raise ConfigError(str(path), exc.field, exc.message) from exc

    def ground_ft(self, x_ft: FloatOrArray) -> FloatOrArray:
        """The raw ground (ft): linear between the samples and held outside them, not ``F - clearance``."""
        return self.ground(x_ft)

    def profile_ft(self, x_ft: FloatOrArray) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        """F (ft), dF/dx and d2F/dx2 (1/ft) at ``x_ft`` (ft); float in, float out, array in, array out.

        Outside ``[0, x_final_ft]`` F holds its end value with zero slope and curvature.
        """
        return held_outside(self._evaluate, x_ft, self.x_final_ft)

    def _fit_within_limits(
        self, x: npt.NDArray[np.float64], z: npt.NDArray[np.float64], guess_log10: float | None
    ) -> tuple[tuple[npt.NDArray[np.float64], ...], float]:
        """Pieces of the least-smoothed spline meeting both limits, and its lambda (see class notes).

        The bracket is grown from ``guess_log10`` (the previous envelope pass's value, which is close)
        in doubling steps, or from the smoothest end when there is no guess, then bisected.
        """
        slope_limit = math.tan(math.radians(self.max_slope_deg))
        curvature_limit = self.max_curvature_per_ft

        def fit(log10_lam: float) -> tuple[tuple[npt.NDArray[np.float64], ...], bool, float, float]:
            coeffs = _smoothing_pieces(x, z, 10.0**log10_lam)
            slope, curvature = _slope_curvature_extremes(x, coeffs)
            return coeffs, slope <= slope_limit and curvature <= curvature_limit, slope, curvature

        lo_bound, hi_bound = self._LOG10_LAMBDA_RANGE
        start = hi_bound if guess_log10 is None else min(max(guess_log10, lo_bound), hi_bound)
        coeffs, ok, slope, curvature = fit(start)
        step = 1.0
        if ok:
            hi, coeffs_hi = start, coeffs
            while True:
                lo = max(hi - step, lo_bound)
                coeffs, ok, _, _ = fit(lo)
                if not ok:
                    break
                hi, coeffs_hi = lo, coeffs
                if lo == lo_bound:
                    return coeffs_hi, 10.0**lo
                step *= 2.0
        else:
            lo = start
            while True:
                if lo == hi_bound:
                    field = "max_slope_deg" if slope > slope_limit else "max_curvature_per_ft"
                    raise _FieldError(
                        field,
                        "no smoothing meets the limits: the smoothest fit still has max slope "
                        f"{math.degrees(math.atan(slope)):.3f} deg and max curvature {curvature:.3e} 1/ft, "
                        f"against limits max_slope_deg {self.max_slope_deg:g} in "
                        f"{TERRAIN['max_slope_deg'].range()} and "
                        f"max_curvature_per_ft {curvature_limit:g} (> 0); raise the limits or check the "
                        "profile's overall gradient",
                    )
                hi = min(lo + step, hi_bound)
                coeffs, ok, slope, curvature = fit(hi)
                if ok:
                    coeffs_hi = coeffs
                    break
                lo = hi
                step *= 2.0
        # Invariant: lo fails, hi meets the limits; hi is returned, so the result always meets them.
        while hi - lo > self._LOG10_LAMBDA_TOL:
            mid = 0.5 * (lo + hi)
            coeffs_mid, ok, _, _ = fit(mid)
            if ok:
                hi, coeffs_hi = mid, coeffs_mid
            else:
                lo = mid
        return coeffs_hi, 10.0**hi


def _values_at_samples(
    x: npt.NDArray[np.float64], coeffs: tuple[npt.NDArray[np.float64], ...]
) -> npt.NDArray[np.float64]:
    """The pieces' values at every sample (the last from the end of the last piece), ft."""
    a0, a1, a2, a3 = coeffs
    h = x[-1] - x[-2]
    last = a0[-1] + h * (a1[-1] + h * (a2[-1] + h * a3[-1]))
    return np.append(a0, last)


def _smoothing_pieces(
    x: npt.NDArray[np.float64], z: npt.NDArray[np.float64], lam: float
) -> tuple[npt.NDArray[np.float64], ...]:
    """Local cubic coefficients (a0, a1, a2, a3), one per interval, of the smoothing spline in ft.

    The spline is fitted in ``u = (x - x_0) / span`` and its derivatives converted back
    (``d/dx = (1/span) d/du``). ``a3`` comes from the linear ``s''`` on each piece,
    ``a3 = (s''(x_{i+1}) - s''(x_i)) / (6 h_i)``, which is exact for a cubic.
    """
    span = x[-1] - x[0]
    u = (x - x[0]) / span
    spline = make_smoothing_spline(u, z, lam=lam)
    s0 = spline(u)
    s1 = spline(u, 1) / span
    s2 = spline(u, 2) / (span * span)
    h = np.diff(x)
    return s0[:-1], s1[:-1], 0.5 * s2[:-1], (s2[1:] - s2[:-1]) / (6.0 * h)


def _slope_curvature_extremes(
    x: npt.NDArray[np.float64], coeffs: tuple[npt.NDArray[np.float64], ...]
) -> tuple[float, float]:
    """Exact max |dF/dx| and max |d2F/dx2| of the pieces over ``[x_0, x_n]``.

    ``F''`` is linear on a piece, so its extreme is at an end; ``F'`` is quadratic, so its extreme is
    at an end or at the vertex ``d* = -a2 / (3 a3)`` when that lies inside the piece.
    """
    _, a1, a2, a3 = coeffs
    h = np.diff(x)
    slope_left = a1
    slope_right = a1 + h * (2.0 * a2 + 3.0 * a3 * h)
    curv_left = 2.0 * a2
    curv_right = 2.0 * a2 + 6.0 * a3 * h
    with np.errstate(divide="ignore", invalid="ignore"):
        d_star = np.where(a3 != 0.0, -a2 / (3.0 * a3), -1.0)
    inside = (d_star > 0.0) & (d_star < h)
    slope_vertex = np.where(inside, a1 + d_star * (2.0 * a2 + 3.0 * a3 * d_star), 0.0)
    slope = max(np.abs(slope_left).max(), np.abs(slope_right).max(), np.abs(slope_vertex).max())
    curvature = max(np.abs(curv_left).max(), np.abs(curv_right).max())
    return float(slope), float(curvature)


def _largest_deficit_below_chords(
    x: npt.NDArray[np.float64], z: npt.NDArray[np.float64], coeffs: tuple[npt.NDArray[np.float64], ...]
) -> float:
    """Largest amount by which the pieces fall below the piecewise-linear ground, ft.

    On piece i, ``d(t) = s - chord`` is a cubic in ``t = x - x_i``; its minimum is at an end or at a root
    of ``d'``, which :meth:`scipy.interpolate.PPoly.roots` finds exactly. The result may be negative
    (the spline is above the ground everywhere), in which case the shift lowers it to touch.
    """
    a0, a1, a2, a3 = coeffs
    chord_slope = np.diff(z) / np.diff(x)
    diff_poly = PPoly(np.vstack([a3, a2, a1 - chord_slope, a0 - z[:-1]]), x)
    critical = diff_poly.derivative().roots(extrapolate=False)
    candidates = np.concatenate([x, critical[np.isfinite(critical)]])
    return float(-np.min(diff_poly(candidates)))
