"""Terrain profiles F(x) for terrain following (Lu & Pierson 1995, Sec. III).

The paper's reference altitude is the terrain plus a set clearance, ``h* = F(X)``, with the flight-path
angle ``gamma* = atan(F')`` and its rate from ``F''`` (Eqs. 24-27). Its own profile (Ref. 1 of the
paper) is not available, so two *substitute* kinds are provided:

* :class:`AnalyticTerrain`, the default of NOTES.md ("Default terrain"): a smoothstep rise plus
  ``cos**4`` bumps, C^3, with analytic first and second derivatives;
* :class:`SampledTerrain`, built from a sampled elevation profile (CSV, any spacing) by a cubic
  smoothing spline whose smoothing is raised until slope and curvature limits hold, then lifted so that
  it never passes below the ground.

Both satisfy the :class:`Terrain` protocol. Every evaluation accepts a Python float (a fast path with
:mod:`math`, for scalar calls in a control loop) or a numpy array (broadcast, for grids and batches of
flights); the formulas are written once and run on either.

Outside ``[0, x_final_ft]`` every terrain holds its end value with zero slope and zero curvature. For
the analytic default this is exact (``F' = F'' = 0`` at both ends, up to a rounding residue below
1e-30 from ``cos(pi/2)``, and every bump lies inside the interval), so F stays C^2 everywhere;
for a sampled terrain F stays continuous but ``F'`` and ``F''`` jump at the ends to zero.
NaN inputs propagate to NaN outputs.

Configuration (``kind: analytic`` or ``kind: sampled``) is read by :func:`tf_core.config.load_terrain`
(:func:`tf_core.config.terrain_from_section`); see ``config/terrain.yaml``.
"""

from __future__ import annotations

import bisect
import csv
import hashlib
import math
import pathlib
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
from scipy.interpolate import PPoly, make_smoothing_spline

from .. import units
from ..errors import ConfigError, InputError
from ..parameters import TERRAIN

FloatOrArray = float | npt.NDArray[np.float64]
"""A Python float (scalar fast path) or a numpy array of float64 (broadcast path)."""

CSV_HEADER: tuple[str, str] = ("downrange_ft", "elevation_ft")
"""Header row of a sampled elevation profile in feet."""

CSV_HEADER_M: tuple[str, str] = ("downrange_m", "elevation_m")
"""Header row of a sampled elevation profile in metres (read into feet)."""

MIN_SAMPLES: int = 5
"""Fewest samples a profile may have (the cubic smoothing spline needs five)."""

MAX_ENVELOPE_ITERATIONS: int = TERRAIN["envelope_iterations"].hi
"""Largest allowed number of upper-envelope passes of :class:`SampledTerrain`."""

_HALF_PI = 0.5 * math.pi


@runtime_checkable
class Terrain(Protocol):
    """A terrain-plus-clearance profile F with its first two derivatives.

    Attributes
    ----------
    x_final_ft : float
        End of the profile, ft; the profile is defined on ``[0, x_final_ft]`` and held outside.
    clearance_ft : float
        Set clearance included in F, ft; the ground is ``F - clearance_ft``.
    """

    x_final_ft: float
    clearance_ft: float

    def profile_ft(self, x_ft: FloatOrArray) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        """F (ft), dF/dx (ft/ft) and d2F/dx2 (1/ft) at downrange ``x_ft`` (ft)."""
        ...

    def profile(self, X: FloatOrArray) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        """F, F_X and F_XX in the paper's dimensionless units at dimensionless downrange ``X``."""
        ...

    def ground_ft(self, x_ft: FloatOrArray) -> FloatOrArray:
        """Ground elevation ``F - clearance_ft`` (ft) at downrange ``x_ft`` (ft)."""
        ...


class _TerrainBase:
    """Dimensionless and ground views shared by both terrain kinds, built on ``profile_ft``."""

    # Each subclass sets these and defines profile_ft (F, dF/dx, d2F/dx2 in ft units).
    x_final_ft: float
    clearance_ft: float

    def profile(self, X: FloatOrArray) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        """The profile in the paper's dimensionless units (Eq. 20).

        With ``L = v_s**2 / g`` (:data:`tf_core.units.LENGTH_SCALE_FT`) and ``x = L X``:
        ``F = F_ft / L``, ``F_X = dF/dx`` (a slope is the same number in both systems) and
        ``F_XX = L d2F/dx2``.

        Parameters
        ----------
        X : float or ndarray
            Dimensionless downrange ``g x / v_s**2``.

        Returns
        -------
        F, F_X, F_XX : float or ndarray
            Same type and shape as ``X``.
        """
        scale = units.LENGTH_SCALE_FT
        f_ft, slope, curvature_per_ft = self.profile_ft(X * scale)
        return f_ft / scale, slope, curvature_per_ft * scale

    def ground_ft(self, x_ft: FloatOrArray) -> FloatOrArray:
        """Ground elevation ``F(x) - clearance_ft``, ft (float or array like ``x_ft``)."""
        return self.profile_ft(x_ft)[0] - self.clearance_ft

    def content_hash(self) -> str:
        """SHA-256 (hex) of what defines the terrain (its full ``repr``): equal terrains, equal hashes."""
        return hashlib.sha256(repr(self).encode()).hexdigest()


class _Backend(NamedTuple):
    """Elementwise functions for one evaluation path, so each formula is written once."""

    cos: object
    sin: object
    clip: object


def _clip_scalar(x: float, lo: float, hi: float) -> float:
    # max first, then min: a NaN x then propagates instead of becoming lo.
    return min(max(x, lo), hi)


_SCALAR = _Backend(math.cos, math.sin, _clip_scalar)
_ARRAY = _Backend(np.cos, np.sin, np.clip)


def _backend(x_ft: FloatOrArray) -> tuple[_Backend, FloatOrArray]:
    """The scalar path for Python numbers, the numpy path (as float64 arrays) for everything else."""
    if isinstance(x_ft, (float, int)) and not isinstance(x_ft, bool):
        return _SCALAR, float(x_ft)
    return _ARRAY, np.asarray(x_ft, dtype=float)


def held_outside(evaluate, x_ft: FloatOrArray, x_final_ft: float):
    """``evaluate(backend, x)`` (F, dF/dx, d2F/dx2 of a piecewise cubic on [0, x_final_ft]) at ``x_ft``,
    with F held at its end values, and zero slope and curvature, outside that interval."""
    be, x = _backend(x_ft)
    xc = be.clip(x, 0.0, x_final_ft)
    f, d1, d2 = evaluate(be, xc)
    if be is _SCALAR:
        if x != xc:
            return f, 0.0, 0.0
        return f, d1, d2
    outside = x != xc
    if outside.any():
        d1 = np.where(outside, 0.0, d1)
        d2 = np.where(outside, 0.0, d2)
    return f, d1, d2


class Bump(NamedTuple):
    """One ``cos**4`` bump ``height_ft * cos**4(pi (x - center_ft) / (2 half_width_ft))``, all in ft."""

    center_ft: float
    half_width_ft: float
    height_ft: float


DEFAULT_BUMPS: tuple[Bump, ...] = (
    Bump(14000.0, 10000.0, 300.0),
    Bump(33000.0, 11000.0, 400.0),
    Bump(51000.0, 11000.0, 200.0),
)
"""The three bumps of the NOTES.md default terrain (*substitute*)."""


class AnalyticTerrain(_TerrainBase):
    r"""The analytic default terrain of NOTES.md (*substitute* for the paper's Ref. 1 profile).

    .. math::

        F(x) = c + r\,S(\xi) + \sum_i a_i B(x; c_i, w_i), \qquad \xi = x / x_f,

        S(\xi) = 10\xi^3 - 15\xi^4 + 6\xi^5,

        B(x; c, w) = \cos^4\!\big(\pi (x - c) / (2w)\big) \text{ for } |x - c| < w, \text{ else } 0,

    with clearance ``c``, rise ``r`` and bumps ``(c_i, w_i, a_i)``. ``S`` has ``S' = S'' = 0`` at both
    ends and each bump is C^3 with compact support, so F is C^3 and, with every bump inside
    ``[0, x_f]``, ``F' = F'' = 0`` at both ends. Derivatives are analytic: with
    ``theta = pi (x - c) / (2w)`` and ``k = pi / (2w)``,
    ``B' = -4 k cos^3(theta) sin(theta)`` and ``B'' = 4 k^2 cos^2(theta) (3 sin^2(theta) - cos^2(theta))``.

    Parameters
    ----------
    x_final_ft : float
        End of the profile ``x_f``, ft, > 0.
    clearance_ft : float
        Set clearance ``c`` included in F, ft, >= 0.
    rise_ft : float
        Total smoothstep rise ``r`` from ``x = 0`` to ``x_f``, ft (negative for a descent).
    bumps : sequence of Bump or (center_ft, half_width_ft, height_ft)
        The bumps, ft; each needs ``half_width_ft > 0`` and support
        ``[center_ft - half_width_ft, center_ft + half_width_ft]`` inside ``[0, x_final_ft]``.

    Raises
    ------
    InputError
        If a parameter is non-finite or outside its range.

    Notes
    -----
    With the defaults, F(0) = 200 ft, F(65,000 ft) = 640 ft and the largest slope is about 4.95 deg.
    """

    def __init__(
        self,
        x_final_ft: float = TERRAIN["x_final_ft"].default,
        clearance_ft: float = TERRAIN["clearance_ft"].default,
        rise_ft: float = TERRAIN["rise_ft"].default,
        bumps: tuple[Bump, ...] | list[tuple[float, float, float]] = DEFAULT_BUMPS,
    ) -> None:
        _require_finite("x_final_ft", x_final_ft)
        _require_finite("clearance_ft", clearance_ft)
        _require_finite("rise_ft", rise_ft)
        for name, value in (("x_final_ft", x_final_ft), ("clearance_ft", clearance_ft), ("rise_ft", rise_ft)):
            err = _range_error(name, value, f"{value}")
            if err is not None:
                raise InputError(str(err))
        checked = []
        for i, bump in enumerate(bumps):
            b = Bump(*(float(v) for v in bump))
            for name, value in zip(Bump._fields, b, strict=True):
                _require_finite(f"bumps[{i}].{name}", value)
            if not 0.0 <= b.center_ft <= x_final_ft:
                raise InputError(
                    f"bumps[{i}].center_ft: {b.center_ft} is outside the allowed range [0, {x_final_ft:g}] ft"
                )
            widest = min(b.center_ft, x_final_ft - b.center_ft)
            if not 0.0 < b.half_width_ft <= widest:
                raise InputError(
                    f"bumps[{i}].half_width_ft: {b.half_width_ft} is outside the allowed range "
                    f"(0, {widest:g}] ft (the bump must lie inside [0, x_final_ft])"
                )
            checked.append(b)
        self.x_final_ft = float(x_final_ft)
        self.clearance_ft = float(clearance_ft)
        self.rise_ft = float(rise_ft)
        self.bumps: tuple[Bump, ...] = tuple(checked)
        # Per bump (center, k = pi / (2w), height): precomputed once for the control loop.
        self._bump_consts = tuple((b.center_ft, _HALF_PI / b.half_width_ft, b.height_ft) for b in checked)

    def __repr__(self) -> str:
        return (
            f"AnalyticTerrain(x_final_ft={self.x_final_ft!r}, clearance_ft={self.clearance_ft!r}, "
            f"rise_ft={self.rise_ft!r}, bumps={self.bumps!r})"
        )

    def profile_ft(self, x_ft: FloatOrArray) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        """F (ft), dF/dx and d2F/dx2 (1/ft) at ``x_ft`` (ft); float in, float out, array in, array out.

        Outside ``[0, x_final_ft]`` the end value is held with zero slope and curvature, which is
        exact for this terrain (see the class notes).
        """
        be, x = _backend(x_ft)
        xf = self.x_final_ft
        x = be.clip(x, 0.0, xf)
        # Smoothstep rise: S = xi^3 (10 - 15 xi + 6 xi^2), S' = 30 xi^2 (1 - xi)^2,
        # S'' = 60 xi (1 - xi) (1 - 2 xi); d/dx = (1/xf) d/dxi.
        xi = x / xf
        one_minus = 1.0 - xi
        r = self.rise_ft
        f = self.clearance_ft + r * xi * xi * xi * (10.0 + xi * (-15.0 + 6.0 * xi))
        d1 = (30.0 * r / xf) * xi * xi * one_minus * one_minus
        d2 = (60.0 * r / (xf * xf)) * xi * one_minus * (1.0 - 2.0 * xi)
        for center, k, height in self._bump_consts:
            # Clipping theta to [-pi/2, pi/2] gives cos = 0 outside the support, so B, B' and B''
            # vanish there without a branch (the same code serves floats and arrays).
            theta = be.clip(k * (x - center), -_HALF_PI, _HALF_PI)
            c = be.cos(theta)
            s = be.sin(theta)
            c2 = c * c
            f = f + height * c2 * c2
            d1 = d1 - (4.0 * height * k) * c2 * c * s
            d2 = d2 + (4.0 * height * k * k) * c2 * (3.0 * s * s - c2)
        return f, d1, d2


class _PiecewiseCubic:
    """Evaluation of a C^2 piecewise cubic in local form (``_breaks``, ``_coeffs``: F = a0 + a1 d + a2 d^2
    + a3 d^3, d = x - x_i, and their lists), shared by :class:`SampledTerrain` and
    :class:`~tf_core.terrain.envelope.EnvelopeTerrain`.

    Hand-written rather than ``scipy.interpolate.PPoly`` (the same pieces, equal to 2e-13 ft) because
    it is faster where the flights call it: measured PPoly / this = 12.4x for one float (the scalar
    flights' clearance every sample) and 1.46x for 1,000 points (value and two derivatives; timeit, one
    run, ridges.csv).
    """

    def _evaluate(self, be: _Backend, x: FloatOrArray) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        """The pieces at ``x`` (no hold): piece lookup per backend, then one Horner scheme."""
        if be is _SCALAR:
            i = min(max(bisect.bisect_right(self._breaks_list, x) - 1, 0), self._n_pieces - 1)
            a0, a1, a2, a3 = (c[i] for c in self._coeffs_lists)
            d = x - self._breaks_list[i]
        else:
            # len(_breaks), not _n_pieces: an EnvelopeTerrain evaluates its pieces before it sets the lists
            i = np.clip(np.searchsorted(self._breaks, x, side="right") - 1, 0, len(self._breaks) - 1)
            a0, a1, a2, a3 = (c[i] for c in self._coeffs)
            d = x - self._breaks[i]
        f = a0 + d * (a1 + d * (a2 + d * a3))
        d1 = a1 + d * (2.0 * a2 + d * (3.0 * a3))
        d2 = 2.0 * a2 + d * (6.0 * a3)
        return f, d1, d2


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
        from .ground import RawGround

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


class _FieldError(InputError):
    """An :class:`InputError` that remembers the field, so loaders can re-raise it as ConfigError."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


def _range_error(key: str, value, shown: str, name: str = "") -> _FieldError | None:
    """The error for ``value`` outside ``TERRAIN[key]``'s range (named ``name``, else ``key``), else None."""
    f = TERRAIN[key]
    if f.problem(value) is None:
        return None
    unit = "" if f.unit == "1" else f" {f.unit}"
    return _FieldError(name or key, f"{shown} is outside the allowed range {f.range()}{unit}")


def _require_finite(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _FieldError(name, f"{value!r} is not a finite number")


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


def read_profile_csv(path: str | pathlib.Path) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Read a sampled elevation profile.

    Format: UTF-8 text; lines whose first non-blank character is ``#`` and blank lines are comments;
    the first other line is the header ``downrange_ft,elevation_ft`` (or ``downrange_m,elevation_m``,
    converted to feet); then one sample per line, two finite numbers, downrange strictly increasing,
    at least :data:`MIN_SAMPLES` samples.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.

    Returns
    -------
    downrange_ft, elevation_ft : ndarray, shape (n,)

    Raises
    ------
    ConfigError
        Naming the file, the line (1-based) and column, and what is allowed.
    """
    source = str(path)
    try:
        text = pathlib.Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(source, "<file>", f"cannot read the profile: {exc.strerror}") from exc
    header_seen = False
    header = CSV_HEADER
    xs: list[float] = []
    zs: list[float] = []
    last_line = 0
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        last_line = lineno
        cells = [c.strip() for c in row]
        if not cells or all(c == "" for c in cells) or cells[0].startswith("#"):
            continue
        if not header_seen:
            if tuple(cells) not in (CSV_HEADER, CSV_HEADER_M):
                raise ConfigError(
                    source,
                    f"line {lineno}",
                    f"header is {','.join(cells)!r}; expected {','.join(CSV_HEADER)!r} "
                    f"or {','.join(CSV_HEADER_M)!r}",
                )
            header = tuple(cells)
            header_seen = True
            continue
        if len(cells) != 2:
            raise ConfigError(source, f"line {lineno}", f"expected 2 columns {header}, got {len(cells)}")
        values = []
        for column, cell in zip(header, cells, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise ConfigError(source, f"line {lineno}, {column}", f"{cell!r} is not a number") from None
            if not math.isfinite(value):
                raise ConfigError(
                    source, f"line {lineno}, {column}", f"{cell} is not finite (allowed range (-inf, inf))"
                )
            values.append(value)
        if xs and not values[0] > xs[-1]:
            raise ConfigError(
                source,
                f"line {lineno}, {header[0]}",
                f"{values[0]:g} must be > {xs[-1]:g}, the previous downrange (strictly increasing)",
            )
        xs.append(values[0])
        zs.append(values[1])
    if not header_seen:
        raise ConfigError(source, f"line {last_line}", f"no header {','.join(CSV_HEADER)!r} found")
    if len(xs) < MIN_SAMPLES:
        raise ConfigError(
            source, f"line {last_line}", f"{len(xs)} samples; at least {MIN_SAMPLES} are required"
        )
    if header == CSV_HEADER_M:
        return units.m_to_ft(np.array(xs)), units.m_to_ft(np.array(zs))
    return np.array(xs), np.array(zs)
