"""Independent check of the reference's throttle: a direct optimisation (test and report use only).

The generator's bang-bang solution (:mod:`.generator`) is compared against a piecewise-constant
throttle optimised directly by SLSQP over the same speed passes (Ref. 1's structure, found by a
different method).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..units import TIME_SCALE_S
from .generator import ReferenceGenerator


def piecewise_flight(
    generator: ReferenceGenerator, levels: Sequence[float], n_steps: int = 2000
) -> tuple[float, float]:
    """Flight with a piecewise-constant throttle on equal downrange intervals (coarse RK4).

    Returns (final Mach, flight time s); used by :func:`direct_piecewise_optimum`.
    """
    levels = list(levels)
    edges = np.linspace(0.0, generator.x_final, len(levels) + 1)
    per = max(1, n_steps // len(levels))
    V, tau = generator.V0, 0.0
    for i, eta in enumerate(levels):
        seg = generator._integrate(np.linspace(edges[i], edges[i + 1], per + 1), V, float(eta))
        V, tau = float(seg.V[-1]), tau + float(seg.tau[-1])
    return V, tau * TIME_SCALE_S


def direct_piecewise_optimum(generator: ReferenceGenerator, n_pieces: int = 6, n_steps: int = 1200):
    """Direct optimisation of a piecewise-constant throttle in the band (SLSQP), as an independent check.

    Minimises the flight time (J / phi of Eq. 27 with h = F) over ``n_pieces`` throttle levels on equal
    downrange intervals, subject to V(x_f) = V_f. Returns (levels, flight time s, final Mach).
    """
    from scipy.optimize import minimize

    p = generator.problem

    def run(z):
        return piecewise_flight(generator, z, n_steps)

    cache: dict[tuple, tuple[float, float]] = {}

    def cached(z):
        key = tuple(np.round(z, 12))
        if key not in cache:
            cache[key] = run(z)
        return cache[key]

    z0 = np.full(n_pieces, 0.5 * (p.eta_low + p.eta_high))
    res = minimize(
        lambda z: cached(z)[1],
        z0,
        method="SLSQP",
        bounds=[(p.eta_low, p.eta_high)] * n_pieces,
        constraints=[{"type": "eq", "fun": lambda z: cached(z)[0] - generator.Vf}],
        options={"maxiter": 60, "ftol": 1e-10},
    )
    V_f, t_f = run(res.x)
    return res.x, t_f, V_f
