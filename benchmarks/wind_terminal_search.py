"""Search the law's weights for the wind cases' terminal errors alone, and say what the sets that meet
the other targets end with.

Issue 14 asks of tuned gains, on the wind with Δy(0) = 600 ft: no ground contact, at most 50 ft below
the reference, and terminal errors no worse than the paper gains'. ``tf-tune`` ranks its trials on all
of that together with the settling distance; this study drops the settling and scores each set on the
wind600 flight (sampled, 100 Hz, ``--substeps`` RK4 sub-steps, stopped at a ground contact) by its
terminal-error excess over the paper gains' (:func:`tf_core.tuning.score_metrics`'s
``terminal_violations``) plus 1,000 per contact and 10 per ft of undershoot beyond 50 ft. Optuna's
TPE (seeded) over :data:`tf_core.tuning.SEARCH_SPACE`, started from the paper's wind gains, tf-tune's
wind-class set and one stiff set; the study is in SQLite in ``--out`` (the same command resumes it).
Then it prints, over every study in ``--out``, how many sets stayed clear, within 50 ft and ended within
20 ft of the reference, and the smallest |Δγ_f| among them (Eq. 56: holding the altitude at x_f in
the -26 ft/s wind there takes Δγ_f = +1.36°), and writes ``summary.json``::

    python benchmarks/wind_terminal_search.py --trials 300 --seed 5 --out out/wind_terminal_search
    python benchmarks/wind_terminal_search.py --trials 0 --out out/wind_terminal_search   # summary only
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

UNDERSHOOT_LIMIT_FT = 50.0
"""Issue 14's bound below the reference, ft."""
TRACKING_FT = 20.0
"""A set "tracks" at x_f when it ends within this of the reference, ft."""
SEEDS = (
    # the paper's wind gains (config/scenarios/wind600.yaml)
    {"delta": 0.0025, "q_h": 5e5, "q_v": 1.0, "q_gamma": 2.0, "r_eta": 0.001, "r_alpha": 0.2},
    # tf-tune's wind-class set (config/overlays/tuned.yaml), rounded
    {"delta": 0.00749, "q_h": 2845.0, "q_v": 2.41, "q_gamma": 0.707, "r_eta": 3.7e-4, "r_alpha": 0.629},
    # a stiff set that meets the terminal errors on wind0 (where there is no dive to survive)
    {"delta": 0.001925, "q_h": 904827.0, "q_v": 2.278, "q_gamma": 2.4445, "r_eta": 5.0e-4, "r_alpha": 0.2702},
)


def search(out: Path, trials: int, seed: int, substeps: int) -> None:
    import optuna

    from tf_core.config import load_aircraft, load_reference_problem, load_terrain
    from tf_core.reference import ReferenceGenerator
    from tf_core.scenarios import load_scenario
    from tf_core.tuning import SEARCH_SPACE, TuningFlight, fly, law_from_trial_params, score_metrics

    aircraft, terrain = load_aircraft(), load_terrain()
    table = ReferenceGenerator(aircraft, terrain, load_reference_problem()).generate()
    flight = TuningFlight("wind600", load_scenario("wind600"))
    baseline = {flight.label: fly(flight, None, aircraft, terrain, table, substeps=substeps)}

    def objective(trial):
        p = {k: trial.suggest_float(k, lo, hi, log=True) for k, (lo, hi) in SEARCH_SPACE.items()}
        m = fly(
            flight,
            law_from_trial_params(p),
            aircraft,
            terrain,
            table,
            substeps=substeps,
            stop_on_contact=True,
        )
        s = score_metrics([m], baseline)
        trial.set_user_attr("m", {k: m[k] for k in ("dy_f_ft", "dv_f_fps", "dgamma_f_deg", "min_dh_ft")})
        excess = max(0.0, s.worst_undershoot_ft - UNDERSHOOT_LIMIT_FT)
        return s.terminal_violations + 1e3 * s.contacts + 10.0 * excess

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        sampler=optuna.samplers.TPESampler(seed=seed),
        storage=f"sqlite:///{out / f'study_{seed}.db'}",
        study_name="wind_terminal",
        load_if_exists=True,
    )
    if not study.trials:
        for p in SEEDS:
            study.enqueue_trial(p)
    t0 = time.time()
    from tqdm import tqdm

    with tqdm(total=trials, desc=f"seed {seed}", file=sys.stderr) as bar:

        def tick(_study, _trial):
            bar.update()

        study.optimize(objective, n_trials=trials, callbacks=[tick])
    print(f"seed {seed}: {trials} trials in {time.time() - t0:.0f} s", file=sys.stderr)


def summary(out: Path) -> dict:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    rows = []
    for db in sorted(out.glob("study_*.db")):
        study = optuna.load_study(study_name="wind_terminal", storage=f"sqlite:///{db}")
        rows += [(db.name, t) for t in study.trials if t.value is not None]
    clear = [(n, t) for n, t in rows if t.user_attrs["m"]["dy_f_ft"] is not None]
    within = [(n, t) for n, t in clear if t.user_attrs["m"]["min_dh_ft"] >= -UNDERSHOOT_LIMIT_FT]
    tracking = [(n, t) for n, t in within if abs(t.user_attrs["m"]["dy_f_ft"]) <= TRACKING_FT]
    met = [(n, t) for n, t in within if t.value == 0.0]

    def by_dgamma(r):
        return abs(r[1].user_attrs["m"]["dgamma_f_deg"])

    best = min(tracking, key=by_dgamma, default=None)
    closest = min(tracking, key=lambda r: r[1].value, default=None)

    def row(r):
        return (
            None
            if r is None
            else {"study": r[0], "trial": r[1].number, **r[1].user_attrs["m"], **r[1].params}
        )

    out_doc = {
        "trials": len(rows),
        "reached_x_f_without_contact": len(clear),
        "and_within_50_ft": len(within),
        "and_ending_within_20_ft": len(tracking),
        "meeting_every_target": len(met),
        "smallest_abs_dgamma_f_deg_of_those_ending_within_20_ft": row(best),
        "smallest_abs_dgamma_f_deg_within_50_ft": row(min(within, key=by_dgamma, default=None)),
        "best_score_of_those_ending_within_20_ft": row(closest),
    }
    (out / "summary.json").write_text(json.dumps(out_doc, indent=1) + "\n", encoding="utf-8")
    return out_doc


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--trials", type=int, default=300, help="trials to add to the study of --seed (0: summary)"
    )
    p.add_argument("--seed", type=int, default=5, help="TPE seed; each seed has its own study file")
    p.add_argument("--substeps", type=int, default=2, help="RK4 sub-steps per 100 Hz period (tf-tune's)")
    p.add_argument("--out", type=Path, default=Path("out/wind_terminal_search"))
    args = p.parse_args(argv)
    if args.trials < 0 or args.substeps < 1:
        p.error("--trials must be >= 0 and --substeps >= 1")
    args.out.mkdir(parents=True, exist_ok=True)
    if args.trials:
        search(args.out, args.trials, args.seed, args.substeps)
    print(json.dumps(summary(args.out), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
