"""The CSV file of a sampled elevation profile (downrange, elevation; feet or metres)."""

from __future__ import annotations

import csv
import math
import pathlib

import numpy as np
import numpy.typing as npt

from .. import units
from ..errors import ConfigError
from .ground import MIN_SAMPLES

CSV_HEADER: tuple[str, str] = ("downrange_ft", "elevation_ft")
"""Header row of a sampled elevation profile in feet."""

CSV_HEADER_M: tuple[str, str] = ("downrange_m", "elevation_m")
"""Header row of a sampled elevation profile in metres (read into feet)."""


def read_profile_csv(path: str | pathlib.Path) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Read a sampled elevation profile.

    Format: UTF-8 text; lines whose first non-blank character is ``#`` and blank lines are comments;
    the first other line is the header ``downrange_ft,elevation_ft`` (or ``downrange_m,elevation_m``,
    converted to feet); then one sample per line, two finite numbers, downrange strictly increasing,
    at least :data:`MIN_SAMPLES` samples.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.

    Returns
    -------
    downrange_ft, elevation_ft : ndarray, shape (n,)

    Raises
    ------
    ConfigError
        Naming the file, the line (1-based) and column, and what is allowed.
    """
    source = str(path)
    try:
        text = pathlib.Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(source, "<file>", f"cannot read the profile: {exc.strerror}") from exc
    header_seen = False
    header = CSV_HEADER
    xs: list[float] = []
    zs: list[float] = []
    last_line = 0
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        last_line = lineno
        cells = [c.strip() for c in row]
        if not cells or all(c == "" for c in cells) or cells[0].startswith("#"):
            continue
        if not header_seen:
            if tuple(cells) not in (CSV_HEADER, CSV_HEADER_M):
                raise ConfigError(
                    source,
                    f"line {lineno}",
                    f"header is {','.join(cells)!r}; expected {','.join(CSV_HEADER)!r} "
                    f"or {','.join(CSV_HEADER_M)!r}",
                )
            header = tuple(cells)
            header_seen = True
            continue
        if len(cells) != 2:
            raise ConfigError(source, f"line {lineno}", f"expected 2 columns {header}, got {len(cells)}")
        values = []
        for column, cell in zip(header, cells, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise ConfigError(source, f"line {lineno}, {column}", f"{cell!r} is not a number") from None
            if not math.isfinite(value):
                raise ConfigError(
                    source, f"line {lineno}, {column}", f"{cell} is not finite (allowed range (-inf, inf))"
                )
            values.append(value)
        if xs and not values[0] > xs[-1]:
            raise ConfigError(
                source,
                f"line {lineno}, {header[0]}",
                f"{values[0]:g} must be > {xs[-1]:g}, the previous downrange (strictly increasing)",
            )
        xs.append(values[0])
        zs.append(values[1])
    if not header_seen:
        raise ConfigError(source, f"line {last_line}", f"no header {','.join(CSV_HEADER)!r} found")
    if len(xs) < MIN_SAMPLES:
        raise ConfigError(
            source, f"line {last_line}", f"{len(xs)} samples; at least {MIN_SAMPLES} are required"
        )
    if header == CSV_HEADER_M:
        return units.m_to_ft(np.array(xs)), units.m_to_ft(np.array(zs))
    return np.array(xs), np.array(zs)
