"""CasADi symbols as a third kind of argument to the core's model (floats and numpy arrays are the others).

The equations of :mod:`tf_core.dynamics` and :mod:`tf_core.aircraft` are written once; called with
CasADi ``SX``/``MX`` expressions they build the symbolic model the NMPC peer (:mod:`tf_core.nmpc`)
optimises over. CasADi is imported only when such an argument is met, so the float and numpy paths
neither pay for it nor change.
"""

from __future__ import annotations

from types import SimpleNamespace

_CASADI_OPS: SimpleNamespace | None = None


def is_symbolic(value) -> bool:
    """True for a CasADi expression (SX, MX, DM): the one test of the third argument kind."""
    return type(value).__module__.startswith("casadi")


def casadi_ops() -> SimpleNamespace:
    """CasADi's elementary functions under the names ``tf_core.dynamics`` uses (imported on first use)."""
    global _CASADI_OPS
    if _CASADI_OPS is None:
        import casadi

        _CASADI_OPS = SimpleNamespace(
            sin=casadi.sin,
            cos=casadi.cos,
            tan=casadi.tan,
            atan=casadi.atan,
            sqrt=casadi.sqrt,
            exp=casadi.exp,
            fmin=casadi.fmin,
            fmax=casadi.fmax,
        )
    return _CASADI_OPS
