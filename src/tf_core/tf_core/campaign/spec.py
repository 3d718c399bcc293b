"""Campaign files: N dispersed flights about a scenario, drawn from one root seed (validated YAML).

Schema (every key validated, unknown keys rejected; errors name the file, the dotted field and the
allowed range)::

    name: str                               # must equal the file stem
    description: str
    scenario: case1                         # base scenario: controller gains, rate, substeps, and the
                                            # value of every parameter that is not dispersed below
    flights: 1000                           # N (ranges here: tf_core.parameters.CAMPAIGN, FLIGHT, RUN)
    seed: 20261216                          # root seed
    batch_size: 250                         # flights per batch (results never depend on it)
    max_flight_time_s: 600                  # tf_core.parameters.FLIGHT
    ground_contact: stop | continue         # default: the scenario's
    law: predictive | nmpc                  # default predictive (batched); nmpc: the NMPC peer, each
                                            # flight on the scalar path (it cannot batch)
    nmpc: {rate_hz, clearance, clearance_margin_ft}   # law nmpc only; defaults: the scenario's rate, NMPC's
    model_code: auto | compiled | python    # the batches' plant periods: C (tf_core.compiled_batch) where it
                                            # covers the plant, else numpy (auto); table column plant_code
    initial:    {altitude_ft, speed_fps, gamma_deg}                    # initial state - reference at x = 0
    plant:      {cl_alpha_factor, cd0_factor, thrust_factor, weight_factor}
    wind:       {amplitude_fps, wavelength_ft, phase_deg}               # Eq. 59 with a phase
    turbulence: {sigma_fps, length_ft}                                  # Dryden field, tf_core.campaign.wind
    sensors:    {altitude_bias_ft, altitude_noise_ft, speed_bias_fps, speed_noise_fps,
                 gamma_bias_deg, gamma_noise_deg}                       # what the controller sees
    actuators:  {alpha_frequency_rad_s, alpha_damping, engine_lag_s,
                 alpha_rate_limit_deg_s, throttle_rate_limit_per_s}    # 0 = off

Each parameter is a number (fixed) or a distribution::

    {dist: fixed, value: v}
    {dist: normal, mean: m, std: s}                   # m +- 6 s must lie in the allowed range
    {dist: uniform, low: a, high: b}
    {dist: truncated_normal, mean: m, std: s, low: a, high: b}

A parameter left out keeps the base scenario's value (no dispersion, model error, wind, turbulence,
sensor error or actuator dynamics unless the scenario has them), so a campaign of fixed values flies
the scenario exactly.

Seeds: flight k draws its parameters from ``SeedSequence(seed, spawn_key=(k, 0))``, its turbulence
phases from ``(k, 1)`` and its sensor noise from ``(k, 2)``, so a flight's values depend on the root
seed and k only (never on batch size, chunking or the number of workers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..aircraft import Aircraft
from ..config import config_dir, read_yaml
from ..errors import ConfigError, InputError
from ..parameters import (
    ACTUATORS,
    CAMPAIGN,
    CODE,
    DISPERSION,
    FLIGHT,
    NMPC,
    PLANT_ERROR,
    PLANT_FACTORS,
    RUN,
    SENSORS,
    SIMULATION,
    TURBULENCE,
    WIND,
    Field,
    GroundContact,
    Law,
    ground_contact_mode,
)
from ..reference import ReferenceTable
from ..scenarios import GROUND_CONTACT_MODES, Scenario, load_scenario
from ..schema import Section
from ..simulation import PlantState
from ..stepper import Actuators, FlightPlant, PlantModel, SensorErrors
from ..units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS
from .wind import TURBULENCE_COMPONENTS, DispersedWind, dryden_components

DISTRIBUTIONS = ("fixed", "normal", "uniform", "truncated_normal")


@dataclass(frozen=True)
class Param:
    """One dispersible parameter: its group and its :class:`tf_core.parameters.Field` (name, unit,
    allowed range, description, and the value a campaign that leaves it out keeps where the base
    scenario has none)."""

    group: str
    field: Field

    @property
    def name(self) -> str:
        return self.field.name

    @property
    def lo(self) -> float:
        return self.field.lo

    @property
    def hi(self) -> float:
        return self.field.hi

    @property
    def lo_open(self) -> bool:
        return self.field.lo_open

    @property
    def doc(self) -> str:
        return self.field.text

    @property
    def key(self) -> str:
        return f"{self.group}.{self.name}"

    @property
    def column(self) -> str:
        return f"{self.group}_{self.name}"


def _params(group: str, *fields: Field) -> tuple[Param, ...]:
    return tuple(Param(group, f) for f in fields)


PARAMS: tuple[Param, ...] = (
    *_params("initial", *DISPERSION.values()),
    *_params("plant", *PLANT_ERROR.values()),
    *_params("plant", *PLANT_FACTORS.values()),
    *_params(
        "wind",
        replace(WIND["amplitude_fps"], default=0.0),
        WIND["wavelength_ft"],
        Field("phase_deg", 0.0, "deg", "Eq. 59 phase, {unit}", lo=-360.0, hi=360.0),
    ),
    *_params("turbulence", *TURBULENCE.values()),
    *_params("sensors", *SENSORS.values()),
    *_params("actuators", *ACTUATORS.values()),
)
"""Every dispersible parameter; those a scenario also has (initial state, Eq. 55 and Eq. 59's wind) are
the scenario's fields of :mod:`tf_core.parameters`, the rest its campaign-only groups (TURBULENCE,
SENSORS, ACTUATORS); only the wind's phase is declared here."""
PARAM_BY_KEY = {p.key: p for p in PARAMS}
GROUPS = tuple(dict.fromkeys(p.group for p in PARAMS))


def scenario_values(sc: Scenario) -> dict[str, float]:
    """Every parameter's value in the base scenario (what a parameter left out of a campaign keeps):
    the scenario's dispersion, model error and wind, else the parameter's default."""
    out = {p.key: p.field.default for p in PARAMS}
    out.update({f"initial.{k}": getattr(sc.dispersion, k) for k in DISPERSION})
    out.update({"plant.cl_alpha_factor": sc.cl_alpha_factor, "plant.cd0_factor": sc.cd0_factor})
    if sc.wind is not None:
        out.update({"wind.amplitude_fps": sc.wind.amplitude_fps, "wind.wavelength_ft": sc.wind.wavelength_ft})
    return out


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution (see the module docstring)."""

    dist: str
    a: float = 0.0
    """fixed: value; normal/truncated: mean; uniform: low."""
    b: float = 0.0
    """normal/truncated: std; uniform: high."""
    low: float = -math.inf
    high: float = math.inf

    @property
    def dispersed(self) -> bool:
        return self.dist != "fixed"

    def draw(self, rng: np.random.Generator) -> float:
        if self.dist == "fixed":
            return self.a
        if self.dist == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.dist == "normal":
            return float(self.a + self.b * rng.standard_normal())
        # truncated normal by rejection from the flight's own stream (deterministic; the spec
        # requires the interval to hold a fair share of the mass, so it ends quickly)
        for _ in range(10_000):
            x = self.a + self.b * rng.standard_normal()
            if self.low <= x <= self.high:
                return float(x)
        raise InputError("truncated_normal: interval too far in the tail")  # excluded by validation

    def describe(self) -> str:
        if self.dist == "fixed":
            return f"{self.a:g}"
        if self.dist == "uniform":
            return f"U({self.a:g}, {self.b:g})"
        if self.dist == "normal":
            return f"N({self.a:g}, {self.b:g}^2)"
        return f"N({self.a:g}, {self.b:g}^2) in [{self.low:g}, {self.high:g}]"


def _distribution(sec: Section, p: Param) -> Distribution:
    key = p.name
    raw = sec.raw(key)
    rng = dict(lo=p.lo, hi=p.hi, lo_open=p.lo_open)
    if not isinstance(raw, dict):
        return Distribution("fixed", sec.number(key, **rng))
    d = sec.section(key)
    kind = d.string("dist", choices=DISTRIBUTIONS)
    if kind == "fixed":
        out = Distribution("fixed", d.number("value", **rng))
    elif kind == "uniform":
        lo, hi = d.number("low", **rng), d.number("high", **rng)
        if not hi > lo:
            raise d.error("high", f"{hi:g} must be greater than low = {lo:g}")
        out = Distribution("uniform", lo, hi)
    elif kind == "normal":
        mean = d.number("mean", **rng)
        std = d.number("std", lo=0.0, lo_open=True, hi=1e9)
        lo_ok = mean - 6 * std > p.lo or (not p.lo_open and mean - 6 * std == p.lo)
        if not (lo_ok and mean + 6 * std <= p.hi):
            raise d.error(
                "std",
                f"mean +- 6 std = [{mean - 6 * std:g}, {mean + 6 * std:g}] leaves the allowed range "
                f"{'(' if p.lo_open else '['}{p.lo:g}, {p.hi:g}]; use truncated_normal",
            )
        out = Distribution("normal", mean, std)
    else:
        mean = d.number("mean", lo=-1e12, hi=1e12)
        std = d.number("std", lo=0.0, lo_open=True, hi=1e9)
        lo, hi = d.number("low", **rng), d.number("high", **rng)
        if not hi > lo:
            raise d.error("high", f"{hi:g} must be greater than low = {lo:g}")
        # at least ~1e-3 of the mass inside, so rejection sampling ends quickly
        from scipy.stats import norm

        mass = norm.cdf((hi - mean) / std) - norm.cdf((lo - mean) / std)
        if mass < 1e-3:
            raise d.error(
                "low", f"[{lo:g}, {hi:g}] holds {mass:.2g} of N({mean:g}, {std:g}^2): at least 1e-3"
            )
        out = Distribution("truncated_normal", mean, std, lo, hi)
    d.finish()
    return out


@dataclass(frozen=True)
class FlightParams:
    """The drawn values of one flight (keys as in :data:`PARAMS`) and its seeds."""

    index: int
    values: dict
    turbulence_seed: np.random.SeedSequence
    sensor_seed: np.random.SeedSequence


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign file."""

    name: str
    description: str
    scenario: Scenario
    flights: int
    seed: int
    batch_size: int
    max_flight_time_s: float
    stop_on_ground_contact: bool
    distributions: dict = field(default_factory=dict)
    """Parameter key -> Distribution, for every parameter (the scenario's value where not given)."""
    source: str = ""
    law: str = RUN["law"].default
    """``predictive`` (the paper's law, in batches) or ``nmpc`` (:mod:`tf_core.nmpc`, flight by flight)."""
    nmpc: dict = field(default_factory=dict)
    """Law nmpc: ``rate_hz`` (None: the scenario's), ``clearance``, ``clearance_margin_ft``."""
    fly_up: bool = False
    """Fly every flight with the fly-up monitor (tf_core.protection_batch; file field ``fly_up``,
    default false: the law alone, so a campaign of the paper's gains measures the paper's law)."""
    model_code: str = CODE["model_code"].default
    """What runs the batches' plant periods (file field ``model_code``): ``auto`` (C where
    :mod:`tf_core.compiled_batch` covers the plant and a compiler builds it, else numpy),
    ``compiled`` (an error where it can not), ``python`` (numpy)."""

    @property
    def dispersed(self) -> list[str]:
        """Keys of the parameters that vary from flight to flight."""
        return [k for k, d in self.distributions.items() if d.dispersed]

    def flight(self, k: int) -> FlightParams:
        """Flight k's drawn values (a function of the root seed and k only)."""
        if not 0 <= k < self.flights:
            raise InputError(f"flight {k}: allowed range [0, {self.flights - 1}]")
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(self.seed, spawn_key=(k, 0))))
        values = {p.key: self.distributions[p.key].draw(rng) for p in PARAMS}
        return FlightParams(
            k,
            values,
            np.random.SeedSequence(self.seed, spawn_key=(k, 1)),
            np.random.SeedSequence(self.seed, spawn_key=(k, 2)),
        )

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "scenario": self.scenario.name,
            "flights": self.flights,
            "seed": self.seed,
            "batch_size": self.batch_size,
            "max_flight_time_s": self.max_flight_time_s,
            "ground_contact": ground_contact_mode(self.stop_on_ground_contact),
            "distributions": {k: d.describe() for k, d in self.distributions.items() if d.dispersed},
            **({"law": self.law, "nmpc": self.nmpc} if self.law != Law.PREDICTIVE else {}),
            "fly_up": self.fly_up,
            # how, not what: only where it was chosen (a run's manifest from before the field compares equal)
            **({"model_code": self.model_code} if self.model_code != CODE["model_code"].default else {}),
        }


def law_conflict(law: str, fly_up: bool) -> str | None:
    """Why a campaign cannot fly this law with this fly-up setting (None: it can)."""
    if fly_up and law == Law.NMPC:
        return "only with law: predictive (the fly-up monitor wraps the paper's law)"
    return None


def campaign_from_section(sec: Section, base_dir: Path | None = None) -> CampaignSpec:
    name = sec.string("name")
    description = sec.string("description", "")
    scenario_name = sec.string("scenario", "nominal")
    try:
        scenario = load_scenario(scenario_name)
    except ConfigError as exc:
        raise sec.error("scenario", str(exc)) from exc
    flights, seed, batch_size = (f.read(sec) for f in CAMPAIGN.values())
    max_t = FLIGHT["max_flight_time_s"].read(sec)
    gc = sec.string("ground_contact", scenario.simulation.ground_contact, choices=GROUND_CONTACT_MODES)
    base = scenario_values(scenario)
    dists = {}
    for group in GROUPS:
        g = sec.section(group, {})
        for p in PARAMS:
            if p.group != group:
                continue
            dists[p.key] = _distribution(g, p) if g.has(p.name) else Distribution("fixed", base[p.key])
        g.finish()
    law = RUN["law"].read(sec)
    n = sec.section("nmpc", {})
    nmpc = {
        "rate_hz": SIMULATION["rate_hz"].read(n) if n.has("rate_hz") else None,
        "clearance": NMPC["clearance"].read(n),
        "clearance_margin_ft": NMPC["clearance_margin_ft"].read(n),
    }
    n.finish()
    if law != Law.NMPC and sec.has("nmpc"):
        raise sec.error("nmpc", "only with law: nmpc")
    fly_up = sec.boolean("fly_up", False)
    if (why := law_conflict(law, fly_up)) is not None:
        raise sec.error("fly_up", why)
    model_code = CODE["model_code"].read(sec)
    sec.finish()
    return CampaignSpec(
        name,
        description,
        scenario,
        flights,
        seed,
        batch_size,
        max_t,
        gc == GroundContact.STOP,
        dists,
        sec.source,
        law=law,
        nmpc=nmpc if law == Law.NMPC else {},
        fly_up=fly_up,
        model_code=model_code,
    )


def campaign_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.parent != Path("."):
        return p
    return config_dir() / "campaigns" / f"{p}.yaml"


def load_campaign(name_or_path: str | Path) -> CampaignSpec:
    """Load and validate a campaign by name (``config/campaigns/<name>.yaml``) or path."""
    path = campaign_path(name_or_path)
    if not path.is_file():
        raise ConfigError(str(path), "<file>", "no such campaign file")
    doc, source = read_yaml(path)
    spec = campaign_from_section(Section(doc, source), path.parent)
    if spec.name != path.stem:
        raise ConfigError(source, "name", f"{spec.name!r} must equal the file name {path.stem!r}")
    return spec


# --- from drawn values to the core's batch objects ---------------------------------------------------


def _col(flights: list[FlightParams], key: str) -> np.ndarray:
    return np.array([f.values[key] for f in flights], float)


class BatchSetup:
    """The core's objects for a batch of flights (or for one flight: ``scalar=True`` gives floats)."""

    def __init__(
        self, aircraft: Aircraft, reference: ReferenceTable, flights: list[FlightParams], scalar=False
    ):
        self.flights = flights
        n = len(flights)
        if scalar and n != 1:
            raise InputError("a scalar set-up is one flight")

        def col(key):
            c = _col(flights, key)
            return float(c[0]) if scalar else c

        # initial state: as Dispersion.initial_state, elementwise
        r = reference.at(float(reference.X[0]))
        X0 = float(reference.X[0])
        h0 = r.h + col("initial.altitude_ft") / LENGTH_SCALE_FT
        V0 = r.V + col("initial.speed_fps") / SPEED_OF_SOUND_FTPS
        g0 = (
            r.gamma + np.radians(col("initial.gamma_deg"))
            if not scalar
            else r.gamma + math.radians(col("initial.gamma_deg"))
        )
        if scalar:
            self.initial = PlantState(X0, h0, V0, g0, 0.0)
        else:
            self.initial = PlantState(np.full(n, X0), h0, V0, g0, np.zeros(n))
        model = PlantModel(
            aircraft,
            col("plant.cl_alpha_factor"),
            col("plant.cd0_factor"),
            col("plant.thrust_factor"),
            col("plant.weight_factor"),
        )
        amp = col("wind.amplitude_fps")
        turb_sigma = _col(flights, "turbulence.sigma_fps")
        wind = None
        if np.any(_col(flights, "wind.amplitude_fps") != 0.0) or np.any(turb_sigma > 0.0):
            turb = phases = None
            if np.any(turb_sigma > 0.0):
                a = np.zeros((n, TURBULENCE_COMPONENTS))
                k = np.ones((n, TURBULENCE_COMPONENTS))
                phases = np.zeros((n, TURBULENCE_COMPONENTS))
                for i, f in enumerate(flights):
                    rng = np.random.Generator(np.random.PCG64(f.turbulence_seed))
                    phases[i] = rng.uniform(0.0, 2.0 * math.pi, TURBULENCE_COMPONENTS)
                    if f.values["turbulence.sigma_fps"] > 0.0:
                        a[i], k[i] = dryden_components(
                            f.values["turbulence.sigma_fps"], f.values["turbulence.length_ft"], phases[i]
                        )
                turb = (a[0], k[0]) if scalar else (a, k)
                phases = phases[0] if scalar else phases
            phase = col("wind.phase_deg")
            phase = math.radians(phase) if scalar else np.radians(phase)
            wind = DispersedWind(amp, col("wind.wavelength_ft"), phase, turb, phases)
        act = Actuators(
            col("actuators.alpha_frequency_rad_s"),
            col("actuators.alpha_damping"),
            col("actuators.engine_lag_s"),
            (
                math.radians(col("actuators.alpha_rate_limit_deg_s"))
                if scalar
                else np.radians(col("actuators.alpha_rate_limit_deg_s"))
            ),
            col("actuators.throttle_rate_limit_per_s"),
        )
        self.plant = FlightPlant(model, wind, act)
        bias = (
            col("sensors.altitude_bias_ft") / LENGTH_SCALE_FT,
            col("sensors.speed_bias_fps") / SPEED_OF_SOUND_FTPS,
            (
                math.radians(col("sensors.gamma_bias_deg"))
                if scalar
                else np.radians(col("sensors.gamma_bias_deg"))
            ),
        )
        sigma = (
            col("sensors.altitude_noise_ft") / LENGTH_SCALE_FT,
            col("sensors.speed_noise_fps") / SPEED_OF_SOUND_FTPS,
            (
                math.radians(col("sensors.gamma_noise_deg"))
                if scalar
                else np.radians(col("sensors.gamma_noise_deg"))
            ),
        )
        on = any(np.any(np.asarray(v) != 0.0) for v in (*bias, *sigma))
        seeds = flights[0].sensor_seed if scalar else [f.sensor_seed for f in flights]
        self.sensors = SensorErrors(bias, sigma, seeds) if on else None
