"""One flight of the plant, step by step: the node's settings turned into the core's sampled flight.

The sampled loop lives in the core once (:mod:`tf_core.stepper`): :func:`tf_core.simulation.simulate_sampled`
and this node both step a :class:`tf_core.stepper.SampledFlight`; the node only cuts the loop at the
command, which comes over a topic:

1. :attr:`Flight.state` is published; the controller solves on it;
2. :meth:`Flight.step` takes the command, checks ground contact, x_f and the time limit on the state
   the command answers, then advances the plant ``1 / rate_hz`` s with the command held.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from tf_core.aircraft import Aircraft
from tf_core.compiled_plant import select as select_model_code
from tf_core.parameters import DISPERSION, WIND, GroundContact
from tf_core.reference import ReferenceTable
from tf_core.scenarios import Scenario
from tf_core.simulation import Dispersion, PlantState
from tf_core.stepper import SampledFlight
from tf_core.terrain import Terrain
from tf_core.wind import SinusoidalVerticalWind

# The node's SI parameters and the scenario's core units convert through the fields that declare
# them (tf_core.parameters: Field.to_si / from_si), as the parameter descriptors do.
_ALTITUDE, _SPEED, _GAMMA = DISPERSION["altitude_ft"], DISPERSION["speed_fps"], DISPERSION["gamma_deg"]
_AMPLITUDE, _WAVELENGTH = WIND["amplitude_fps"], WIND["wavelength_ft"]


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
            _ALTITUDE.to_si(sc.dispersion.altitude_ft),
            _SPEED.to_si(sc.dispersion.speed_fps),
            _GAMMA.to_si(sc.dispersion.gamma_deg),
            sc.cl_alpha_factor,
            sc.cd0_factor,
            _AMPLITUDE.to_si(wind.amplitude_fps) if sc.wind else 0.0,
            _WAVELENGTH.to_si(wind.wavelength_ft),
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
                _ALTITUDE.from_si(self.dispersion_altitude_m),
                _SPEED.from_si(self.dispersion_speed_mps),
                _GAMMA.from_si(self.dispersion_gamma_rad),
            )
        wind = sc.wind
        if (self.wind_amplitude_mps, self.wind_wavelength_m) != (
            base.wind_amplitude_mps,
            base.wind_wavelength_m,
        ):
            wind = (
                SinusoidalVerticalWind(
                    _AMPLITUDE.from_si(self.wind_amplitude_mps), _WAVELENGTH.from_si(self.wind_wavelength_m)
                )
                if self.wind_amplitude_mps != 0.0
                else None
            )
        return replace(
            sc, dispersion=d, cl_alpha_factor=self.cl_alpha_factor, cd0_factor=self.cd0_factor, wind=wind
        )


class Flight(SampledFlight):
    """The plant side of one sampled flight of a scenario: :class:`tf_core.stepper.SampledFlight` (the
    core's one sampled loop, which ``simulate_sampled`` steps too) built from the node's settings.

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
    plant : optional
        A plant to fly instead of the scenario's (a campaign's flight, :class:`tf_core.stepper.FlightPlant`).
    initial : PlantState, optional
        Its initial state.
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
        plant=None,
        initial: PlantState | None = None,
    ) -> None:
        r0 = reference.at(float(reference.X[0]))
        super().__init__(
            scenario.plant(aircraft) if plant is None else plant,
            terrain,
            scenario.initial_state(reference) if initial is None else initial,
            reference.x_final,
            rate_hz,
            substeps,
            stop_on_ground_contact,
            max_flight_time_s,
            (r0.eta, r0.alpha),
        )
        self.max_flight_time_s = max_flight_time_s
        self.model_code = "python"
        """What runs the plant's periods (:func:`tf_core.compiled_plant.select`'s report)."""

    @classmethod
    def from_parameters(
        cls, scenario: Scenario, aircraft: Aircraft, terrain: Terrain, reference: ReferenceTable, p
    ) -> Flight:
        """The flight the sim node's parameters ``p`` ask for on ``reference``: the scenario's plant, or
        flight ``campaign_flight`` of the tf-campaign run ``campaign_dir``."""
        initial = None
        if p["campaign_dir"]:
            from tf_core.campaign.run import campaign_flight_plant

            run, k = p["campaign_dir"], p["campaign_flight"]
            plant, initial = campaign_flight_plant(run, k, aircraft, reference)
        else:
            plant = scenario.plant(aircraft)
        # the same bits either way (tf_core.compiled_plant); PlantCompileError under "compiled"
        plant, report = select_model_code(plant, p["substeps"], p["model_code"])
        stop = p["ground_contact"] == GroundContact.STOP
        settings = (p["rate_hz"], p["substeps"], stop, p["max_flight_time_s"])
        flight = cls(scenario, aircraft, terrain, reference, *settings, plant, initial)
        flight.model_code = report
        return flight
