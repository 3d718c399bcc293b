"""Closed-loop simulations of Sec. IV (paper mode and sampled mode), ground contact, scenario files.

What the issue asks the reproduction to show, asserted against the paper's statements and numbers:

* nominal: tracking error below 1e-6 ft over the whole flight, one fixed-point iteration almost always
  (Sec. IV: "tracked perfectly if there are no trajectory dispersions");
* cases 1 and 2 (Eqs. 53-54): |dy_f| <= 0.1 ft and |dgamma_f| <= 0.001 deg (paper: 0.07 / 0.03 ft and
  0.0003 / -0.0002 deg), both controls saturated at first, one iteration for the large majority;
* sampled mode at 100 Hz (zero-order hold, RK4 in time) ends within 0.1 ft of paper mode on case 1;
* ground contact is found where the flight first goes below the ground (checked against the terrain
  directly) and, with ``ground_contact: stop``, ends the run there;
* scenario files are validated: errors name the file, the field and the allowed range.

Each paper-mode flight takes about 2 s, so the flights are flown once per module.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tf_core.errors import ConfigError
from tf_core.paper import run_scenario
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled
from tf_core.units import LENGTH_SCALE_FT


@pytest.fixture(scope="module")
def runs(aircraft, terrain, reference_table):
    return {n: run_scenario(n, aircraft, terrain, reference_table) for n in ("nominal", "case1", "case2")}


@pytest.mark.slow
def test_nominal_tracks_perfectly(runs):
    m = runs["nominal"].metrics
    assert m["ended"] == "x_final" and m["final_x_ft"] == pytest.approx(65_000.0, abs=1e-6)
    assert m["max_abs_dh_ft"] < 1e-6
    assert abs(m["dv_f_fps"]) < 1e-6 and abs(m["dgamma_f_deg"]) < 1e-6
    assert m["fp_one_iteration_share"] >= 0.99 and m["fp_not_converged"] == 0
    assert not m["crashed"] and m["min_ground_clearance_ft"] == pytest.approx(200.0, abs=1e-3)
    # about 16,800 RK4 steps of 1e-4 and four solves each (the paper's set-up)
    assert 16_800 <= m["samples"] <= 16_850 and m["solves"] == 4 * (m["samples"] - 1) + 1


@pytest.mark.slow
@pytest.mark.parametrize("case", ["case1", "case2"])
def test_cases_1_and_2_terminal_errors_and_saturation(runs, case):
    run = runs[case]
    m = run.metrics
    assert m["ended"] == "x_final"
    assert abs(m["dy_f_ft"]) <= 0.1  # paper: 0.07 (case 1), 0.03 (case 2)
    assert abs(m["dgamma_f_deg"]) <= 0.001  # paper: 0.0003, -0.0002
    a = run.log.arrays()
    assert a["eta_saturated"][0] and a["alpha_saturated"][0]  # "both controls saturate at first"
    assert m["saturation_intervals_ft"]["eta"][0][0] == 0.0
    assert m["saturation_intervals_ft"]["alpha"][0][0] == 0.0
    assert m["fp_one_iteration_share"] >= 0.8
    # the settled tracking error, after the transient, is far below the clearance
    assert m["max_abs_dh_after_ft"] < 50.0


@pytest.mark.slow
def test_case2_ground_contact_is_reported(runs, terrain):
    """With the substitute data case 2 dives below the ground; where and how deep, from the terrain itself."""
    run = runs["case2"]
    m = run.metrics
    a = run.log.arrays()
    x_ft = a["X"] * LENGTH_SCALE_FT
    clearance = a["h"] * LENGTH_SCALE_FT - terrain.ground_ft(x_ft)
    first = int(np.argmax(clearance < 0.0))
    assert m["crashed"] and first > 0 and clearance[first - 1] >= 0.0
    gc = m["ground_contact"]
    assert gc["x_ft"] == pytest.approx(x_ft[first], abs=1e-6)
    assert gc["depth_ft"] == pytest.approx(-clearance.min(), rel=1e-9)
    assert gc["depth_ft"] == pytest.approx(-m["min_ground_clearance_ft"], rel=1e-9)
    assert m["min_dh_ft"] == pytest.approx(m["min_ground_clearance_ft"] - 200.0, abs=1e-6)


def test_ground_contact_stop_ends_the_run(aircraft, terrain, reference_table):
    sc = load_scenario("case2")
    stop = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, ground_contact="stop"))
    assert stop.stop_on_ground_contact
    run = run_scenario(stop, aircraft, terrain, reference_table)
    log = run.log
    assert log.ended == "ground_contact"
    x_end_ft = log.X[-1] * LENGTH_SCALE_FT
    assert x_end_ft == pytest.approx(log.ground_contact["x_ft"], abs=1e-9)
    # ended on the first node below ground: one RK4 step (3.9 ft) past a node that was above it
    assert terrain.ground_ft(x_end_ft) > log.h[-1] * LENGTH_SCALE_FT
    assert terrain.ground_ft(log.X[-2] * LENGTH_SCALE_FT) <= log.h[-2] * LENGTH_SCALE_FT
    assert 0.0 < log.ground_contact["depth_ft"] < 5.0
    assert run.metrics["dy_f_ft"] is None and run.metrics["crashed"]
    assert x_end_ft < 10_000.0


@pytest.mark.slow
def test_sampled_100hz_matches_paper_mode_on_case1(runs, aircraft, terrain, reference_table):
    sc = load_scenario("case1")
    log = simulate_sampled(
        sc.plant(aircraft),
        sc.controller(aircraft, reference_table),
        terrain,
        sc.initial_state(reference_table),
        rate_hz=100.0,
        substeps=10,
    )
    assert log.ended == "x_final" and log.X[-1] == reference_table.x_final
    paper = runs["case1"].log
    assert paper.X[-1] == reference_table.x_final
    assert abs(log.h[-1] - paper.h[-1]) * LENGTH_SCALE_FT < 0.1
    assert abs(log.gamma[-1] - paper.gamma[-1]) < math.radians(0.001)
    # a fixed rate in time: 100 samples per second of flight
    assert len(log.X) == pytest.approx(100.0 * log.t_s[-1], abs=2)


@pytest.mark.parametrize(
    "edit,field,message",
    [
        (lambda t: t + "foo: 1\n", "foo", r"unknown key \(allowed keys here: controller, description"),
        (
            lambda t: t.replace("delta: 0.005", "delta: 2.0"),
            "controller.delta",
            r"outside the allowed range \(0, 1\]",
        ),
        (
            lambda t: t.replace("q_h: 30000.0", "q_h: -5.0"),
            "controller.q_h",
            r"outside the allowed range \[0, ",
        ),
        (lambda t: t + "wind: {kind: gusty}\n", "wind.kind", r"'gusty' is not one of 'none', 'sinusoidal'"),
        (
            lambda t: t.replace("ground_contact: continue", "ground_contact: maybe"),
            "simulation.ground_contact",
            r"'maybe' is not one of 'stop', 'continue'",
        ),
        (
            lambda t: t.replace("altitude_ft: 600.0", "altitude_ft: .nan"),
            "initial_dispersion.altitude_ft",
            r"nan is not finite \(allowed range \[-10000, 100000\]\)",
        ),
        (
            lambda t: t.replace("name: case1", "name: case7"),
            "name",
            r"'case7' must equal the file name 'mine'",
        ),
    ],
)
def test_scenario_files_are_validated(tmp_path, config_dir, edit, field, message):
    text = (config_dir / "scenarios" / "case1.yaml").read_text(encoding="utf-8")
    text = text.replace("name: case1", "name: mine") if field != "name" else text
    path = tmp_path / "mine.yaml"
    path.write_text(edit(text), encoding="utf-8")
    with pytest.raises(ConfigError, match=message) as info:
        load_scenario(path)
    assert info.value.source == str(path)
    assert info.value.field == field
    assert str(path) in str(info.value)


def test_unknown_scenario_lists_the_shipped_ones():
    with pytest.raises(ConfigError, match=r"no such scenario; shipped scenarios: case1, case2, model_error"):
        load_scenario("case9")
