"""Exponential atmosphere of the paper (Sec. III, below Eq. 23).

The paper assumes density ``rho(y) = rho0 * exp(-y / H)`` with scale height ``H = 23,800 ft``;
NOTES.md takes ``rho0 = 0.0023769 slug/ft^3`` (standard sea level).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .units import LENGTH_SCALE_FT


@dataclass(frozen=True)
class ExponentialAtmosphere:
    """Isothermal exponential density profile.

    Parameters
    ----------
    rho0_slug_ft3 : float
        Sea-level density, slug/ft^3 (> 0).
    scale_height_ft : float
        Scale height H, ft (> 0).
    """

    rho0_slug_ft3: float = 0.0023769
    scale_height_ft: float = 23_800.0

    def __post_init__(self) -> None:
        for name in ("rho0_slug_ft3", "scale_height_ft"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"{name} = {value!r}: allowed range (0, inf)")

    @property
    def h_per_scale_height(self) -> float:
        """Dimensionless altitude h per scale height: ``L / H`` with ``L = v_s^2 / g``."""
        return LENGTH_SCALE_FT / self.scale_height_ft

    def density_slug_ft3(self, altitude_ft):
        """Density at altitude ``y`` (ft), slug/ft^3; floats or numpy arrays."""
        if isinstance(altitude_ft, np.ndarray):
            return self.rho0_slug_ft3 * np.exp(-altitude_ft / self.scale_height_ft)
        return self.rho0_slug_ft3 * math.exp(-altitude_ft / self.scale_height_ft)
