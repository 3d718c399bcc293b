"""Interpolation of the reference table between its nodes (Hermite, consistent with the derivatives).

V and gamma are cubic Hermite in their stored derivatives, h quintic Hermite in (h, tan gamma,
gamma'/cos^2 gamma), eta linear, alpha cubic Hermite in a difference slope (see
:class:`~tf_core.reference.table.ReferenceTable`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..numerics import cubic_hermite_basis


class ReferencePoint(NamedTuple):
    """The reference and its X-derivatives at one X (dimensionless; angles in rad)."""

    h: float | np.ndarray
    V: float | np.ndarray
    gamma: float | np.ndarray
    eta: float | np.ndarray
    alpha: float | np.ndarray
    dh: float | np.ndarray
    """h*' = tan(gamma*) (Eq. 17)."""
    dV: float | np.ndarray
    """V*' (Eq. 18)."""
    dgamma: float | np.ndarray
    """gamma*' (Eq. 19)."""
    d2h: float | np.ndarray
    """h*'' = gamma*' / cos^2(gamma*)."""


def hermite_point(s, h0, k, hc, hd, hdd, vc, vd, gc, gd, ec, ac, ad) -> ReferencePoint:
    """The reference at local coordinate s in [0, 1] of segment k (length h0) of the table columns.

    Hand-written rather than scipy's ``CubicHermiteSpline`` (V, gamma) and ``BPoly.from_derivatives``
    (the quintic h) because it is faster for the look-ups the flights make: scipy measured 5.1x the
    time for one X (every control period of a scalar flight) and 2.1x for 1,000 points (value and
    derivatives; timeit, one run, default table). It also keeps the switch rows' left and right values.
    """
    k1 = k + 1
    s2 = s * s
    s3 = s2 * s
    h00, h10, h01, h11 = cubic_hermite_basis(s)
    # and its derivatives (d/ds)
    d00 = (6 * s2 - 6 * s) / h0
    d10 = 3 * s2 - 4 * s + 1
    d01 = (-6 * s2 + 6 * s) / h0
    d11 = 3 * s2 - 2 * s
    V = h00 * vc[k] + h10 * h0 * vd[k] + h01 * vc[k1] + h11 * h0 * vd[k1]
    dV = d00 * vc[k] + d10 * vd[k] + d01 * vc[k1] + d11 * vd[k1]
    gamma = h00 * gc[k] + h10 * h0 * gd[k] + h01 * gc[k1] + h11 * h0 * gd[k1]
    dgamma = d00 * gc[k] + d10 * gd[k] + d01 * gc[k1] + d11 * gd[k1]
    # quintic Hermite for h with (h, h', h'') at both ends
    s4 = s3 * s
    s5 = s4 * s
    q0 = 1 - 10 * s3 + 15 * s4 - 6 * s5
    q1 = s - 6 * s3 + 8 * s4 - 3 * s5
    q2 = 0.5 * (s2 - 3 * s3 + 3 * s4 - s5)
    q3 = 10 * s3 - 15 * s4 + 6 * s5
    q4 = -4 * s3 + 7 * s4 - 3 * s5
    q5 = 0.5 * (s3 - 2 * s4 + s5)
    p0 = -30 * s2 + 60 * s3 - 30 * s4
    p1 = 1 - 18 * s2 + 32 * s3 - 15 * s4
    p2 = 0.5 * (2 * s - 9 * s2 + 12 * s3 - 5 * s4)
    p3 = 30 * s2 - 60 * s3 + 30 * s4
    p4 = -12 * s2 + 28 * s3 - 15 * s4
    p5 = 0.5 * (3 * s2 - 8 * s3 + 5 * s4)
    r0 = -60 * s + 180 * s2 - 120 * s3
    r1 = -36 * s + 96 * s2 - 60 * s3
    r2 = 0.5 * (2 - 18 * s + 36 * s2 - 20 * s3)
    r3 = 60 * s - 180 * s2 + 120 * s3
    r4 = -24 * s + 84 * s2 - 60 * s3
    r5 = 0.5 * (6 * s - 24 * s2 + 20 * s3)
    a0, a1, a2 = hc[k], hd[k] * h0, hdd[k] * h0 * h0
    b0, b1, b2 = hc[k1], hd[k1] * h0, hdd[k1] * h0 * h0
    h = q0 * a0 + q1 * a1 + q2 * a2 + q3 * b0 + q4 * b1 + q5 * b2
    dh = (p0 * a0 + p1 * a1 + p2 * a2 + p3 * b0 + p4 * b1 + p5 * b2) / h0
    d2h = (r0 * a0 + r1 * a1 + r2 * a2 + r3 * b0 + r4 * b1 + r5 * b2) / (h0 * h0)
    eta = (1 - s) * ec[k] + s * ec[k1]
    alpha = h00 * ac[k] + h10 * h0 * ad[k] + h01 * ac[k1] + h11 * h0 * ad[k1]
    return ReferencePoint(h, V, gamma, eta, alpha, dh, dV, dgamma, d2h)
