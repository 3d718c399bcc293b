"""The summary of a ``tf-fly`` flight: scores, timing, input guards, the core comparison, outputs.

:func:`summarise` turns what :func:`tf_bringup.launch.run_nodes` left (the monitor's record, the
nodes' exit codes) into the summary: the tracking scores of :func:`tf_core.metrics.flight_metrics`,
the loops' timing, what the input guards refused, and in lock-step the comparison of every sample
with the core's sampled mode flown in-process on the same reference (``max_rel_diff_vs_core``,
:func:`tf_core.metrics.compare_logs`); with ``--out`` it writes ``summary.json``, ``flight.csv`` and
the figure ``flight.png``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from tf_core.config import load_aircraft
from tf_core.events import NORMAL_ENDS, Unfinished
from tf_core.interface import TOPIC_COMMAND, TOPIC_STATE
from tf_core.metrics import compare_logs, flight_metrics
from tf_core.parameters import Law, TimeMode
from tf_core.simulation import simulate_sampled
from tf_core.terrain import terrain_summary
from tf_ros.messages import LEVEL_ERROR

from .launch import DRAIN_MAX_S, RECORDER, NodeRun

EXIT_OK = 0
EXIT_FAILURE = 1
LOG_COLUMNS = ("t_s", "X", "h", "V", "gamma", "eta", "alpha", "eta_saturated", "alpha_saturated")
"""Columns of flight.csv (with fly-up protection also ``fly_up``, after them)."""


def summarise(args, scenario, aircraft, terrain, run: NodeRun) -> tuple[dict, int]:
    """The flight's summary and tf-fly's exit status (with ``--out``, the files written too)."""
    record, died, codes, lost = run.record, run.died, run.codes, run.lost
    final = record.final or {}
    if run.interrupted:
        unfinished = Unfinished.INTERRUPTED
    else:
        unfinished = Unfinished.TIMEOUT if died is None else Unfinished.NODE_FAILURE
    ended = final.get("event", unfinished)
    summary: dict = {"scenario": scenario.name, "mode": args.mode, "rate_hz": args.rate, "ended": ended}
    if run.interrupted:
        summary["error"] = Unfinished.INTERRUPTED
        return summary, run.exit_status
    lockstep = args.mode == TimeMode.LOCKSTEP
    missing = record.missing() if record.final is not None else []
    arrays = record.arrays(lockstep)
    if record.reference is None or len(arrays["X"]) == 0:
        # Nothing to score: no reference, or (lock-step) no state with the command that answered it.
        summary["error"] = died or _lacking(missing) or "no state with the command that answered it"
        summary["node_exit_codes"] = codes
        return summary, EXIT_FAILURE
    reference = record.reference
    plant = scenario.plant_aircraft(aircraft)
    summary.update(flight_metrics(arrays, reference, terrain, ended, record.ground_contact, plant))
    summary["terrain"] = terrain_summary(terrain)
    summary["flight_files"] = {k: str(v) if v else None for k, v in vars(args.files).items()}
    summary["ended"] = ended
    diag = record.last_diagnostics()
    wall = _timing(summary, arrays, diag, final, run)
    summary.update(_input_guards(record, diag, final, run.writer_alarms))
    summary["flight_wall_time_s"] = wall
    summary["max_rel_diff_vs_core"] = None
    if lockstep and getattr(args, "campaign", None):
        from .campaign_flight import compare_with_replay

        summary.update(compare_with_replay(args, reference, terrain, arrays))
    elif lockstep:
        summary.update(_compare_with_core(scenario, args, reference, terrain, arrays, aircraft))
    summary["node_exit_codes"] = codes
    if died:
        summary["error"] = died
    elif summary["compromised"]:
        summary["error"] = "compromised: " + "; ".join(summary["writer_alarms"])
    elif summary["rejected_total"]:
        summary["error"] = f"input refused: {summary['rejected_by_kind']}"
    summary["status_events"] = [s.get("event") for s in record.statuses]
    reasons = _failure_reasons(summary, ended, final, died, codes, lost, record.errors)
    if missing:
        reasons.append(f"{_lacking(missing)} (waiting up to {DRAIN_MAX_S:g} s after the final status)")
    if args.out and not args.no_record and not lost and not missing:
        reasons.extend(bag_gaps(Path(args.out) / "bag", record))
    if reasons:
        # Every failed flight says why (a flight that reached x_final can still fail: a node that did
        # not exit cleanly, a monitor that could not read a message, a bag left incomplete).
        summary["failure_reasons"] = reasons
        summary.setdefault("error", "; ".join(reasons))
    if lost:
        summary["recorder_error"] = lost[RECORDER]
    if record.errors:
        summary["monitor_errors"] = record.errors[:10]
    if args.out and not args.no_record:
        summary["bag"] = str(Path(args.out) / "bag")
    if args.out:
        _write_outputs(Path(args.out), summary, arrays, reference, terrain, scenario.name)
    return summary, EXIT_FAILURE if reasons else EXIT_OK


def bag_gaps(bag: Path, record) -> list[str]:
    """Whether the recorder kept the whole flight: the bag's count of states, and in lock-step of
    commands, against :meth:`FlightRecord.expected`; one line per shortfall (empty: none).

    The recorder's readers match the nodes' writers as the monitor's do, possibly after a short flight
    is over; the counts come from the bag's summary, so the check reads no message."""
    from tf_bag.errors import BagError
    from tf_bag.reader import Reader

    expected = record.expected()
    if expected is None:
        return []
    try:
        with Reader(bag) as reader:
            topics = reader.topics
    except (BagError, OSError) as exc:
        return [f"the bag {bag} cannot be read: {exc}"]
    out = []
    for topic, need in zip((TOPIC_STATE, TOPIC_COMMAND), expected, strict=True):
        have = topics[topic].message_count if topic in topics else 0
        if need is not None and have < need:
            out.append(f"the bag {bag} holds {have} {topic} messages of the flight's {need}")
    return out


def _lacking(missing: list[str]) -> str:
    """:meth:`FlightRecord.missing` as one line (empty if nothing is missing)."""
    return "the monitor's record lacks " + "; ".join(missing) if missing else ""


def _timing(summary: dict, arrays, diag: dict, final: dict, run: NodeRun) -> float:
    """Real-time factor, deadline misses, both loops' latency and jitter into ``summary``; returns the
    flight's wall time, s."""
    # The sim's own wall time from the start of the flight to its final status; the monitor's view
    # (first poll with a state to the final status) only if the sim gave none.
    wall = _num(final.get("wall_time_s")) or run.monitor_wall_s()
    summary["real_time_factor"] = _num(final.get("real_time_factor")) or (
        float(arrays["t_s"][-1] - arrays["t_s"][0]) / wall if wall > 0 else None
    )
    summary["deadline_misses"] = int(diag.get("deadline_misses", 0))
    summary["rejected_messages"] = int(diag.get("rejected_messages", 0))
    summary["solve_time_max_us"] = _num(diag.get("solve_time_max_us"))
    for key in ("latency_p99_us", "latency_max_us", "jitter_p99_us", "jitter_max_us"):
        summary[f"controller_{key}"] = _num(diag.get(key))
    for key in ("loop_deadline_misses", "loop_latency_p99_us", "loop_jitter_p99_us"):
        summary[f"sim_{key}"] = _num(final.get(key))
    summary.update(_loop_timing(diag, final))
    summary["stale_events"] = int(final.get("stale_events", 0))
    # what ran the model's equations (tf_core.compiled_plant): the sim's plant, the fly-up's prediction
    summary["sim_model_code"] = final.get("model_code", "")
    summary["fly_up_model_code"] = diag.get("fly_up_model_code", "")
    return wall


def _failure_reasons(summary, ended, final, died, codes, lost, monitor_errors) -> list[str]:
    """Why a flight failed, one line per reason (empty: it did not)."""
    reasons = []
    if ended not in NORMAL_ENDS:
        reasons.append(f"the flight ended {ended!r}, not one of {', '.join(NORMAL_ENDS)}")
    elif final.get("level") == str(LEVEL_ERROR):
        reasons.append(f"the final status {ended!r} has level ERROR: {final.get('message', '')}")
    if died:
        reasons.append(died)
    for name, code in codes.items():
        if name not in lost and code != 0:
            how = "was still running" if code is None else f"exited with status {code}"
            if code is not None and code < 0:
                how = f"was killed by signal {-code}"
            reasons.append(f"{name} {how} after the flight (expected 0 after SIGINT)")
    if monitor_errors:
        reasons.append(f"the monitor could not read {len(monitor_errors)} message(s): {monitor_errors[0]}")
    if summary.get("compromised"):
        reasons.append("compromised: " + "; ".join(summary.get("writer_alarms", [])))
    if summary.get("rejected_total"):
        reasons.append(f"input refused: {summary['rejected_by_kind']}")
    if lost:
        reasons.extend(lost.values())
    return reasons


LOOP_TIMING_PREFIXES = ("latency_p", "jitter_p", "stalls", "gc_", "os_scheduling", "ticks", "skipped_periods")


def _loop_timing(diag: dict, final: dict) -> dict:
    """Real time: both loops' percentiles, stalls and collector figures (controller_*, sim_loop_*)."""
    out = {}
    for key, value in diag.items():
        if key.startswith(LOOP_TIMING_PREFIXES):
            out[f"controller_{key}"] = (
                value if key in ("stalls_worst", "os_scheduling", "gc_mode") else _num(value)
            )
    for key, value in final.items():
        if key.startswith("loop_") or key == "os_scheduling":
            text = key.endswith(("stalls_worst", "gc_mode")) or key == "os_scheduling"
            out[f"sim_{key}"] = value if text else _num(value)
    return out


def _input_guards(record, diag: dict, final: dict, writer_alarms: list[str]) -> dict:
    """What the input guards refused, by node and kind, and whether a second writer appeared."""
    rejected = {
        f"controller_state_{k.removeprefix('rejected_')}": int(v)
        for k, v in diag.items()
        if k.startswith("rejected_") and k not in ("rejected_messages", "rejected_references")
    }
    rejected["controller_reference"] = int(diag.get("rejected_references", 0))
    rejected.update(
        {
            f"sim_command_{k.removeprefix('rejected_commands_')}": int(v)
            for k, v in final.items()
            if k.startswith("rejected_commands_")
        }
    )
    rejected["sim_reference"] = int(final.get("rejected_references", 0))
    rejected.update({f"monitor_{k}": v for k, v in record.rejected.items()})
    alarms = list(writer_alarms)
    alarms += [a for a in final.get("writer_alarms", "").split(" | ") if a and a not in alarms]
    return {
        "rejected_by_kind": {k: v for k, v in rejected.items() if v},
        "rejected_total": sum(rejected.values()),
        "ignored_commands": int(final.get("ignored_commands", 0)),
        "compromised": bool(alarms) or final.get("compromised") == "true",
        "writer_alarms": alarms,
    }


def _compare_with_core(scenario, args, reference, terrain, arrays, aircraft=None) -> dict:
    """Fly the core's sampled mode on the same reference and compare every sample."""
    aircraft = aircraft or load_aircraft()
    if getattr(args, "law", Law.PREDICTIVE) == Law.NMPC:
        from tf_core.nmpc import NmpcController, NmpcParameters, NmpcProblem

        controller = NmpcController(NmpcProblem(aircraft, NmpcParameters(), terrain), reference)
    else:
        controller = scenario.controller(aircraft, reference)
    core = simulate_sampled(
        scenario.plant(aircraft),
        controller,
        terrain,
        scenario.initial_state(reference),
        args.rate,
        scenario.simulation.substeps,
        scenario.stop_on_ground_contact,
        max_time_s=args.max_flight_time,
        protection=_core_fly_up(args, aircraft, terrain),
    )
    core_arrays = core.arrays()
    out = {"core_samples": len(core_arrays["X"]), "core_ended": core.ended}
    try:
        per_key = compare_logs(arrays, core_arrays)
    except ValueError as exc:
        out["core_comparison_error"] = str(exc)
        return out
    out["max_rel_diff_vs_core"] = max(per_key.values())
    out["rel_diff_vs_core"] = per_key
    return out


def _core_fly_up(args, aircraft, terrain):
    """The controller node's fly-up monitor as the core runs it (its parameter defaults, in SI)."""
    if getattr(args, "fly_up", "on") == "off":
        return None
    from tf_controller_node.parameters import fly_up_specs
    from tf_core.protection import FlyUpMonitor, parameters_from_si

    return FlyUpMonitor(aircraft, terrain, parameters_from_si({s.name: s.default for s in fly_up_specs()}))


def _num(value: str | None) -> float | None:
    if value is None or value == "None":
        return None
    v = float(value)
    return v if math.isfinite(v) else None


def _write_outputs(out: Path, summary: dict, arrays, reference, terrain, name: str) -> None:
    from tf_core.plots import plot_flight

    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    columns = LOG_COLUMNS + (("fly_up",) if "fly_up" in arrays else ())
    table = np.column_stack([np.asarray(arrays[k], dtype=float) for k in columns])
    np.savetxt(out / "flight.csv", table, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")
    plot_flight(arrays, reference, terrain, out, f"tf-fly {name} ({summary['mode']})")


def print_summary(summary: dict) -> None:
    """The summary's main figures, one per line (without --json)."""
    keys = (
        "scenario",
        "mode",
        "ended",
        "dy_f_ft",
        "dv_f_fps",
        "dgamma_f_deg",
        "min_dh_ft",
        "min_ground_clearance_ft",
        "crashed",
        "fly_ups",
        "min_predicted_clearance_ft",
        "fp_one_iteration_share",
        "fp_max_iterations",
        "samples",
        "real_time_factor",
        "sim_model_code",
        "fly_up_model_code",
        "deadline_misses",
        "max_rel_diff_vs_core",
        "rejected_total",
        "ignored_commands",
        "compromised",
        "recorder_error",
        "error",
    )
    for k in keys:
        if k in summary:
            v = summary[k]
            print(f"{k:26s} {v:.6g}" if isinstance(v, float) else f"{k:26s} {v}")
