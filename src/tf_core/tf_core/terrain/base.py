"""The terrain protocol and what every terrain kind shares (Lu & Pierson 1995, Sec. III).

The paper's reference altitude is the terrain plus a set clearance, ``h* = F(X)``, with the flight-path
angle ``gamma* = atan(F')`` and its rate from ``F''`` (Eqs. 24-27). Every terrain kind satisfies the
:class:`Terrain` protocol. Every evaluation accepts a Python float (a fast path with :mod:`math`, for
scalar calls in a control loop) or a numpy array (broadcast, for grids and batches of flights); the
formulas are written once and run on either back end (:class:`_Backend`: :data:`_SCALAR`, :data:`_ARRAY`).

Outside ``[0, x_final_ft]`` every terrain holds its end value with zero slope and zero curvature
(:func:`held_outside`). NaN inputs propagate to NaN outputs.

Here too: :class:`_TerrainBase` (the dimensionless and ground views, Eq. 20) and :class:`_PiecewiseCubic`
(the evaluation of a C^2 piecewise cubic, shared by the sampled and the lowest-safe-profile terrains).
"""

from __future__ import annotations

import bisect
import hashlib
import math
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from .. import units

FloatOrArray = float | npt.NDArray[np.float64]
"""A Python float (scalar fast path) or a numpy array of float64 (broadcast path)."""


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
    """Dimensionless and ground views shared by the terrain kinds, built on ``profile_ft``."""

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
