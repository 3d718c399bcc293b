"""Per-flight metrics of a batch, accumulated sample by sample (no time histories kept).

:class:`FlightStats` is an observer of :func:`tf_core.stepper.simulate_batch`: it sees every sample
of every flight still flying and keeps, per flight, what :func:`tf_core.metrics.flight_metrics`
reports for one flight (same definitions: samples of the sampled loop, the reference at the sample's
X, the clearance of :func:`tf_core.simulation.ground_clearance_ft`), the control effort (rms over
the samples of the command's departure from the reference's controls at the sample's X, η − η* and
α − α*), plus the altitude at fixed downrange stations for the fan chart. A scalar flight (a
replay) is scored by the same class with arrays of one flight, so the campaign's row and the
replay's row come from one piece of code.
"""

from __future__ import annotations

import numpy as np

from ..events import FlightEvent
from ..metrics import completed_at_x_final, terminal_errors
from ..reference import ReferenceTable
from ..simulation import ground_clearance_ft
from ..terrain import Terrain
from ..units import LENGTH_SCALE_FT

PROFILE_STATIONS = 301
"""Downrange stations (0 .. x_f) at which each flight's altitude is kept for the fan chart."""

METRIC_COLUMNS = (
    "ended",
    "min_dh_ft",
    "min_dh_x_ft",
    "min_clearance_ft",
    "min_clearance_x_ft",
    "contact",
    "contact_x_ft",
    "contact_t_s",
    "contact_depth_ft",
    "dy_f_ft",
    "dv_f_fps",
    "dgamma_f_deg",
    "eta_saturated_s",
    "alpha_saturated_s",
    "fp_iterations_mean",
    "fp_iterations_max",
    "fp_not_converged",
    "thrust_clamped_samples",
    "eta_rms",
    "alpha_rms_deg",
    "samples",
    "flight_time_s",
    "final_x_ft",
)


class FlightStats:
    """Running metrics of n flights (observer of ``simulate_batch``)."""

    def __init__(self, n: int, reference: ReferenceTable, terrain: Terrain, rate_hz: float, aircraft) -> None:
        self.reference = reference
        self.terrain = terrain
        self.dt_s = 1.0 / rate_hz
        self.thrust = aircraft.thrust
        inf = np.full(n, np.inf)
        self.min_dh = inf.copy()
        self.min_dh_x = np.zeros(n)
        self.min_clr = inf.copy()
        self.min_clr_x = np.zeros(n)
        self.sat_eta = np.zeros(n, int)
        self.sat_alpha = np.zeros(n, int)
        self.iters = np.zeros(n, int)
        self.iters_max = np.zeros(n, int)
        self.not_conv = np.zeros(n, int)
        self.clamped = np.zeros(n, int)
        self.sq_eta = np.zeros(n)  # sums of squared departures from the reference controls
        self.sq_alpha = np.zeros(n)
        self.samples = np.zeros(n, int)
        self.last = np.full((n, 5), np.nan)  # X, h, V, gamma, t_s of the last sample
        self.stations = np.linspace(float(reference.X[0]), reference.x_final, PROFILE_STATIONS)
        self.profile = np.full((n, PROFILE_STATIONS), np.nan)  # altitude ft at the stations
        self._next = np.zeros(n, int)  # next station index per flight
        self._prev = np.full((n, 2), np.nan)  # previous sample's (X, h)

    takes_shared_terms = True
    """``simulate_batch`` passes the reference point and the clearance it computed for the sample."""

    def __call__(self, idx, s, res, k, ref=None, clearance_ft=None) -> None:
        X, h = np.asarray(s.X), np.asarray(s.h)
        ref = self.reference.at(X) if ref is None else ref
        dh = (h - ref.h) * LENGTH_SCALE_FT
        clr = ground_clearance_ft(self.terrain, X, h) if clearance_ft is None else clearance_ft
        x_ft = X * LENGTH_SCALE_FT
        better = dh < self.min_dh[idx]
        self.min_dh[idx] = np.where(better, dh, self.min_dh[idx])
        self.min_dh_x[idx] = np.where(better, x_ft, self.min_dh_x[idx])
        better = clr < self.min_clr[idx]
        self.min_clr[idx] = np.where(better, clr, self.min_clr[idx])
        self.min_clr_x[idx] = np.where(better, x_ft, self.min_clr_x[idx])
        self.sat_eta[idx] += np.asarray(res.eta_saturated, bool)
        self.sat_alpha[idx] += np.asarray(res.alpha_saturated, bool)
        it = np.asarray(res.iterations)
        self.iters[idx] += it
        self.iters_max[idx] = np.maximum(self.iters_max[idx], it)
        self.not_conv[idx] += ~np.asarray(res.converged, bool)
        # clamping depends on (M, y) only, not on the plant's factors
        self.clamped[idx] += np.asarray(self.thrust(np.asarray(s.V), h * LENGTH_SCALE_FT).clamped, bool)
        # control effort: the command's departure from the reference's controls at the sample's X
        self.sq_eta[idx] += (np.asarray(res.eta) - ref.eta) ** 2
        self.sq_alpha[idx] += (np.asarray(res.alpha) - ref.alpha) ** 2
        self.samples[idx] += 1
        self.last[idx] = np.column_stack([X, h, np.asarray(s.V), np.asarray(s.gamma), np.asarray(s.t_s)])
        # altitude at the stations this flight passed since its last sample (linear between samples)
        prev = self._prev[idx]
        nxt = self._next[idx]
        for _ in range(4):  # a 10 ms step spans far less than one station (233 ft apart); loop is safe
            st = self.stations[np.minimum(nxt, PROFILE_STATIONS - 1)]
            hit = (nxt < PROFILE_STATIONS) & (X >= st)
            if not hit.any():
                break
            x0 = np.where(np.isnan(prev[:, 0]), X, prev[:, 0])
            h0 = np.where(np.isnan(prev[:, 1]), h, prev[:, 1])
            w = np.where(X > x0, (st - x0) / np.where(X > x0, X - x0, 1.0), 1.0)
            y = (h0 + w * (h - h0)) * LENGTH_SCALE_FT
            rows = idx[hit]
            self.profile[rows, nxt[hit]] = y[hit]
            nxt = nxt + hit
        self._next[idx] = nxt
        self._prev[idx] = np.column_stack([X, h])

    def rows(self, ended: list, contact: list) -> dict[str, np.ndarray | list]:
        """Columns of :data:`METRIC_COLUMNS` over the n flights."""
        last = self.last
        done = completed_at_x_final(
            np.array([e == FlightEvent.X_FINAL for e in ended]), last[:, 0], self.reference.x_final
        )
        r = self.reference.at(last[:, 0].copy())
        dy, dv, dg = terminal_errors(last[:, 1], last[:, 2], last[:, 3], r.h, r.V, r.gamma)
        dy, dv, dg = (np.where(done, v, np.nan) for v in (dy, dv, np.degrees(dg)))

        def contact_col(key):
            return np.array([c[key] if c is not None else np.nan for c in contact], float)

        return {
            "ended": list(ended),
            "min_dh_ft": self.min_dh,
            "min_dh_x_ft": self.min_dh_x,
            "min_clearance_ft": self.min_clr,
            "min_clearance_x_ft": self.min_clr_x,
            "contact": np.array([c is not None for c in contact], bool),
            "contact_x_ft": contact_col("x_ft"),
            "contact_t_s": contact_col("t_s"),
            "contact_depth_ft": contact_col("depth_ft"),
            "dy_f_ft": dy,
            "dv_f_fps": dv,
            "dgamma_f_deg": dg,
            "eta_saturated_s": self.sat_eta * self.dt_s,
            "alpha_saturated_s": self.sat_alpha * self.dt_s,
            "fp_iterations_mean": self.iters / np.maximum(self.samples, 1),
            "fp_iterations_max": self.iters_max,
            "fp_not_converged": self.not_conv,
            "thrust_clamped_samples": self.clamped,
            "eta_rms": np.sqrt(self.sq_eta / np.maximum(self.samples, 1)),
            "alpha_rms_deg": np.degrees(np.sqrt(self.sq_alpha / np.maximum(self.samples, 1))),
            "samples": self.samples,
            "flight_time_s": self.last[:, 4],
            "final_x_ft": self.last[:, 0] * LENGTH_SCALE_FT,
        }
