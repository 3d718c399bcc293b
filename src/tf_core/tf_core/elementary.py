"""The elementary functions of each kind of argument the core's equations take (one copy of the dispatch).

The equations of :mod:`tf_core.atmosphere`, :mod:`tf_core.aircraft`, :mod:`tf_core.dynamics` and
:mod:`tf_core.tf_law` are written once and take an ``ops`` namespace: ``math``'s functions for Python
floats (one flight, the fast path), numpy's for arrays (a batch of flights, broadcasting) and CasADi's
for symbolic expressions (:mod:`tf_core.symbolic`, the NMPC peer's model). This module sits below all
of them (it imports only :mod:`tf_core.symbolic`), so the atmosphere and the aircraft can use it too.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from .symbolic import casadi_ops, is_symbolic

MATH_OPS = SimpleNamespace(
    sin=math.sin, cos=math.cos, tan=math.tan, atan=math.atan, sqrt=math.sqrt, exp=math.exp
)
NUMPY_OPS = SimpleNamespace(sin=np.sin, cos=np.cos, tan=np.tan, atan=np.arctan, sqrt=np.sqrt, exp=np.exp)


def ops_for(*values) -> SimpleNamespace:
    """Elementary functions for these arguments: numpy's if any is an array, CasADi's if any is a
    CasADi expression, else ``math``'s."""
    for value in values:
        if type(value) is not float:
            if isinstance(value, np.ndarray):
                return NUMPY_OPS
            if is_symbolic(value):
                return casadi_ops()
    return MATH_OPS


def clip_float(x: float, lo: float, hi: float) -> float:
    """``x`` clipped to [lo, hi], one float (``np.clip``'s values; a NaN stays NaN)."""
    return lo if x < lo else (hi if x > hi else x)
