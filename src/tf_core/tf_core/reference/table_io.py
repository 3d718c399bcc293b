"""The reference table's file format ``tf-reference-table/1``: CSV with a one-line JSON header."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS
from .table import TABLE_COLUMNS, TABLE_FORMAT, ReferenceTable


def save_table(table: ReferenceTable, path: str | Path) -> Path:
    """Write the table as CSV with a one-line JSON header.

    Format ``tf-reference-table/1``: line 1 is ``# `` followed by a JSON object (``format``,
    ``columns``, ``units`` and the generation summary); line 2 is the comma-separated column names
    of :data:`TABLE_COLUMNS`; each further line is one row, every value written with ``repr``
    (shortest round-trip float), so a load reproduces the table bit for bit.
    """
    path = Path(path)
    header = {
        "format": TABLE_FORMAT,
        "columns": list(TABLE_COLUMNS),
        "units": {
            "X": "g x / v_s^2 (Eq. 20)",
            "t_s": "s",
            "h": "g y / v_s^2",
            "V": "v / v_s (Mach)",
            "gamma": "rad",
            "eta": "1",
            "alpha": "rad",
            "dV_dX": "dV/dX",
            "dgamma_dX": "rad per unit X",
        },
        "rows": int(len(table.X)),
        "length_scale_ft": LENGTH_SCALE_FT,
        "speed_of_sound_fps": SPEED_OF_SOUND_FTPS,
        **table.metadata,
    }
    data = np.column_stack(
        [table.X, table.t_s, table.h, table.V, table.gamma, table.eta, table.alpha, table.dV, table.dgamma]
    )
    lines = ["# " + json.dumps(header, sort_keys=True), ",".join(TABLE_COLUMNS)]
    lines.extend(",".join(repr(v) for v in row) for row in data.tolist())
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def load_table(path: str | Path, cls=ReferenceTable) -> ReferenceTable:
    """Read a table written by :func:`save_table` (as ``cls``, a ReferenceTable); malformed files raise
    :class:`InputError` with the line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot read reference table ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not a text file (byte {exc.start} is not UTF-8)") from None
    lines = text.splitlines()
    if not lines or not lines[0].startswith("# "):
        raise InputError(f"{path}: line 1: expected '# ' and a JSON header of format {TABLE_FORMAT}")
    try:
        header = json.loads(lines[0][2:])
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: line 1: header is not valid JSON ({exc.msg})") from exc
    if header.get("format") != TABLE_FORMAT:
        raise InputError(f"{path}: line 1: format {header.get('format')!r}, expected {TABLE_FORMAT!r}")
    if len(lines) < 2 or lines[1].split(",") != list(TABLE_COLUMNS):
        raise InputError(f"{path}: line 2: columns must be {','.join(TABLE_COLUMNS)}")
    rows = []
    for number, line in enumerate(lines[2:], start=3):
        parts = line.split(",")
        if len(parts) != len(TABLE_COLUMNS):
            raise InputError(f"{path}: line {number}: {len(parts)} values, expected {len(TABLE_COLUMNS)}")
        try:
            rows.append([float(p) for p in parts])
        except ValueError as exc:
            raise InputError(f"{path}: line {number}: {exc}") from exc
    expected = header.get("rows")
    if not isinstance(expected, int) or len(rows) != expected:
        raise InputError(
            f"{path}: line {len(lines) + 1}: {len(rows)} rows, but the header says {expected!r} "
            "(truncated or edited file)"
        )
    data = np.array(rows, dtype=float).reshape(-1, len(TABLE_COLUMNS)).T
    metadata = {k: v for k, v in header.items() if k not in ("format", "columns", "units", "rows")}
    try:
        return cls(*data, metadata=metadata)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from exc
