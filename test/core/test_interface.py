"""The SI layout of the node suite's messages (tf_core.interface): exact round trips and refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tf_core import interface as tfi
from tf_core.errors import InputError
from tf_core.metrics import flight_metrics
from tf_core.simulation import PlantState
from tf_core.units import FT_TO_M, LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS


def test_scales_are_the_paper_units_in_metres():
    # Eq. 20: one unit of X or h is v_s^2/g ft; one unit of V is v_s ft/s (exact foot, 0.3048 m).
    assert tfi.LENGTH_M == pytest.approx(38_633.74 * 0.3048, rel=1e-6)
    assert tfi.SPEED_MPS == pytest.approx(1114.9 * 0.3048, rel=1e-15)


def test_state_round_trip_is_exact_to_rounding():
    s = PlantState(0.731, 0.0123, 0.8712, math.radians(-7.5), 31.25)
    back = tfi.state_from_si(tfi.state_to_si(s))
    for a, b in zip(s, back, strict=True):
        assert b == pytest.approx(a, rel=1e-15, abs=1e-300)
    q = tfi.gamma_quaternion(s.gamma)
    assert tfi.gamma_from_quaternion(*q) == pytest.approx(s.gamma, rel=1e-15)
    # The climb convention: gamma > 0 is a rotation of -gamma about +y (x toward +z).
    assert q[1] < 0.0 if s.gamma > 0 else q[1] > 0.0


def test_reference_round_trip(reference_table):
    back = tfi.reference_from_si(tfi.reference_to_si(reference_table))
    for col in ("X", "t_s", "h", "V", "gamma", "eta", "alpha", "dV", "dgamma"):
        np.testing.assert_allclose(getattr(back, col), getattr(reference_table, col), rtol=1e-15, atol=0)


@pytest.mark.parametrize(
    ("state", "field", "allowed"),
    [
        (tfi.StateSI(0.0, 0.0, 100.0, float("nan"), 0.0), "state.v_mps", "not finite"),
        (tfi.StateSI(0.0, 0.0, 100.0, -1.0, 0.0), "state.v_mps", r"allowed range \(0, inf\) m/s"),
        (tfi.StateSI(0.0, 0.0, 100.0, 200.0, 2.0), "state.gamma_rad", r"allowed range \(-pi/2, pi/2\)"),
        (tfi.StateSI(0.0, 0.0, -6e6, 200.0, 0.0), "state.y_m", r"allowed range \[-10000, 100000\] m"),
    ],
)
def test_impossible_states_are_refused(state, field, allowed):
    with pytest.raises(InputError, match=f"{field} = .*{allowed}"):
        tfi.state_from_si(state)


def test_thrust_clamping_from_states_when_the_column_is_missing(aircraft, terrain, reference_table):
    # A flight collected from topics has no clamp column: with the aircraft it is evaluated from (V, y),
    # without it the count is unknown (None), never a silent 0. y = -100 ft is below the table (0 ft).
    X = np.array([0.0, 0.001])
    arrays = {
        "X": X, "t_s": np.array([0.0, 0.1]), "V": np.array([0.5, 0.5]), "gamma": np.zeros(2),
        "h": np.array([200.0, -100.0]) / LENGTH_SCALE_FT,
    }  # fmt: skip
    assert flight_metrics(arrays, reference_table, terrain, "fault")["thrust_table_clamped_samples"] is None
    m = flight_metrics(arrays, reference_table, terrain, "fault", aircraft=aircraft)
    assert m["thrust_table_clamped_samples"] == 1
    assert SPEED_OF_SOUND_FTPS * FT_TO_M == tfi.SPEED_MPS
