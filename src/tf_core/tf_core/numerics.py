"""Numerical building blocks written once: the classical RK4 step and the cubic Hermite basis.

Every integrator of the project (the plant in time, the downrange loop of paper mode and Theorem 2,
the reference's speed passes, the fly-up prediction, the actuator states) takes its steps through
:func:`rk4_step`; the few hand-unrolled copies kept in hot loops (:meth:`tf_core.simulation.Plant._rk4`,
:func:`tf_core.simulation.fly_downrange`, the fly-up's one-flight prediction) say so in their
docstrings, with the measured speed-up, and are tested to give the same bits.
"""

from __future__ import annotations


def rk4_step(rates, y, h):
    """One classical Runge-Kutta step of ``y' = f(y)`` of length ``h``: the one copy of the RK4 combination.

    Parameters
    ----------
    rates : callable
        ``rates(stage, y) -> sequence of dy``: the right-hand side at stage 0 (the start), 1 and 2
        (the midpoint) and 3 (the end). ``stage`` lets a right-hand side that depends on the
        independent variable, or on a per-stage warm start, pick it; an autonomous one ignores it.
    y : sequence of floats or arrays
        The state at the start of the step (each component broadcasts with ``h``).
    h : float or ndarray
        Step length (per component's broadcast, e.g. one step per flight of a batch).

    Returns
    -------
    list
        The state at the end: ``y + h / 6 (k1 + 2 (k2 + k3) + k4)``, evaluated in this order for every
        caller (so the unrolled copies elsewhere give the same bits).
    """
    half = 0.5 * h
    k1 = rates(0, y)
    k2 = rates(1, [a + half * d for a, d in zip(y, k1, strict=True)])
    k3 = rates(2, [a + half * d for a, d in zip(y, k2, strict=True)])
    k4 = rates(3, [a + h * d for a, d in zip(y, k3, strict=True)])
    c = h / 6.0
    return [a + c * (d1 + 2.0 * (d2 + d3) + d4) for a, d1, d2, d3, d4 in zip(y, k1, k2, k3, k4, strict=True)]


def cubic_hermite_basis(s):
    """The cubic Hermite basis on [0, 1] at ``s`` (float or array): (h00, h10, h01, h11).

    ``y(s) = h00 y0 + h10 L y0' + h01 y1 + h11 L y1'`` on a segment of length L.
    """
    s2 = s * s
    s3 = s2 * s
    return 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2


def cubic_hermite(s, h0, y0, d0, y1, d1):
    """Cubic Hermite interpolant at local coordinate ``s`` of a segment of length ``h0`` with values
    ``y0``, ``y1`` and slopes ``d0``, ``d1`` at its ends."""
    h00, h10, h01, h11 = cubic_hermite_basis(s)
    return h00 * y0 + h10 * h0 * d0 + h01 * y1 + h11 * h0 * d1
