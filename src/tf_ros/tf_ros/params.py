"""Declared parameters: one :class:`ParamSpec` each, descriptors with ranges, refusal with reasons.

A node lists its parameters as specs (name, default, unit, range or choices, read-only), and
:func:`declare` declares them all with a ``ParameterDescriptor`` (description with the unit, a
``FloatingPointRange``/``IntegerRange``, ``read_only``), after registering an on-set callback that
checks what a descriptor cannot say (open interval ends, string choices, non-finite numbers). rclpy
runs that callback for the declared values too, so a bad value from ``--params-file`` or ``-p`` at start
and a bad ``set_parameters`` later are refused by the same check. At start the refusal becomes a
:class:`ParameterError` naming the parameter and its allowed range; the node's ``main`` prints it and
exits non-zero.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from tf_core.parameters import Field, in_range, range_text

_FIELD = object()
"""Default of :meth:`ParamSpec.from_field`'s ``value``: the field's own default."""


class ParameterError(ValueError):
    """A parameter value was refused at start (the message names the parameter and the allowed values)."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a node.

    Parameters
    ----------
    name : str
    default : float, int, str or bool
        Default value; its Python type fixes the parameter type (a float default makes a double).
    description : str
        What it is, with its unit.
    lo, hi : float, optional
        Allowed range of a number (closed unless ``lo_open``/``hi_open``).
    choices : tuple of str
        Allowed values of a string.
    read_only : bool
        True where changing the value mid-flight makes no sense.
    integer_as_text : bool
        A string parameter that also takes an integer, kept as its decimal text: ``-p name:=1``
        reaches the node as the integer 1 (the command line's values are YAML), e.g. one CPU of a
        CPU list.
    """

    name: str
    default: float | int | str | bool
    description: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    read_only: bool = False
    integer_as_text: bool = False

    @classmethod
    def from_field(
        cls,
        field: Field,
        *,
        name: str | None = None,
        value=_FIELD,
        description: str | None = None,
        prefix: str = "",
        context: str = "",
        read_only: bool = False,
    ) -> ParamSpec:
        """The node parameter of a core field (:mod:`tf_core.parameters`), in SI (REP 103).

        The unit conversion is :meth:`tf_core.parameters.Field.si`'s, for the name suffix, the range
        and the default alike, so a node's range is the core's range converted and never a second copy.

        Parameters
        ----------
        field : Field
            The core's declaration (core units: ft, ft/s, deg, ...).
        name : str, optional
            Node parameter name (default: the field's SI name, e.g. ``altitude_ft`` -> ``altitude_m``,
            after ``prefix``).
        value : optional
            Default in the field's (core) unit, e.g. a scenario's value; default: the field's default.
        description : str, optional
            Node-specific wording (``{unit}``: the SI unit); default: the field's description.
        prefix : str
            Put before the SI name when ``name`` is not given, e.g. ``dispersion_``.
        context : str
            Put before the description, e.g. ``nmpc: ``.
        """
        si = field.si()
        default = si.default if value is _FIELD else field.to_si(value)
        if si.kind == "float":
            default = float(default)
        text = (description if description is not None else field.description).format(unit=si.unit)
        return cls(
            name if name is not None else prefix + si.name,
            default,
            context + text,
            lo=si.lo,
            hi=si.hi,
            lo_open=si.lo_open,
            hi_open=si.hi_open,
            choices=si.choices,
            read_only=read_only,
        )

    def allowed(self) -> str:
        """Human-readable allowed values, e.g. ``(0, 1000]`` or ``one of lockstep, realtime``."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.integer_as_text:
            return "a str or an integer"
        if self.lo is None and self.hi is None:
            return (
                "any finite value" if isinstance(self.default, float) else f"a {type(self.default).__name__}"
            )
        return range_text(self.lo, self.hi, self.lo_open, self.hi_open)

    def check(self, value) -> str | None:
        """Reason the value is refused, or None if it is allowed."""
        if self.integer_as_text:
            if isinstance(value, str) or (isinstance(value, int) and not isinstance(value, bool)):
                return None
            return self._reason(value)
        if self.choices:
            return None if value in self.choices else self._reason(value)
        if isinstance(self.default, bool) or isinstance(self.default, str):
            return None
        if isinstance(value, float) and not math.isfinite(value):
            return self._reason(value)
        if not in_range(value, self.lo, self.hi, self.lo_open, self.hi_open):
            return self._reason(value)
        return None

    def _reason(self, value) -> str:
        return f"parameter {self.name} = {value!r}: allowed {self.allowed()} ({self.description})"

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        # rclpy checks a value's type against the default's unless the type is dynamic: the check of
        # the type is then check()'s.
        d.dynamic_typing = self.integer_as_text
        if self.choices:
            d.additional_constraints = "one of: " + ", ".join(self.choices)
        elif isinstance(self.default, bool | str):
            pass
        elif isinstance(self.default, int):
            d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=0)]
        elif isinstance(self.default, float) and self.lo is not None and self.hi is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi))]
            if self.lo_open or self.hi_open:
                d.additional_constraints = f"allowed {self.allowed()}"
        return d


def declare(
    node: Node,
    specs: Iterable[ParamSpec],
    on_change: Callable[[Mapping[str, object]], str | None] | None = None,
) -> dict[str, object]:
    """Declare every spec on ``node`` and return the effective values (overrides applied).

    Parameters
    ----------
    node : Node
    specs : iterable of ParamSpec
    on_change : callable, optional
        Called after the checks pass, for a change made once the node runs, with the new values; it
        may refuse them by returning a reason (e.g. weights that the controller core rejects), or apply
        them and return None.

    Raises
    ------
    ParameterError
        A declared value (default or override) is out of range or of the wrong type.
    """
    specs = list(specs)
    by_name = {s.name: s for s in specs}
    started = False

    def on_set(params: list[Parameter]) -> SetParametersResult:
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            reason = spec.check(p.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        if started and on_change is not None:
            reason = on_change({p.name: p.value for p in params if p.name in by_name})
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    values: dict[str, object] = {}
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
            values[spec.name] = str(value) if spec.integer_as_text else value
        except InvalidParameterTypeException as exc:
            raise ParameterError(
                f"parameter {spec.name}: expected a {type(spec.default).__name__} "
                f"(e.g. {spec.default!r}), allowed {spec.allowed()}: {exc}"
            ) from None
        except InvalidParameterValueException as exc:
            # The exception text carries the refused value and rclpy's or our reason.
            raise ParameterError(
                f"parameter {spec.name}: allowed {spec.allowed()} ({spec.description}); {exc}"
            ) from None
    started = True
    return values
