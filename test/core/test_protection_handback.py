"""The fly-up's hand-back goes to a law that does not dive straight back into a recovery.

With the paper's gains and with the tuned overlay (config/overlays/tuned.yaml), each with protection,
on all six scenarios of Sec. IV: no ground contact, at most a few fly-ups (before the hand-back test of
``release_hold_s`` the tuned law on case 2 engaged 34 times), and
the terminal errors reported (printed with ``-s``). Sampled mode, 100 Hz, 2 plant RK4 sub-steps per
period (the README's protected tables).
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
