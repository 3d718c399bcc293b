"""One terrain for the whole flight: flight files, provenance, and reference boundary conditions that
default to the terrain (tf_core.flight_files, ReferenceProblem.resolved)."""

from __future__ import annotations

import math
import pathlib
import re

import numpy as np
import pytest

from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.errors import ConfigError, TrajectoryError
from tf_core.flight_files import (
    FlightFiles,
    decode_label,
    encode_label,
    load_flight_file,
    mismatch,
    provenance,
    resolve,
)
from tf_core.reference import ReferenceGenerator
from tf_core.scenarios import load_scenario
from tf_core.terrain import EnvelopeTerrain, ProfileLimits, RawGround

CONFIG_DIR = pathlib.Path(__file__).resolve().parents[2] / "config"


def _ground_csv(path, length_ft=65000.0, step=50.0, relief=300.0):
    x = np.arange(0.0, length_ft + 1e-9, step)
    z = 150.0 + 0.002 * x + relief * np.exp(-(((x - 0.45 * length_ft) / 3000.0) ** 2))
    lines = [
        "downrange_ft,elevation_ft",
        *(f"{a!r},{b!r}" for a, b in zip(x.tolist(), z.tolist(), strict=True)),
    ]
    path.write_text("\n".join(lines) + "\n")
    return x, z


def _profile_yaml(tmp_path, name="terrain.yaml", **kw):
    _ground_csv(tmp_path / "ground.csv", **kw)
    (tmp_path / name).write_text(
        "kind: profile\nclearance_ft: 200.0\nprofile:\n  csv: ground.csv\n  max_slope_deg: 8.0\n"
        "  load_factors: {speed_fps: 1114.9, pull_up_g: 3.0, push_over_g: 0.0}\n"
    )
    return tmp_path / name


def test_precedence_explicit_over_flight_file_over_scenario(tmp_path):
    a = _profile_yaml(tmp_path, "a.yaml")
    b = tmp_path / "b.yaml"
    b.write_text(a.read_text())
    (tmp_path / "flight.yaml").write_text(
        "terrain: b.yaml\naircraft: " + str(CONFIG_DIR / "aircraft.yaml") + "\n"
    )
    scenario = FlightFiles(terrain=a)
    assert resolve(scenario).terrain == a
    assert resolve(scenario, tmp_path / "flight.yaml").terrain == b
    assert resolve(scenario, tmp_path / "flight.yaml", terrain=a).terrain == a
    assert resolve(scenario, tmp_path / "flight.yaml").aircraft == CONFIG_DIR / "aircraft.yaml"
    assert load_flight_file(tmp_path / "flight.yaml").reference is None


def test_scenario_names_its_flight_files(tmp_path):
    terrain = _profile_yaml(tmp_path)
    text = (CONFIG_DIR / "scenarios" / "case1.yaml").read_text()
    (tmp_path / "case1.yaml").write_text(text + "flight: {terrain: terrain.yaml}\n")
    assert load_scenario(tmp_path / "case1.yaml").files.terrain == terrain
    (tmp_path / "case1.yaml").write_text(text + "flight: {terrain: nowhere.yaml}\n")
    with pytest.raises(ConfigError, match=r"case1.yaml: flight.terrain: '.*nowhere.yaml' does not exist"):
        load_scenario(tmp_path / "case1.yaml")
    (tmp_path / "f.yaml").write_text("terrain: terrain.yaml\n")
    (tmp_path / "case1.yaml").write_text(text + "flight: f.yaml\n")
    assert load_scenario(tmp_path / "case1.yaml").files.terrain == terrain


def test_provenance_travels_in_the_label_and_mismatches_name_each_file(tmp_path):
    aircraft = load_aircraft()
    default = load_terrain()
    mine = load_terrain(_profile_yaml(tmp_path))
    theirs = provenance(default, aircraft, "", "")
    assert decode_label(encode_label(theirs)) == theirs and decode_label("rows") is None
    ours = provenance(mine, aircraft, tmp_path / "terrain.yaml", "")
    assert mismatch(theirs, provenance(load_terrain(), aircraft, "", ""), "tf_sim_node") == ""
    message = mismatch(theirs, ours, "tf_sim_node")
    assert (
        f"tf_sim_node loaded terrain {tmp_path / 'terrain.yaml'} (sha256 {mine.content_hash()[:12]})"
        in message
    )
    assert f"built the reference on the config/ default (sha256 {default.content_hash()[:12]})" in message
    # The aircraft agree, so only the terrain is named.
    assert "aircraft" not in message.split(":")[0]
    assert mismatch(None, ours, "tf_sim_node") == ""  # nothing published to compare with


def test_shipped_reference_problem_flies_any_terrain(tmp_path, aircraft):
    # The boundary altitudes and angles come from the terrain: the shipped file works for a sampled one.
    terrain = load_terrain(_profile_yaml(tmp_path))
    gen = ReferenceGenerator(aircraft, terrain, load_reference_problem())
    f0, d0, _ = terrain.profile_ft(0.0)
    assert gen.problem.initial_altitude_ft == f0 and gen.problem.final_gamma_deg == math.degrees(
        math.atan(terrain.profile_ft(terrain.x_final_ft)[1])
    )
    table = gen.generate()
    assert table.h[0] * 38634.5 == pytest.approx(f0, rel=1e-4)
    assert abs(table.V[-1] - 1.0) < 1e-6


def test_explicit_boundary_values_are_checked_with_file_field_and_full_precision(tmp_path, aircraft, terrain):
    text = (CONFIG_DIR / "reference.yaml").read_text()
    bad = tmp_path / "reference.yaml"
    bad.write_text(text.replace("final:                   # Eq. 46, at x_f = terrain.x_final_ft\n",
                                "final:\n  altitude_ft: 640.00001\n"))  # fmt: skip
    with pytest.raises(TrajectoryError) as info:
        ReferenceGenerator(aircraft, terrain, load_reference_problem(bad))
    message = str(info.value)
    assert message.startswith(f"{bad}: final.altitude_ft: 640.00000999999997 ft")
    assert "F = 640 ft (difference 1.000e-05 ft, tolerance 1e-06 ft)" in message
    bad.write_text(
        text.replace("initial:                 # Eq. 45, at x = 0\n", "initial:\n  gamma_deg: 1.0e-7\n")
    )
    with pytest.raises(
        TrajectoryError, match=re.escape(f"{bad}: initial.gamma_deg: 9.9999999999999995e-08 deg")
    ):
        ReferenceGenerator(aircraft, terrain, load_reference_problem(bad))
    ok = tmp_path / "ok.yaml"
    ok.write_text(
        text.replace("initial:                 # Eq. 45, at x = 0\n", "initial:\n  altitude_ft: 200.0\n")
    )
    assert (
        ReferenceGenerator(aircraft, terrain, load_reference_problem(ok)).problem.initial_altitude_ft == 200.0
    )


@pytest.mark.slow
def test_long_profile_error_names_the_fields_that_fix_it(tmp_path, aircraft):
    x = np.arange(0.0, 150000.0 + 1e-9, 100.0)
    ground = RawGround(x, 150.0 + 200.0 * np.sin(x / 9000.0) ** 2)
    limits = ProfileLimits.from_load_factors(
        clearance_ft=200.0,
        max_slope_deg=8.0,
        speed_fps=1114.9,
        pull_up_load_factor=3.0,
        push_over_load_factor=0.0,
    )
    terrain = EnvelopeTerrain(ground, limits)
    path = CONFIG_DIR / "reference.yaml"
    with pytest.raises(TrajectoryError) as info:
        ReferenceGenerator(aircraft, terrain, load_reference_problem(path)).generate()
    message = str(info.value)
    assert message.startswith(f"{path}: no one-switch bang-bang throttle")
    assert "over this 150000 ft terrain" in message
    assert "lower throttle_band.eta_low, or raise final.speed_fps to at least" in message
    low = tmp_path / "reference.yaml"
    low.write_text(path.read_text().replace("eta_low: 0.3", "eta_low: 0.2"))
    table = ReferenceGenerator(aircraft, terrain, load_reference_problem(low)).generate()
    assert table.x_final * 38634.5 == pytest.approx(150000.0, rel=1e-4) and abs(table.V[-1] - 1.0) < 1e-6
