"""Argument checks of the terrain constructors, with errors that name the field and the allowed range.

The ranges are those declared once in :data:`tf_core.parameters.TERRAIN`. A :class:`_FieldError` keeps the
field apart from the message, so the configuration loaders (:mod:`tf_core.config`) and ``tf-terrain``
re-raise it as a :class:`~tf_core.errors.ConfigError` naming the file and the dotted field.
"""

from __future__ import annotations

import math

from ..errors import InputError
from ..parameters import TERRAIN


class _FieldError(InputError):
    """An :class:`InputError` that remembers the field, so loaders can re-raise it as ConfigError."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


def _range_error(key: str, value, shown: str, name: str = "") -> _FieldError | None:
    """The error for ``value`` outside ``TERRAIN[key]``'s range (named ``name``, else ``key``), else None."""
    f = TERRAIN[key]
    if f.problem(value) is None:
        return None
    unit = "" if f.unit == "1" else f" {f.unit}"
    return _FieldError(name or key, f"{shown} is outside the allowed range {f.range()}{unit}")


def _require_finite(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _FieldError(name, f"{value!r} is not a finite number")
