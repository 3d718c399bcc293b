"""End to end over real ground: a GeoTIFF (matplotlib's topobathy.npz relief of the Coast Mountains)
cut by tf-terrain, flown through tf-fly --terrain by the three node processes, and the clearance checked
over the raw ground samples, independently of the code that reports it; then nodes given different
terrain files refuse to fly."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest

from tf_core.cli import terrain_cli
from tf_core.config import config_dir, load_terrain
from tf_core.terrain import read_profile_csv
from tf_core.terrain.dem import topobathy_geotiff
from tf_core.units import LENGTH_SCALE_FT

pytestmark = pytest.mark.ros

FLY_TIMEOUT_S = 400


@pytest.fixture(scope="module")
def real_terrain(tmp_path_factory):
    """tf-terrain over the Coast Mountains north of Howe Sound: 65,000 ft from sea level to 3,500 ft."""
    base = tmp_path_factory.mktemp("real")
    tif = base / "topobathy.tif"
    topobathy_geotiff(tif)
    out = base / "terrain"
    code = terrain_cli.main(
        ["profile", "--dem", str(tif), "--start=-123.25,49.62", "--heading", "50", "--length-ft", "65000",
         "--sea-surface", "--out", str(out), "--json"]
    )  # fmt: skip
    assert code == 0
    return out


def _fly(*args: str) -> tuple[subprocess.CompletedProcess, dict | None]:
    proc = subprocess.run(
        [shutil.which("tf-fly"), "--json", *args], capture_output=True, text=True, timeout=FLY_TIMEOUT_S
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    return proc, (json.loads(lines[0]) if lines else None)


@pytest.mark.slow
def test_case1_over_a_geotiff_terrain_clears_the_raw_ground(domain_id, real_terrain, tmp_path):
    out = tmp_path / "flight"
    proc, s = _fly("--scenario", "case1", "--terrain", str(real_terrain / "terrain.yaml"), "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert s["ended"] == "x_final" and s["max_rel_diff_vs_core"] < 1e-9
    terrain = load_terrain(real_terrain / "terrain.yaml")
    assert s["terrain"]["kind"] == "profile" and s["terrain"]["content_sha256"] == terrain.content_hash()
    # Independently: the flown altitude against the ground samples of ground.csv, linear between them.
    x_g, z_g = read_profile_csv(real_terrain / "ground.csv")
    assert z_g.max() > 3000.0  # real relief, not a gentle profile
    log = np.genfromtxt(out / "flight.csv", delimiter=",", names=True)
    x_ft, y_ft = log["X"] * LENGTH_SCALE_FT, log["h"] * LENGTH_SCALE_FT
    over_raw = y_ft - np.interp(x_ft, x_g, z_g)
    assert s["min_ground_clearance_ft"] == pytest.approx(float(over_raw.min()), abs=1e-9)
    assert s["crashed"] is False and over_raw.min() > 150.0
    # Measured against the smoothed profile's "ground" (F - clearance) it would look lower: the raw ground
    # is what counts, and the lowest safe profile rides on it only where the limits let it.
    over_smoothed = y_ft - (terrain.profile_ft(x_ft)[0] - terrain.clearance_ft)
    assert over_raw.min() >= over_smoothed.min()
    # The bag holds the raw ground itself, and tf-bag report scores the flight over it alike.
    report = subprocess.run(
        [shutil.which("tf-bag"), "report", str(out / "bag"), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert report.returncode == 0, report.stderr[-2000:]
    r = json.loads(report.stdout)
    assert r["min_ground_clearance_ft"] == pytest.approx(s["min_ground_clearance_ft"], abs=1e-9)
    assert "ground.csv" in r["terrain"]


@pytest.mark.slow
def test_nodes_with_different_terrain_refuse_to_fly(domain_id, real_terrain):
    default = config_dir() / "terrain.yaml"
    terrain = str(real_terrain / "terrain.yaml")
    proc, s = _fly("--scenario", "case1", "--terrain", terrain, "-p", f"tf_sim_node:terrain_file:={default}")
    assert proc.returncode == 1
    assert f"tf_sim_node loaded terrain {default}" in proc.stderr
    assert f"tf_reference_node built the reference on {real_terrain / 'terrain.yaml'}" in proc.stderr
    assert s is not None and "tf_sim_node exited with status 1" in s.get("error", "")


def test_parameter_pass_through_syntax():
    from tf_bringup.launch import parse_params
    from tf_core.errors import TfCoreError

    got = parse_params(["q_h:=1e4", "tf_controller_node:r_alpha:=0.5", "tf_sim_node:terrain_file:=/a:b.yaml"])
    assert got == {
        None: ["q_h:=1e4"],
        "tf_controller_node": ["r_alpha:=0.5"],
        "tf_sim_node": ["terrain_file:=/a:b.yaml"],
    }
    for bad, why in (("q_h=1", "expected"), ("tf_nowhere_node:q_h:=1", "is not one of"), (":=1", "expected")):
        with pytest.raises(TfCoreError, match=why):
            parse_params([bad])
