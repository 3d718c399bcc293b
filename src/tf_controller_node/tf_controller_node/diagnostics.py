"""What the controller node says about each solve (``/tf/controller/diagnostics``) and about the
fly-up (``/tf/flight_status``), in SI units."""

from __future__ import annotations

from tf_core.events import ControllerEvent
from tf_core.parameters import Law
from tf_core.units import ft_to_m
from tf_ros.messages import LEVEL_OK, LEVEL_WARN


def solve_diagnostics(node, res, solve_s: float, fly) -> tuple[int, str, dict]:
    """(level, message, values) of one solve of ``node`` (a ControllerNode): the result ``res``, its
    time ``solve_s`` (s), the node's counters, the loop's timing (real time), NMPC and fly-up figures."""
    values = {
        "iterations": int(res.iterations),
        "converged": bool(res.converged),
        "eta_saturated": bool(res.eta_saturated),
        "alpha_saturated": bool(res.alpha_saturated),
        "eta": float(res.eta),
        "alpha_rad": float(res.alpha),
        "solve_time_us": round(solve_s * 1e6, 1),
        "solve_time_max_us": round(node.solve_time_max_s * 1e6, 1),
        "solves": node.solves,
        "not_converged": node.not_converged,
        "deadline_misses": node.driver.deadline_misses(),
        "rejected_messages": sum(node.rejected.values()),
        **{f"rejected_{k}": v for k, v in node.rejected.items()},
        "rejected_references": node.rejected_references,
    }
    loop = node.loop
    if loop.stats is not None:
        values.update({k: v for k, v in loop.summary().items() if k != "deadline_misses"})
        if loop.os_report:
            values["os_scheduling"] = "; ".join(loop.os_report)
    nmpc = node.nmpc_problem is not None
    if nmpc:
        core = node.core
        values.update(
            {
                "law": Law.NMPC.value,
                "nmpc_status": res.status,
                "nmpc_held": bool(res.held),
                "nmpc_failures": core.failures,
                "nmpc_late": core.late,
                "nmpc_held_total": core.held,
            }
        )
    elif node.core.law.params.scheduled:  # tf_core.schedule: the far weights' share of this command
        values["schedule_blend"] = float(node.core.blend)
    if fly is not None:
        values.update(fly_up_values(node.fly_up, fly))
    converged = bool(res.converged)
    message = "converged" if converged else f"not converged after {res.iterations} iterations"
    if nmpc and res.held:
        message = f"nmpc solve {'late' if res.late else 'failed'} ({res.status}): command held"
    return (LEVEL_OK if converged else LEVEL_WARN), message, values


def fly_up_values(monitor, fly) -> dict:
    """Per-solve diagnostics of the fly-up ``monitor`` (:class:`tf_core.protection.FlyUpMonitor`)."""
    rep = monitor.report()
    return {
        "fly_up": fly.blend > 0.0,
        "fly_up_blend": fly.blend,
        "predicted_clearance_m": ft_to_m(fly.predicted_clearance_ft),
        "fly_ups": rep["fly_ups"],
        "fly_up_min_predicted_clearance_m": ft_to_m(rep["min_predicted_clearance_ft"]),
        "fly_up_model_code": "python" if monitor.compiled is None else "compiled",
    }


def fly_up_status(monitor, event: str) -> tuple[int, str, dict]:
    """(level, message, values) of a fly-up that started (``fly_up``) or ended (``fly_up_end``)."""
    ev = monitor.report()["events"][-1]
    values = {
        "final": False,
        "fly_up_start_x_m": ft_to_m(ev["start_x_ft"]),
        "fly_up_start_t_s": ev["start_t_s"],
        "fly_up_min_predicted_clearance_m": ft_to_m(ev["min_predicted_clearance_ft"]),
        "fly_ups": monitor.report()["fly_ups"],
    }
    if event == ControllerEvent.FLY_UP_END:
        values.update(fly_up_end_x_m=ft_to_m(ev["end_x_ft"]), fly_up_end_t_s=ev["end_t_s"])
        message = f"fly-up ended at x = {values['fly_up_end_x_m']:.0f} m, control back to the law"
    else:
        message = (
            f"fly-up at x = {values['fly_up_start_x_m']:.0f} m: predicted recovery "
            f"{values['fly_up_min_predicted_clearance_m']:.1f} m above ground"
        )
    return (LEVEL_WARN if event == ControllerEvent.FLY_UP else LEVEL_OK), message, values
