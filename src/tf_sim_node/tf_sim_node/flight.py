"""One flight of the plant, step by step (ROS-free): the loop of ``simulate_sampled`` cut at the command.

:func:`tf_core.simulation.simulate_sampled` runs solve -> record -> checks -> advance in one loop. The
sim node cannot call the solve: the command comes over a topic. :class:`Flight` keeps the plant side of
that loop, in the same order, so that a lock-step flight through the nodes is the core's sampled mode:

1. :attr:`Flight.state` is published; the controller solves on it;
2. :meth:`Flight.step` takes the command, checks ground contact, x_f and the time limit on the state
   the command answers, then advances the plant ``1 / rate_hz`` s with the command held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from tf_core.aircraft import Aircraft
from tf_core.reference import ReferenceTable
from tf_core.scenarios import Scenario
from tf_core.simulation import Dispersion, GroundMonitor, PlantState, check_state
from tf_core.terrain import Terrain
from tf_core.units import FT_TO_M
from tf_core.wind import SinusoidalVerticalWind

"""What :meth:`Flight.step` can report (the node adds waiting, stale_command, controller_timeout)."""


@dataclass(frozen=True)
class PlantSettings:
    """What the sim node's parameters say about the plant, in SI (the scenario's values by default).

    Parameters
    ----------
    dispersion_altitude_m, dispersion_speed_mps, dispersion_gamma_rad : float
        Initial state minus the reference at x = 0 (Eqs. 53-54).
    cl_alpha_factor, cd0_factor : float
        Plant model error (Eq. 55), dimensionless.
    wind_amplitude_mps, wind_wavelength_m : float
        Eq. 59 vertical wind; amplitude 0 means no wind.
    """

    dispersion_altitude_m: float
    dispersion_speed_mps: float
    dispersion_gamma_rad: float
    cl_alpha_factor: float
    cd0_factor: float
    wind_amplitude_mps: float
    wind_wavelength_m: float

    @classmethod
    def from_scenario(cls, sc: Scenario) -> PlantSettings:
        wind = sc.wind or SinusoidalVerticalWind(0.0)
        return cls(
            sc.dispersion.altitude_ft * FT_TO_M,
            sc.dispersion.speed_fps * FT_TO_M,
            math.radians(sc.dispersion.gamma_deg),
            sc.cl_alpha_factor,
            sc.cd0_factor,
            wind.amplitude_fps * FT_TO_M if sc.wind else 0.0,
            wind.wavelength_ft * FT_TO_M,
        )

    def apply(self, sc: Scenario) -> Scenario:
        """The scenario with these values; unchanged fields keep the scenario's exact numbers."""
        base = PlantSettings.from_scenario(sc)
        d = sc.dispersion
        if (self.dispersion_altitude_m, self.dispersion_speed_mps, self.dispersion_gamma_rad) != (
            base.dispersion_altitude_m,
            base.dispersion_speed_mps,
            base.dispersion_gamma_rad,
        ):
            d = Dispersion(
                self.dispersion_altitude_m / FT_TO_M,
                self.dispersion_speed_mps / FT_TO_M,
                math.degrees(self.dispersion_gamma_rad),
            )
        wind = sc.wind
        if (self.wind_amplitude_mps, self.wind_wavelength_m) != (
            base.wind_amplitude_mps,
            base.wind_wavelength_m,
        ):
            wind = (
                SinusoidalVerticalWind(self.wind_amplitude_mps / FT_TO_M, self.wind_wavelength_m / FT_TO_M)
                if self.wind_amplitude_mps != 0.0
                else None
            )
        return replace(
            sc, dispersion=d, cl_alpha_factor=self.cl_alpha_factor, cd0_factor=self.cd0_factor, wind=wind
        )


class Flight:
    """The plant side of one sampled flight.

    Parameters
    ----------
    scenario : Scenario
        Dispersion, model error and wind (already with the node's overrides applied).
    aircraft : Aircraft
        Nominal aircraft; the plant gets the scenario's model error.
    terrain : Terrain
        For ground-contact detection.
    reference : ReferenceTable
        Gives the initial state (dispersion about the reference at x = 0) and x_f.
    rate_hz : float
        Control rate; the plant advances ``1 / rate_hz`` s per command.
    substeps : int
        RK4 sub-steps per control period.
    stop_on_ground_contact : bool
    max_flight_time_s : float
        A flight still going at this simulated time ends with ``time_limit``.
    """

    def __init__(
        self,
        scenario: Scenario,
        aircraft: Aircraft,
        terrain: Terrain,
        reference: ReferenceTable,
        rate_hz: float,
        substeps: int,
        stop_on_ground_contact: bool,
        max_flight_time_s: float,
    ) -> None:
        self.plant = scenario.plant(aircraft)
        self.ground = GroundMonitor(terrain)
        self.x_final = reference.x_final
        self.dt_s = 1.0 / rate_hz
        self.substeps = substeps
        self.stop_on_ground_contact = stop_on_ground_contact
        self.max_flight_time_s = max_flight_time_s
        self.state: PlantState = scenario.initial_state(reference)
        check_state(self.state, "initial")
        self.steps = 0
        self.ended: str | None = None

    def step(self, eta: float, alpha: float) -> list[str]:
        """Apply the command that answers :attr:`state`; returns the events, in order.

        After a final event (``x_final``, ``time_limit``, ``diverged``, or ``ground_contact`` when
        stopping on it) :attr:`ended` is set and :attr:`state` is the last state of the flight.
        """
        if self.ended is not None:
            raise RuntimeError(f"flight already ended ({self.ended})")
        s = self.state
        events = []
        first_contact = self.ground.contact is None
        if self.ground.check(s) and first_contact:
            events.append("ground_contact")
            if self.stop_on_ground_contact:
                self.ended = "ground_contact"
                return events
        if s.X >= self.x_final:
            self.ended = "x_final"
        elif s.t_s > self.max_flight_time_s:
            self.ended = "time_limit"
        if self.ended is not None:
            return [*events, self.ended]
        try:
            s = self.plant.advance(s, self.dt_s, eta, alpha, self.substeps, x_stop=self.x_final)
        except ArithmeticError:  # overflow or division by zero: the plant left any meaningful state
            self.ended = "diverged"
            return [*events, "diverged"]
        self.steps += 1
        self.state = s
        if not (math.isfinite(s.h) and s.V > 0.0 and abs(s.gamma) < 0.5 * math.pi):
            self.ended = "diverged"
            events.append("diverged")
        return events
