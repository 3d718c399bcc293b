"""Campaigns with fly-up protection and tuned weights (tf-campaign run --fly-up, --overlay), and
overlays with one set of weights per scenario (class), as the paper has.

* an overlay's ``scenarios:`` entry is laid over its ``controller:`` for that scenario only, and bad
  entries name the file and the dotted field;
* a protected campaign's table has ``fly_ups``, ``fly_up_samples`` and ``min_predicted_clearance_ft``
  per flight, the summary counts the fly-ups, a flight replayed on the scalar path matches its row,
  and a resume with other options is refused with one line (exit 2);
* the default stays the law alone (the shipped campaign measures the paper's law);
* an overlay's gain schedule (tf_core.schedule) flies in the batch as in the scalar replay.
"""

from __future__ import annotations

import json
import math

import pyarrow.parquet as pq
import pytest
import yaml

from tf_core.campaign.run import World
from tf_core.campaign.spec import load_campaign
from tf_core.cli import campaign_cli
from tf_core.errors import ConfigError
from tf_core.overlay import apply_overlay, load_overlay, overlay_text
from tf_core.scenarios import load_scenario


def test_overlay_per_scenario_entries(tmp_path):
    path = tmp_path / "classes.yaml"
    path.write_text(
        overlay_text(
            {"delta": 0.0075, "q_h": 7000.0},
            "test",
            scenarios={"wind0": {"delta": 0.003, "q_h": 4e5}, "model_error": {"q_gamma": 3.0}},
        ),
        encoding="utf-8",
    )
    assert load_overlay(path) == {"delta": 0.0075, "q_h": 7000.0}
    assert load_overlay(path, "case2") == {"delta": 0.0075, "q_h": 7000.0}
    assert load_overlay(path, "wind0") == {"delta": 0.003, "q_h": 4e5}
    assert load_overlay(path, "model_error") == {"delta": 0.0075, "q_h": 7000.0, "q_gamma": 3.0}
    sc = apply_overlay(load_scenario("model_error"), load_overlay(path, "model_error"))
    assert (sc.law.delta, sc.law.q_h, sc.law.q_gamma) == (0.0075, 7000.0, 3.0)
    assert sc.law.r_alpha == load_scenario("model_error").law.r_alpha


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("controller: {}\nscenarios: {wind0: {delta: 0.0}}", r"scenarios\.wind0\.delta.*\(0, 1\]"),
        ("controller: {}\nscenarios: {wind0: {qh: 1}}", r"scenarios\.wind0.*qh"),
        ("controller: {}\nscenarios: {wind0: 3}", r"scenarios\.wind0"),
    ],
)
def test_bad_scenario_entries_name_the_file_and_field(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=match) as exc:
        load_overlay(path, "wind0")
    assert "bad.yaml" in str(exc.value)


def test_shipped_campaign_flies_the_law_alone_by_default():
    assert load_campaign("paper_dispersions").fly_up is False


def _campaign(tmp_path):
    # Case-2 starts (1,200-1,400 ft high, where the paper's law dives into the ground), the campaign's
    # actuator lags, cut at 8 s: the dive, the fly-up and its hand-back.
    doc = {
        "name": "flyup",
        "scenario": "case2",
        "flights": 2,
        "seed": 3,
        "batch_size": 1,
        "max_flight_time_s": 8.0,
        "initial": {"altitude_ft": {"dist": "uniform", "low": 1200.0, "high": 1400.0}},
        "actuators": {"alpha_frequency_rad_s": 8.0, "engine_lag_s": 0.5},
    }
    path = tmp_path / "flyup.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


@pytest.mark.slow
def test_protected_campaign_records_and_counts_fly_ups(
    tmp_path, capsys, monkeypatch, aircraft, terrain, reference_table
):
    world = World(aircraft, terrain, reference_table)
    monkeypatch.setattr(campaign_cli, "_world_factory", lambda reference=True: world)
    path = _campaign(tmp_path)
    ov = tmp_path / "ov.yaml"
    ov.write_text(
        overlay_text({"q_h": 25000.0}, "test", scenarios={"case2": {"q_h": 20000.0}}), encoding="utf-8"
    )
    out = tmp_path / "run"
    args = ["run", str(path), "--out", str(out), "--fly-up", "on", "--overlay", str(ov), "--no-progress"]
    assert campaign_cli.main([*args, "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    t = pq.read_table(out / "flights.parquet").to_pydict()
    assert all(k >= 1 for k in t["fly_ups"])
    assert all(n > 0 for n in t["fly_up_samples"])
    assert all(c < 50.0 for c in t["min_predicted_clearance_ft"])  # it did engage below the minimum
    assert s["fly_up"] is True and s["fly_ups"] == sum(t["fly_ups"]) and s["flights_with_fly_up"] == 2
    assert s["ground_contacts"] == 0
    assert "Fly-up protection on" in (out / "summary.md").read_text()
    meta = json.loads((out / "run.json").read_text())
    assert meta["options"] == {"fly_up": True, "controller_overlay": {"q_h": 20000.0}}
    # the scalar replay flies the same monitor and weights: its row matches, fly-ups included
    assert campaign_cli.main(["replay", str(out), "--flight", "1", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["row"]["fly_ups"] == t["fly_ups"][1]
    assert rep["campaign_row_diffs"]["min_clearance_ft"] <= 1e-6
    # resuming with other options is refused with one line
    assert campaign_cli.main(["run", str(path), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "other options" in err[0]
    # the law alone: the same columns, no fly-ups, NaN predicted clearance
    out2 = tmp_path / "plain"
    assert campaign_cli.main(["run", str(path), "--out", str(out2), "--no-progress", "--json"]) == 0
    s2 = json.loads(capsys.readouterr().out)
    t2 = pq.read_table(out2 / "flights.parquet").to_pydict()
    assert t2["fly_ups"] == [0, 0] and all(math.isnan(c) for c in t2["min_predicted_clearance_ft"])
    assert s2["fly_up"] is False and s2["fly_ups"] == 0


def test_a_campaign_flies_an_overlays_gain_schedule_as_its_replay(
    tmp_path, capsys, monkeypatch, aircraft, terrain, reference_table
):
    """The shipped tuned overlay's wind600 entry is a gain schedule (tf_core.schedule): a batch of
    wind600 starts 500-700 ft high flies it (no contact: the paper's weights alone dive into the
    ground from 600 ft), records it in run.json, and the scalar replay of a flight equals its row."""
    from tf_core.config import config_dir

    world = World(aircraft, terrain, reference_table)
    monkeypatch.setattr(campaign_cli, "_world_factory", lambda reference=True: world)
    doc = {
        "name": "schedule",
        "scenario": "wind600",
        "flights": 3,
        "seed": 5,
        "batch_size": 3,
        "max_flight_time_s": 15.0,
        "initial": {"altitude_ft": {"dist": "uniform", "low": 500.0, "high": 700.0}},
    }
    path = tmp_path / "schedule.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    overlay = config_dir() / "overlays" / "tuned.yaml"
    out = tmp_path / "run"
    args = ["run", str(path), "--out", str(out), "--overlay", str(overlay), "--no-progress", "--json"]
    assert campaign_cli.main(args) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["ground_contacts"] == 0
    flown = json.loads((out / "run.json").read_text())["options"]["controller_overlay"]
    assert flown == load_overlay(overlay, "wind600") and flown["schedule_far_ft"] > flown["schedule_near_ft"]
    t = pq.read_table(out / "flights.parquet").to_pydict()
    assert campaign_cli.main(["replay", str(out), "--flight", "2", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["campaign_row_diffs"]["min_clearance_ft"] <= 1e-6
    assert rep["row"]["min_clearance_ft"] == pytest.approx(t["min_clearance_ft"][2], abs=1e-6)


def test_a_campaign_over_another_terrain_keeps_it_for_replay_and_resume(tmp_path, capsys, aircraft):
    """tf-campaign run --terrain: the flights fly over that terrain with a reference generated over it;
    run.json keeps the file and its content hash, the summary names it, a replay flies over it (its
    row again), a resume without it is refused, and a terrain file changed since is refused by name."""
    import shutil

    from tf_core.config import config_dir

    src = config_dir() / "terrain_profiles"
    terrain_dir = tmp_path / "terrain"
    terrain_dir.mkdir()
    for name in ("ridges_profile.yaml", "ridges.csv"):
        shutil.copyfile(src / name, terrain_dir / name)
    terrain_file = terrain_dir / "ridges_profile.yaml"
    path = _campaign(tmp_path)
    out = tmp_path / "run"
    args = ["run", str(path), "--out", str(out), "--terrain", str(terrain_file), "--no-progress", "--json"]
    assert campaign_cli.main(args) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["terrain"] == str(terrain_file.resolve())
    assert f"Terrain: {terrain_file.resolve()}" in (out / "summary.md").read_text()
    kept = json.loads((out / "run.json").read_text())["options"]["terrain"]
    assert kept["file"] == str(terrain_file.resolve()) and len(kept["sha256"]) == 64
    t = pq.read_table(out / "flights.parquet").to_pydict()
    assert campaign_cli.main(["replay", str(out), "--flight", "1", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["campaign_row_diffs"]["min_clearance_ft"] <= 1e-6
    # the default terrain gives another lowest clearance: the replay did fly over the campaign's
    default = tmp_path / "default"
    assert campaign_cli.main(["run", str(path), "--out", str(default), "--no-progress", "--json"]) == 0
    capsys.readouterr()
    t_default = pq.read_table(default / "flights.parquet").to_pydict()
    assert abs(t_default["min_clearance_ft"][1] - t["min_clearance_ft"][1]) > 1.0
    assert campaign_cli.main(["run", str(path), "--out", str(out), "--no-progress"]) == 2
    assert "other options" in capsys.readouterr().err
    csv = terrain_dir / "ridges.csv"
    csv.write_text(csv.read_text().replace("\n0.0,", "\n0.0,1", 1), encoding="utf-8")
    assert campaign_cli.main(["replay", str(out), "--flight", "1"]) == 2
    err = capsys.readouterr().err
    assert "that file now holds another terrain" in err and str(terrain_file.resolve()) in err
