"""Scenarios of Sec. IV as validated files (``config/scenarios/*.yaml``).

A scenario fixes everything a flight needs beyond the aircraft, terrain and reference: the initial
dispersion (Eqs. 53-54), the plant's model error (Eq. 55), the wind (Eqs. 56-59), the controller
parameters (Eq. 52 and its variants), the simulation settings and the paper's reported numbers.

Schema (every key validated; unknown keys rejected; defaults, units and ranges of the numbers are
declared once in :mod:`tf_core.parameters`)::

    name: str                          # must equal the file stem
    description: str
    initial_dispersion: {altitude_ft, speed_fps, gamma_deg}     # actual - reference at x = 0
    plant: {cl_alpha_factor, cd0_factor}                         # Eq. 55 (plant only)
    wind: {kind: none} | {kind: sinusoidal, amplitude_fps, wavelength_ft}   # Eq. 59
    controller: {delta, q_h, q_v, q_gamma, r_eta, r_alpha, tolerance, max_iterations}
    simulation: {step, rate_hz, substeps, ground_contact: stop | continue}
    paper: {dy_f_ft, dv_f_fps, dgamma_f_deg, notes}            # optional, for reports
    flight: {aircraft, terrain, reference} | flight-file.yaml  # optional (tf_core.flight_files)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from .aircraft import Aircraft
from .config import config_dir, read_yaml
from .errors import ConfigError, InputError
from .flight_files import FlightFiles, flight_files_from_value
from .parameters import DISPERSION, LAW, PLANT_ERROR, SIMULATION, WIND, GroundContact
from .reference import ReferenceTable
from .schema import Section
from .simulation import ControllerCore, Dispersion, Plant, PlantState
from .tf_law import LawParameters, TerrainFollowingLaw
from .wind import SinusoidalVerticalWind

GROUND_CONTACT_MODES = SIMULATION["ground_contact"].choices


@dataclass(frozen=True)
class SimulationSettings:
    """How a scenario is flown.

    Parameters
    ----------
    step : float
        Paper mode: RK4 step in dimensionless X (paper: 1e-4).
    rate_hz : float
        Sampled mode and nodes: controller rate, Hz.
    substeps : int
        Sampled mode and nodes: RK4 sub-steps of the plant per control period.
    ground_contact : str
        "stop" ends the run at the first ground contact; "continue" flies on to x_f (the paper).
    """

    step: float = SIMULATION["step"].default
    rate_hz: float = SIMULATION["rate_hz"].default
    substeps: int = SIMULATION["substeps"].default
    ground_contact: str = SIMULATION["ground_contact"].default

    def at_rate(self, rate_hz: float | None) -> tuple[float, int]:
        """(rate, sub-steps) of a controller flown at ``rate_hz`` (None: this rate) with this plant step.

        A controller at its own rate (the NMPC) keeps the plant's RK4 step ``1 / (rate_hz substeps)``
        of the scenario, as near as whole sub-steps allow. The rate is checked against its range.
        """
        rate = float(rate_hz or self.rate_hz)
        SIMULATION["rate_hz"].check(rate, "controller", unit=True)
        return rate, max(1, round(self.substeps * self.rate_hz / rate))

    def with_plant_step(self, step_s: float) -> SimulationSettings:
        """These settings with the plant's RK4 step as near ``step_s`` (s, > 0) as whole sub-steps of a
        control period allow (at least one per period)."""
        if not (isinstance(step_s, (int, float)) and math.isfinite(step_s) and step_s > 0.0):
            raise InputError(f"plant step {step_s!r} s: allowed range (0, inf) s")
        return replace(self, substeps=max(1, round(1.0 / (step_s * self.rate_hz))))


@dataclass(frozen=True)
class PaperResult:
    """What the paper reports for a scenario (Sec. IV), for side-by-side tables (which figures show a
    scenario is :data:`tf_core.paper.FIGURES`)."""

    dy_f_ft: float | None = None
    dv_f_fps: float | None = None
    dgamma_f_deg: float | None = None
    notes: str = ""


@dataclass(frozen=True)
class Scenario:
    """One experiment of Sec. IV."""

    name: str
    description: str
    dispersion: Dispersion = field(default_factory=Dispersion)
    cl_alpha_factor: float = 1.0
    cd0_factor: float = 1.0
    wind: SinusoidalVerticalWind | None = None
    law: LawParameters = field(default_factory=LawParameters)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    paper: PaperResult = field(default_factory=PaperResult)
    files: FlightFiles = field(default_factory=FlightFiles)
    """The aircraft, terrain and reference problem files the scenario flies (key ``flight``)."""

    @property
    def stop_on_ground_contact(self) -> bool:
        return self.simulation.ground_contact == GroundContact.STOP

    def plant_aircraft(self, aircraft: Aircraft) -> Aircraft:
        """The plant: the nominal aircraft with this scenario's model error (Eq. 55)."""
        if self.cl_alpha_factor == 1.0 and self.cd0_factor == 1.0:
            return aircraft
        return aircraft.with_model_error(self.cl_alpha_factor, self.cd0_factor)

    def plant(self, aircraft: Aircraft) -> Plant:
        return Plant(self.plant_aircraft(aircraft), self.wind)

    def controller_law(self, aircraft: Aircraft) -> TerrainFollowingLaw:
        """The law on the *nominal* model (the controller is not told the model error or the wind)."""
        return TerrainFollowingLaw(aircraft, self.law)

    def controller(self, aircraft: Aircraft, reference: ReferenceTable) -> ControllerCore:
        return ControllerCore(self.controller_law(aircraft), reference)

    def initial_state(self, reference: ReferenceTable) -> PlantState:
        return self.dispersion.initial_state(reference)


def scenario_from_section(sec: Section) -> Scenario:
    """Validate a scenario mapping (see the module docstring for the schema; defaults and ranges are
    those of :mod:`tf_core.parameters`)."""
    name = sec.string("name")
    description = sec.string("description", "")
    d = sec.section("initial_dispersion", {})
    dispersion = Dispersion(*(f.read(d) for f in DISPERSION.values()))
    d.finish()
    p = sec.section("plant", {})
    cla, cd0 = (f.read(p) for f in PLANT_ERROR.values())
    p.finish()
    w = sec.section("wind", {"kind": "none"})
    kind = w.string("kind", choices=("none", "sinusoidal"))
    wind = None
    if kind == "sinusoidal":
        wind = SinusoidalVerticalWind(WIND["amplitude_fps"].read(w), WIND["wavelength_ft"].read(w, ...))
    w.finish()
    c = sec.section("controller", {})
    law = LawParameters(**{k: f.read(c) for k, f in LAW.items()})
    c.finish()
    s = sec.section("simulation", {})
    sim = SimulationSettings(**{k: f.read(s) for k, f in SIMULATION.items()})
    s.finish()
    pp = sec.section("paper", {})

    def opt(key):
        return pp.number(key, lo=-1e9, hi=1e9) if pp.has(key) else None

    paper = PaperResult(opt("dy_f_ft"), opt("dv_f_fps"), opt("dgamma_f_deg"), pp.string("notes", ""))
    pp.finish()
    files = flight_files_from_value(sec.raw("flight", None), sec.source, "flight", Path(sec.source).parent)
    sec.finish()
    return Scenario(name, description, dispersion, cla, cd0, wind, law, sim, paper, files)


def scenario_path(name_or_path: str | Path) -> Path:
    """``config/scenarios/<name>.yaml`` for a bare name, else the path itself."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.parent != Path("."):
        return p
    return config_dir() / "scenarios" / f"{p}.yaml"


def list_scenarios() -> list[str]:
    """Names of the scenarios shipped in ``config/scenarios/``."""
    return sorted(p.stem for p in (config_dir() / "scenarios").glob("*.yaml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario by name (see :func:`list_scenarios`) or path."""
    path = scenario_path(name_or_path)
    if not path.is_file():
        raise ConfigError(
            str(path), "<file>", f"no such scenario; shipped scenarios: {', '.join(list_scenarios())}"
        )
    doc, source = read_yaml(path)
    sec = Section(doc, source)
    try:
        scenario = scenario_from_section(sec)
    except InputError as exc:
        raise ConfigError(source, "<root>", str(exc)) from exc
    if scenario.name != path.stem:
        raise ConfigError(source, "name", f"{scenario.name!r} must equal the file name {path.stem!r}")
    return scenario
