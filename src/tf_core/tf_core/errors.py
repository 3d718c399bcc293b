"""Errors of the core library.

Every error that comes from bad input subclasses ``ValueError`` and says what was wrong, where,
and what is allowed.
"""

from __future__ import annotations


class TfCoreError(Exception):
    """Base class of the core library's own errors."""


class ConfigError(TfCoreError, ValueError):
    """A configuration or scenario file is malformed.

    Parameters
    ----------
    source : str
        File (or other source) the value came from.
    field : str
        Dotted path of the offending key, e.g. ``"thrust.mach"``.
    message : str
        What is wrong, including the allowed range.
    """

    def __init__(self, source: str, field: str, message: str) -> None:
        self.source = source
        self.field = field
        self.message = message
        super().__init__(f"{source}: {field}: {message}")


class InputError(TfCoreError, ValueError):
    """A value passed to a core function is outside its allowed range (names field and range)."""


class TrajectoryError(TfCoreError):
    """The reference trajectory could not be generated (e.g. no switching point meets M(x_f))."""
