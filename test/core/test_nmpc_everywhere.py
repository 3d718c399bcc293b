"""The NMPC peer wherever the paper's law flies: ``tf-paper --law nmpc`` and campaigns with ``law: nmpc``.

* a campaign with ``law: nmpc`` flies each flight on the scalar path with :class:`NmpcController`: its
  Parquet table has the law's columns plus the solve-time columns, every row is the flight flown
  directly (``simulate_sampled`` with an NMPC built here), and one process and a two-worker dask
  cluster give the same table;
* ``tf-paper --law nmpc`` flies case 2 with the NMPC in sampled mode and reports it like the law's runs
  (summary, report, figures), with the solve counts; the NMPC, unlike the paper's law, stays above
  the ground on case 2 (the law's paper-mode contact is in README's Results).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from tf_core.campaign.run import NMPC_COLUMNS, CampaignRun, World, execute
from tf_core.campaign.spec import BatchSetup, campaign_from_section
from tf_core.cli import paper_cli
from tf_core.errors import ConfigError
from tf_core.nmpc import NmpcController, NmpcParameters, NmpcProblem
from tf_core.paper import run_scenario
from tf_core.schema import Section
from tf_core.simulation import simulate_sampled
from tf_core.units import LENGTH_SCALE_FT

FLIGHT_S = 1.0


@pytest.fixture(scope="module")
def world(aircraft, terrain, reference_table):
    return World(aircraft, terrain, reference_table)


def _doc(**over):
    doc = {
        "name": "tnmpc",
        "scenario": "case1",
        "flights": 3,
        "seed": 5,
        "batch_size": 1,
        "max_flight_time_s": FLIGHT_S,
        "law": "nmpc",
        "nmpc": {"rate_hz": 20.0, "clearance": True, "clearance_margin_ft": 100.0},
        "initial": {"altitude_ft": {"dist": "uniform", "low": 0.0, "high": 1400.0}},
        "plant": {"cd0_factor": {"dist": "uniform", "low": 1.0, "high": 1.5}},
    }
    doc.update(over)
    return doc


def test_law_field_is_validated():
    spec = campaign_from_section(Section(_doc(), "t.yaml"))
    assert spec.law == "nmpc" and spec.nmpc["rate_hz"] == 20.0 and spec.to_dict()["law"] == "nmpc"
    plain = _doc(law="predictive")
    del plain["nmpc"]
    assert campaign_from_section(Section(plain, "t.yaml")).law == "predictive"
    with pytest.raises(ConfigError, match=r"t\.yaml.*law"):
        campaign_from_section(Section(_doc(law="mpc"), "t.yaml"))
    doc = _doc(law="predictive")
    with pytest.raises(ConfigError, match=r"nmpc.*only with law: nmpc"):
        campaign_from_section(Section(doc, "t.yaml"))
    with pytest.raises(ConfigError, match=r"nmpc\.rate_hz"):
        campaign_from_section(Section(_doc(nmpc={"rate_hz": 0.0}), "t.yaml"))


def test_nmpc_campaign_rows_are_the_direct_flights_on_one_process_and_two_workers(tmp_path, world):
    path = tmp_path / "tnmpc.yaml"
    path.write_text(yaml.safe_dump(_doc()))
    tables = []
    for out, workers in (("local", None), ("dask", 2)):
        run, spec, _ = CampaignRun.prepare(path, tmp_path / out, lambda reference=True: world)
        execute(run, spec, world, workers=workers, progress=False)
        table, profiles = run.assemble()
        tables.append(table)
    a, b = tables
    assert a.num_rows == 3 and profiles.shape[0] == 3
    assert set(NMPC_COLUMNS) <= set(a.column_names)
    for name in a.column_names:
        if name.startswith("solve_time_"):
            continue  # wall time: differs between the runs
        x, y = a.column(name).to_numpy(zero_copy_only=False), b.column(name).to_numpy(zero_copy_only=False)
        np.testing.assert_array_equal(x, y, err_msg=name)
    # Each row against the flight flown here, with an NMPC built here: 20 Hz, the scenario's 1 ms plant step.
    sc = spec.scenario
    for k in range(3):
        setup = BatchSetup(world.aircraft, world.reference, [spec.flight(k)], scalar=True)
        ctl = NmpcController(
            NmpcProblem(world.aircraft, NmpcParameters(clearance=True), world.terrain), world.reference
        )
        log = simulate_sampled(
            setup.plant, ctl, world.terrain, setup.initial, 20.0, 50, sc.stop_on_ground_contact, FLIGHT_S
        )
        arr = log.arrays()
        r = world.reference.at(arr["X"])
        min_dh = float(np.min(arr["h"] - r.h) * LENGTH_SCALE_FT)
        clr = float(np.min(arr["h"] * LENGTH_SCALE_FT - world.terrain.ground_ft(arr["X"] * LENGTH_SCALE_FT)))
        row = {n: a.column(n)[k].as_py() for n in a.column_names}
        print(
            f"flight {k}: dh0 {row['initial_altitude_ft']:.0f} ft, min dh {min_dh:.2f} ft, "
            f"clearance {clr:.2f} ft"
        )
        assert row["min_dh_ft"] == pytest.approx(min_dh, abs=1e-6)
        assert row["min_clearance_ft"] == pytest.approx(clr, abs=1e-6)
        st = ctl.statistics()
        print(f"  solves {st['solves']}, failed {st['failures']}, held {st['held']}")
        # Failed solves happen (held and counted, test_nmpc): the row counts the direct flight's.
        assert row["nmpc_solves"] == len(arr["X"]) == row["samples"] == st["solves"]
        assert row["nmpc_failures"] == st["failures"] and row["nmpc_held"] == st["held"]
        assert 0 < row["solve_time_median_us"] <= row["solve_time_p99_us"] <= row["solve_time_max_us"]
        assert row["fp_iterations_max"] >= 1  # the NMPC's SQP iterations in the law's column


def test_tf_paper_law_nmpc_flies_case2_in_sampled_mode(tmp_path, capsys, aircraft, terrain, reference_table):
    out = tmp_path / "paper"
    argv = ["--out", str(out), "--law", "nmpc", "--nmpc-rate", "20", "--scenario", "case2", "--json"]
    assert paper_cli.main(argv) == 0
    s = json.loads(capsys.readouterr().out)["case2"]
    print({k: s[k] for k in ("ended", "crashed", "min_ground_clearance_ft", "dy_f_ft", "nmpc")})
    assert s["law"] == "nmpc" and s["ended"] == "x_final" and not s["crashed"]
    n = s["nmpc"]
    assert n["rate_hz"] == 20.0 and n["plant_substeps"] == 50 and n["failures"] == 0
    assert n["solves"] > 1300  # 70 s at 20 Hz
    # The same flight through the core's API, independently of the CLI.
    direct = run_scenario("case2", aircraft, terrain, reference_table, law="nmpc", nmpc_rate_hz=20.0)
    assert s["dy_f_ft"] == pytest.approx(direct.metrics["dy_f_ft"], abs=1e-9)
    assert s["min_ground_clearance_ft"] > 100.0 and math.isfinite(s["dv_f_fps"])
    report = (out / "report.md").read_text()
    assert "Flown by the NMPC peer, not the paper's law" in report and "| case2 | 20 |" in report
    assert (out / "summary.json").is_file()  # figures need both cases of a figure; one scenario has none
    # NMPC options without the NMPC: one line, exit 2.
    assert paper_cli.main(["--out", str(tmp_path / "x"), "--nmpc-rate", "20", "--scenario", "case2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--law nmpc" in err[0]


def test_tf_campaign_run_law_option_flies_what_the_file_field_flies(tmp_path, monkeypatch, capsys, world):
    """``tf-campaign run --law nmpc --nmpc-rate 20 --nmpc-clearance`` on a file of the paper's law gives
    the rows of the same file with ``law: nmpc`` and those settings; the run directory keeps the
    option (a resume with another law is refused) and bad combinations are refused with one line."""
    from tf_core.cli import campaign_cli

    monkeypatch.setattr(campaign_cli, "_world_factory", lambda reference=True: world)
    doc = _doc(flights=2)
    (tmp_path / "field").mkdir()
    (tmp_path / "plain").mkdir()
    as_field = tmp_path / "field" / "tnmpc.yaml"
    as_field.write_text(yaml.safe_dump(doc))
    plain = dict(doc, law="predictive")
    del plain["nmpc"]
    as_option = tmp_path / "plain" / "tnmpc.yaml"
    as_option.write_text(yaml.safe_dump(plain))
    opt = ["--law", "nmpc", "--nmpc-rate", "20", "--nmpc-clearance", "--no-progress", "--json"]
    assert campaign_cli.main(["run", str(as_field), "--out", str(tmp_path / "a"), "--no-progress"]) == 0
    assert campaign_cli.main(["run", str(as_option), "--out", str(tmp_path / "b"), *opt]) == 0
    a = CampaignRun(tmp_path / "a").assemble()[0]
    b = CampaignRun(tmp_path / "b").assemble()[0]
    assert set(NMPC_COLUMNS) <= set(b.column_names)
    for name in a.column_names:
        if not name.startswith("solve_time_"):
            x, y = (t.column(name).to_numpy(zero_copy_only=False) for t in (a, b))
            np.testing.assert_array_equal(x, y, err_msg=name)
    spec = CampaignRun(tmp_path / "b").spec()
    assert spec.law == "nmpc" and spec.nmpc == {
        "rate_hz": 20.0,
        "clearance": True,
        "clearance_margin_ft": 100.0,
    }
    capsys.readouterr()
    refused = [
        ["run", str(as_option), "--out", str(tmp_path / "b"), "--no-progress"],  # resume, other law
        ["run", str(as_option), "--out", str(tmp_path / "c"), "--nmpc-rate", "20"],  # predictive law
        ["run", str(as_option), "--out", str(tmp_path / "d"), "--law", "nmpc", "--fly-up", "on"],
        ["run", str(as_option), "--out", str(tmp_path / "e"), "--law", "nmpc", "--nmpc-rate", "0"],
    ]
    for argv, why in zip(refused, ("--law", "only with --law nmpc", "fly-up", "--nmpc-rate 0"), strict=True):
        assert campaign_cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("tf-campaign: error:") and why in err and err.count("\n") == 1, err
