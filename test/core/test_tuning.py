"""tf-tune's core (tf_core.tuning), scenario overlays (tf_core.overlay) and the tf-tune CLI."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess

import numpy as np
import pytest

from tf_core.errors import ConfigError
from tf_core.overlay import apply_overlay, load_overlay, overlay_text
from tf_core.scenarios import load_scenario
from tf_core.tf_law import LawParameters, critical_q_h
from tf_core.tuning import (
    CONTACT_WEIGHT,
    damping_ratio_to_critical,
    dispersed_flights,
    pareto_front,
    score_metrics,
    settling_distance_ft,
)
from tf_core.units import LENGTH_SCALE_FT


def _m(label, crashed=False, min_dh=-10.0, settle=1000.0, dy=0.1, dv=1.0, dg=0.001, max_dh=10.0):
    return {
        "label": label,
        "crashed": crashed,
        "ended": "x_final",
        "min_dh_ft": min_dh,
        "settling_distance_ft": settle,
        "dy_f_ft": dy,
        "dv_f_fps": dv,
        "dgamma_f_deg": dg,
        "max_abs_dh_ft": max_dh,
    }


def test_score_is_lexicographic_contacts_then_undershoot_then_settling():
    clean = score_metrics([_m("a", min_dh=-300.0, settle=60_000.0)])
    crashed = score_metrics([_m("a", crashed=True, min_dh=-1.0, settle=0.0)])
    assert crashed.contacts == 1 and clean.contacts == 0
    assert crashed.value > clean.value  # one contact outweighs 300 ft of undershoot and 60 km to settle
    deep = score_metrics([_m("a", min_dh=-60.0, settle=0.0)])
    shallow = score_metrics([_m("a", min_dh=-50.0, settle=65_000.0)])  # 10 ft beat the whole x_f
    assert deep.value > shallow.value
    assert score_metrics([_m("a", settle=2000.0)]).value > score_metrics([_m("a", settle=1000.0)]).value
    assert crashed.value >= CONTACT_WEIGHT


def test_score_constraints_nominal_exact_and_terminal_errors_no_worse():
    base = {"case1": _m("case1", dy=1e-4, dv=0.003, dg=1e-6)}
    ok = score_metrics([_m("nominal", max_dh=1e-6), _m("case1", dy=0.005, dv=0.05, dg=1e-4)], base)
    assert ok.nominal_exact and ok.terminal_violations == 0.0  # all within the floors
    worse = score_metrics([_m("nominal", max_dh=1e-6), _m("case1", dy=0.02, dv=0.05, dg=1e-4)], base)
    assert worse.terminal_violations == pytest.approx(0.02 / 0.0101 - 1.0)  # 0.02 against 1e-4 + 0.01 ft
    # Larger errors: worse only by more than the floor (wind600: 0.6181 ft against the paper's 0.6161)
    base = {"wind600": _m("wind600", dy=0.6161, dv=-21.26, dg=-0.1484)}
    close = score_metrics([_m("wind600", dy=0.6181, dv=-20.65, dg=-0.1482)], base)
    assert close.terminal_violations == 0.0
    far = score_metrics([_m("wind600", dy=0.6361, dv=-20.65, dg=-0.1502)], base)
    assert far.terminal_violations == pytest.approx(0.6361 / 0.6261 - 1.0 + 0.1502 / 0.1494 - 1.0)
    inexact = score_metrics([_m("nominal", max_dh=0.5)], base)
    assert not inexact.nominal_exact and inexact.value > ok.value and worse.value > ok.value


def test_settling_distance(reference_table):
    X = reference_table.X[::50]
    ref = reference_table.at(X)
    x_ft = X * LENGTH_SCALE_FT
    dh_ft = np.where(x_ft < 10_000.0, 100.0, 5.0)
    arrays = {"X": X, "h": ref.h + dh_ft / LENGTH_SCALE_FT}
    d = settling_distance_ft(arrays, reference_table)
    assert 10_000.0 <= d <= 10_000.0 + np.max(np.diff(x_ft))
    assert settling_distance_ft({"X": X, "h": ref.h}, reference_table) == 0.0


def test_pareto_front_against_brute_force():
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 1, (60, 2))
    front = set(pareto_front(pts).tolist())
    brute = {
        i
        for i in range(len(pts))
        if not any((pts[j] <= pts[i]).all() and (pts[j] < pts[i]).any() for j in range(len(pts)))
    }
    assert front == brute


def test_damping_ratio_is_one_at_eq38():
    law = LawParameters(delta=0.005, q_h=critical_q_h(0.005, 2.0), q_gamma=2.0)
    assert damping_ratio_to_critical(law) == pytest.approx(1.0)
    assert damping_ratio_to_critical(LawParameters()) == pytest.approx(30_000.0 / 33_137.08, rel=1e-5)


def test_dispersed_flights_are_reproducible_and_in_their_ranges():
    a, b = dispersed_flights(9, seed=5), dispersed_flights(9, seed=5)
    assert [f.scenario for f in a] == [f.scenario for f in b]
    assert [f.scenario for f in a] != [f.scenario for f in dispersed_flights(9, seed=6)]
    for f in a:
        d = f.scenario.dispersion
        assert 0.0 <= d.altitude_ft <= 1400.0 and -100.0 <= d.speed_fps <= 557.5 and abs(d.gamma_deg) <= 10.0
        assert 0.7 <= f.scenario.cl_alpha_factor <= 1.0 and 1.0 <= f.scenario.cd0_factor <= 2.0
    assert sum(f.scenario.wind is not None for f in a) == 3


def test_overlay_round_trip_and_apply(tmp_path):
    path = tmp_path / "tuned.yaml"
    path.write_text(overlay_text({"delta": 0.01, "q_h": 5000.0}, "test", {"trial": 3}), encoding="utf-8")
    ctl = load_overlay(path)
    assert ctl == {"delta": 0.01, "q_h": 5000.0}
    sc = apply_overlay(load_scenario("wind600"), ctl)
    assert sc.law.delta == 0.01 and sc.law.q_h == 5000.0
    assert sc.law.q_gamma == load_scenario("wind600").law.q_gamma  # the rest stays the scenario's
    assert sc.dispersion == load_scenario("wind600").dispersion
    assert apply_overlay(sc, {}) is sc


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("controller: {delta: 0.0}", r"controller\.delta.*\(0, 1\]"),
        ("controller: {q_h: -1}", r"controller\.q_h"),
        ("controller: {qh: 1}", r"qh"),
        ("format: other/2\ncontroller: {}", r"format"),
    ],
)
def test_bad_overlay_names_the_file_and_field(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=match) as exc:
        load_overlay(path)
    assert "bad.yaml" in str(exc.value)


@pytest.mark.parametrize(
    "args",
    [["--trials", "0"], ["--workers", "0"], ["--scenario", "case9"], ["--bias-time-constant", "-1"]],
)
def test_tf_tune_bad_arguments_exit_2_with_one_line(tmp_path, args):
    proc = subprocess.run(
        [shutil.which("tf-tune"), "--out", str(tmp_path / "o"), "--no-report", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().startswith("tf-tune: error:") and len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_tf_tune_searches_resumes_and_writes_an_overlay(tmp_path):
    """Two trials on the nominal flight, then a resumed run to three: the SQLite study keeps them, and
    tuned.yaml is an overlay that tf_core.overlay loads; the first trial is the paper's gains."""
    out = tmp_path / "tune"
    base = [shutil.which("tf-tune"), "--out", str(out), "--workers", "1", "--dispersed", "0"]
    base += ["--scenario", "nominal", "--no-report"]
    for n in (2, 3):
        proc = subprocess.run([*base, "--trials", str(n)], capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr[-3000:]
    import optuna

    study = optuna.load_study(study_name="tf-tune", storage=f"sqlite:///{out / 'study.db'}")
    # The paper's gains and Eq. 38's starting points are enqueued first; those not yet flown wait.
    assert sum(t.state.is_finished() for t in study.trials) == 3
    first = study.trials[0]
    assert first.params["q_h"] == 30_000.0 and first.params["delta"] == 0.005
    assert first.user_attrs["contacts"] == 0 and first.user_attrs["nominal_exact"] is True
    ctl = load_overlay(out / "tuned.yaml")
    assert set(ctl) == {"delta", "q_h", "q_v", "q_gamma", "r_eta", "r_alpha"}
    baseline = json.loads((out / "baseline.json").read_text())
    assert set(baseline) == {"nominal"}
    # The study searched with the model-error estimate off: resuming it with it on would mix the two.
    proc = subprocess.run(
        [*base, "--trials", "4", "--bias-time-constant", "0.1"], capture_output=True, text=True, timeout=900
    )
    assert proc.returncode == 2 and "searched with 0; give that, or another --study" in proc.stderr
    proc = subprocess.run(
        [*base, "--trials", "1", "--bias-time-constant", "0.1", "--study", "with-estimate"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert load_overlay(out / "tuned.yaml")["bias_time_constant_s"] == 0.1  # the overlay carries it
    # A study of one set is not resumed as a gain schedule, and a schedule study writes its far weights
    # and band, to be laid over each scenario's own weights.
    proc = subprocess.run([*base, "--trials", "4", "--schedule"], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 2 and "searched one set; leave out --schedule" in proc.stderr
    proc = subprocess.run(
        [*base, "--trials", "1", "--schedule", "--study", "schedule"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    ctl = load_overlay(out / "tuned.yaml")
    assert ctl["schedule_near_ft"] == 50.0 and ctl["schedule_far_ft"] == 150.0  # the first, enqueued trial
    assert ctl["far_q_h"] == 30_000.0 and "q_h" not in ctl


def test_report_tables_and_pareto_figure(tmp_path):
    """The report writer on a small stored study, with the flights replaced by made-up metrics (the
    real flights are the slow test's business): tables, P(contact) interval, JSON and the PNG."""
    import argparse

    import optuna

    from tf_core.cli.tune_cli import _wilson
    from tf_core.cli.tune_report import write_report
    from tf_core.tuning import SEARCH_SPACE, law_from_trial_params

    study = optuna.create_study(storage=f"sqlite:///{tmp_path / 's.db'}", study_name="t")
    rng = np.random.default_rng(1)
    for i in range(6):
        t = study.ask(
            {
                k: optuna.distributions.FloatDistribution(lo, hi, log=True)
                for k, (lo, hi) in SEARCH_SPACE.items()
            }
        )
        attrs = {
            "contacts": int(i % 3 == 0),
            "worst_undershoot_ft": float(rng.uniform(5, 300)),
            "mean_settling_ft": float(rng.uniform(1e3, 3e4)),
            "nominal_exact": True,
            "terminal_violations": 0.0,
        }
        for k, v in attrs.items():
            t.set_user_attr(k, v)
        study.tell(t, float(i))
    best = study.trials[1]
    law = law_from_trial_params(best.params)
    args = argparse.Namespace(
        report_flights=3, seed=1, workers=1, dispersed=2, substeps=1, scenario=None, report_substeps=None
    )
    report = write_report(
        tmp_path,
        study,
        best,
        law,
        "unused.csv",
        args,
        _SerialContext(),
        _fake_fly_job,
        _wilson,
    )
    rows = report["results"]
    assert set(rows) == {
        f"{g} gains, {w} protection" for g in ("paper", "tuned") for w in ("with", "without")
    }
    camp = rows["paper gains, without protection"]["campaign"]
    assert camp["flights"] == 3 and camp["contacts"] == 3 and camp["p_contact_95"][0] > 0.3
    assert rows["tuned gains, with protection"]["campaign"]["contacts"] == 0
    md = (tmp_path / "report.md").read_text()
    assert "P(contact)" in md and "Q_h / Q_h,crit" in md
    # how each scenario meets x_f, beside its terminal errors
    assert "| Δy rate at x_f, ft/s | last 10 %: max abs Δy, ft |" in md
    assert "| 0.01 | 0.1 | 0 | -28.9 | 15.1 |" in md and "| 0.01 | 0.1 | 0 | 0.001 | 0.01 |" in md
    assert (tmp_path / "pareto.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "report.json").read_text())["best_trial"] == 1
    assert "model-error estimate" not in md
    # The same report for gains searched with the model-error estimate says so.
    write_report(
        tmp_path,
        study,
        best,
        dataclasses.replace(law, bias_time_constant_s=0.1),
        "unused.csv",
        args,
        _SerialContext(),
        _fake_fly_job,
        _wilson,
    )
    md = (tmp_path / "report.md").read_text()
    assert "fly with the model-error estimate (`bias_time_constant_s` = 0.1 s" in md
    # A gain schedule (tf-tune --schedule): the trials' parameters are far_* and the band; the report
    # shows the far weights, the band, and the far law's Q_h / Q_h,crit.
    from tf_core.tuning import schedule_from_trial_params, schedule_search_space

    space = schedule_search_space()
    sched_study = optuna.create_study(storage=f"sqlite:///{tmp_path / 's2.db'}", study_name="t")
    for i in range(3):
        t = sched_study.ask(
            {k: optuna.distributions.FloatDistribution(lo, hi, log=True) for k, (lo, hi) in space.items()}
        )
        for k, v in {"contacts": 0, "worst_undershoot_ft": 20.0 + i, "mean_settling_ft": 8000.0}.items():
            t.set_user_attr(k, v)
        sched_study.tell(t, float(i))
    best = sched_study.trials[0]
    law = schedule_from_trial_params(best.params)
    assert law["schedule_far_ft"] == best.params["schedule_near_ft"] + best.params["schedule_width_ft"]
    report = write_report(
        tmp_path, sched_study, best, law, "u.csv", args, _SerialContext(), _fake_fly_job, _wilson
    )
    assert report["tuned"]["far_q_h"] == best.params["far_q_h"]
    far = LawParameters(
        delta=best.params["far_delta"], q_h=best.params["far_q_h"], q_gamma=best.params["far_q_gamma"]
    )
    assert report["tuned_q_h_over_critical"] == pytest.approx(damping_ratio_to_critical(far))
    md = (tmp_path / "report.md").read_text()
    assert f"| tuned schedule, far weights (\\|Δy\\| ≥ {law['schedule_far_ft']:.4g} ft) |" in md
    assert "The tuned gains are a gain schedule" in md


def _fake_fly_job(job):
    _ref, flight, law, protected, _sub = job
    crashed = law is None and not protected and flight.label.startswith("dispersed")
    return {
        "label": flight.label,
        "crashed": crashed,
        "ended": "x_final",
        "min_dh_ft": -10.0,
        "min_ground_clearance_ft": 190.0,
        "settling_distance_ft": 5000.0,
        "dy_f_ft": 0.01,
        "dv_f_fps": 0.1,
        "dgamma_f_deg": 0.0,
        "dy_rate_f_fps": -28.9 if flight.label.startswith("wind") else 0.001,
        "max_abs_dh_end_ft": 15.1 if flight.label.startswith("wind") else 0.01,
        "fly_ups": 1 if protected else None,
    }


class _SerialContext:
    """Stands in for a multiprocessing context: the report's flights run in this process."""

    class Pool:
        def __init__(self, _workers):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def imap(self, fn, jobs):
            return map(fn, jobs)
