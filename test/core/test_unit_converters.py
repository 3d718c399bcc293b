"""ft <-> m and ft/s <-> m/s only through tf_core.units (or a parameter's Field.to_si / from_si).

The converters keep the arithmetic that was written inline before (``x * FT_TO_M`` to SI, ``x / FT_TO_M``
back), so every value converted through them has the same bits; and no module outside ``units.py``
and ``parameters.py`` multiplies or divides by FT_TO_M itself.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from tf_core import units
from tf_core.parameters import DISPERSION, NMPC, WIND
from tf_core.units import FT_TO_M, fps_to_mps, ft_to_m, m_to_ft, mps_to_fps

SRC = Path(__file__).resolve().parents[2] / "src"
RNG = np.random.default_rng(20261216)
VALUES = np.concatenate([[0.0, 1.0, -1.0, 3.0, 1e5, -1e4, 1e-300, 5e-324], RNG.uniform(-1e5, 1e5, 2000)])


def test_the_exact_foot():
    assert FT_TO_M == 0.3048
    assert ft_to_m(1.0) == 0.3048 and fps_to_mps(1.0) == 0.3048
    assert m_to_ft(0.3048) == 1.0 and mps_to_fps(0.3048) == 1.0
    assert ft_to_m(10_000.0) == pytest.approx(3048.0, rel=0, abs=1e-12)
    assert m_to_ft(1609.344) == pytest.approx(5280.0, rel=0, abs=1e-9)  # the statute mile


@pytest.mark.parametrize(
    "to_si, from_si", [(ft_to_m, m_to_ft), (fps_to_mps, mps_to_fps)], ids=["length", "speed"]
)
def test_floats_and_arrays_keep_the_bits_of_the_written_out_arithmetic(to_si, from_si):
    si = to_si(VALUES)
    assert isinstance(si, np.ndarray) and si.dtype == np.float64
    np.testing.assert_array_equal(si, VALUES * 0.3048)
    np.testing.assert_array_equal(from_si(si), si / 0.3048)
    for x in VALUES[:50]:
        assert to_si(float(x)) == float(x) * 0.3048
        assert from_si(float(x)) == float(x) / 0.3048
        assert type(to_si(float(x))) is float
    # Not x * (1 / 0.3048): that differs in the last bit for some values, and the converters must not.
    assert np.any(VALUES / 0.3048 != VALUES * (1 / 0.3048))


def test_the_registry_converts_with_the_same_operations():
    # The sim node's dispersion and wind and the controller's NMPC margin go through these fields.
    for field in (DISPERSION["altitude_ft"], DISPERSION["speed_fps"], WIND["wavelength_ft"]):
        np.testing.assert_array_equal(field.to_si(VALUES), ft_to_m(VALUES))
        np.testing.assert_array_equal(field.from_si(VALUES), m_to_ft(VALUES))
    np.testing.assert_array_equal(NMPC["clearance_margin_ft"].from_si(VALUES), m_to_ft(VALUES))
    # deg -> rad: the same bits as math.radians, which the sim node used before.
    gamma = DISPERSION["gamma_deg"]
    assert all(gamma.to_si(float(x)) == math.radians(float(x)) for x in RNG.uniform(-89, 89, 2000))


def _hand_conversions(text: str, label: str) -> list[str]:
    """``x * FT_TO_M``, ``x / FT_TO_M``, ``FT_TO_M * x``, ... in one module (names or ``units.FT_TO_M``)."""
    tree = ast.parse(text, filename=label)
    hits = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, (ast.Mult, ast.Div)):
            operands = (node.left, node.right) if isinstance(node, ast.BinOp) else (node.target, node.value)
            for operand in operands:
                name = operand.id if isinstance(operand, ast.Name) else getattr(operand, "attr", None)
                if name == "FT_TO_M":
                    hits.append(f"{label}:{node.lineno}")
    return hits


def test_no_module_converts_feet_by_hand():
    allowed = {SRC / "tf_core" / "tf_core" / "units.py", SRC / "tf_core" / "tf_core" / "parameters.py"}
    modules = [p for p in SRC.glob("*/*/**/*.py") if p not in allowed and "test" not in p.parts]
    assert len(modules) > 50  # the packages were found
    hits = [hit for p in modules for hit in _hand_conversions(p.read_text(), str(p.relative_to(SRC)))]
    assert hits == [], "convert through tf_core.units (ft_to_m, m_to_ft, ...) or Field.to_si/from_si"


def test_the_check_finds_a_hand_conversion():
    # The structural check above can fail: it finds each spelling, and not a mere mention.
    text = "from tf_core.units import FT_TO_M\nfrom tf_core import units\n"
    text += "a = 3.0 * FT_TO_M\nb = a / units.FT_TO_M\nb *= FT_TO_M\nc = a + FT_TO_M\nd = {'ft': FT_TO_M}\n"
    assert sorted(_hand_conversions(text, "probe")) == ["probe:3", "probe:4", "probe:5"]
    assert units.FT_TO_M == FT_TO_M
