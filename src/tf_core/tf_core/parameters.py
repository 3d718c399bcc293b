"""Every shared parameter declared once: default, unit, allowed range and description.

The scenario reader (:mod:`tf_core.scenarios`), the campaign reader (:mod:`tf_core.campaign.spec`), the
overlay reader, the config dataclasses' validation (:class:`tf_core.tf_law.LawParameters`,
:class:`tf_core.nmpc.NmpcParameters`, :class:`tf_core.protection.FlyUpParameters`,
:class:`tf_core.theorem2.Theorem2Parameters`, the sampled loop's rate check), the nodes' parameter
descriptors (:meth:`tf_ros.params.ParamSpec.from_field`) and the CLIs' option checks all read the
fields below, so a range is changed in one line and every reader follows
(``test/core/test_parameters_registry.py`` and ``test/nodes/test_params_one_source.py`` probe each
reader at the bounds).

Units are the core's (imperial or the paper's dimensionless, :mod:`tf_core.units`); :meth:`Field.si`
is the one conversion to the SI units of the ROS parameters (REP 103): ft -> m, ft/s -> m/s, deg -> rad,
with the range, default and name suffix (``_ft`` -> ``_m``, ``_fps`` -> ``_mps``, ``_deg`` -> ``_rad``)
converted together. A description may hold ``{unit}``, filled with the unit of the side that shows it.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from .errors import InputError
from .units import FT_TO_M, SPEED_OF_SOUND_FTPS

DIMENSIONLESS = "1"
_OWN = object()
"""Default of :meth:`Field.read`'s ``default``: the field's own."""

SI_UNITS: dict[str, tuple[str, float, str, str]] = {
    "ft": ("m", FT_TO_M, "_ft", "_m"),
    "ft/s": ("m/s", FT_TO_M, "_fps", "_mps"),
    "deg": ("rad", math.pi / 180.0, "_deg", "_rad"),
}
"""Core unit -> (SI unit, factor to SI, name suffix in the core, name suffix in SI). Units not listed
are shown as they are: s, Hz and dimensionless are SI already (a campaign's deg/s has no node
parameter)."""


def range_text(lo, hi, lo_open: bool = False, hi_open: bool = False) -> str:
    """``(0, 10000]``-style text of an interval (``-inf``/``inf`` for a missing end)."""
    lo_text = "-inf" if lo is None else f"{lo:g}"
    hi_text = "inf" if hi is None else f"{hi:g}"
    return f"{'(' if lo_open else '['}{lo_text}, {hi_text}{')' if hi_open else ']'}"


def in_range(value, lo, hi, lo_open: bool = False, hi_open: bool = False) -> bool:
    """Whether ``value`` lies inside ``[lo, hi]`` (an end open where ``lo_open``/``hi_open``; None: no
    end). The one range rule: fields, the config reader, node parameters and the aircraft's tables
    all ask it. Finiteness is the caller's check (a NaN passes here)."""
    if lo is not None and (value < lo or (lo_open and value == lo)):
        return False
    return not (hi is not None and (value > hi or (hi_open and value == hi)))


@dataclass(frozen=True)
class Field:
    """One parameter: name, default, unit, allowed values, description.

    Parameters
    ----------
    name : str
        Key in files and dataclasses (with its unit suffix, e.g. ``altitude_ft``).
    default : float, int, str, bool or None
        Default value; None where the value is required. Its Python type gives the kind of a number
        field unless ``kind`` is set.
    unit : str
        The core's unit (``1`` for dimensionless; keys of :data:`SI_UNITS` convert to SI).
    description : str
        What it is; ``{unit}`` is replaced by the unit of the side that shows it.
    lo, hi, lo_open, hi_open
        Allowed range of a number (closed ends unless open).
    choices : tuple of str
        Allowed values of a string.
    kind : str
        ``float``, ``int``, ``str`` or ``bool`` (default: from ``default``; ``float`` if it is None).
    """

    name: str
    default: Any
    unit: str = DIMENSIONLESS
    description: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    kind: str = ""

    def __post_init__(self) -> None:
        if not self.kind:
            kind = "float" if self.default is None else type(self.default).__name__
            object.__setattr__(self, "kind", kind)
        if self.kind not in ("float", "int", "str", "bool"):
            raise TypeError(f"parameter {self.name}: kind {self.kind!r}")
        if self.default is not None and self.problem(self.default) is not None:
            raise ValueError(f"parameter {self.name}: default {self.default!r} is not {self.allowed()}")

    # -- text --------------------------------------------------------------------------------------
    @property
    def text(self) -> str:
        """The description with this field's unit."""
        return self.description.format(unit=self.unit)

    def range(self) -> str:
        """``(0, 10000]``-style text of the allowed range (numbers only)."""
        return range_text(self.lo, self.hi, self.lo_open, self.hi_open)

    def allowed(self) -> str:
        """``range (0, 1]``, ``one of sqp, ipopt`` or ``true or false``."""
        if self.kind == "bool":
            return "true or false"
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind == "str":
            return "a string"
        return f"range {self.range()}"

    # -- checks ------------------------------------------------------------------------------------
    def problem(self, value) -> str | None:
        """None if ``value`` is allowed, else ``allowed ...`` (the text of the refusal)."""
        if self.kind == "bool":
            ok = isinstance(value, bool)
        elif self.kind == "str":
            ok = isinstance(value, str) and (not self.choices or value in self.choices)
        elif self.kind == "int":
            ok = isinstance(value, int) and not isinstance(value, bool) and self._in_range(value)
        else:
            ok = (
                isinstance(value, numbers.Real)  # numpy scalars too, as math.isfinite took them
                and not isinstance(value, bool)
                and math.isfinite(value)
                and self._in_range(value)
            )
        return None if ok else f"allowed {self.allowed()}"

    def _in_range(self, v) -> bool:
        return in_range(v, self.lo, self.hi, self.lo_open, self.hi_open)

    def check(self, value, label: str = "", *, unit: bool = False):
        """``value`` if allowed, else InputError ``<label> <name> = <value>: allowed ...`` (with the
        unit after the range where ``unit``)."""
        reason = self.problem(value)
        if reason is not None:
            raise InputError(
                f"{label + ' ' if label else ''}{self.name} = {value!r}: {reason}{self._unit(unit)}"
            )
        return value

    def check_option(self, option: str, value):
        """A CLI option's value, else InputError ``--option <value>: allowed range ... <unit>``."""
        reason = self.problem(value)
        if reason is not None:
            raise InputError(f"{option} {value!r}: {reason}{self._unit(True)}")
        return value

    def _unit(self, show: bool) -> str:
        return f" {self.unit}" if show and self.unit != DIMENSIONLESS else ""

    def read(self, sec, default: Any = _OWN, *, key: str = ""):
        """This field from a :class:`tf_core.schema.Section` (error: file, dotted field, range).

        ``default`` overrides the field's default (e.g. a base scenario's value; ``...``: required);
        without one a field of default None is required. ``key`` is the file's key where it is not the
        field's name (``initial.speed_fps`` of the field ``initial_speed_fps``).
        """
        key = key or self.name
        if default is _OWN:
            default = ... if self.default is None else self.default
        if self.kind == "bool":
            return sec.boolean(key, default)
        if self.kind == "str":
            return sec.string(key, default, choices=self.choices or None)
        if self.kind == "int":
            return sec.integer(key, default, lo=self.lo, hi=self.hi)
        return sec.number(key, default, lo=self.lo, hi=self.hi, lo_open=self.lo_open, hi_open=self.hi_open)

    # -- SI ----------------------------------------------------------------------------------------
    @property
    def si_factor(self) -> float:
        """Factor from this field's unit to its SI unit (1 where it is SI already)."""
        return SI_UNITS[self.unit][1] if self.unit in SI_UNITS else 1.0

    def to_si(self, value):
        return value * self.si_factor if self.unit in SI_UNITS else value

    def from_si(self, value):
        return value / self.si_factor if self.unit in SI_UNITS else value

    def si(self) -> Field:
        """The same parameter in SI units: name suffix, unit, range and default converted."""
        if self.unit not in SI_UNITS:
            return self
        unit, factor, core_suffix, si_suffix = SI_UNITS[self.unit]
        name = self.name
        if name.endswith(core_suffix):
            name = name[: -len(core_suffix)] + si_suffix
        return dataclasses.replace(
            self,
            name=name,
            unit=unit,
            default=None if self.default is None else self.default * factor,
            lo=None if self.lo is None else self.lo * factor,
            hi=None if self.hi is None else self.hi * factor,
        )


def group(*fields: Field) -> dict[str, Field]:
    """Fields by name (in declaration order)."""
    return {f.name: f for f in fields}


def defaults(fields: Mapping[str, Field]) -> dict[str, Any]:
    return {name: f.default for name, f in fields.items()}


def to_node_parameters(fields: Mapping[str, Field], values: Mapping[str, Any]) -> dict[str, Any]:
    """Core values (core names and units) as node parameters: SI names and values (REP 103)."""
    return {fields[k].si().name: fields[k].to_si(v) for k, v in values.items()}


def from_node_parameters(fields: Mapping[str, Field], values: Mapping[str, Any]) -> dict[str, Any]:
    """The core values (core names and units) of those ``fields`` present among node parameters
    ``values`` (SI names and values)."""
    out = {}
    for k, f in fields.items():
        name = f.si().name
        if name in values:
            out[k] = f.from_si(values[name])
    return out


def check_all(obj, fields: Mapping[str, Field], label: str) -> None:
    """Check every field of a dataclass instance (the config dataclasses' ``__post_init__``)."""
    for name, f in fields.items():
        f.check(getattr(obj, name), label)


# --- the paper's law (Eqs. 9, 15-16, 52) ------------------------------------------------------------
LAW = group(
    Field(
        "delta",
        0.005,
        description="prediction horizon in dimensionless downrange X (Eq. 52)",
        lo=0.0,
        lo_open=True,
        hi=1.0,
    ),
    Field("q_h", 30_000.0, description="altitude error weight Q_h (Eq. 9), dimensionless", lo=0.0, hi=1e12),
    Field("q_v", 1.0, description="speed error weight Q_V (Eq. 9), dimensionless", lo=0.0, hi=1e12),
    Field(
        "q_gamma", 1.0, description="flight-path error weight Q_gamma (Eq. 9), dimensionless", lo=0.0, hi=1e12
    ),
    Field(
        "r_eta", 0.001, description="throttle weight R1 (Eq. 9), dimensionless", lo=0.0, lo_open=True, hi=1e12
    ),
    Field(
        "r_alpha",
        0.2,
        description="angle-of-attack weight R2 (Eq. 9), dimensionless",
        lo=0.0,
        lo_open=True,
        hi=1e12,
    ),
    Field(
        "tolerance",
        1e-4,
        description="fixed-point tolerance on eta [1] and alpha [rad] (Eq. 16)",
        lo=0.0,
        lo_open=True,
        hi=1.0,
    ),
    Field("max_iterations", 50, description="fixed-point iteration cap (Eqs. 15-16)", lo=1, hi=10_000),
    Field(
        "bias_time_constant_s",
        0.0,
        "s",
        "time constant of the model-error estimate fed into the law's prediction and reference control "
        "(tf_core.model_error_aware; not in the paper), {unit}; 0: off, the paper's law",
        lo=0.0,
        hi=1e4,
    ),
    Field(
        "schedule_near_ft",
        0.0,
        "ft",
        "gain schedule on the altitude error (tf_core.schedule; not in the paper): at |h - h*| up to "
        "this, {unit}, the law flies its own weights",
        lo=0.0,
        hi=1e5,
    ),
    Field(
        "schedule_far_ft",
        0.0,
        "ft",
        "gain schedule: from |h - h*| = this on, {unit}, the law flies the far_* weights; between the "
        "two edges the two solves' commands are blended linearly in |h - h*|; 0: no schedule, the "
        "paper's law",
        lo=0.0,
        hi=1e5,
    ),
)
"""The law's horizon and weights (:class:`tf_core.tf_law.LawParameters`, a scenario's ``controller``,
an overlay, the controller node)."""
SCHEDULED_WEIGHTS = ("delta", "q_h", "q_v", "q_gamma", "r_eta", "r_alpha")
"""The weights a gain schedule changes (:mod:`tf_core.schedule`): far from the reference the law
flies ``far_<name>`` for each of these."""
LAW.update(
    {
        f"far_{k}": dataclasses.replace(
            LAW[k], name=f"far_{k}", description="gain schedule, far from the reference: " + LAW[k].text
        )
        for k in SCHEDULED_WEIGHTS
    }
)

THEOREM2 = {k: dataclasses.replace(LAW[k], lo_open=True) for k in ("delta", "q_h", "q_v", "q_gamma")}
"""Theorem 2's weights (:class:`tf_core.theorem2.Theorem2Parameters`): the law's, each strictly positive
(the theorem needs Q_h, Q_gamma > 0; R = 0)."""

# --- a scenario's initial dispersion, plant error and wind (Eqs. 53-55, 59) --------------------------
DISPERSION = group(
    Field(
        "altitude_ft",
        0.0,
        "ft",
        "initial altitude minus reference at x = 0, {unit} (Eqs. 53-54)",
        lo=-1e4,
        hi=1e5,
    ),
    Field("speed_fps", 0.0, "ft/s", "initial speed minus reference at x = 0, {unit}", lo=-1e4, hi=1e4),
    Field(
        "gamma_deg",
        0.0,
        "deg",
        "initial flight-path angle minus reference at x = 0, {unit}",
        lo=-89.0,
        hi=89.0,
    ),
)
"""Initial state minus the reference at x = 0 (a scenario's ``initial_dispersion``, a campaign's
``initial``, the sim node's ``dispersion_*``)."""

PLANT_ERROR = group(
    Field(
        "cl_alpha_factor",
        1.0,
        description="plant lift-slope factor (Eq. 55), 1 = nominal",
        lo=0.0,
        lo_open=True,
        hi=10.0,
    ),
    Field(
        "cd0_factor", 1.0, description="plant zero-lift drag factor (Eq. 55), 1 = nominal", lo=0.0, hi=10.0
    ),
)
"""The plant's model error (Eq. 55; the controller keeps the nominal model)."""

PLANT_FACTORS = group(
    Field("thrust_factor", 1.0, description="maximum-thrust factor", lo=0.0, lo_open=True, hi=10.0),
    Field("weight_factor", 1.0, description="weight factor", lo=0.0, lo_open=True, hi=10.0),
)
"""A dispersed plant's thrust and weight beyond the model error (campaigns, ``FlightPlant``)."""

WIND = group(
    Field(
        "amplitude_fps",
        None,
        "ft/s",
        "vertical wind amplitude w0 of Eq. 59, {unit} (0 = no wind)",
        lo=-1000.0,
        hi=1000.0,
    ),
    Field(
        "wavelength_ft",
        3500.0,
        "ft",
        "vertical wind wavelength of Eq. 59, {unit}",
        lo=0.0,
        lo_open=True,
        hi=1e7,
    ),
)
"""Eq. 59's sinusoidal vertical wind (a scenario's ``wind`` of kind sinusoidal requires the amplitude;
3500 ft is the paper's wavelength)."""


class Choice(StrEnum):
    """One value of a choice field, written once: a member is a ``str`` equal to its value and formats,
    ``repr``s and serialises (JSON) as it, so YAML, ROS parameters, argparse and reports carry the same
    text; the ``choices`` tuples below hold the plain values. ``test/test_events.py`` checks that no
    module under ``src/`` compares with one of these values written as a string."""

    def __repr__(self) -> str:
        return repr(self._value_)


class GroundContact(Choice):
    """What a flight does at the first ground contact (a scenario's ``simulation.ground_contact``)."""

    STOP = "stop"
    """The flight ends there (``ground_contact`` is its end event)."""
    CONTINUE = "continue"
    """The flight flies on to x_f, as the paper's runs do."""


def ground_contact_mode(stop: bool) -> str:
    """The ``ground_contact`` text of a flight that stops (or not) at ground contact."""
    return (GroundContact.STOP if stop else GroundContact.CONTINUE).value


GROUND_CONTACT_MODES = tuple(m.value for m in GroundContact)

SIMULATION = group(
    Field(
        "step",
        1e-4,
        description="paper mode: RK4 step in dimensionless X (paper: 1e-4)",
        lo=0.0,
        lo_open=True,
        hi=0.01,
    ),
    Field("rate_hz", 100.0, "Hz", "control rate, {unit}", lo=0.0, lo_open=True, hi=10_000.0),
    Field("substeps", 10, description="RK4 sub-steps of the plant per control period", lo=1, hi=1000),
    Field(
        "ground_contact",
        GroundContact.STOP.value,
        description="at ground contact: stop the flight, or continue to x_f (the paper)",
        choices=GROUND_CONTACT_MODES,
    ),
)
"""How a scenario is flown (a scenario's ``simulation``; ``rate_hz`` and ``substeps`` also the sampled
loop's check, the sim and controller nodes and ``tf-fly --rate``)."""

FLIGHT = group(
    Field(
        "max_flight_time_s",
        600.0,
        "s",
        "simulated time after which the flight ends (time_limit), {unit}",
        lo=0.0,
        lo_open=True,
        hi=3600.0,
    ),
    Field(
        "reference_timeout_s", 30.0, "s", "longest wait for /tf/reference at start, {unit}", lo=0.1, hi=3600.0
    ),
)
"""Limits of one flight (the sim node, a campaign, ``tf-fly --max-flight-time``; the nodes' wait for
the reference)."""

# --- the NMPC peer (tf_core.nmpc) -------------------------------------------------------------------
NMPC_SOLVERS = ("sqp", "ipopt")

NMPC = group(
    Field("horizon_steps", 10, description="shooting intervals N", lo=1, hi=500),
    Field(
        "step",
        0.01,
        description="interval length in dimensionless downrange X (0.01: about 386 ft)",
        lo=0.0,
        lo_open=True,
        hi=0.1,
    ),
    Field("substeps", 1, description="RK4 steps per interval in the shooting constraints", lo=1, hi=20),
    dataclasses.replace(LAW["q_h"], description="altitude error weight at every node, dimensionless"),
    dataclasses.replace(LAW["q_v"], description="speed error weight at every node, dimensionless"),
    dataclasses.replace(LAW["q_gamma"], description="flight-path error weight at every node, dimensionless"),
    dataclasses.replace(LAW["r_eta"], description="throttle weight (departure from eta*), dimensionless"),
    dataclasses.replace(
        LAW["r_alpha"], description="angle-of-attack weight (departure from alpha*), dimensionless"
    ),
    Field("clearance", False, description="hold h >= ground + margin over the horizon"),
    Field(
        "clearance_margin_ft",
        100.0,
        "ft",
        "margin over the ground (terrain without its set clearance), {unit}",
        lo=0.0,
        hi=1e4,
    ),
    Field("clearance_backoff_ft", 3.0, "ft", "tightening of the planned floor, {unit}", lo=0.0, hi=1e3),
    Field(
        "slack_weight",
        1e4,
        description="exact-penalty weight on the clearance slack",
        lo=0.0,
        lo_open=True,
        hi=1e12,
    ),
    Field("solver", "sqp", description="NLP solver", choices=NMPC_SOLVERS),
    Field("max_iterations", 50, description="solver iteration cap", lo=1, hi=10_000),
    Field("tolerance", 1e-4, description="solver tolerance", lo=0.0, lo_open=True, hi=1.0),
    Field("jit", False, description="compile the NLP's functions with CasADi's JIT"),
)
"""NMPC settings (:class:`tf_core.nmpc.NmpcParameters`, the controller node's ``nmpc_*``, a
campaign's ``nmpc``)."""

# --- the fly-up monitor (tf_core.protection) --------------------------------------------------------
FLY_UP = group(
    Field(
        "min_clearance_ft",
        50.0,
        "ft",
        "lowest clearance above ground of the recovery, {unit}",
        lo=0.0,
        hi=5000.0,
    ),
    Field("reaction_delay_s", 0.25, "s", "command held before the predicted pull-up, {unit}", lo=0.0, hi=5.0),
    Field(
        "look_ahead_s", 10.0, "s", "length of the predicted recovery, {unit}", lo=0.0, lo_open=True, hi=60.0
    ),
    Field(
        "climb_gamma_deg",
        10.0,
        "deg",
        "flight-path angle the recovery holds, {unit}",
        lo=0.0,
        lo_open=True,
        hi=60.0,
        hi_open=True,
    ),
    Field(
        "climb_gain",
        3.0,
        "rad/rad",
        "recovery alpha per flight-path error, {unit}",
        lo=0.0,
        lo_open=True,
        hi=100.0,
    ),
    Field("alpha_lag_s", 0.0, "s", "plant's angle-of-attack lag in the prediction, {unit}", lo=0.0, hi=20.0),
    Field("engine_lag_s", 0.0, "s", "plant's engine lag in the prediction, {unit}", lo=0.0, hi=20.0),
    Field("step_s", 0.2, "s", "RK4 step of the prediction, {unit}", lo=0.0, lo_open=True, hi=1.0),
    Field(
        "release_margin_ft", 50.0, "ft", "hand-back hysteresis over the clearance, {unit}", lo=0.0, hi=5000.0
    ),
    Field("release_time_s", 1.0, "s", "blend back to the law's command, {unit}", lo=0.0, hi=60.0),
    Field(
        "release_hold_s",
        2.0,
        "s",
        "command held in the hand-back's predicted recovery, {unit}",
        lo=0.0,
        hi=60.0,
    ),
    Field(
        "lift_factor",
        0.7,
        description="C_Lalpha factor of the pessimistic aircraft the recovery is predicted for",
        lo=0.0,
        lo_open=True,
        hi=1.0,
    ),
    Field(
        "drag_factor",
        2.0,
        description="C_D0 factor of the pessimistic aircraft the recovery is predicted for",
        lo=1.0,
        hi=10.0,
    ),
)
"""The fly-up monitor's settings (:class:`tf_core.protection.FlyUpParameters`; the controller node's
``fly_up_*`` in SI, :data:`tf_core.protection.SI_FIELDS`)."""


# --- how a flight is run: the law, the time mode, a campaign's size ---------------------------------
class Law(Choice):
    """The controller's law (``law`` of the controller node, a campaign, ``tf-fly``/``tf-paper --law``)."""

    PREDICTIVE = "predictive"
    """The paper's nonlinear continuous predictive law (Eqs. 47-52)."""
    NMPC = "nmpc"
    """The CasADi NMPC peer (:mod:`tf_core.nmpc`)."""


class TimeMode(Choice):
    """The nodes' time mode (``mode`` of the sim and controller nodes, ``tf-fly --mode``)."""

    LOCKSTEP = "lockstep"
    """Simulated time on ``/clock``, each step waiting for its command."""
    REALTIME = "realtime"
    """The wall clock."""


LAWS = tuple(m.value for m in Law)
TIME_MODES = tuple(m.value for m in TimeMode)

RUN = group(
    Field(
        "law",
        Law.PREDICTIVE.value,
        description="predictive (the paper's law, Eqs. 47-52) or nmpc (the CasADi NMPC peer, tf_core.nmpc)",
        choices=LAWS,
    ),
    Field(
        "mode",
        TimeMode.LOCKSTEP.value,
        description="time mode: lockstep (simulated time, /clock) or realtime (wall clock)",
        choices=TIME_MODES,
    ),
)
"""The controller's law (the controller node, a campaign, ``tf-fly``/``tf-paper --law``) and the nodes'
time mode (the sim and controller nodes, ``tf-fly --mode``)."""

MODEL_CODES = ("auto", "compiled", "python")
CODE = group(
    Field(
        "model_code",
        MODEL_CODES[0],
        description="what runs the model's equations in the loop (the sim's plant periods, the "
        "controller's fly-up prediction): compiled (C generated from the core's own equations, the "
        "same bits, tf_core.compiled_plant), python (the core's steps), auto (compiled where a C "
        "compiler can build it, else python, with the reason reported)",
        choices=MODEL_CODES,
    ),
)
"""How the sim and controller nodes run the model (:func:`tf_core.compiled_plant.select`)."""

CAMPAIGN = group(
    Field("flights", None, description="flights N of a campaign", lo=1, hi=10_000_000, kind="int"),
    Field("seed", None, description="root seed of a campaign's draws", lo=0, hi=2**63 - 1, kind="int"),
    Field("batch_size", 250, description="flights per batch (results never depend on it)", lo=1, hi=100_000),
)
"""A campaign's size (tf_core.campaign.spec; the sim node's ``campaign_flight`` index is below
``flights``)."""

# --- the aircraft and its atmosphere (config/aircraft.yaml; Sec. IV, Eqs. 22-23, 41-44) ---------------
AIRCRAFT = group(
    Field("weight_lbf", 34_000.0, "lbf", "weight W, {unit} (paper: 34,000 lb)", lo=0.0, lo_open=True, hi=1e7),
    Field(
        "reference_area_ft2",
        530.0,
        "ft^2",
        "wing reference area S, {unit} (substitute: the paper gives none)",
        lo=0.0,
        lo_open=True,
        hi=1e5,
    ),
    Field(
        "alpha_min_deg",
        -10.0,
        "deg",
        "lower angle-of-attack bound, {unit} (Eq. 43)",
        lo=-90.0,
        hi=90.0,
        lo_open=True,
        hi_open=True,
    ),
    Field(
        "alpha_max_deg",
        20.0,
        "deg",
        "upper angle-of-attack bound, {unit} (Eq. 43)",
        lo=-90.0,
        hi=90.0,
        lo_open=True,
        hi_open=True,
    ),
    Field("eta_min", 0.0, description="lower throttle bound (Eq. 44)", lo=0.0, hi=1.0),
    Field("eta_max", 1.0, description="upper throttle bound (Eq. 44)", lo=0.0, hi=1.0),
)
"""The aircraft's scalars (``config/aircraft.yaml``, :class:`tf_core.aircraft.Aircraft`, whose alpha
bounds are these in rad); its model-error factors are :data:`PLANT_ERROR` (``aerodynamics.*``)."""

ATMOSPHERE = group(
    Field(
        "sea_level_density_slug_ft3",
        0.0023769,
        "slug/ft^3",
        "sea-level density rho0, {unit} (standard sea level)",
        lo=0.0,
        lo_open=True,
        hi=1.0,
    ),
    Field(
        "scale_height_ft",
        23_800.0,
        "ft",
        "density scale height H, {unit} (paper: 23,800 ft)",
        lo=0.0,
        lo_open=True,
        hi=1e6,
    ),
)
"""The exponential atmosphere (``config/aircraft.yaml``'s ``atmosphere``,
:class:`tf_core.atmosphere.ExponentialAtmosphere`, whose ``rho0_slug_ft3`` is the density here)."""

# --- the reference problem (config/reference.yaml; Eqs. 24-27, 45-46) --------------------------------
_BOUNDARY_ALTITUDE = dict(unit="ft", lo=-2000.0, hi=1e5)
_BOUNDARY_GAMMA = dict(unit="deg", lo=-90.0, hi=90.0, lo_open=True, hi_open=True)
_BOUNDARY_SPEED = dict(unit="ft/s", lo=0.0, lo_open=True, hi=1e4)

REFERENCE = group(
    Field(
        "initial_altitude_ft",
        None,
        description="y(0), {unit}; left out: F(0) of the terrain",
        **_BOUNDARY_ALTITUDE,
    ),
    Field(
        "final_altitude_ft",
        None,
        description="y(x_f), {unit}; left out: F(x_f) of the terrain",
        **_BOUNDARY_ALTITUDE,
    ),
    Field(
        "initial_gamma_deg",
        None,
        description="gamma(0), {unit}; left out: atan F'(0)",
        **_BOUNDARY_GAMMA,
    ),
    Field(
        "final_gamma_deg",
        None,
        description="gamma(x_f), {unit}; left out: atan F'(x_f)",
        **_BOUNDARY_GAMMA,
    ),
    Field("initial_speed_fps", 557.5, description="v(0), {unit} (paper: M 0.5)", **_BOUNDARY_SPEED),
    Field("final_speed_fps", 1114.9, description="v(x_f), {unit} (paper: M 1.0)", **_BOUNDARY_SPEED),
    Field("eta_low", 0.3, description="lower throttle of the reference's band (Eqs. 45-46)", lo=0.0, hi=1.0),
    Field("eta_high", 0.7, description="upper throttle of the reference's band (Eqs. 45-46)", lo=0.0, hi=1.0),
    Field(
        "phi",
        0.5,
        description="weight of flight time in Eq. 27",
        lo=0.0,
        hi=1.0,
        lo_open=True,
        hi_open=True,
    ),
    dataclasses.replace(
        SIMULATION["step"], description="largest RK4 step of the reference in dimensionless X (paper: 1e-4)"
    ),
    Field(
        "boundary_tolerance_ft",
        1e-6,
        "ft",
        "allowed mismatch of an explicit boundary altitude and F at that end, {unit}",
        lo=0.0,
        lo_open=True,
        hi=1e3,
    ),
)
"""The reference problem (:class:`tf_core.reference.ReferenceProblem`; ``config/reference.yaml`` keys
``initial.altitude_ft`` ... ``final.speed_fps``, ``throttle_band.eta_low/eta_high``, ``phi``,
``step``). ``step`` is the paper mode's step (:data:`SIMULATION`): one range for the reference, the
paper-mode loop and Theorem 2's simulation."""

# --- terrain (config/terrain.yaml, tf-terrain; tf_core.terrain) -------------------------------------
_CURVATURE = dict(unit="1/ft", lo=0.0, lo_open=True, hi=1e-2)

TERRAIN = group(
    Field("x_final_ft", 65_000.0, "ft", "end of the profile x_f, {unit}", lo=0.0, lo_open=True, hi=1e7),
    Field("clearance_ft", 200.0, "ft", "set clearance included in F, {unit}", lo=0.0, hi=1e5),
    Field(
        "rise_ft", 440.0, "ft", "analytic terrain's smoothstep rise over [0, x_f], {unit}", lo=-1e5, hi=1e5
    ),
    Field("height_ft", None, "ft", "height of an analytic bump, {unit}", lo=-1e5, hi=1e5),
    Field(
        "max_slope_deg",
        8.0,
        "deg",
        "slope limit |atan F'|, {unit}",
        lo=0.0,
        hi=45.0,
        lo_open=True,
        hi_open=True,
    ),
    Field("max_curvature_per_ft", None, description="sampled terrain's |F''| limit, {unit}", **_CURVATURE),
    Field("envelope_iterations", 10, description="sampled terrain's upper-envelope passes", lo=0, hi=100),
    Field(
        "knot_spacing_ft",
        50.0,
        "ft",
        "B-spline knot spacing of the lowest safe profile, {unit}",
        lo=1.0,
        hi=1000.0,
    ),
    Field("pull_up_per_ft", None, description="largest F'' (pull-up), {unit}", **_CURVATURE),
    Field("push_over_per_ft", None, description="largest -F'' (push-over), {unit}", **_CURVATURE),
    Field(
        "rate_per_ft2",
        None,
        "1/ft^2",
        "limit on |F'''|, {unit} (optional)",
        lo=0.0,
        lo_open=True,
        hi=1e-3,
    ),
    Field(
        "speed_fps",
        SPEED_OF_SOUND_FTPS,
        "ft/s",
        "flight speed the load factors are turned into curvature at, {unit}",
        lo=0.0,
        lo_open=True,
        hi=1e4,
    ),
    Field("pull_up_g", 3.0, "g", "pull-up normal load factor limit, {unit}", lo=1.0, lo_open=True, hi=15.0),
    Field(
        "push_over_g", 0.0, "g", "push-over normal load factor limit, {unit}", lo=-10.0, hi=1.0, hi_open=True
    ),
    Field(
        "rate_g_per_s",
        2.0,
        "g/s",
        "load-factor rate limit, {unit}: keeps the curvature from chattering between its limits",
        lo=0.0,
        lo_open=True,
        hi=100.0,
    ),
)
"""Terrain profiles (``config/terrain.yaml``: ``x_final_ft``, ``clearance_ft``, ``analytic.*``,
``sampled.*``, ``profile.*`` with ``profile.curvature.*`` or ``profile.load_factors.*``; the
dataclasses :class:`tf_core.terrain.AnalyticTerrain`, :class:`~tf_core.terrain.SampledTerrain`,
:class:`~tf_core.terrain.ProfileLimits`; ``tf-terrain``'s options and defaults). A None default is
required where it is read (the file's ``max_slope_deg`` too: the default 8 deg is tf-terrain's)."""

TURBULENCE = group(
    Field("sigma_fps", 0.0, "ft/s", "vertical gust RMS (Dryden), {unit}", lo=0.0, hi=100.0),
    Field("length_ft", 1750.0, "ft", "Dryden scale length, {unit}", lo=0.0, lo_open=True, hi=1e5),
)
"""A campaign's Dryden vertical turbulence (not in the paper; :mod:`tf_core.campaign.wind`)."""

SENSORS = group(
    Field("altitude_bias_ft", 0.0, "ft", "altitude bias, {unit}", lo=-1000.0, hi=1000.0),
    Field("altitude_noise_ft", 0.0, "ft", "altitude noise (1 sigma per sample), {unit}", lo=0.0, hi=1000.0),
    Field("speed_bias_fps", 0.0, "ft/s", "speed bias, {unit}", lo=-500.0, hi=500.0),
    Field("speed_noise_fps", 0.0, "ft/s", "speed noise, {unit}", lo=0.0, hi=500.0),
    Field("gamma_bias_deg", 0.0, "deg", "flight-path angle bias, {unit}", lo=-10.0, hi=10.0),
    Field("gamma_noise_deg", 0.0, "deg", "flight-path angle noise, {unit}", lo=0.0, hi=10.0),
)
"""Errors on the state the controller sees, in a campaign (:class:`tf_core.stepper.SensorErrors`)."""

ACTUATORS = group(
    Field(
        "alpha_frequency_rad_s",
        0.0,
        "rad/s",
        "alpha inner-loop natural frequency, {unit} (0: off)",
        lo=0.0,
        hi=1000.0,
    ),
    Field("alpha_damping", 0.7, description="alpha inner-loop damping ratio", lo=0.0, lo_open=True, hi=10.0),
    Field("engine_lag_s", 0.0, "s", "engine thrust time constant, {unit} (0: off)", lo=0.0, hi=100.0),
    Field(
        "alpha_rate_limit_deg_s",
        0.0,
        "deg/s",
        "alpha command rate limit, {unit} (0: off)",
        lo=0.0,
        hi=1000.0,
    ),
    Field(
        "throttle_rate_limit_per_s",
        0.0,
        "1/s",
        "throttle command rate limit, {unit} (0: off)",
        lo=0.0,
        hi=100.0,
    ),
)
"""The dynamics the point-mass model leaves out, as a campaign draws them (the paper's open question of
a stability augmentation system; :class:`tf_core.stepper.Actuators`)."""
