"""The plant leaving the T_max table is reported, sample by sample (issue 2: clamp and report)."""

from __future__ import annotations

from tf_core.metrics import flight_metrics
from tf_core.simulation import ControllerCore, Dispersion, Plant, simulate_sampled
from tf_core.tf_law import TerrainFollowingLaw


def _fly(aircraft, terrain, reference, dispersion):
    controller = ControllerCore(TerrainFollowingLaw(aircraft), reference)
    log = simulate_sampled(
        Plant(aircraft),
        controller,
        terrain,
        dispersion.initial_state(reference),
        20.0,
        5,
        stop_on_ground_contact=True,
        max_time_s=3.0,
    )
    return log, flight_metrics(log.arrays(), reference, terrain, log.ended, log.ground_contact)


def test_inside_the_table_nothing_is_clamped(aircraft, terrain, reference_table):
    # The reference starts at y = 200 ft, M 0.5: inside the table's 0..70,000 ft, M 0..1.8.
    log, m = _fly(aircraft, terrain, reference_table, Dispersion())
    assert m["thrust_table_clamped_samples"] == 0
    assert not any(log.thrust_clamped)


def test_below_the_table_is_clamped_and_counted(aircraft, terrain, reference_table):
    # 300 ft below the 200 ft reference is y = -100 ft, below the table's lowest altitude (0 ft): the
    # look-up holds the sea-level row and the sample is flagged. The flight also starts below ground.
    log, m = _fly(aircraft, terrain, reference_table, Dispersion(altitude_ft=-300.0))
    assert log.thrust_clamped[0]
    assert m["thrust_table_clamped_samples"] >= 1
    assert m["crashed"] and log.ended == "ground_contact"
    assert abs(m["ground_contact"]["depth_ft"] - 100.0) < 1e-6
