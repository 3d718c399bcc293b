"""tf-fly --campaign DIR --flight K: one campaign flight through the three node processes.

Lock-step equals the core's scalar replay of the flight to 1e-9 in every sample, and the flight's
lowest heights above the reference and the ground equal its campaign row within 1e-6 ft.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest
import yaml

from tf_core.cli import campaign_cli

pytestmark = pytest.mark.ros

CAMPAIGN = {
    "name": "fly_campaign",
    "scenario": "case1",
    "flights": 2,
    "seed": 8,
    "batch_size": 2,
    "max_flight_time_s": 4.0,
    "initial": {"altitude_ft": {"dist": "uniform", "low": 300.0, "high": 900.0}},
    "plant": {"cl_alpha_factor": {"dist": "uniform", "low": 0.8, "high": 1.1}, "thrust_factor": 0.95},
    "wind": {"amplitude_fps": {"dist": "uniform", "low": 10.0, "high": 60.0}, "phase_deg": 30.0},
    "turbulence": {"sigma_fps": 4.0},
    "actuators": {"alpha_frequency_rad_s": 8.0, "engine_lag_s": 0.5, "alpha_rate_limit_deg_s": 30.0},
}


def _run_campaign(tmp_path, **over):
    doc = {**CAMPAIGN, **over}
    path = tmp_path / f"{doc['name']}.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / doc["name"]
    assert campaign_cli.main(["run", str(path), "--out", str(out), "--no-progress"]) == 0
    return out


def test_campaign_flight_through_the_nodes_equals_its_replay_and_row(domain_id, tmp_path):
    out = _run_campaign(tmp_path)
    proc = subprocess.run(
        [shutil.which("tf-fly"), "--json", "--campaign", str(out), "--flight", "1"],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert proc.returncode == 0 and len(lines) == 1, proc.stderr[-3000:]
    s = json.loads(lines[0])
    assert s["ended"] == s["replay_ended"] == "time_limit"
    assert s["samples"] == s["replay_samples"]
    assert s["max_rel_diff_vs_replay"] < 1e-9
    assert max(s["campaign_row_diff_ft"].values()) <= 1e-6


def test_a_flight_with_sensor_errors_is_refused_with_one_line(domain_id, tmp_path):
    out = _run_campaign(
        tmp_path, name="fly_sensors", sensors={"altitude_noise_ft": 2.0}, max_flight_time_s=0.2
    )
    proc = subprocess.run(
        [shutil.which("tf-fly"), "--campaign", str(out), "--flight", "0"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 2
    assert "sensor errors" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def _fly(out, *extra, timeout=300):
    proc = subprocess.run(
        [shutil.which("tf-fly"), "--json", "--campaign", str(out), "--flight", "1", *extra],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    return proc, (json.loads(lines[0]) if len(lines) == 1 else None)


def test_a_campaign_flown_with_fly_up_and_an_overlay_flies_so_through_the_nodes(domain_id, tmp_path):
    """tf-fly --campaign flies what the campaign flew: its fly-up (with the campaign's lags) and its
    overlay's weights, so the node flight still equals the replay; a contrary --fly-up is refused."""
    from tf_core.overlay import overlay_text

    doc = {**CAMPAIGN, "name": "fly_protected", "max_flight_time_s": 3.0}
    doc["initial"] = {"altitude_ft": {"dist": "uniform", "low": 1200.0, "high": 1400.0}}
    path = tmp_path / "fly_protected.yaml"
    path.write_text(yaml.safe_dump(doc))
    ov = tmp_path / "ov.yaml"
    ov.write_text(overlay_text({"q_h": 25000.0}, "test"), encoding="utf-8")
    out = tmp_path / "run"
    argv = ["run", str(path), "--out", str(out), "--fly-up", "on", "--overlay", str(ov), "--no-progress"]
    assert campaign_cli.main(argv) == 0
    proc, s = _fly(out)
    assert proc.returncode == 0 and s is not None, proc.stderr[-3000:]
    assert s["samples"] == s["replay_samples"] and s["max_rel_diff_vs_replay"] < 1e-9
    assert max(s["campaign_row_diff_ft"].values()) <= 1e-6
    proc, _ = _fly(out, "--fly-up", "off", timeout=60)
    assert proc.returncode == 2 and "fly-up on" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_an_nmpc_campaign_flight_is_flown_by_the_nmpc_through_the_nodes(domain_id, tmp_path):
    """A campaign run with --law nmpc: tf-fly --campaign flies its flight with the controller node's
    NMPC at the campaign's rate and the scenario's plant step, equal to the replay."""
    doc = {**CAMPAIGN, "name": "fly_nmpc", "max_flight_time_s": 1.0}
    del doc["turbulence"]  # (the NMPC flights are slow; a short calm one is enough here)
    path = tmp_path / "fly_nmpc.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "run"
    argv = ["run", str(path), "--out", str(out), "--law", "nmpc", "--nmpc-rate", "20", "--no-progress"]
    assert campaign_cli.main(argv) == 0
    proc, s = _fly(out)
    assert proc.returncode == 0 and s is not None, proc.stderr[-3000:]
    assert s["rate_hz"] == 20.0
    assert s["samples"] == s["replay_samples"] == 21
    assert s["max_rel_diff_vs_replay"] < 1e-9


def test_a_campaign_over_another_terrain_flies_so_through_the_nodes(domain_id, tmp_path):
    """A campaign flown with tf-campaign run --terrain: its flight through the nodes flies over that
    terrain (every node loads it, the reference is the campaign's) and equals its replay and row; a
    contrary --terrain is refused with one line."""
    from tf_core.config import config_dir

    terrain = config_dir() / "terrain_profiles" / "ridges_profile.yaml"
    doc = {**CAMPAIGN, "name": "fly_terrain"}
    path = tmp_path / "fly_terrain.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "fly_terrain"
    argv = ["run", str(path), "--out", str(out), "--terrain", str(terrain), "--no-progress"]
    assert campaign_cli.main(argv) == 0
    proc, s = _fly(out)
    assert proc.returncode == 0 and s is not None, proc.stderr[-3000:]
    assert s["max_rel_diff_vs_replay"] < 1e-9 and max(s["campaign_row_diff_ft"].values()) <= 1e-6
    assert s["terrain"]["kind"] == "profile"  # the lowest safe profile over ridges.csv, not the default
    proc, _ = _fly(out, "--terrain", str(config_dir() / "terrain.yaml"), timeout=60)
    assert proc.returncode == 2 and "the campaign flew over" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
