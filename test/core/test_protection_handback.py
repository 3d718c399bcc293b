"""The fly-up's hand-back goes to a law that does not dive straight back into a recovery.

With the paper's gains and with the tuned overlay (config/overlays/tuned.yaml), each with protection,
on all six scenarios of Sec. IV: no ground contact, at most a few fly-ups (before the hand-back test of
``release_hold_s`` the tuned law on case 2 engaged 34 times), and
the terminal errors reported (printed with ``-s``); and the same twelve flights over sampled ground
(config/terrain_profiles/ridges_profile.yaml), none touching it. Sampled mode, 100 Hz, 2 plant RK4
sub-steps per period (the README's protected tables).
"""

from __future__ import annotations

import pathlib

import pytest

from tf_core.overlay import apply_overlay, load_overlay
from tf_core.protection import FlyUpParameters
from tf_core.tuning import PAPER_SCENARIOS, TuningFlight, fly

TUNED = pathlib.Path(__file__).resolve().parents[2] / "config" / "overlays" / "tuned.yaml"
MAX_FLY_UPS = 3


@pytest.mark.slow
@pytest.mark.parametrize("gains", ["paper", "tuned"])
@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_protected_flights_hand_back_for_good(gains, name, aircraft, terrain, reference_table):
    from tf_core.scenarios import load_scenario

    sc = load_scenario(name)
    if gains == "tuned":
        sc = apply_overlay(sc, load_overlay(TUNED, name))
    m = fly(TuningFlight(name, sc), None, aircraft, terrain, reference_table, FlyUpParameters(), 2)
    print(
        f"\n{gains:5s} {name:12s} fly-ups {m['fly_ups']}, lowest below ref {m['min_dh_ft']:.1f} ft, "
        f"above ground {m['min_ground_clearance_ft']:.1f} ft, dy_f {m['dy_f_ft']:.3g} ft, "
        f"dv_f {m['dv_f_fps']:.3g} ft/s, dgamma_f {m['dgamma_f_deg']:.3g} deg"
    )
    assert not m["crashed"] and m["ended"] == "x_final"
    assert m["min_ground_clearance_ft"] > 0.0
    assert m["fly_ups"] <= MAX_FLY_UPS
    for key in ("dy_f_ft", "dv_f_fps", "dgamma_f_deg"):
        assert m[key] is not None


@pytest.fixture(scope="module")
def ridges(aircraft):
    """config/terrain_profiles/ridges_profile.yaml (the lowest safe profile over sampled ground) and its
    own reference (the reference problem's ends default to the terrain)."""
    from tf_core.config import config_dir, load_reference_problem, load_terrain
    from tf_core.reference import ReferenceGenerator

    terrain = load_terrain(config_dir() / "terrain_profiles" / "ridges_profile.yaml")
    return terrain, ReferenceGenerator(aircraft, terrain, load_reference_problem()).generate()


@pytest.mark.slow
@pytest.mark.parametrize("gains", ["paper", "tuned"])
@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_on_sampled_terrain_no_scenario_touches_the_ground_with_protection(gains, name, aircraft, ridges):
    """The six scenarios over sampled ground (clearance over the raw samples): with the paper's gains
    case 2, the model error and wind600 hit it without protection (measured 2026-12-24: 177.8, 48.5 and
    69.7 ft deep); with protection no flight does, with either set of gains."""
    from tf_core.scenarios import load_scenario

    terrain, reference = ridges
    sc = load_scenario(name)
    if gains == "tuned":
        sc = apply_overlay(sc, load_overlay(TUNED, name))
    flight = TuningFlight(name, sc)
    m = fly(flight, None, aircraft, terrain, reference, FlyUpParameters(), 2)
    assert not m["crashed"] and m["ended"] == "x_final" and m["min_ground_clearance_ft"] > 0.0, m
    assert m["fly_ups"] <= MAX_FLY_UPS
    if gains == "paper" and name in ("case2", "model_error", "wind600"):
        alone = fly(flight, None, aircraft, terrain, reference, None, 2)
        assert alone["crashed"] and alone["min_ground_clearance_ft"] < 0.0
