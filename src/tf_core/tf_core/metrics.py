"""Tracking metrics of a flight: the numbers Sec. IV reports and those that matter for terrain following.

All metrics come from plain arrays (a :class:`~tf_core.simulation.FlightLog`, or topics read back from a
bag), so a simulated flight, a flight through the ROS nodes and a replayed bag are scored by the same code.
Outputs are in the paper's reporting units: ft, ft/s, deg.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .events import FlightEvent
from .reference import ReferenceTable
from .simulation import ground_clearance_ft
from .terrain import Terrain
from .units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS

SETTLE_FRACTION = 0.1
"""``max_abs_dh_after_ft`` counts the flight after this fraction of x_f (the initial transient left out)."""


def completed_at_x_final(ended_at_x_final, X_last, x_final: float):
    """Whether a flight has terminal errors: it ended at x_f and its last sample is on x_f (to 1e-9).

    Floats (one flight) or arrays (a campaign's flights); ``ended_at_x_final``: its end event was
    ``x_final``.
    """
    return ended_at_x_final & (abs(X_last - x_final) < 1e-9)


def terminal_errors(h, V, gamma, ref_h, ref_V, ref_gamma):
    """(Delta y ft, Delta v ft/s, Delta gamma rad) of a flight's last sample against the reference there.

    The state and the reference point in the paper's units (dimensionless h and V, rad); floats or
    arrays.
    """
    return (h - ref_h) * LENGTH_SCALE_FT, (V - ref_V) * SPEED_OF_SOUND_FTPS, gamma - ref_gamma


def intervals(x_ft: np.ndarray, flags: np.ndarray) -> list[list[float]]:
    """Runs of True in ``flags`` as [[x_start_ft, x_end_ft], ...] (inclusive sample positions)."""
    flags = np.asarray(flags, bool)
    out = []
    if flags.size == 0:
        return out
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    starts = np.nonzero(edges == 1)[0]
    ends = np.nonzero(edges == -1)[0] - 1
    for a, b in zip(starts, ends, strict=True):
        out.append([float(x_ft[a]), float(x_ft[b])])
    return out


def _clamped_samples(arrays, aircraft, h, V) -> int | None:
    if "thrust_clamped" in arrays:
        return int(np.sum(arrays["thrust_clamped"]))
    if aircraft is None:
        return None
    # Clamping depends on (M, y) only, so the model-error factors of the plant do not matter here.
    return int(np.sum(aircraft.thrust(V, h * LENGTH_SCALE_FT).clamped))


def flight_metrics(
    arrays: dict[str, np.ndarray],
    reference: ReferenceTable,
    terrain: Terrain,
    ended: str = FlightEvent.X_FINAL,
    ground_contact: dict | None = None,
    aircraft=None,
) -> dict[str, Any]:
    """Score one flight.

    Parameters
    ----------
    arrays : dict
        Node columns X, t_s, h, V, gamma (dimensionless, rad), eta_saturated, alpha_saturated, and per-solve
        columns solve_X, solve_iterations, solve_converged (see ``FlightLog.arrays``).
    reference : ReferenceTable
    terrain : Terrain
    ended : str
        Why the flight stopped ("x_final", "ground_contact", ...).
    ground_contact : dict, optional
        First contact as found during the run ({"x_ft", "t_s", "depth_ft"}); recomputed from the
        samples if not given.
    aircraft : Aircraft, optional
        The plant's aircraft: with it, thrust-table clamping is evaluated from (V, h) when ``arrays``
        has no ``thrust_clamped`` column (a flight collected from topics); without either the count
        is None (unknown), never a silent 0.

    Returns
    -------
    dict
        ``dy_f_ft``, ``dv_f_fps``, ``dgamma_f_deg`` (actual minus reference at the last sample, which is
        x_f for a completed flight; None otherwise), ``min_dh_ft`` (lowest height above the reference:
        negative is an overshoot below it), ``max_abs_dh_ft``, ``max_abs_dh_after_ft`` (after the first
        10 % of x_f, the settled tracking error), ``min_ground_clearance_ft`` (lowest height above the
        raw ground, ``terrain.ground_ft``: the samples themselves for a sampled terrain, F minus its
        clearance for the analytic default), ``crashed``, ``ground_contact``,
        ``fp_one_iteration_share``, ``fp_max_iterations``, ``fp_max_iterations_x_ft``,
        ``fp_not_converged``, ``saturation_intervals_ft`` ({"eta": [...], "alpha": [...]}),
        ``thrust_table_clamped_samples`` (samples where the plant left the T_max table and its edge
        value was used), ``eta_rms`` and ``alpha_rms_deg`` (control effort, :func:`control_effort`;
        None without command columns), the fly-up keys of :func:`fly_up_metrics`,
        ``flight_time_s``, ``final_x_ft``, ``samples``, ``solves``, ``ended``.
    """
    X = np.asarray(arrays["X"], float)
    h = np.asarray(arrays["h"], float)
    V = np.asarray(arrays["V"], float)
    gamma = np.asarray(arrays["gamma"], float)
    t_s = np.asarray(arrays["t_s"], float)
    ref = reference.at(X)
    x_ft = X * LENGTH_SCALE_FT
    dh_ft = (h - ref.h) * LENGTH_SCALE_FT
    clearance_ft = ground_clearance_ft(terrain, X, h)
    completed = completed_at_x_final(ended == FlightEvent.X_FINAL, X[-1], reference.x_final)
    if ground_contact is None and np.any(clearance_ft < 0.0):
        i = int(np.argmax(clearance_ft < 0.0))
        ground_contact = {
            "x_ft": float(x_ft[i]),
            "t_s": float(t_s[i]),
            "depth_ft": float(-clearance_ft.min()),
        }
    it = np.asarray(arrays.get("solve_iterations", []), int)
    sx = np.asarray(arrays.get("solve_X", []), float)
    conv = np.asarray(arrays.get("solve_converged", []), bool)
    settle = X > SETTLE_FRACTION * reference.x_final
    dy_f, dv_f, dg_f = terminal_errors(h[-1], V[-1], gamma[-1], ref.h[-1], ref.V[-1], ref.gamma[-1])
    out: dict[str, Any] = {
        "dy_f_ft": float(dy_f) if completed else None,
        "dv_f_fps": float(dv_f) if completed else None,
        "dgamma_f_deg": float(math.degrees(dg_f)) if completed else None,
        "min_dh_ft": float(dh_ft.min()),
        "min_dh_x_ft": float(x_ft[int(np.argmin(dh_ft))]),
        "max_abs_dh_ft": float(np.max(np.abs(dh_ft))),
        "max_abs_dh_after_ft": float(np.max(np.abs(dh_ft[settle]))) if settle.any() else None,
        "min_ground_clearance_ft": float(clearance_ft.min()),
        "min_ground_clearance_x_ft": float(x_ft[int(np.argmin(clearance_ft))]),
        "crashed": ground_contact is not None,
        "ground_contact": ground_contact,
        "fp_one_iteration_share": float(np.mean(it == 1)) if it.size else None,
        "fp_max_iterations": int(it.max()) if it.size else None,
        "fp_max_iterations_x_ft": float(sx[int(np.argmax(it))] * LENGTH_SCALE_FT) if it.size else None,
        "fp_not_converged": int(np.sum(~conv)) if conv.size else None,
        "saturation_intervals_ft": {
            "eta": intervals(x_ft, arrays.get("eta_saturated", np.zeros(len(X), bool))),
            "alpha": intervals(x_ft, arrays.get("alpha_saturated", np.zeros(len(X), bool))),
        },
        "thrust_table_clamped_samples": _clamped_samples(arrays, aircraft, h, V),
        **control_effort(arrays, ref),
        **fly_up_metrics(x_ft, arrays),
        "flight_time_s": float(t_s[-1] - t_s[0]),
        "final_x_ft": float(x_ft[-1]),
        "samples": int(len(X)),
        "solves": int(it.size),
        "ended": ended,
    }
    return out


END_FRACTION = 0.1
""":func:`terminal_crossing`'s envelope: the last this fraction of the flown downrange."""
TERMINAL_CROSSING_KEYS = ("dy_rate_f_fps", "dpath_f_deg", "max_abs_dh_end_ft", "max_abs_dgamma_end_deg")
"""The keys of :func:`terminal_crossing`, in its order."""


def end_window(X: np.ndarray, fraction: float = END_FRACTION) -> np.ndarray:
    """The samples in the last ``fraction`` of the flown downrange, over samples increasing in X: the
    mask X >= X_f - fraction * (X_f - X_0) (what :func:`terminal_crossing` and
    :func:`tf_core.plots.plot_end_of_flight` look at)."""
    return X >= X[-1] - fraction * (X[-1] - X[0])


def terminal_crossing(
    arrays: dict[str, np.ndarray], reference: ReferenceTable, window_fraction: float = END_FRACTION
) -> dict[str, float]:
    """How a flight meets its last sample (x_f): the slope of its altitude error there, and its errors
    just before.

    The terminal errors are one sample. Where a disturbance persists to the end (Eq. 59's gusts) the
    flight oscillates about the reference, and a small Δy_f may be only the moment it passes through
    it. This measures that passage from the samples alone (no model and no wind, so a bag's flight is
    measured alike):

    * ``dy_rate_f_fps``: d(Δy)/dt over the last sample interval, ft/s;
    * ``dpath_f_deg``: the ground path's angle minus the reference's over that interval,
      atan(Δh/ΔX) − atan(Δh*/ΔX), deg. In calm air it is Δγ at the last sample (to the interval's
      length). In a vertical wind γ is the angle to the air (Eqs. 56-58) and
      tan(γ* + Δpath) = tan γ + W / (V cos γ) (Eq. 56): the Δγ that holds the altitude
      (Δpath = 0) is :func:`tf_core.wind.altitude_holding_dgamma`, about −W / V;
    * ``max_abs_dh_end_ft``, ``max_abs_dgamma_end_deg``: the largest |Δy| and |Δγ| (deg) over the last
      ``window_fraction`` of the flown downrange, the envelope the terminal sample is drawn from.

    Raises ValueError unless the last two samples that differ in X also differ in time.
    """
    X = np.asarray(arrays["X"], float)
    h = np.asarray(arrays["h"], float)
    t_s = np.asarray(arrays["t_s"], float)
    gamma = np.asarray(arrays["gamma"], float)
    if len(X) < 2 or not X[-1] > X[0]:
        raise ValueError(
            f"terminal_crossing: needs samples increasing in X, got {len(X)} from X = {X[:1]} to {X[-1:]}"
        )
    ref = reference.at(X)
    dy_ft = (h - ref.h) * LENGTH_SCALE_FT
    # the last interval of nonzero length (samples repeated at the end, as a bag may hold, are skipped)
    j = len(X) - 2
    while j > 0 and not X[-1] > X[j]:
        j -= 1
    if not t_s[-1] > t_s[j]:
        raise ValueError(
            f"terminal_crossing: t_s does not increase over the last interval (X {X[j]!r} to {X[-1]!r}: "
            f"t_s {t_s[j]!r} to {t_s[-1]!r})"
        )
    dX = X[-1] - X[j]
    path = math.atan((h[-1] - h[j]) / dX) - math.atan((ref.h[-1] - ref.h[j]) / dX)
    window = end_window(X, window_fraction)
    values = (
        float((dy_ft[-1] - dy_ft[j]) / (t_s[-1] - t_s[j])),
        math.degrees(path),
        float(np.max(np.abs(dy_ft[window]))),
        float(np.degrees(np.max(np.abs(gamma[window] - ref.gamma[window])))),
    )
    return dict(zip(TERMINAL_CROSSING_KEYS, values, strict=True))


def control_effort(arrays: dict[str, np.ndarray], ref) -> dict[str, float | None]:
    """The control effort of a flight: the rms over its samples of the command's departure from the
    reference's controls at the sample's X, ``eta_rms`` (throttle, dimensionless) and ``alpha_rms_deg``.

    ``ref`` is the reference at the samples' X. Both None where the arrays carry no command per sample
    (a flight collected from topics). :class:`tf_core.campaign.metrics.FlightStats` keeps the same
    figure as running sums, sample by sample.
    """
    n = len(ref.eta)
    eta, alpha = arrays.get("eta"), arrays.get("alpha")
    if eta is None or alpha is None or len(eta) != n or len(alpha) != n:
        return {"eta_rms": None, "alpha_rms_deg": None}
    d_eta = np.asarray(eta, float) - ref.eta
    d_alpha = np.asarray(alpha, float) - ref.alpha
    return {
        "eta_rms": float(np.sqrt(np.mean(d_eta * d_eta))),
        "alpha_rms_deg": float(np.degrees(np.sqrt(np.mean(d_alpha * d_alpha)))),
    }


def fly_up_metrics(x_ft: np.ndarray, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Fly-up protection (tf_core.protection) in a flight: ``fly_ups`` (count of engagements),
    ``fly_up_intervals_ft`` ([[x_start, x_end], ...] where its command was applied), ``fly_up_samples``
    and ``min_predicted_clearance_ft`` (lowest clearance of a recovery predicted during the flight). All
    None for a flight without protection (no ``fly_up`` column)."""
    if "fly_up" not in arrays:
        return {
            "fly_ups": None,
            "fly_up_intervals_ft": None,
            "fly_up_samples": None,
            "min_predicted_clearance_ft": None,
        }
    flags = np.asarray(arrays["fly_up"], bool)
    spans = intervals(x_ft, flags)
    pred = np.asarray(arrays.get("predicted_clearance_ft", []), float)
    pred = pred[np.isfinite(pred)]
    return {
        "fly_ups": len(spans),
        "fly_up_intervals_ft": spans,
        "fly_up_samples": int(flags.sum()),
        "min_predicted_clearance_ft": float(pred.min()) if pred.size else None,
    }


def compare_logs(
    a: dict[str, np.ndarray], b: dict[str, np.ndarray], keys=("X", "h", "V", "gamma", "eta", "alpha")
):
    """Largest relative difference, per key, between two equally long sampled logs (for 1e-9 checks).

    Each difference is scaled by the column's largest magnitude, so a column that crosses zero (gamma)
    is not divided by zero.
    """
    out = {}
    for k in keys:
        x = np.asarray(a[k], float)
        y = np.asarray(b[k], float)
        if x.shape != y.shape:
            raise ValueError(f"compare_logs: column {k} has {x.shape} vs {y.shape} samples")
        scale = max(np.max(np.abs(x)), np.max(np.abs(y)), 1e-300)
        out[k] = float(np.max(np.abs(x - y)) / scale)
    return out
