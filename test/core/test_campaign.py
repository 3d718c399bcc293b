"""Campaigns (tf_core.campaign, tf-campaign): validated files, seeds, scenarios reproduced exactly,
batch-size and worker independence, resume, the summary's interval."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from tf_core.campaign.results import clopper_pearson
from tf_core.campaign.run import CampaignRun, World, execute, fly_chunk, local_cluster, replay_flight
from tf_core.campaign.spec import PARAMS, campaign_from_section, load_campaign
from tf_core.cli import campaign_cli
from tf_core.errors import ConfigError
from tf_core.scenarios import load_scenario
from tf_core.schema import Section
from tf_core.simulation import simulate_sampled

DISPERSED = {
    "initial": {
        "altitude_ft": {"dist": "truncated_normal", "mean": 600.0, "std": 300.0, "low": 0.0, "high": 1400.0},
        "gamma_deg": {"dist": "normal", "mean": 0.0, "std": 3.0},
    },
    "plant": {"cl_alpha_factor": {"dist": "uniform", "low": 0.8, "high": 1.1}},
    "wind": {"amplitude_fps": {"dist": "uniform", "low": 0.0, "high": 60.0}},
    "turbulence": {"sigma_fps": 3.0},
    "sensors": {"altitude_noise_ft": 2.0},
    "actuators": {"alpha_frequency_rad_s": 8.0, "engine_lag_s": 0.5},
}


def _spec(**over):
    doc = {
        "name": "t",
        "scenario": "case1",
        "flights": 4,
        "seed": 11,
        "batch_size": 2,
        "max_flight_time_s": 0.3,
    }
    doc.update(DISPERSED)
    doc.update(over)
    return campaign_from_section(Section(doc, "t.yaml"))


@pytest.fixture(scope="module")
def world(aircraft, terrain, reference_table):
    return World(aircraft, terrain, reference_table)


@pytest.mark.parametrize(
    ("edit", "field", "message"),
    [
        ({"flights": 0}, "flights", "[1, 1e+07]"),
        ({"plant": {"cl_alpha_factor": 0.0}}, "plant.cl_alpha_factor", "(0, 10]"),
        (
            {"initial": {"altitude_ft": {"dist": "normal", "mean": 0, "std": 1e5}}},
            "initial.altitude_ft.std",
            "truncated_normal",
        ),
        (
            {"wind": {"phase_deg": {"dist": "uniform", "low": 10, "high": 5}}},
            "wind.phase_deg.high",
            "greater than low",
        ),
        ({"wind": {"phase_deg": {"dist": "gamma"}}}, "wind.phase_deg.dist", "'truncated_normal'"),
        ({"sensors": {"altitude_noise": 1.0}}, "sensors.altitude_noise", "unknown key"),
        ({"scenario": "case9"}, "scenario", "no such scenario"),
    ],
)
def test_campaign_files_are_validated(edit, field, message):
    with pytest.raises(ConfigError) as err:
        _spec(**edit)
    text = str(err.value)
    assert "t.yaml" in text and field in text and message in text


def test_shipped_campaign_loads():
    spec = load_campaign("paper_dispersions")
    assert spec.flights == 1000 and spec.scenario.name == "case1"
    assert "initial.altitude_ft" in spec.dispersed and "actuators.engine_lag_s" in spec.dispersed


def test_nmpc_comparison_campaign_loads():
    """The NMPC comparison's flights (benchmarks/compare_nmpc.py): 200 flights of 15 s about the
    nominal scenario, initial errors and plant factors dispersed, nothing else."""
    spec = load_campaign("nmpc_comparison")
    assert (spec.flights, spec.max_flight_time_s, spec.scenario.name) == (200, 15.0, "nominal")
    assert spec.stop_on_ground_contact
    assert set(spec.dispersed) == {
        "initial.altitude_ft",
        "initial.speed_fps",
        "initial.gamma_deg",
        "plant.cl_alpha_factor",
        "plant.cd0_factor",
    }


def test_flight_values_depend_on_the_root_seed_and_index_only():
    a, b = _spec(flights=4), _spec(flights=1000, batch_size=7)
    for k in range(4):
        assert a.flight(k).values == b.flight(k).values
    assert a.flight(0).values != a.flight(1).values
    assert _spec(seed=12).flight(0).values != a.flight(0).values


@pytest.mark.parametrize("name", ["case1", "model_error", "wind600"])
def test_fixed_campaign_flies_the_scenario_exactly(name, world, aircraft, terrain, reference_table):
    """A campaign that disperses nothing is its scenario, bit for bit (scalar replay), and its batch
    row is the scenario flight's to rounding."""
    spec = campaign_from_section(
        Section({"name": "f", "scenario": name, "flights": 1, "seed": 0, "max_flight_time_s": 2.0}, "f.yaml")
    )
    sc = load_scenario(name)
    log = simulate_sampled(
        sc.plant(aircraft),
        sc.controller(aircraft, reference_table),
        terrain,
        sc.initial_state(reference_table),
        100.0,
        10,
        sc.stop_on_ground_contact,
        2.0,
    )
    replay, row = replay_flight(spec, world, 0)
    a, b = log.arrays(), replay.arrays()
    for key in a:
        assert np.array_equal(a[key], b[key]), key
    batch = fly_chunk(spec, world, 0, 1)["columns"]
    assert batch["ended"][0] == row["ended"] == "time_limit"
    for key in ("min_dh_ft", "min_clearance_ft", "fp_iterations_max", "samples"):
        assert batch[key][0] == pytest.approx(row[key], rel=1e-12, abs=1e-9), key


def test_rows_do_not_depend_on_the_batch_size(world):
    one = fly_chunk(_spec(batch_size=4), world, 0, 4)["columns"]
    parts = [fly_chunk(_spec(batch_size=1), world, k, 1)["columns"] for k in range(4)]
    for key, col in one.items():
        joined = [p[key][0] for p in parts]
        if key == "ended":
            assert list(col) == joined
        else:
            np.testing.assert_array_equal(np.asarray(col), np.asarray(joined), err_msg=key)


def test_replay_equals_the_campaign_row(world):
    spec = _spec()
    cols = fly_chunk(spec, world, 0, 4)["columns"]
    for k in (1, 3):
        _, row = replay_flight(spec, world, k)
        for key in ("min_dh_ft", "min_clearance_ft", "dy_f_ft", "contact_depth_ft", "samples"):
            a, b = float(cols[key][k]), float(row[key])
            assert (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-6, key


def test_control_effort_columns_equal_flight_metrics(world, reference_table, terrain):
    """eta_rms and alpha_rms_deg of a row (FlightStats' running sums, sample by sample) equal
    tf_core.metrics.control_effort over the replay's time history (whole arrays), and the batch row
    the replay's to rounding."""
    from tf_core.metrics import flight_metrics

    spec = _spec()
    cols = fly_chunk(spec, world, 0, 4)["columns"]
    for k in (0, 2):
        log, row = replay_flight(spec, world, k)
        m = flight_metrics(log.arrays(), reference_table, terrain, log.ended, log.ground_contact)
        assert m["eta_rms"] > 1e-3 and m["alpha_rms_deg"] > 0.1  # dispersed: the law works off r*
        assert row["eta_rms"] == pytest.approx(m["eta_rms"], rel=1e-12)
        assert row["alpha_rms_deg"] == pytest.approx(m["alpha_rms_deg"], rel=1e-12)
        assert cols["eta_rms"][k] == pytest.approx(m["eta_rms"], rel=1e-9)
        assert cols["alpha_rms_deg"][k] == pytest.approx(m["alpha_rms_deg"], rel=1e-9)


def test_solve_times_record_every_controller_call_and_its_flights(world):
    """SolveTimes: one entry per control period; a batch's call counts the flights still flying
    (here two of four start below the ground and stop at their first sample), so the entries'
    flights add up to the samples of every flight."""
    from tf_core.stepper import SolveTimes

    low = {"altitude_ft": {"dist": "uniform", "low": -420.0, "high": 300.0}}
    spec = _spec(max_flight_time_s=0.5, ground_contact="stop", initial=low)
    times = SolveTimes()
    cols = fly_chunk(spec, world, 0, 4, solve_times=times)["columns"]
    samples = np.asarray(cols["samples"])
    assert set(samples.tolist()) == {1, 51}, samples  # two contacts at the first sample, two flew 0.5 s
    assert times.flights[0] == 4 and times.flights[1] == 2 and bool(np.all(np.diff(times.flights) <= 0))
    assert sum(times.flights) == int(samples.sum()) and len(times.times_s) == int(samples.max())
    assert all(t > 0.0 for t in times.times_s)
    np.testing.assert_allclose(times.per_flight_s(), np.array(times.times_s) / np.array(times.flights))
    one = SolveTimes()
    sc = load_scenario("case1")
    log = simulate_sampled(
        sc.plant(world.aircraft),
        sc.controller(world.aircraft, world.reference),
        world.terrain,
        sc.initial_state(world.reference),
        100.0,
        2,
        False,
        0.3,
        solve_times=one,
    )
    n = len(log.arrays()["X"])
    assert n == 31 and one.flights == [1] * n and len(one.times_s) == n


def test_a_run_with_chunks_of_an_older_version_still_assembles(tmp_path, world):
    """Chunks written before a column was added (here the control effort) assemble with the newer
    ones: the older rows get nulls in that column, nothing is lost."""
    import pyarrow as pa

    path = _write(tmp_path)
    run, spec, _ = CampaignRun.prepare(path, tmp_path / "run", lambda: world)
    for first, count in ((0, 2), (2, 2)):
        result = fly_chunk(spec, world, first, count)
        if first == 0:
            result = {**result, "columns": {k: v for k, v in result["columns"].items() if "rms" not in k}}
        run.write_chunk(first, result)
    table, profiles = run.assemble()
    assert table.num_rows == 4 and profiles.shape[0] == 4
    eta = table.column("eta_rms")
    assert eta.null_count == 2 and pa.compute.min(eta.slice(2)).as_py() > 0.0
    assert table.column("flight").to_pylist() == [0, 1, 2, 3]


def _same_table(a, b):
    """Equal column by column, bit for bit (NaN where no value: a flight that did not reach x_f)."""
    assert a.column_names == b.column_names and a.num_rows == b.num_rows
    for name in a.column_names:
        x, y = a.column(name).to_numpy(zero_copy_only=False), b.column(name).to_numpy(zero_copy_only=False)
        np.testing.assert_array_equal(x, y, err_msg=name)


def _write(tmp_path, **over):
    doc = {
        "name": "tcamp",
        "scenario": "case1",
        "flights": 4,
        "seed": 3,
        "batch_size": 2,
        "max_flight_time_s": 0.3,
    }
    doc.update(DISPERSED)
    doc.update(over)
    path = tmp_path / "tcamp.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_one_process_and_a_two_worker_cluster_give_identical_tables(tmp_path, world):
    path = _write(tmp_path)
    tables = []
    for out, workers in (("local", None), ("dask", 2)):
        run, spec, _ = CampaignRun.prepare(path, tmp_path / out, lambda reference=True: world)
        execute(run, spec, world, workers=workers, progress=False)
        table, _ = run.assemble()
        tables.append(table)
    _same_table(tables[0], tables[1])
    assert tables[0].num_rows == 4


def test_the_local_cluster_workers_run_without_the_sampling_profiler():
    import dask
    from dask.distributed import Client

    key = "distributed.worker.profile.enabled"
    before = dask.config.get(key)

    def profiled(dask_worker):
        return dask.config.get(key), "profile" in dask_worker.periodic_callbacks

    with local_cluster(1) as cluster, Client(cluster) as client:
        assert list(client.run(profiled).values()) == [(False, False)]
        client.restart()  # a worker its nanny starts again is configured alike
        assert list(client.run(profiled).values()) == [(False, False)]
    assert dask.config.get(key) == before  # the caller's own configuration is left as it was


def test_cli_run_resumes_and_summarises(tmp_path, capsys, world, monkeypatch):
    monkeypatch.setattr(campaign_cli, "_world_factory", lambda reference=True: world)
    path = _write(tmp_path)
    out = tmp_path / "run"
    assert campaign_cli.main(["run", str(path), "--out", str(out), "--no-progress", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    table = pq.read_table(out / "flights.parquet")
    assert table.num_rows == 4 and first["flights_done"] == 4
    assert {p.column for p in PARAMS} <= set(table.column_names)
    for png in ("fan_chart.png", "min_clearance_hist.png", "min_clearance_vs_params.png"):
        assert (out / png).stat().st_size > 1000
    # an interrupted run: one chunk lost; running again flies only that chunk and gives the same table
    chunk = sorted((out / "chunks").glob("*.parquet"))[1]
    chunk.unlink()
    mtime = sorted((out / "chunks").glob("*.parquet"))[0].stat().st_mtime_ns
    assert campaign_cli.main(["run", str(path), "--out", str(out), "--no-progress", "--json"]) == 0
    capsys.readouterr()
    assert sorted((out / "chunks").glob("*.parquet"))[0].stat().st_mtime_ns == mtime
    _same_table(pq.read_table(out / "flights.parquet"), table)
    assert first["plant_code"] == {"compiled": 4}  # auto, with a compiler here
    # a resume may change what runs the plant (how, not what): the same rows, the column says which
    sorted((out / "chunks").glob("*.parquet"))[1].unlink()
    argv = ["run", str(path), "--out", str(out), "--no-progress", "--json", "--model-code", "python"]
    assert campaign_cli.main(argv) == 0
    mixed = json.loads(capsys.readouterr().out)
    assert mixed["plant_code"] == {"compiled": 2, "python": 2}
    again = pq.read_table(out / "flights.parquet")
    assert again.column("plant_code").to_pylist() == ["compiled", "compiled", "python", "python"]
    keep = [n for n in table.column_names if n != "plant_code"]
    _same_table(again.select(keep), table.select(keep))
    # replay through the CLI matches its row
    assert campaign_cli.main(["replay", str(out), "--flight", "2", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["campaign_row_max_abs_diff"] <= 1e-6
    # a different file on the same directory is refused with one line, exit 2
    other = _write(tmp_path, seed=4)
    assert campaign_cli.main(["run", str(other), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another campaign file" in err[0]


def test_cli_bad_file_exits_2_naming_the_field(tmp_path, capsys):
    path = _write(tmp_path, flights=-1)
    assert campaign_cli.main(["run", str(path), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "flights" in err[0] and "tcamp.yaml" in err[0]


def test_clopper_pearson_against_closed_forms():
    # k = 0: upper = 1 - (alpha/2)^(1/n); k = n: lower = (alpha/2)^(1/n)
    lo, hi = clopper_pearson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 10), rel=1e-12)
    lo, hi = clopper_pearson(10, 10)
    assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / 10), rel=1e-12)
    lo, hi = clopper_pearson(5, 100)  # tabulated: [0.01643, 0.11284]
    assert lo == pytest.approx(0.016432, abs=2e-6) and hi == pytest.approx(0.112835, abs=2e-6)
