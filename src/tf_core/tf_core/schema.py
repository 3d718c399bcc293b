"""Validation primitives for configuration mappings (YAML files, ROS parameter dicts).

Every loader in the core reads its mapping through a :class:`Section`, so that every error names the
source file, the dotted field path and the allowed range, and unknown keys are never silently ignored.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from .errors import ConfigError
from .parameters import in_range, range_text


class Section:
    """A validated view of one mapping in a configuration source.

    Parameters
    ----------
    data : Mapping
        The mapping to read (e.g. a parsed YAML document or one of its sub-mappings).
    source : str
        Name of the file or other source, used in error messages.
    path : str, optional
        Dotted path of this section inside the source ("" for the document root).

    Notes
    -----
    Call :meth:`finish` after reading every field: it rejects keys that were never read, so that a
    misspelt key is an error rather than a silently ignored value.
    """

    def __init__(self, data: Any, source: str, path: str = "") -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(source, path or "<root>", f"expected a mapping, got {type(data).__name__}")
        self.data = data
        self.source = source
        self.path = path
        self._read: set[str] = set()

    def field(self, key: str) -> str:
        """Dotted path of ``key`` in this section."""
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, message: str) -> ConfigError:
        """A :class:`ConfigError` for ``key`` of this section."""
        return ConfigError(self.source, self.field(key), message)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = ..., expected: str = "") -> Any:
        """The unvalidated value of ``key``; missing keys are an error unless ``default`` is given.

        ``expected`` describes the allowed values for the error message of a missing key.
        """
        self._read.add(key)
        if key not in self.data:
            if default is ...:
                raise self.error(key, "missing required key" + (f" ({expected})" if expected else ""))
            return default
        return self.data[key]

    def section(self, key: str, default: Any = ...) -> Section:
        value = self.raw(key, default, "a mapping")
        return Section(value, self.source, self.field(key))

    def number(
        self,
        key: str,
        default: Any = ...,
        *,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
    ) -> float:
        """A finite real number in ``[lo, hi]`` (open ends where ``lo_open``/``hi_open``)."""
        value = self.raw(key, default, f"a number in {_range_text(lo, hi, lo_open, hi_open)}")
        return check_number(
            value, self.source, self.field(key), lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open
        )

    def integer(self, key: str, default: Any = ..., *, lo: int | None = None, hi: int | None = None) -> int:
        value = self.raw(key, default, f"an integer in {_range_text(lo, hi, False, False)}")
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {value!r}")
        if not in_range(value, lo, hi):
            raise self.error(key, f"{value} is outside the allowed range {_range_text(lo, hi, False, False)}")
        return value

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.raw(key, default, "true or false")
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {value!r}")
        return value

    def string(self, key: str, default: Any = ..., *, choices: Iterable[str] | None = None) -> str:
        allowed = None if choices is None else tuple(choices)
        value = self.raw(key, default, "one of " + ", ".join(map(repr, allowed)) if allowed else "a string")
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {value!r}")
        if allowed is not None:
            if value not in allowed:
                raise self.error(key, f"{value!r} is not one of {', '.join(repr(c) for c in allowed)}")
        return value

    def numbers(
        self,
        key: str,
        default: Any = ...,
        *,
        min_len: int = 1,
        increasing: bool = False,
        lo: float | None = None,
        hi: float | None = None,
    ) -> tuple[float, ...]:
        """A list of finite numbers; ``increasing`` requires strictly increasing values."""
        value = self.raw(key, default, f"a list of at least {min_len} numbers")
        field = self.field(key)
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ConfigError(self.source, field, f"expected a list of numbers, got {value!r}")
        if len(value) < min_len:
            raise ConfigError(self.source, field, f"expected at least {min_len} values, got {len(value)}")
        out = tuple(check_number(v, self.source, f"{field}[{i}]", lo=lo, hi=hi) for i, v in enumerate(value))
        if increasing:
            for i in range(1, len(out)):
                if not out[i] > out[i - 1]:
                    raise ConfigError(
                        self.source,
                        f"{field}[{i}]",
                        f"values must be strictly increasing, but {out[i]} follows {out[i - 1]}",
                    )
        return out

    def finish(self) -> None:
        """Reject keys that were present but never read."""
        unknown = sorted(str(k) for k in self.data if k not in self._read)
        if unknown:
            raise ConfigError(
                self.source,
                self.field(unknown[0]),
                f"unknown key (allowed keys here: {', '.join(sorted(self._read)) or 'none'})",
            )


_range_text = range_text  # one interval notation for files, dataclasses, nodes and CLIs


def check_number(
    value: Any,
    source: str,
    field: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Validate one finite number against ``[lo, hi]`` and return it as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(source, field, f"expected a number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:
        raise ConfigError(
            source,
            field,
            f"integer of {value.bit_length()} bits is too large (allowed range "
            f"{_range_text(lo, hi, lo_open, hi_open)})",
        ) from None
    allowed = _range_text(lo, hi, lo_open, hi_open)
    if not math.isfinite(value):
        raise ConfigError(source, field, f"{value} is not finite (allowed range {allowed})")
    if not in_range(value, lo, hi, lo_open, hi_open):
        raise ConfigError(source, field, f"{value:g} is outside the allowed range {allowed}")
    return value
