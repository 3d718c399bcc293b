"""The reference problem: boundary conditions and throttle band (Eqs. 24-27, 45-46)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

from ..errors import InputError, TrajectoryError
from ..parameters import REFERENCE
from ..terrain import Terrain

BOUNDARY_FIELDS = {
    "initial_altitude_ft": "initial.altitude_ft",
    "initial_gamma_deg": "initial.gamma_deg",
    "final_altitude_ft": "final.altitude_ft",
    "final_gamma_deg": "final.gamma_deg",
}
"""Boundary conditions that default to the terrain, and their dotted fields in ``reference.yaml``."""

GAMMA_TOLERANCE_RAD = 1e-9
"""Allowed mismatch between an explicit boundary flight-path angle and atan(F') at that end, rad."""


@dataclass(frozen=True)
class ReferenceProblem:
    """Boundary conditions and throttle band of the reference (Eqs. 24-27, 45-46).

    Parameters
    ----------
    initial_altitude_ft, final_altitude_ft : float or None
        y(0) and y(x_f), ft (paper: 200 and 640). The reference flies h* = F exactly, so these are
        F at the ends: None (the default) takes them from the terrain (:meth:`resolved`); an explicit
        value must equal F there to ``boundary_tolerance_ft``.
    initial_gamma_deg, final_gamma_deg : float or None
        gamma(0) and gamma(x_f), deg (paper: 0 and 0); None takes atan(F') at the ends; an explicit
        value must match it to :data:`GAMMA_TOLERANCE_RAD`.
    initial_speed_fps, final_speed_fps : float
        v(0) and v(x_f), ft/s (paper: 557.5, M 0.5, and 1114.9, M 1.0).
    eta_low, eta_high : float
        Throttle band of the reference (paper: 0.3 and 0.7).
    phi : float
        Weight of flight time in Eq. 27, in (0, 1) (paper: 0.5).
    step : float
        Largest dimensionless RK4 step in X (paper's integration step: 1e-4, about 3.9 ft).
    boundary_tolerance_ft : float
        Allowed mismatch between explicit boundary altitudes and F at the ends, ft.
    source : str
        The file the problem came from ("" if built in code), named in boundary errors.
    """

    # defaults, units and ranges: tf_core.parameters.REFERENCE
    initial_altitude_ft: float | None = REFERENCE["initial_altitude_ft"].default
    final_altitude_ft: float | None = REFERENCE["final_altitude_ft"].default
    initial_gamma_deg: float | None = REFERENCE["initial_gamma_deg"].default
    final_gamma_deg: float | None = REFERENCE["final_gamma_deg"].default
    initial_speed_fps: float = REFERENCE["initial_speed_fps"].default
    final_speed_fps: float = REFERENCE["final_speed_fps"].default
    eta_low: float = REFERENCE["eta_low"].default
    eta_high: float = REFERENCE["eta_high"].default
    phi: float = REFERENCE["phi"].default
    step: float = REFERENCE["step"].default
    boundary_tolerance_ft: float = REFERENCE["boundary_tolerance_ft"].default
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if name == "source" or (value is None and name in BOUNDARY_FIELDS):
                continue
            if not math.isfinite(value):
                raise InputError(f"reference problem {name} = {value!r} is not finite")
        for name, f in REFERENCE.items():
            value = getattr(self, name)
            if value is not None or name not in BOUNDARY_FIELDS:
                f.check(value, "reference", unit=True)  # the registry's range, as reference.yaml's reader
        if not self.eta_low < self.eta_high:
            raise InputError(
                f"reference throttle band [{self.eta_low:g}, {self.eta_high:g}]: "
                "need 0 <= eta_low < eta_high <= 1"
            )

    def resolved(self, terrain: Terrain) -> ReferenceProblem:
        """This problem with every boundary condition left out taken from the terrain, the others checked.

        h*(0) = F(0), h*(x_f) = F(x_f), gamma*(0) = atan F'(0), gamma*(x_f) = atan F'(x_f).

        Raises
        ------
        TrajectoryError
            An explicit value that does not match the terrain; the message names the file and the
            dotted field and prints both values with the digits the tolerance needs.
        """
        f0, d0, _ = terrain.profile_ft(0.0)
        ff, df, _ = terrain.profile_ft(float(terrain.x_final_ft))
        terrain_values = {
            "initial_altitude_ft": f0,
            "final_altitude_ft": ff,
            "initial_gamma_deg": math.degrees(math.atan(d0)),
            "final_gamma_deg": math.degrees(math.atan(df)),
        }
        where = f"{self.source}: " if self.source else "reference problem "
        filled = {}
        for name, dotted in BOUNDARY_FIELDS.items():
            given = getattr(self, name)
            wanted = terrain_values[name]
            if given is None:
                filled[name] = wanted
                continue
            end = "x = 0" if name.startswith("initial") else f"x_f = {terrain.x_final_ft:.17g} ft"
            if name.endswith("altitude_ft"):
                tol = self.boundary_tolerance_ft
                if abs(given - wanted) > tol:
                    raise TrajectoryError(
                        f"{where}{dotted}: {given:.17g} ft but the terrain-plus-clearance at {end} is "
                        f"F = {wanted:.17g} ft (difference {given - wanted:.3e} ft, tolerance {tol:g} ft): "
                        "the reference flies h* = F exactly; leave the field out to take it from the terrain"
                    )
            else:
                diff = math.radians(given) - math.radians(wanted)
                if abs(diff) > GAMMA_TOLERANCE_RAD:
                    raise TrajectoryError(
                        f"{where}{dotted}: {given:.17g} deg but the terrain slope at {end} gives "
                        f"atan(F') = {wanted:.17g} deg (difference {diff:.3e} rad, tolerance "
                        f"{GAMMA_TOLERANCE_RAD:g} rad): gamma* = atan F'; leave the field out to take it "
                        "from the terrain"
                    )
        return replace(self, **filled) if filled else self
