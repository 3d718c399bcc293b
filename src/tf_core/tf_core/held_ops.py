"""numpy elementary functions that evaluate each held argument once (the batch paths' trig hoisting).

Inside one control period of a batch some arguments of the model's elementary functions do not change:
the held command alpha over the 40 RK4 stages of the plant (zero-order hold), the state's gamma and the
reference's gamma over the fixed-point iterations of one solve of the law. The equations are written
once (:mod:`tf_core.dynamics`, :mod:`tf_core.tf_law`) and take an ``ops`` namespace; :class:`HeldOps`
is numpy's namespace that remembers ``sin``/``cos``/``tan`` of the arrays it was told are held (by
identity), so the same code computes them once per period instead of once per call, with the same bits.
Only the holder creates and drops a ``HeldOps`` (never kept past the period), and held arrays are never
written in place while it lives.
"""

from __future__ import annotations

import numpy as np


class HeldOps:
    """numpy's ``sin, cos, tan, atan, sqrt``; ``sin, cos, tan`` of the held arrays are computed once."""

    __slots__ = ("_held", "_ids", "_memo")
    atan = staticmethod(np.arctan)
    sqrt = staticmethod(np.sqrt)

    def __init__(self, *held) -> None:
        self._held = held  # keeps the held arrays alive, so their ids stay theirs
        self._ids = frozenset(id(h) for h in held if isinstance(h, np.ndarray))
        self._memo: dict = {}

    def _eval(self, fn, x):
        if id(x) not in self._ids:
            return fn(x)
        key = (fn, id(x))
        out = self._memo.get(key)
        if out is None:
            out = self._memo[key] = fn(x)
        return out

    def sin(self, x):
        return self._eval(np.sin, x)

    def cos(self, x):
        return self._eval(np.cos, x)

    def tan(self, x):
        return self._eval(np.tan, x)
