"""``tf-tune``: search the law's weights with Optuna and report paper against tuned gains.

    tf-tune --out DIR [--trials N] [--storage URL] [--study NAME] [--workers N] [--dispersed K]
            [--seed S] [--substeps N] [--report-flights K] [--schedule] [--bias-time-constant S]
            [--no-report] [--json]

Each trial flies the scoring set (the six scenarios of Sec. IV in sampled mode plus ``--dispersed``
flights drawn around them; :func:`tf_core.tuning.score_flights`) with the trial's weights and is
scored lexicographically: ground contacts, then the worst undershoot below the reference, then the
settling distance, with nominal tracking exact and the paper scenarios' terminal errors no worse than
the paper gains' as constraints (``--schedule``: the trial is a gain schedule, :mod:`tf_core.schedule`,
its far weights and band laid over each scenario's own weights). The study lives in ``--storage``
(default: SQLite ``DIR/study.db``), so a stopped run resumes where it stopped and several machines can
share one study (any Optuna storage URL); ``--workers`` processes run trials in parallel on it.
Progress goes to stderr.

Writes into DIR: ``tuned.yaml`` (the best weights as a scenario overlay for ``tf-paper --overlay``,
``tf-fly --overlay``, :func:`tf_core.overlay.apply_overlay`), ``report.md`` and ``report.json`` (paper
gains against tuned gains, each without and with fly-up protection, on the six scenarios and on
``--report-flights`` dispersed flights of another seed: contacts, P(contact) with its 95 % Wilson
interval, worst undershoot, settling distance, terminal errors), and ``pareto.png`` (every trial's
worst undershoot against settling distance with the Pareto front, and against Q_h / Q_h,crit with the
critical damping of Eq. 38 marked). Exit status 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import sys
import time
from pathlib import Path

from ..errors import TfCoreError
from ..parameters import LAW, SIMULATION

PROTECTION_LABELS = ("without protection", "with protection")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tf-tune", description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="output directory (created if missing)")
    p.add_argument("--trials", type=int, default=40, help="trials the study should have in all (default 40)")
    p.add_argument("--storage", default=None, help="Optuna storage URL (default sqlite:///DIR/study.db)")
    p.add_argument("--study", default="tf-tune", help="study name (default tf-tune)")
    p.add_argument("--workers", type=int, default=2, help="processes running trials in parallel (default 2)")
    p.add_argument(
        "--dispersed", type=int, default=2, help="dispersed flights in the scoring set (default 2)"
    )
    p.add_argument(
        "--scenario",
        action="extend",
        nargs="+",
        metavar="NAME",
        help="paper scenarios in the scoring set (default: all but nominal, which the report flies; its "
        "tracking is exact for any weights, the law returning r* where every error is zero)",
    )
    p.add_argument("--seed", type=int, default=14, help="seed of the sampler and the dispersed flights")
    p.add_argument(
        "--substeps",
        type=int,
        default=1,
        help="plant RK4 sub-steps per control period while searching (default 1; the report flies 10)",
    )
    p.add_argument(
        "--report-flights",
        type=int,
        default=12,
        help="dispersed flights of the report's campaign (default 12)",
    )
    p.add_argument(
        "--report-substeps",
        type=int,
        default=None,
        help="plant RK4 sub-steps per period of the report's flights (default: the scenarios' own, 10)",
    )
    p.add_argument(
        "--bias-time-constant",
        type=float,
        default=BIAS.default,
        help=f"{BIAS.text} (held fixed while the weights are searched; default 0)",
    )
    p.add_argument(
        "--schedule",
        action="store_true",
        help="search a gain schedule (tf_core.schedule): each scenario keeps its own weights near the "
        "reference; the far weights and the band's edges are searched",
    )
    p.add_argument("--no-report", action="store_true", help="only search; write tuned.yaml")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    return p


SUBSTEPS = SIMULATION["substeps"]
BIAS = LAW["bias_time_constant_s"]
SCHEDULE_SEED_BAND = {"schedule_near_ft": 50.0, "schedule_width_ft": 100.0}
"""``--schedule``: the band of the enqueued first trials, ft (near edge, width)."""


def _check(args: argparse.Namespace) -> None:
    for name, lo, hi in (
        ("trials", 1, 100_000),
        ("workers", 1, 64),
        ("dispersed", 0, 10_000),
        ("substeps", SUBSTEPS.lo, SUBSTEPS.hi),  # the scenarios' range (tf_core.parameters)
        ("report_flights", 0, 10_000),
    ):
        v = getattr(args, name)
        if not lo <= v <= hi:
            raise TfCoreError(f"--{name.replace('_', '-')} = {v}: allowed range [{lo}, {hi}]")
    BIAS.check_option("--bias-time-constant", args.bias_time_constant)


# --- worker side: one process flies flights against a reference saved by the parent -------------------

_WORLD: dict = {}


def _world(reference_csv: str):
    if _WORLD.get("path") != reference_csv:
        from ..config import load_aircraft, load_terrain
        from ..reference import ReferenceTable

        _WORLD.update(
            path=reference_csv,
            aircraft=load_aircraft(),
            terrain=load_terrain(),
            reference=ReferenceTable.load(reference_csv),
        )
    return _WORLD["aircraft"], _WORLD["terrain"], _WORLD["reference"]


def _fly_job(job: tuple) -> dict:
    from ..protection import FlyUpParameters
    from ..tuning import fly

    reference_csv, flight, law, protected, substeps, *stop = job
    aircraft, terrain, reference = _world(reference_csv)
    protection = FlyUpParameters() if protected else None
    return fly(flight, law, aircraft, terrain, reference, protection, substeps, bool(stop and stop[0]))


def _run_trials(
    storage: str,
    study_name: str,
    n_trials: int,
    reference_csv: str,
    flights,
    baseline,
    substeps,
    bias_s,
    schedule=False,
):
    import optuna

    from .. import tuning
    from ..tf_law import LawParameters

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name=study_name, storage=storage)
    space = tuning.schedule_search_space() if schedule else tuning.SEARCH_SPACE

    def objective(trial):
        params = {k: trial.suggest_float(k, lo, hi, log=True) for k, (lo, hi) in space.items()}
        if schedule:
            law = tuning.schedule_from_trial_params(params, bias_s)
        else:
            law = tuning.law_from_trial_params(params, LawParameters(bias_time_constant_s=bias_s))
        results = [_fly_job((reference_csv, f, law, False, substeps, True)) for f in flights]
        score = tuning.score_metrics(results, baseline)
        for k, v in score.as_dict().items():
            trial.set_user_attr(k, v)
        return score.value

    study.optimize(objective, n_trials=n_trials)


# --- parent side ---------------------------------------------------------------------------------------


def _wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def run(args: argparse.Namespace) -> int:
    import optuna
    from tqdm import tqdm

    from ..config import load_aircraft, load_reference_problem, load_terrain
    from ..overlay import overlay_text
    from ..reference import ReferenceGenerator
    from ..tf_law import LawParameters, critical_q_h
    from ..tuning import (
        SCORING_SCENARIOS,
        SEARCH_SPACE,
        dispersed_flights,
        law_from_trial_params,
        paper_flights,
        schedule_from_trial_params,
        searched_weights,
        shown_law,
    )

    _check(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    storage = args.storage or f"sqlite:///{(out / 'study.db').resolve()}"
    six = paper_flights()
    chosen = args.scenario or list(SCORING_SCENARIOS)
    unknown = sorted(set(chosen) - {f.label for f in six})
    if unknown:
        raise TfCoreError(f"--scenario {unknown[0]!r}: choose from {', '.join(f.label for f in six)}")
    six = [f for f in six if f.label in chosen]
    reference_csv = out / "reference.csv"
    if not reference_csv.is_file():
        print("tf-tune: generating the reference trajectory ...", file=sys.stderr)
        aircraft, terrain = load_aircraft(), load_terrain()
        ReferenceGenerator(aircraft, terrain, load_reference_problem()).generate().save(reference_csv)
    ref = str(reference_csv)
    flights = six + dispersed_flights(args.dispersed, args.seed)
    ctx = multiprocessing.get_context("spawn")
    baseline_path = out / "baseline.json"
    if baseline_path.is_file():
        baseline = json.loads(baseline_path.read_text(encoding="utf-8"))
    else:
        print(f"tf-tune: the paper's gains on the {len(flights)} scoring flights ...", file=sys.stderr)
        with ctx.Pool(args.workers) as pool:
            jobs = [(ref, f, None, False, args.substeps) for f in flights]
            results = list(
                tqdm(pool.imap(_fly_job, jobs), total=len(jobs), desc="paper gains", file=sys.stderr)
            )
        baseline = {m["label"]: m for m in results}
        baseline_path.write_text(json.dumps(baseline, indent=1) + "\n", encoding="utf-8")
    paper_only = {k: v for k, v in baseline.items() if k in {f.label for f in six}}

    sampler = optuna.samplers.TPESampler(seed=args.seed)
    study = optuna.create_study(
        study_name=args.study, storage=storage, load_if_exists=True, direction="minimize", sampler=sampler
    )
    # A study searches with one model-error estimate setting; resuming it with another would mix them.
    held = study.user_attrs.get("bias_time_constant_s")
    if held is None:  # a new study, or one from before the option (which searched with it off)
        held = 0.0 if study.trials else args.bias_time_constant
        study.set_user_attr("bias_time_constant_s", held)
    if held != args.bias_time_constant:
        raise TfCoreError(
            f"--bias-time-constant {args.bias_time_constant:g}: study {args.study!r} in {storage} searched "
            f"with {held:g}; give that, or another --study"
        )
    scheduled = study.user_attrs.get("schedule")
    if scheduled is None:
        scheduled = False if study.trials else args.schedule
        study.set_user_attr("schedule", scheduled)
    if scheduled != args.schedule:
        raise TfCoreError(
            f"study {args.study!r} in {storage} searched {'a gain schedule' if scheduled else 'one set'}"
            f"; {'give' if scheduled else 'leave out'} --schedule, or another --study"
        )
    if not study.trials:
        # Start from the paper's gains (Eq. 52), so the best found is never worse than them,
        seeds = [{k: getattr(LawParameters(), k) for k in SEARCH_SPACE}]
        # and from Eq. 38's guideline: longer horizons, Q_h at or below its critical value.
        for delta, ratio, q_gamma in (
            (0.0075, 0.5, 1.0),
            (0.0075, 1.0, 2.0),
            (0.006, 0.7, 2.0),
            (0.01, 1.0, 4.0),
        ):
            guide = dict(seeds[0])
            guide.update(delta=delta, q_gamma=q_gamma, q_h=ratio * critical_q_h(delta, q_gamma))
            seeds.append(guide)
        for seed in seeds:  # a schedule: these as the far weights, over a 50-150 ft band
            if args.schedule:
                seed = {**{f"far_{k}": v for k, v in seed.items()}, **SCHEDULE_SEED_BAND}
            study.enqueue_trial(seed)
    base = LawParameters(bias_time_constant_s=args.bias_time_constant)
    done = sum(t.state.is_finished() for t in study.trials)
    todo = max(0, args.trials - done)
    if todo:
        per = [todo // args.workers + (i < todo % args.workers) for i in range(args.workers)]
        procs = [
            ctx.Process(
                target=_run_trials,
                args=(
                    storage,
                    args.study,
                    n,
                    ref,
                    flights,
                    paper_only,
                    args.substeps,
                    args.bias_time_constant,
                    args.schedule,
                ),
            )
            for n in per
            if n
        ]
        for p in procs:
            p.start()
        bar = tqdm(total=args.trials, initial=done, desc="trials", file=sys.stderr)
        while any(p.is_alive() for p in procs):
            time.sleep(2.0)
            n = sum(
                t.state.is_finished()
                for t in optuna.load_study(study_name=args.study, storage=storage).trials
            )
            bar.update(max(0, n - bar.n))
        bar.close()
        for p in procs:
            p.join()
        if any(p.exitcode for p in procs):
            raise TfCoreError("a trial worker failed (see its traceback above)")
    study = optuna.load_study(study_name=args.study, storage=storage)
    from ..tuning import refolded

    finished = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not finished:
        raise TfCoreError(f"study {args.study!r} in {storage} has no complete trial")
    best = min(finished, key=lambda t: refolded(t.user_attrs))
    if args.schedule:
        law = schedule_from_trial_params(best.params, args.bias_time_constant)
        what = "a gain schedule found by search: each scenario's own weights near the reference"
    else:
        law = law_from_trial_params(best.params, base)
        what = "the law's weights found by search (one set for every scenario)"
    shown = shown_law(law)
    tuned = searched_weights(shown)
    if shown.bias_time_constant_s > 0.0:
        tuned["bias_time_constant_s"] = shown.bias_time_constant_s
    (out / "tuned.yaml").write_text(
        overlay_text(
            tuned,
            f"tf-tune: {what}",
            {
                "study": args.study,
                "trial": best.number,
                "trials": len(study.trials),
                "score": refolded(best.user_attrs),
                **{
                    k: best.user_attrs.get(k) for k in ("contacts", "worst_undershoot_ft", "mean_settling_ft")
                },
            },
        ),
        encoding="utf-8",
    )
    print(
        f"tf-tune: best trial {best.number} (score {best.value:.6g}) -> {out / 'tuned.yaml'}", file=sys.stderr
    )
    if args.no_report:
        return 0
    from .tune_report import write_report

    report = write_report(out, study, best, law, ref, args, ctx, _fly_job, _wilson)
    if args.json:
        print(json.dumps(report))
    else:
        print((out / "report.md").read_text(encoding="utf-8"))
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except (TfCoreError, ValueError) as exc:
        print(f"tf-tune: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
