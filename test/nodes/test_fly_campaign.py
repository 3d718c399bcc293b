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
