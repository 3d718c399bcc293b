"""Gain schedule on the altitude error: two sets of weights, blended by |h - h*| (not in the paper).

Sec. IV flies each scenario with one set of weights, and the paper calls tuning open. In Eq. 59's wind
the paper's stiff set (Q_h = 5e5, delta = 0.0025) tracks closely, and its terminal errors are small
because the flight passes through the reference at x_f; but started 600 ft high it dives at both
control limits and goes 300 ft into the ground. A single set that stays clear and within 50 ft ends the
flight at another point of the gusts' oscillation (README, the wind's terminal errors). The schedule
flies the scenario's own set near the reference and another set, tuned for the approach, far from it:

    s = clip((|h - h*| - near) / (far - near), 0, 1)          (ft; near < far)
    u = (1 - s) u_near + s u_far

u_near and u_far are the law's fixed points (Eqs. 15-16) with its own weights and with the ``far_*``
weights (:meth:`tf_core.tf_law.LawParameters.far`), each solved from its own warm start at every sample
while the schedule is on. s is a continuous function of the state, so the command has no jump at the
band's edges. At s = 0 the command is the near law's exactly (1 * u + 0 * u' = u in floating point): a
flight that stays within ``near`` of the reference is the flight of its own weights bit for bit, and one
that arrives there from far converges onto that flight. One flight (floats) and a batch (arrays) do the
same arithmetic.

The schedule needs two solves per sample, so it is a sampled controller's
(:class:`~tf_core.simulation.ControllerCore`); paper mode, which solves the law alone at every RK4
stage, refuses it.
"""

from __future__ import annotations

import numpy as np

from .tf_law import LawResult
from .units import LENGTH_SCALE_FT


def blend_weight(h, h_ref, near_ft: float, far_ft: float):
    """s of the module docstring for dimensionless altitudes ``h``, ``h_ref`` (floats or arrays):
    0 within ``near_ft`` of the reference, 1 from ``far_ft`` on, linear between (NaN stays NaN)."""
    s = (abs(h - h_ref) * LENGTH_SCALE_FT - near_ft) / (far_ft - near_ft)
    if isinstance(s, np.ndarray):
        return np.clip(s, 0.0, 1.0)
    return s if s != s else min(max(s, 0.0), 1.0)


def blended(near: LawResult, far: LawResult, s) -> LawResult:
    """The command (1 - s) u_near + s u_far with the solve statistics of the law that flies it.

    At either end (s = 0 or 1) the result is that law's own, every field; between, the iterations are
    both laws' sum, converged needs both, and each saturation flag is that of the law with the larger
    share.
    """
    if not isinstance(s, np.ndarray):
        if s == 0.0:
            return near
        if s == 1.0:
            return far
        pick = near if s <= 0.5 else far
        return LawResult(
            (1.0 - s) * near.eta + s * far.eta,
            (1.0 - s) * near.alpha + s * far.alpha,
            near.iterations + far.iterations,
            bool(near.converged and far.converged),
            pick.eta_saturated,
            pick.alpha_saturated,
        )
    at_near, at_far = s == 0.0, s == 1.0

    def ends(a_near, a_far, between):
        return np.where(at_near, a_near, np.where(at_far, a_far, between))

    nearer = s <= 0.5
    return LawResult(
        ends(near.eta, far.eta, (1.0 - s) * near.eta + s * far.eta),
        ends(near.alpha, far.alpha, (1.0 - s) * near.alpha + s * far.alpha),
        ends(near.iterations, far.iterations, near.iterations + far.iterations),
        ends(near.converged, far.converged, near.converged & far.converged),
        np.where(nearer, near.eta_saturated, far.eta_saturated),
        np.where(nearer, near.alpha_saturated, far.alpha_saturated),
    )
