"""Vertical wind of a dispersed flight: Eq. 59 with a phase, plus turbulence, for one flight or a batch.

``w(x) = w0 sin(2 pi x / lambda + phi) + sum_j a_j sin(k_j x + psi_j)``, x in ft. The turbulence sum
is a frozen (spatial) Dryden vertical-gust field: the one-sided spectrum

    Phi_w(k) = sigma^2 L / pi * (1 + 3 (L k)^2) / (1 + (L k)^2)^2      (integrates to sigma^2 over k > 0)

sampled at :data:`TURBULENCE_COMPONENTS` log-spaced wavenumbers between 0.05 / L and 20 / L (about
94 % of sigma^2 is in that band; the component amplitudes a_j = sqrt(2 Phi_w(k_j) dk_j) keep it, so the
field's RMS is slightly below sigma), with phases psi_j drawn from the flight's own random stream. A
flown aircraft sweeps the frozen field at its ground speed, which is what a gust field does to a fast
aircraft (Taylor's hypothesis). W_X is the exact derivative, as Eqs. 56-58 need.

With amplitude 0 and no turbulence the wind is zero in every bit (so such a flight flies as in calm
air), and with phase 0 and no turbulence it is :class:`tf_core.wind.SinusoidalVerticalWind` to the bit.
"""

from __future__ import annotations

import math

import numpy as np

from ..elementary import ops_for
from ..units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS
from ..wind import eq59, eq59_constants

TURBULENCE_COMPONENTS = 12
"""Sinusoids in the turbulence sum."""
_BAND = (0.05, 20.0)  # wavenumber band in units of 1 / L


def dryden_components(sigma_fps: float, length_ft: float, phases: np.ndarray):
    """(a_j, k_j) of the turbulence sum: amplitudes ft/s and wavenumbers rad/ft (see the module doc)."""
    edges = np.geomspace(_BAND[0], _BAND[1], TURBULENCE_COMPONENTS + 1) / length_ft
    k = np.sqrt(edges[:-1] * edges[1:])
    u = length_ft * k
    phi = sigma_fps**2 * length_ft / math.pi * (1.0 + 3.0 * u * u) / (1.0 + u * u) ** 2
    a = np.sqrt(2.0 * phi * np.diff(edges))
    return a, k


class DispersedWind:
    """Eq. 59 (amplitude ft/s, wavelength ft, phase rad) plus a Dryden turbulence field, per flight.

    Parameters are floats (one flight) or arrays of shape (n,); ``turbulence`` is None or a pair
    (amplitudes ft/s, wavenumbers rad/ft) of shape (n, m) (or (m,) for one flight), with ``phases``
    of the same shape.
    """

    def __init__(self, amplitude_fps, wavelength_ft, phase_rad=0.0, turbulence=None, phases=None) -> None:
        self.amplitude_fps = amplitude_fps
        self.wavelength_ft = wavelength_ft
        self.phase_rad = phase_rad
        self.turbulence = turbulence
        self.phases = phases
        self._w0, self._k = eq59_constants(amplitude_fps, wavelength_ft)
        if turbulence is not None:
            a, k = turbulence
            self._ta = np.asarray(a, float) / SPEED_OF_SOUND_FTPS
            self._tk = np.asarray(k, float) * LENGTH_SCALE_FT
            self._tp = np.asarray(phases, float)

    def take(self, idx) -> DispersedWind:
        def pick(v):
            return v[idx] if isinstance(v, np.ndarray) else v

        turb = None if self.turbulence is None else (self.turbulence[0][idx], self.turbulence[1][idx])
        return DispersedWind(
            pick(self.amplitude_fps),
            pick(self.wavelength_ft),
            pick(self.phase_rad),
            turb,
            None if self.phases is None else self.phases[idx],
        )

    def item(self, i: int) -> DispersedWind:
        def pick(v):
            return float(v[i]) if isinstance(v, np.ndarray) else float(v)

        turb = None if self.turbulence is None else (self.turbulence[0][i], self.turbulence[1][i])
        return DispersedWind(
            pick(self.amplitude_fps),
            pick(self.wavelength_ft),
            pick(self.phase_rad),
            turb,
            None if self.phases is None else self.phases[i],
        )

    def __call__(self, X):
        """(W, W_X) at dimensionless downrange X (Eqs. 56-59), floats or arrays."""
        arr = isinstance(X, np.ndarray)
        ops = ops_for(X)
        sin, cos = ops.sin, ops.cos
        w0, k = self._w0, self._k
        w, w_x = eq59(w0, k, k * X + self.phase_rad, sin, cos)
        if self.turbulence is not None:
            a, kk, p = self._ta, self._tk, self._tp
            for j in range(a.shape[-1]):  # one component at a time: the same sums for a flight and a batch
                aj, kj, pj = (a[..., j], kk[..., j], p[..., j])
                if not arr:  # one flight: floats; a traced one (tf_core.compiled_batch): its symbols
                    aj, kj, pj = aj.item(), kj.item(), pj.item()
                dw, dw_x = eq59(aj, kj, kj * X + pj, sin, cos)
                w = w + dw
                w_x = w_x + dw_x
        return w, w_x
