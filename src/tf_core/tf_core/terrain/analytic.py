"""The analytic default terrain of NOTES.md ("Default terrain"), a *substitute* for the paper's profile.

The paper's own profile (its Ref. 1) is not available. :class:`AnalyticTerrain` is a smoothstep rise plus
``cos**4`` bumps, C^3, with analytic first and second derivatives; its ground is ``F - clearance``
exactly. Outside ``[0, x_final_ft]`` it holds its end value with zero slope and curvature, which is
exact here (``F' = F'' = 0`` at both ends, up to a rounding residue below 1e-30 from ``cos(pi/2)``, and
every bump lies inside the interval), so F stays C^2 everywhere.

Configuration (``kind: analytic``) is read by :func:`tf_core.config.load_terrain`
(:func:`tf_core.config.terrain_from_section`); see ``config/terrain.yaml``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..errors import InputError
from ..parameters import TERRAIN
from .base import FloatOrArray, _backend, _TerrainBase
from .validation import _range_error, _require_finite

_HALF_PI = 0.5 * math.pi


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
