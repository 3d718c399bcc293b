"""Campaign summary: P(ground contact) with its 95 % Clopper-Pearson interval, percentiles, worst flights."""

from __future__ import annotations

import math

import numpy as np

PERCENTILES = (0.1, 1.0, 5.0, 50.0)
"""Percentiles (in %) of the minimum clearance and the minimum height above the reference."""
WORST = 10


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a binomial proportion k / n (scipy.stats.beta)."""
    from scipy.stats import beta

    a = 1.0 - confidence
    lo = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi


def summarize(table, spec, total: int) -> dict:
    """The summary of the finished flights (``table``: pyarrow Table of the per-flight rows)."""
    cols = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    n = len(cols["flight"])
    k = int(np.sum(cols["contact"]))
    lo, hi = clopper_pearson(k, n) if n else (math.nan, math.nan)
    ended, counts = np.unique(cols["ended"], return_counts=True)

    def pct(x):
        return {f"p{p:g}": float(np.percentile(x, p)) for p in PERCENTILES}

    worst = np.argsort(cols["min_clearance_ft"], kind="stable")[:WORST]
    dispersed = [key.replace(".", "_") for key in spec.dispersed]
    return {
        "campaign": spec.name,
        "scenario": spec.scenario.name,
        "flights_done": n,
        "flights_total": total,
        "complete": n == total,
        "seed": spec.seed,
        "ground_contacts": k,
        "p_ground_contact": k / n if n else math.nan,
        "p_ground_contact_95ci": [lo, hi],
        "min_clearance_ft": pct(cols["min_clearance_ft"]),
        "min_dh_ft": pct(cols["min_dh_ft"]),
        "ended": {str(e): int(c) for e, c in zip(ended, counts, strict=True)},
        "fp_not_converged_flights": int(np.sum(cols["fp_not_converged"] > 0)),
        "fp_iterations_max": int(np.max(cols["fp_iterations_max"])),
        "fly_up": bool(spec.fly_up),
        **_fly_ups(cols),
        "worst_flights": [
            {
                "flight": int(cols["flight"][i]),
                "min_clearance_ft": float(cols["min_clearance_ft"][i]),
                "min_clearance_x_ft": float(cols["min_clearance_x_ft"][i]),
                "min_dh_ft": float(cols["min_dh_ft"][i]),
                "contact_depth_ft": None
                if math.isnan(cols["contact_depth_ft"][i])
                else float(cols["contact_depth_ft"][i]),
                **{c: float(cols[c][i]) for c in dispersed},
            }
            for i in worst
        ],
        "distributions": spec.to_dict()["distributions"],
        # flights per code that ran the plant (a table from before the column: none counted)
        "plant_code": {
            str(c): int(k)
            for c, k in zip(*np.unique(cols.get("plant_code", []), return_counts=True), strict=True)
        },
    }


def _fly_ups(cols: dict) -> dict:
    """Fly-up counts (columns of tf_core.campaign.run.FLY_UP_COLUMNS; zeros for a table without)."""
    if "fly_ups" not in cols:
        return {
            "fly_ups": 0,
            "flights_with_fly_up": 0,
            "fly_up_samples": 0,
            "min_predicted_clearance_ft": None,
        }
    pred = np.asarray(cols["min_predicted_clearance_ft"], float)
    return {
        "fly_ups": int(np.sum(cols["fly_ups"])),
        "flights_with_fly_up": int(np.sum(np.asarray(cols["fly_ups"]) > 0)),
        "fly_up_samples": int(np.sum(cols["fly_up_samples"])),
        "min_predicted_clearance_ft": float(np.nanmin(pred)) if np.isfinite(pred).any() else None,
    }


def summary_markdown(s: dict) -> str:
    lo, hi = s["p_ground_contact_95ci"]
    lines = [
        f"# Campaign {s['campaign']} (scenario {s['scenario']}, seed {s['seed']})",
        "",
        f"Terrain: {s.get('terrain') or 'the default (config/terrain.yaml)'}",
        "",
        f"Flights: {s['flights_done']} of {s['flights_total']}" + ("" if s["complete"] else " (incomplete)"),
        "",
        f"P(ground contact) = {s['ground_contacts']}/{s['flights_done']} = {s['p_ground_contact']:.4f}, "
        f"95 % Clopper-Pearson interval [{lo:.4f}, {hi:.4f}]",
        "",
        "| percentile | min clearance over ground, ft | min height above reference, ft |",
        "| --- | --- | --- |",
    ]
    for key in s["min_clearance_ft"]:
        lines.append(f"| {key[1:]} % | {s['min_clearance_ft'][key]:.1f} | {s['min_dh_ft'][key]:.1f} |")
    if s.get("fly_up"):
        mp = s["min_predicted_clearance_ft"]
        lines += [
            "",
            f"Fly-up protection on: {s['fly_ups']} fly-ups in {s['flights_with_fly_up']} flights, "
            f"{s['fly_up_samples']} control periods with the monitor's command; lowest predicted recovery "
            f"clearance {'-' if mp is None else format(mp, '.1f')} ft",
        ]
    lines += ["", "Ends: " + ", ".join(f"{k} {v}" for k, v in s["ended"].items()), ""]
    if s.get("plant_code"):
        lines += ["Plant periods run by: " + ", ".join(f"{k} {v}" for k, v in s["plant_code"].items()), ""]
    lines += ["Dispersions: " + "; ".join(f"{k} ~ {v}" for k, v in s["distributions"].items()), ""]
    lines += [
        "Worst flights (lowest clearance):",
        "",
        "| flight | min clearance ft | at x ft | min dh ft |",
        "| --- | --- | --- | --- |",
    ]
    for w in s["worst_flights"]:
        lines.append(
            f"| {w['flight']} | {w['min_clearance_ft']:.1f} | {w['min_clearance_x_ft']:.0f} "
            f"| {w['min_dh_ft']:.1f} |"
        )
    return "\n".join(lines) + "\n"
