"""README.md's node-parameter table against the nodes' declared parameter specs.

The table (``| node | parameter | default | range | notes |``) prints every node parameter's default
and range, some converted to SI by hand; the specs (``tf_*_node.parameters``, :mod:`tf_ros.realtime`,
the SI fields of :mod:`tf_core.parameters`) are the one source. Every parameter the table names must
exist on every node its row names, and where a row's range column states numbers each stated default
and interval must equal the spec's, within the printed precision, with the same open/closed ends.
"""

from __future__ import annotations

import decimal
import pathlib
import re

import pytest

from tf_controller_node import parameters as controller_parameters
from tf_reference_node import parameters as reference_parameters
from tf_sim_node import parameters as sim_parameters

README = pathlib.Path(__file__).resolve().parents[2] / "README.md"
HEADER = "| node | parameter | default | range | notes |"
DEFAULT_SCENARIO = sim_parameters.SCENARIO.default
NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?|[-+]?inf"
INTERVAL = re.compile(rf"([\[(])\s*({NUMBER})\s*,\s*({NUMBER})\s*([\])])")
PLUS_MINUS = re.compile(rf"^±\s*({NUMBER})")
NODE_SETS = {
    "all": ("sim", "controller", "reference"),
    "all but reference": ("sim", "controller"),
}


def node_specs() -> dict[str, dict]:
    """Each node's declared specs by name (defaults of the default scenario)."""
    sim = [sim_parameters.SCENARIO, *sim_parameters.specs(DEFAULT_SCENARIO)]
    controller = [controller_parameters.SCENARIO, *controller_parameters.specs(DEFAULT_SCENARIO)]
    return {
        "sim": {s.name: s for s in sim},
        "controller": {s.name: s for s in controller},
        "reference": {s.name: s for s in reference_parameters.specs()},
    }


def cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def table_rows(text: str) -> list[tuple[int, list[str]]]:
    """(line number, cells) of each row of the node-parameter table."""
    lines = text.splitlines()
    starts = [i for i, line in enumerate(lines) if line.strip() == HEADER]
    assert len(starts) == 1, f"README.md must hold one node-parameter table ({HEADER!r})"
    rows = []
    for i in range(starts[0] + 2, len(lines)):
        if not lines[i].startswith("|"):
            break
        rows.append((i + 1, cells(lines[i])))
    assert rows, "the node-parameter table has no rows"
    return rows


def split_top(text: str) -> list[str]:
    """Parts of a cell at top-level ``;`` (else ``,``), outside brackets, parentheses and backticks."""
    for sep in (";", ","):
        parts, depth, code, cur = [], 0, False, ""
        for ch in text:
            if ch == "`":
                code = not code
            elif not code and ch in "[(":
                depth += 1
            elif not code and ch in "])":
                depth -= 1
            if ch == sep and depth == 0 and not code:
                parts.append(cur.strip())
                cur = ""
            else:
                cur += ch
        parts.append(cur.strip())
        if len(parts) > 1:
            return parts
    return [text.strip()]


def per_parameter(text: str, names: list[str], what: str, where: str) -> list[str]:
    parts = split_top(text)
    if len(parts) == 1:
        return parts * len(names)
    assert len(parts) == len(names), f"{where}: {len(parts)} {what} entries for {len(names)} parameters"
    return parts


def number(text: str) -> tuple[float | None, float]:
    """The printed number (None for an infinite end) and half a unit of its last printed digit."""
    if text.lstrip("+-") == "inf":
        return None, 0.0
    d = decimal.Decimal(text)
    return float(d), 0.5 * 10.0 ** d.as_tuple().exponent


def same(printed: str, actual, what: str) -> None:
    value, tol = number(printed)
    if value is None or actual is None:
        assert value is None and actual is None, f"{what}: README {printed}, spec {actual}"
        return
    assert abs(actual - value) <= tol * (1 + 1e-9), f"{what}: README {printed}, spec {actual!r}"


def interval(part: str):
    """(lo, hi, lo_open, hi_open) as printed, or None where the part states no numbers."""
    m = INTERVAL.search(part)
    if m:
        return m.group(2), m.group(3), m.group(1) == "(", m.group(4) == ")"
    m = PLUS_MINUS.search(part)
    if m:
        return "-" + m.group(1).lstrip("+"), m.group(1), False, False
    return None


def check_default(part: str, spec, where: str) -> None:
    m = re.fullmatch(r"\*scenario\*(?:\s*\((.*)\))?", part)
    if m:  # the default scenario's value, where printed
        if m.group(1) is None:
            return
        part = m.group(1).strip()
    if isinstance(spec.default, bool):
        assert part in ("true", "false"), f"{where}: default {part!r} is not a bool"
        assert (part == "true") == spec.default, f"{where}: README {part}, spec {spec.default}"
    elif isinstance(spec.default, str):
        assert part.strip('"') == spec.default, f"{where}: README {part}, spec {spec.default!r}"
    else:
        assert re.fullmatch(NUMBER, part), f"{where}: default {part!r} is not a number"
        same(part, spec.default, f"{where} default")


def check_rows(text: str) -> int:
    """Check the table in ``text``; the number of (parameter, node) ranges compared."""
    specs = node_specs()
    compared = 0
    for line_no, row in table_rows(text):
        assert len(row) == 5, f"README.md:{line_no}: {len(row)} columns"
        nodes_cell, params_cell, default_cell, range_cell, _ = row
        nodes = NODE_SETS.get(nodes_cell) or tuple(n.strip() for n in nodes_cell.split(","))
        names = re.findall(r"`([^`]+)`", params_cell)
        assert names, f"README.md:{line_no}: no parameter named"
        for node in nodes:
            assert node in specs, f"README.md:{line_no}: unknown node {node!r}"
            for name in names:
                if name.endswith("*"):
                    found = [n for n in specs[node] if n.startswith(name[:-1])]
                    assert found, f"README.md:{line_no}: {node} has no parameter {name}"
                else:
                    assert name in specs[node], f"README.md:{line_no}: {node} has no parameter {name}"
        if interval(range_cell) is None and not any(interval(p) for p in split_top(range_cell)):
            continue  # the range column states no numbers (choices, paths, a link)
        ranges = per_parameter(range_cell, names, "range", f"README.md:{line_no}")
        defaults = per_parameter(default_cell, names, "default", f"README.md:{line_no}")
        for name, part, default in zip(names, ranges, defaults, strict=True):
            for node in nodes:
                spec = specs[node][name]
                where = f"README.md:{line_no} {node} {name}"
                check_default(default, spec, where)
                stated = interval(part)
                if stated is None:
                    continue
                lo, hi, lo_open, hi_open = stated
                same(lo, spec.lo, f"{where} lower end")
                same(hi, spec.hi, f"{where} upper end")
                assert (lo_open, hi_open) == (spec.lo_open, spec.hi_open), (
                    f"{where}: README ends {'(' if lo_open else '['}{')' if hi_open else ']'}, "
                    f"spec {spec.allowed()}"
                )
                compared += 1
    return compared


def test_readme_table_matches_the_specs():
    compared = check_rows(README.read_text(encoding="utf-8"))
    assert compared >= 30  # the table's numeric ranges were all found (not a silently empty parse)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("| (0, 10000] Hz |", "| (0, 1000] Hz |", "rate_hz upper end"),
        ("| (0, 10000] Hz |", "| [0, 10000] Hz |", "rate_hz: README ends"),
        ("(0, 3.048e6] m", "(0, 3.2e6] m", "wind_wavelength_m upper end"),
        ("| 0.1 | [0, 3600] s |", "| 0.2 | [0, 3600] s |", "clock_period_s default"),
        (
            "| sim | `stale_command_timeout_s`",
            "| sim | `stale_timeout_s`",
            "sim has no parameter stale_timeout_s",
        ),
        ("| 10, 0.01, sqp, 50 |", "| 10, 0.01, 50 |", "3 default entries for 4 parameters"),
    ],
)
def test_a_wrong_row_fails(old, new, message):
    text = README.read_text(encoding="utf-8")
    assert text.count(old) == 1, old
    with pytest.raises(AssertionError, match=re.escape(message)):
        check_rows(text.replace(old, new))
