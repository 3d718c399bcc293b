"""The events a flight of the core returns are members of :class:`tf_core.events.FlightEvent`, and
the last one is final by :func:`tf_core.events.is_final` exactly when the flight ends there (the
sim node's ``final`` flag comes from the same predicate)."""

from __future__ import annotations

import pytest

from tf_core.events import END_EVENTS, FlightEvent, is_final
from tf_core.simulation import Plant, PlantState
from tf_core.stepper import SampledFlight
from tf_core.units import LENGTH_SCALE_FT


def _fly(aircraft, terrain, reference_table, initial, x_final, stop, max_time_s):
    """Step a flight with the reference's command at x = 0 until it ends; (events per step, ended)."""
    flight = SampledFlight(Plant(aircraft), terrain, initial, x_final, 100.0, 10, stop, max_time_s)
    r0 = reference_table.at(0.0)
    steps = []
    for _ in range(2000):
        steps.append(flight.step(r0.eta, r0.alpha))
        if flight.ended is not None:
            return steps, flight.ended
    raise AssertionError("the flight did not end")


@pytest.mark.parametrize(
    ("case", "stop", "want"),
    [
        ("x_final", True, FlightEvent.X_FINAL),
        ("time_limit", True, FlightEvent.TIME_LIMIT),
        ("ground", True, FlightEvent.GROUND_CONTACT),
        ("ground", False, FlightEvent.X_FINAL),
    ],
)
def test_a_flight_ends_with_a_final_event(aircraft, terrain, reference_table, case, stop, want):
    r0 = reference_table.at(0.0)
    h = r0.h
    if case == "ground":  # start below the ground: contact at the first check
        h = (terrain.ground_ft(0.0) - 50.0) / LENGTH_SCALE_FT
    initial = PlantState(0.0, h, r0.V, r0.gamma, 0.0)
    max_time_s = 0.05 if case == "time_limit" else 60.0
    steps, ended = _fly(aircraft, terrain, reference_table, initial, 0.01, stop, max_time_s)
    assert ended == want and type(ended) is FlightEvent and ended in END_EVENTS
    assert is_final(ended, stop)
    seen = [e for events in steps for e in events]
    assert all(type(e) is FlightEvent for e in seen)
    # only the last event is final; ground contact goes before it when flying on
    assert [is_final(e, stop) for e in seen] == [False] * (len(seen) - 1) + [True]
    if case == "ground":
        assert seen[0] == FlightEvent.GROUND_CONTACT
