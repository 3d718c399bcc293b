"""The gain schedule on the altitude error (tf_core.schedule): two sets of weights, blended by |h - h*|.

Numbers: the blend's definition (0 within the near edge, 1 from the far edge, linear between); a flight
that never leaves the near band is its own weights' flight bit for bit, and one that stays beyond the
far edge is the far weights' flight bit for bit (each law keeps its own warm start); a batch flies each
flight as it flies alone; and the shipped tuned overlay's wind entries meet the issue's targets
against the paper gains on the same flights.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from batch_support import assert_batch_flight_is_the_flight_alone

from tf_core.errors import InputError
from tf_core.scenarios import load_scenario
from tf_core.schedule import blend_weight, blended
from tf_core.simulation import ControllerCore, PlantState, simulate_paper, simulate_sampled
from tf_core.stepper import FlightPlant, PlantModel, simulate_batch
from tf_core.tf_law import LawParameters, LawResult, TerrainFollowingLaw
from tf_core.units import LENGTH_SCALE_FT

FAR = {"far_delta": 0.0075, "far_q_h": 2845.0, "far_q_v": 2.4, "far_q_gamma": 0.71, "far_r_eta": 3.7e-4}
"""Far weights of the tests (about the wind class's soft set of config/overlays/tuned.yaml)."""


def _scheduled(law: LawParameters, near_ft: float, far_ft: float) -> LawParameters:
    return dataclasses.replace(law, schedule_near_ft=near_ft, schedule_far_ft=far_ft, **FAR)


def test_off_by_default_and_each_field_range_checked():
    p = LawParameters()
    assert not p.scheduled and p.sampled_only is None
    with pytest.raises(InputError, match=r"far_ft = 100.0: a gain schedule needs schedule_near_ft < "):
        LawParameters(schedule_near_ft=200.0, schedule_far_ft=100.0)
    with pytest.raises(InputError, match=r"far_delta = 0.0: allowed range \(0, 1\]"):
        LawParameters(far_delta=0.0)
    with pytest.raises(InputError, match=r"schedule_far_ft = -1.0: allowed range \[0, 100000\]"):
        LawParameters(schedule_far_ft=-1.0)
    s = _scheduled(p, 40.0, 120.0)
    assert s.scheduled and s.sampled_only == "schedule_far_ft = 120.0: the gain schedule"
    far = s.far()
    assert (far.delta, far.q_h, far.r_alpha) == (0.0075, 2845.0, p.r_alpha) and not far.scheduled


def test_the_blend_weight():
    near, far = 40.0, 120.0
    dy = np.array([0.0, 39.9, 40.0, 60.0, 80.0, 119.9, 120.0, 500.0, -80.0])
    h = dy / LENGTH_SCALE_FT
    s = blend_weight(h, 0.0, near, far)
    expected = np.clip((np.abs(dy) - near) / (far - near), 0.0, 1.0)
    np.testing.assert_allclose(s, expected, rtol=0, atol=1e-12)
    assert s[0] == s[1] == s[2] == 0.0 and s[6] == s[7] == 1.0 and s[4] == pytest.approx(0.5)
    assert [blend_weight(float(x), 0.0, near, far) for x in h] == s.tolist()  # one flight == a batch
    assert math.isnan(blend_weight(math.nan, 0.0, near, far))


def test_blended_commands_at_the_ends_and_between():
    near = LawResult(0.5, 0.02, 3, True, False, False)
    far = LawResult(1.0, -0.1, 7, False, True, True)
    assert blended(near, far, 0.0) is near and blended(near, far, 1.0) is far
    mid = blended(near, far, 0.25)
    assert mid.eta == pytest.approx(0.625) and mid.alpha == pytest.approx(-0.01)
    assert (mid.iterations, mid.converged, mid.eta_saturated) == (10, False, False)
    # no jump at the band's edge: the command moves by s times the two laws' difference
    for s in (1e-9, 1e-6, 1e-3):
        assert abs(blended(near, far, s).eta - near.eta) <= s * abs(far.eta - near.eta) + 1e-15
    arr = LawResult(*(np.array([a, a, a]) for a in near))
    arr_far = LawResult(*(np.array([a, a, a]) for a in far))
    out = blended(arr, arr_far, np.array([0.0, 0.25, 1.0]))
    for i, s in enumerate((0.0, 0.25, 1.0)):
        one = blended(near, far, s)
        assert [np.asarray(f)[i].item() for f in out] == list(one)


def _flight(sc, law, aircraft, terrain, reference_table, seconds=None, substeps=2):
    sc = dataclasses.replace(sc, law=law)
    ctl = ControllerCore(TerrainFollowingLaw(aircraft, law), reference_table)
    kw = {} if seconds is None else {"max_time_s": seconds}
    log = simulate_sampled(
        sc.plant(aircraft), ctl, terrain, sc.initial_state(reference_table), 100.0, substeps, **kw
    )
    return log.arrays(), ctl


def test_within_the_near_band_the_flight_is_its_own_weights_bit_for_bit(aircraft, terrain, reference_table):
    """wind0 stays within 24.6 ft of the reference (README): with a 40-120 ft band every command is the
    paper's wind weights' own, and every column of every sample equals the unscheduled flight's."""
    sc = load_scenario("wind0")
    plain, _ = _flight(sc, sc.law, aircraft, terrain, reference_table, seconds=30.0)
    law = _scheduled(sc.law, 40.0, 120.0)
    sched, ctl = _flight(sc, law, aircraft, terrain, reference_table, seconds=30.0)
    assert ctl.blend == 0.0
    for k in plain:
        np.testing.assert_array_equal(sched[k], plain[k], err_msg=k)


def test_beyond_the_far_edge_the_flight_is_the_far_weights_bit_for_bit(aircraft, terrain, reference_table):
    """case 2 starts 1,400 ft high: with a 0-100 ft band it flies the far weights until it first comes
    within 100 ft, sample for sample the flight flown with the far weights as its own."""
    sc = load_scenario("case2")
    law = _scheduled(sc.law, 0.0, 100.0)
    sched, _ = _flight(sc, law, aircraft, terrain, reference_table, seconds=20.0, substeps=1)
    far, _ = _flight(sc, law.far(), aircraft, terrain, reference_table, seconds=20.0, substeps=1)
    dy_ft = np.abs(sched["h"] - reference_table.at(sched["X"]).h) * LENGTH_SCALE_FT
    n = int(np.argmax(dy_ft < 100.0))  # the first sample inside the far edge
    assert n > 100, n
    for k in ("X", "h", "V", "gamma"):  # the states up to sample n, the commands before it
        np.testing.assert_array_equal(sched[k][: n + 1], far[k][: n + 1], err_msg=k)
    for k in ("eta", "alpha"):
        np.testing.assert_array_equal(sched[k][:n], far[k][:n], err_msg=k)
    assert sched["eta"][n] != far["eta"][n]  # from there on the blend


def test_a_batch_flies_the_schedule_as_each_flight_alone(aircraft, terrain, reference_table):
    """Three flights, one inside the band, one crossing it, one beyond it all along, as a batch (arrays)
    and each alone (floats): the same commands, to the batch's bounds (1e-12 relative where the
    fixed-point stops agree; test_stepper)."""
    ref = reference_table
    law = TerrainFollowingLaw(aircraft, _scheduled(load_scenario("wind0").law, 40.0, 120.0))
    ones = np.ones(3)
    plant = FlightPlant(PlantModel(aircraft, ones, ones, ones, ones))
    x0 = np.zeros(3)
    r0 = ref.at(x0)
    initial = PlantState(x0, r0.h + np.array([10.0, 100.0, 600.0]) / LENGTH_SCALE_FT, r0.V, r0.gamma, x0)
    rows: dict[int, list] = {}

    def observe(idx, s, res, k):
        for j, i in enumerate(idx):
            rows.setdefault(int(i), []).append((s.h[j], s.V[j], res.eta[j], res.alpha[j], res.iterations[j]))

    ctl = ControllerCore(law, ref)
    simulate_batch(plant, ctl, terrain, initial, 100.0, 2, False, 6.0, None, observe)
    blends = []
    for i in range(3):
        one = PlantState(*(float(v[i]) for v in initial))
        alone = ControllerCore(law, ref)
        log = simulate_sampled(plant.item(i), alone, terrain, one, 100.0, 2, False, 6.0)
        blends.append(alone.blend)
        assert_batch_flight_is_the_flight_alone(rows[i], log, i)
    assert blends[0] == 0.0 and blends[2] == 1.0  # after 6 s: still near, and still far


def test_paper_mode_and_the_wind_aware_controller_refuse_a_schedule(aircraft, terrain, reference_table):
    from tf_core.wind_aware import WindAwareController

    law = TerrainFollowingLaw(aircraft, _scheduled(LawParameters(), 40.0, 120.0))
    initial = load_scenario("nominal").initial_state(reference_table)
    with pytest.raises(InputError, match="schedule_far_ft = 120.0: the gain schedule .* paper mode"):
        simulate_paper(aircraft, law, reference_table, terrain, initial)
    with pytest.raises(ValueError, match="with a gain schedule"):
        WindAwareController(law, reference_table, "estimate")


def test_node_parameters_are_si_and_come_back_to_the_core_units():
    from tf_core.parameters import LAW, from_node_parameters, to_node_parameters

    core = {"schedule_near_ft": 40.0, "schedule_far_ft": 120.0, "far_q_h": 2845.0, "delta": 0.0025}
    node = to_node_parameters(LAW, core)
    assert node == {
        "schedule_near_m": pytest.approx(12.192),
        "schedule_far_m": pytest.approx(36.576),
        "far_q_h": 2845.0,
        "delta": 0.0025,
    }
    back = from_node_parameters(LAW, node)
    assert back.keys() == core.keys()
    assert all(back[k] == pytest.approx(v, rel=1e-15) for k, v in core.items())


def test_the_shipped_wind_schedule_meets_the_tuned_gains_targets(aircraft, terrain, reference_table):
    """config/overlays/tuned.yaml's wind entries (tf-tune --schedule, README): against the paper's
    gains on the same flight, sampled at 100 Hz with 2 RK4 sub-steps: no ground contact (the paper's
    gains go 100 ft into it from 600 ft), at most 50 ft below the reference, and terminal errors no
    worse by more than tuning.TERMINAL_FLOORS. wind0 never leaves the near band, so it is the paper's
    flight itself; wind600 ends on that flight (Δv_f, Δγ_f better than the paper gains' own wind600,
    Δy_f 2 mm above their 0.6161 ft, which their 300 ft dive below the reference set)."""
    from tf_core.config import config_dir
    from tf_core.overlay import load_overlay
    from tf_core.tuning import TuningFlight, fly, score_metrics

    overlay = config_dir() / "overlays" / "tuned.yaml"
    for name in ("wind0", "wind600"):
        flight = TuningFlight(name, load_scenario(name))
        law = load_overlay(overlay, name)
        paper = fly(flight, None, aircraft, terrain, reference_table, substeps=2)
        tuned = fly(flight, law, aircraft, terrain, reference_table, substeps=2)
        assert not tuned["crashed"] and tuned["ended"] == "x_final" and tuned["min_dh_ft"] > -50.0, tuned
        assert score_metrics([tuned], {name: paper}).terminal_violations == 0.0
        assert abs(tuned["dv_f_fps"]) <= abs(paper["dv_f_fps"])
        assert abs(tuned["dgamma_f_deg"]) <= abs(paper["dgamma_f_deg"])
        assert abs(tuned["dy_f_ft"]) - abs(paper["dy_f_ft"]) <= 0.003
        if name == "wind0":
            for k in ("min_dh_ft", "dy_f_ft", "dv_f_fps", "dgamma_f_deg"):
                assert tuned[k] == paper[k], k
        else:
            assert paper["crashed"] and paper["min_dh_ft"] < -300.0
