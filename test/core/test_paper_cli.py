"""``tf-paper`` on two scenarios: JSON on stdout only, progress on stderr, figures and report written.

The numbers checked are the issue's acceptance bounds (|dy_f| <= 0.1 ft and |dgamma_f| <= 0.001 deg
for case 1) and the paper's values carried through from the scenario files (Sec. IV: 0.07 ft,
4.8 ft/s, 0.0003 deg).
"""

from __future__ import annotations

import json

import pytest

from tf_core.cli.paper_cli import main

KEYS = (
    "dy_f_ft",
    "dv_f_fps",
    "dgamma_f_deg",
    "min_dh_ft",
    "min_ground_clearance_ft",
    "fp_one_iteration_share",
    "fp_max_iterations",
    "crashed",
)


@pytest.mark.slow
def test_tf_paper_json_figures_and_report(tmp_path, capsys):
    rc = main(["--out", str(tmp_path), "--json", "--scenario", "case1", "--scenario", "case2"])
    captured = capsys.readouterr()
    assert rc == 0
    result = json.loads(captured.out)  # stdout is exactly one JSON object
    assert list(result) == ["case1", "case2"]
    for name in result:
        assert all(k in result[name] for k in KEYS)
    c1 = result["case1"]
    assert abs(c1["dy_f_ft"]) <= 0.1 and abs(c1["dgamma_f_deg"]) <= 0.001
    assert c1["paper"] == {"dy_f_ft": 0.07, "dv_f_fps": 4.8, "dgamma_f_deg": 0.0003}
    assert result["case2"]["crashed"] is True and result["case2"]["min_ground_clearance_ft"] < 0.0
    assert "case1" in captured.err and "100%" in captured.err  # progress went to stderr
    # Figs. 1-3 need exactly these two cases; the others are skipped
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["fig1.png", "fig2.png", "fig3.png"]
    for p in tmp_path.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 20_000
    report = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "| case1 |" in report and "| 0.07 |" in report and "| 4.8 |" in report
    assert "Ground contact" in report and "38,633.74 ft" in report
    assert json.loads((tmp_path / "summary.json").read_text(encoding="utf-8")) == result


def test_tf_paper_unknown_scenario_exits_2(tmp_path, capsys):
    rc = main(["--out", str(tmp_path), "--scenario", "case9"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "--scenario 'case9': unknown; choose from case1, case2" in err


@pytest.mark.slow
def test_tf_paper_flies_an_overlays_model_error_estimate_in_sampled_mode_and_says_so(tmp_path, capsys):
    """The shipped tuned overlay's model-error entry carries bias_time_constant_s: tf-paper flies that
    scenario with the sampled loop at the scenario's rate (the estimate needs samples), reports it, and
    ends within the paper gains' terminal errors (-6.94 ft, -30.7 ft/s, -0.0010 deg)."""
    from tf_core.config import config_dir

    overlay = config_dir() / "overlays" / "tuned.yaml"
    rc = main(["--out", str(tmp_path), "--json", "--scenario", "model_error", "--overlay", str(overlay)])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    me = json.loads(captured.out)["model_error"]
    assert me["sampled"] == {
        "rate_hz": 100.0,
        "plant_substeps": 10,
        "bias_time_constant_s": 0.1,
        "why": "bias_time_constant_s = 0.1: the model-error estimate",
    }
    assert not me["crashed"] and me["min_dh_ft"] > -50.0
    assert abs(me["dy_f_ft"]) < 6.94 and abs(me["dv_f_fps"]) < 30.7 and abs(me["dgamma_f_deg"]) < 0.0010
    report = (tmp_path / "report.md").read_text("utf-8")
    assert "**Sampled mode, with the model-error estimate" in report
    why = "bias_time_constant_s = 0.1: the model-error estimate"
    assert f"model_error (100 Hz, 10 RK4 sub-steps; {why})" in report
