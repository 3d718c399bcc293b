"""Exponential atmosphere of the paper (Sec. III, below Eq. 23).

The paper assumes density ``rho(y) = rho0 * exp(-y / H)`` with scale height ``H = 23,800 ft``;
NOTES.md takes ``rho0 = 0.0023769 slug/ft^3`` (standard sea level).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .parameters import ATMOSPHERE
from .units import LENGTH_SCALE_FT


@dataclass(frozen=True)
class ExponentialAtmosphere:
    """Isothermal exponential density profile.

    Parameters
    ----------
    rho0_slug_ft3 : float
        Sea-level density, slug/ft^3 (``config/aircraft.yaml``'s ``sea_level_density_slug_ft3``).
    scale_height_ft : float
        Scale height H, ft.

    Defaults and ranges: :data:`tf_core.parameters.ATMOSPHERE`.
    """

    rho0_slug_ft3: float = ATMOSPHERE["sea_level_density_slug_ft3"].default
    scale_height_ft: float = ATMOSPHERE["scale_height_ft"].default

    def __post_init__(self) -> None:
        for name, key in (
            ("rho0_slug_ft3", "sea_level_density_slug_ft3"),
            ("scale_height_ft", "scale_height_ft"),
        ):
            value = getattr(self, name)
            reason = ATMOSPHERE[key].problem(value)
            if reason is not None:
                raise InputError(f"{name} = {value!r}: {reason}")

    @property
    def h_per_scale_height(self) -> float:
        """Dimensionless altitude h per scale height: ``L / H`` with ``L = v_s^2 / g``."""
        return LENGTH_SCALE_FT / self.scale_height_ft

    def density_slug_ft3(self, altitude_ft):
        """Density at altitude ``y`` (ft), slug/ft^3; floats or numpy arrays."""
        if isinstance(altitude_ft, np.ndarray):
            return self.rho0_slug_ft3 * np.exp(-altitude_ft / self.scale_height_ft)
        return self.rho0_slug_ft3 * math.exp(-altitude_ft / self.scale_height_ft)
