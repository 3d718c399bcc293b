"""Exponential atmosphere of the paper (Sec. III, below Eq. 23).

The paper assumes density ``rho(y) = rho0 * exp(-y / H)`` with scale height ``H = 23,800 ft``;
NOTES.md takes ``rho0 = 0.0023769 slug/ft^3`` (standard sea level).
"""

from __future__ import annotations

from dataclasses import dataclass

from .elementary import MATH_OPS, ops_for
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

    def density_ratio(self, altitude_ft, ops=MATH_OPS):
        """The one copy of ``rho(y) / rho0 = exp(-y / H)`` (below Eq. 23), altitude ``y`` in ft.

        ``ops`` holds the elementary functions of the argument kind (:mod:`tf_core.elementary`:
        ``MATH_OPS`` for floats, ``NUMPY_OPS`` for arrays, ``casadi_ops()`` for CasADi expressions).
        """
        return ops.exp(-altitude_ft / self.scale_height_ft)

    def density_slug_ft3(self, altitude_ft):
        """Density at altitude ``y`` (ft), slug/ft^3; floats, numpy arrays or CasADi expressions."""
        return self.rho0_slug_ft3 * self.density_ratio(altitude_ft, ops_for(altitude_ft))
