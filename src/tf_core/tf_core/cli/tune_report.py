"""The report of ``tf-tune``: paper against tuned gains, without and with fly-up protection, and the
trials' Pareto front with the critical damping of Eq. 38 (see :mod:`tf_core.cli.tune_cli`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

GAINS = ("paper", "tuned")


def _fmt(v, spec=".3g") -> str:
    return "-" if v is None else format(v, spec)


def write_report(out: Path, study, best, law, ref: str, args, ctx, fly_job, wilson) -> dict:
    from tqdm import tqdm

    from ..tuning import (
        PAPER_SCENARIOS,
        damping_ratio_to_critical,
        dispersed_flights,
        paper_flights,
        searched_weights,
        shown_law,
    )

    six = paper_flights()
    campaign = dispersed_flights(args.report_flights, args.seed + 1000)
    flights = six + campaign
    jobs, keys = [], []
    for gains in GAINS:
        for protected in (False, True):
            for f in flights:
                jobs.append((ref, f, None if gains == "paper" else law, protected, args.report_substeps))
                keys.append((gains, protected, f.label))
    with ctx.Pool(args.workers) as pool:
        results = list(
            tqdm(pool.imap(fly_job, jobs), total=len(jobs), desc="report flights", file=sys.stderr)
        )
    by = dict(zip(keys, results, strict=True))
    rows = {}
    for gains in GAINS:
        for protected in (False, True):
            tag = f"{gains} gains, {'with' if protected else 'without'} protection"
            scen = {n: by[(gains, protected, n)] for n in PAPER_SCENARIOS}
            camp = [by[(gains, protected, f.label)] for f in campaign]
            k = sum(m["crashed"] for m in camp)
            lo, hi = wilson(k, len(camp))
            rows[tag] = {
                "scenarios": {
                    n: {
                        key: m[key]
                        for key in (
                            "crashed",
                            "min_dh_ft",
                            "min_ground_clearance_ft",
                            "settling_distance_ft",
                            "dy_f_ft",
                            "dv_f_fps",
                            "dgamma_f_deg",
                            "dy_rate_f_fps",
                            "max_abs_dh_end_ft",
                            "fly_ups",
                        )
                    }
                    for n, m in scen.items()
                },
                "campaign": {
                    "flights": len(camp),
                    "contacts": k,
                    "p_contact": k / len(camp) if camp else None,
                    "p_contact_95": [lo, hi],
                    "worst_undershoot_ft": max((-m["min_dh_ft"] for m in camp), default=None),
                    "mean_settling_ft": float(np.mean([m["settling_distance_ft"] for m in camp]))
                    if camp
                    else None,
                    "fly_ups": sum(m["fly_ups"] or 0 for m in camp),
                },
            }
    trials = [t for t in study.trials if t.value is not None and "contacts" in t.user_attrs]
    shown = shown_law(law)
    report = {
        "tuned": searched_weights(shown),
        "tuned_bias_time_constant_s": shown.bias_time_constant_s,
        # a schedule's damping is its far law's (near the reference each scenario keeps its own)
        "tuned_q_h_over_critical": damping_ratio_to_critical(shown.far() if shown.scheduled else shown),
        "paper_q_h_over_critical": damping_ratio_to_critical(six[2].scenario.law),
        "best_trial": best.number,
        "trials": len(trials),
        "results": rows,
    }
    (out / "report.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    chosen = report["tuned_q_h_over_critical"]
    _pareto_png(out / "pareto.png", trials, best, chosen, damping_ratio_to_critical)
    (out / "report.md").write_text(_markdown(report, args, len(campaign)), encoding="utf-8")
    return report


_WEIGHT_NAMES = {
    "delta": "delta",
    "q_h": "Q_h",
    "q_v": "Q_V",
    "q_gamma": "Q_gamma",
    "r_eta": "R1",
    "r_alpha": "R2",
}
"""The law's weights in the report's columns, with the paper's symbols."""


def _paper_exceptions() -> str:
    """The paper scenarios whose weights differ from Eq. 52's, as read from their files (e.g. the
    wind cases' delta 0.0025, Q_h 5e5, Q_gamma 2)."""
    from ..paper import PAPER_SCENARIOS
    from ..scenarios import load_scenario
    from ..tf_law import LawParameters

    base = LawParameters()
    groups: dict[str, list[str]] = {}
    for name in PAPER_SCENARIOS:
        law = load_scenario(name).law
        diff = ", ".join(
            f"{sym} {getattr(law, k):g}"
            for k, sym in _WEIGHT_NAMES.items()
            if getattr(law, k) != getattr(base, k)
        )
        if diff:
            groups.setdefault(diff, []).append(name)
    return "".join(f"; {', '.join(names)}: {diff}" for diff, names in groups.items())


def _estimate_note(report: dict) -> list[str]:
    tau = report.get("tuned_bias_time_constant_s", 0.0)
    if not tau:
        return []
    return [
        f"The tuned gains fly with the model-error estimate (`bias_time_constant_s` = {tau:g} s, "
        "`tf_core.model_error_aware`, not in the paper); the paper's gains without it.",
        "",
    ]


def _markdown(report: dict, args, n_campaign: int) -> str:
    from ..metrics import END_FRACTION
    from ..parameters import SIMULATION
    from ..tf_law import LawParameters
    from ..tuning import SCORING_SCENARIOS

    t = report["tuned"]
    end = f"{END_FRACTION * 100:g} %"
    paper = LawParameters()
    lines = [
        "# tf-tune report",
        "",
        f"Best of {report['trials']} trials (trial {report['best_trial']}); scoring set: "
        f"{', '.join(args.scenario or SCORING_SCENARIOS)} "
        f"and {args.dispersed} dispersed flights in sampled mode "
        f"({args.substeps} RK4 sub-step(s) per period). "
        f"This report re-flies at {SIMULATION['rate_hz'].default:g} Hz with "
        f"{args.report_substeps or SIMULATION['substeps'].default} RK4 sub-step(s) per period "
        "on the six scenarios "
        f"and on {n_campaign} dispersed flights of another seed "
        f"(`tuning.dispersed_flights`, seed {args.seed + 1000}).",
        "",
        "| weights | " + " | ".join(_WEIGHT_NAMES.values()) + " | Q_h / Q_h,crit (Eq. 38) |",
        "|" + " --- |" * (len(_WEIGHT_NAMES) + 2),
        f"| paper (Eq. 52{_paper_exceptions()}) | "
        + " | ".join(f"{getattr(paper, k):g}" for k in _WEIGHT_NAMES)
        + f" | {report['paper_q_h_over_critical']:.3f} |",
        _tuned_row(t, report["tuned_q_h_over_critical"]),
        "",
        *_schedule_note(t),
        *_estimate_note(report),
        "## The six scenarios",
        "",
        "| weights | scenario | contact | lowest below ref, ft | lowest above ground, ft | settling, ft "
        f"| Δy_f ft | Δv_f ft/s | Δγ_f deg | Δy rate at x_f, ft/s | last {end}: max abs Δy, ft "
        "| fly-ups |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for tag, row in report["results"].items():
        for n, m in row["scenarios"].items():
            lines.append(
                f"| {tag} | {n} | {'**yes**' if m['crashed'] else 'no'} | {m['min_dh_ft']:.1f} "
                f"| {m['min_ground_clearance_ft']:.1f} | {m['settling_distance_ft']:.0f} "
                f"| {_fmt(m['dy_f_ft'])} | {_fmt(m['dv_f_fps'])} | {_fmt(m['dgamma_f_deg'])} "
                f"| {_fmt(m['dy_rate_f_fps'])} | {_fmt(m['max_abs_dh_end_ft'])} "
                f"| {_fmt(m['fly_ups'], 'd')} |"
            )
    lines += [
        "",
        "## Dispersed campaign",
        "",
        "| weights | flights | contacts | P(contact) [95 % Wilson] | worst undershoot, ft "
        "| mean settling, ft | fly-ups |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for tag, row in report["results"].items():
        c = row["campaign"]
        lo, hi = c["p_contact_95"]
        lines.append(
            f"| {tag} | {c['flights']} | {c['contacts']} | {_fmt(c['p_contact'], '.2f')} "
            f"[{lo:.2f}, {hi:.2f}] | {_fmt(c['worst_undershoot_ft'], '.1f')} "
            f"| {_fmt(c['mean_settling_ft'], '.0f')} | {c['fly_ups']} |"
        )
    lines += [
        "",
        "The terminal errors are one sample. The Δy rate at x_f and the largest |Δy| over the last "
        f"{end} of the downrange (`tf_core.metrics.terminal_crossing`) show whether the flight "
        "has settled there or passes through the reference at x_f, as in Eq. 59's gusts: where a wind "
        "W_f blows at x_f, holding the altitude takes Δγ ≈ −W_f/V (Eq. 56), so a small Δγ_f there means "
        "a crossing.",
        "",
        "`pareto.png`: every trial's worst undershoot against its mean settling distance (Pareto front of "
        "the contact-free trials drawn), and against Q_h / Q_h,crit with Eq. 38's critical damping marked.",
        "",
    ]
    return "\n".join(lines)


def _tuned_row(t: dict, q_ratio: float) -> str:
    if "schedule_far_ft" not in t:
        weights = " | ".join(f"{t[k]:.4g}" for k in _WEIGHT_NAMES)
        return f"| tuned (one set for all) | {weights} | {q_ratio:.3f} |"
    return (
        f"| tuned schedule, far weights (\\|Δy\\| ≥ {t['schedule_far_ft']:.4g} ft) | "
        + " | ".join(f"{t['far_' + k]:.4g}" for k in _WEIGHT_NAMES)
        + f" | {q_ratio:.3f} |"
    )


def _schedule_note(t: dict) -> list[str]:
    if "schedule_far_ft" not in t:
        return []
    return [
        f"The tuned gains are a gain schedule (`tf_core.schedule`, not in the paper): within "
        f"{t['schedule_near_ft']:.4g} ft of the reference each scenario flies its own (the paper's) "
        f"weights, from {t['schedule_far_ft']:.4g} ft on the far weights above, and between the two "
        "solves' commands are blended linearly in |Δy|.",
        "",
    ]


def _trial_ratio(params: dict, ratio) -> float:
    """Q_h / Q_h,crit of a trial's (far) weights."""
    from ..tuning import SEARCH_SPACE, law_from_trial_params

    return ratio(law_from_trial_params({k: params.get(f"far_{k}", params.get(k)) for k in SEARCH_SPACE}))


def _pareto_png(path: Path, trials, best, chosen_ratio: float, ratio) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..tuning import pareto_front

    und = np.array([t.user_attrs.get("worst_undershoot_ft", np.nan) for t in trials], float)
    settle = np.array([t.user_attrs.get("mean_settling_ft", np.nan) for t in trials], float)
    contacts = np.array([t.user_attrs.get("contacts", 0) for t in trials], int)
    ratios = np.array([_trial_ratio(t.params, ratio) for t in trials], float)
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    ax = axes[0]
    clean = contacts == 0
    ax.scatter(settle[~clean], und[~clean], c="0.6", marker="x", s=20, label="trials with ground contact")
    sc = ax.scatter(
        settle[clean], und[clean], c=np.log10(ratios[clean]), cmap="viridis", s=25, label="no contact"
    )
    if clean.any():
        pts = np.column_stack([settle[clean], und[clean]])
        f = pareto_front(pts)
        ax.plot(pts[f, 0], pts[f, 1], "r-", lw=1.2, label="Pareto front (no contact)")
    ax.scatter(
        [best.user_attrs.get("mean_settling_ft")],
        [best.user_attrs.get("worst_undershoot_ft")],
        s=120,
        facecolors="none",
        edgecolors="r",
        label="chosen (best score)",
    )
    fig.colorbar(sc, ax=ax, label="log10 Q_h / Q_h,crit")
    ax.axhline(50.0, color="k", ls=":", lw=0.8, label="50 ft below the reference")
    ax.set_xlabel("mean settling distance, ft")
    ax.set_ylabel("worst undershoot below the reference, ft")
    ax.set_yscale("symlog", linthresh=10.0)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    ax.scatter(ratios[~clean], und[~clean], c="0.6", marker="x", s=20, label="ground contact")
    ax.scatter(ratios[clean], und[clean], c="C0", s=25, label="no contact")
    ax.axvline(1.0, color="r", ls="--", lw=1.0, label="critical damping, Eq. 38")
    ax.scatter(
        [chosen_ratio],
        [best.user_attrs.get("worst_undershoot_ft")],
        s=120,
        facecolors="none",
        edgecolors="r",
        label="chosen",
    )
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=10.0)
    ax.set_xlabel("Q_h / Q_h,crit = Q_h δ² / (2(√2 − 1) Q_γ)")
    ax.set_ylabel("worst undershoot below the reference, ft")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.savefig(path, dpi=100)
    plt.close(fig)
