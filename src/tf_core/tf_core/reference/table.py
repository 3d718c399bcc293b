"""The reference table: one row per node in X, and its Hermite interpolation (Sec. III).

:class:`ReferenceTable` holds the trajectory the generator produced (:mod:`.generator`), validated on
construction; :meth:`ReferenceTable.at` interpolates it (:mod:`.interpolation`); its file format is
:mod:`.table_io`.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..aircraft import Aircraft
from ..dynamics import path_rates
from ..errors import InputError
from .interpolation import ReferencePoint, hermite_point

TABLE_COLUMNS = ("X", "t_s", "h", "V", "gamma", "eta", "alpha", "dV_dX", "dgamma_dX")
"""Columns of the reference table, in file order (see :meth:`ReferenceTable.save`)."""

TABLE_FORMAT = "tf-reference-table/1"


@dataclass(frozen=True)
class ReferenceTable:
    """Dense reference trajectory, one row per node in X (see :data:`TABLE_COLUMNS`).

    A throttle switch appears as two rows with the same X (left and right values), so interpolation
    never smears the bang-bang discontinuity. Columns are dimensionless (Eq. 20) except ``t_s``
    (seconds) ; angles in rad.

    Interpolation (:meth:`at`) is consistent with the derivative columns: V and gamma are cubic Hermite
    in their stored derivatives, h is quintic Hermite in (h, tan gamma, gamma'/cos^2 gamma), so the
    returned derivatives are the exact derivatives of the returned values; eta is linear (constant
    on each arc) and alpha cubic Hermite in a second-order difference slope taken within each arc.
    """

    X: np.ndarray
    t_s: np.ndarray
    h: np.ndarray
    V: np.ndarray
    gamma: np.ndarray
    eta: np.ndarray
    alpha: np.ndarray
    dV: np.ndarray
    dgamma: np.ndarray
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.X)
        for name in ("t_s", "h", "V", "gamma", "eta", "alpha", "dV", "dgamma"):
            if len(getattr(self, name)) != n:
                raise InputError(
                    f"reference table column {name}: {len(getattr(self, name))} rows, expected {n}"
                )
        if n < 2:
            raise InputError(f"reference table: needs at least 2 rows, got {n}")
        for name in ("X", "t_s", "h", "V", "gamma", "eta", "alpha", "dV", "dgamma"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise InputError(f"reference table column {name}: contains non-finite values")
        if np.any(np.diff(self.X) < 0.0):
            raise InputError("reference table column X: must be non-decreasing")
        # Segment tables for the interpolation fast path (zero-length switch segments are skipped by
        # bisect_right, which lands on the right-hand value exactly at a switch).
        d2h = self.dgamma / np.cos(self.gamma) ** 2
        object.__setattr__(self, "_x_list", self.X.tolist())
        object.__setattr__(
            self,
            "_cols",
            [
                c.tolist()
                for c in (
                    self.h,
                    np.tan(self.gamma),
                    d2h,
                    self.V,
                    self.dV,
                    self.gamma,
                    self.dgamma,
                    self.eta,
                    self.alpha,
                    _piecewise_gradient(self.alpha, self.X),
                )
            ],
        )
        # The same columns as arrays, for the batch path (converting the lists per call cost ms),
        # and the segment lengths (np.diff of the whole table cost 55 us per call).
        object.__setattr__(self, "_cols_array", [np.asarray(c) for c in self._cols])
        object.__setattr__(self, "_seg_len", np.diff(self.X))

    @property
    def x_final(self) -> float:
        return float(self.X[-1])

    @property
    def flight_time_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def switch_points(self) -> np.ndarray:
        """Dimensionless X of the throttle switches (duplicate rows)."""
        return self.X[1:][np.diff(self.X) == 0.0]

    def at(self, X) -> ReferencePoint:
        """Reference and derivatives at dimensionless downrange ``X`` (float or array).

        ``X`` is clamped to the table range (the reference holds its end values).
        """
        if isinstance(X, np.ndarray):
            return self._at_array(X)
        return self._at_scalar(float(X))

    def _at_scalar(self, X: float) -> ReferencePoint:
        xs = self._x_list
        n = len(xs)
        if X <= xs[0]:
            X, k = xs[0], 0
        elif X >= xs[-1]:
            X, k = xs[-1], n - 2
        else:
            k = bisect.bisect_right(xs, X) - 1
        k = min(k, n - 2)
        if xs[k + 1] == xs[k]:  # only at the last row pair; step back to a real segment
            k -= 1
        h0 = xs[k + 1] - xs[k]
        s = (X - xs[k]) / h0
        return hermite_point(s, h0, k, *self._cols)

    def _at_array(self, X: np.ndarray) -> ReferencePoint:
        X = np.clip(np.asarray(X, float), self.X[0], self.X[-1])
        seg_start = self.X[:-1]
        seg_len = self._seg_len
        k = np.searchsorted(self.X, X, side="right") - 1
        k = np.clip(k, 0, len(self.X) - 2)
        k = np.where(seg_len[k] == 0.0, k - 1, k)
        h0 = seg_len[k]
        s = (X - seg_start[k]) / h0
        cols = self._cols_array
        return hermite_point(s, h0, k, *cols)

    def dynamics_residual(self, aircraft: Aircraft) -> float:
        """Largest residual of Eqs. 17-19 over the table (dimensionless).

        The largest of (a) |dV_dX - f_V| and |dgamma_dX - f_gamma| at every row, with the row's
        controls (Eqs. 18-19), and (b) the integration defect of each state column against its
        derivative column over every segment, by the trapezoid rule,
        |y[k+1] - y[k] - (X[k+1] - X[k]) (y'[k] + y'[k+1]) / 2|, for y = h (y' = tan gamma, Eq. 17),
        V and gamma. For an exact solution that defect is step^3 |y'''| / 12, about 1e-11 here.
        """
        terms = aircraft.state_terms(self.h, self.V)
        f_v, f_gamma = path_rates(terms, self.V, self.gamma, self.eta, self.alpha)
        worst = max(float(np.max(np.abs(f_v - self.dV))), float(np.max(np.abs(f_gamma - self.dgamma))))
        dx = np.diff(self.X)
        for y, dy in ((self.h, np.tan(self.gamma)), (self.V, self.dV), (self.gamma, self.dgamma)):
            defect = np.diff(y) - 0.5 * dx * (dy[:-1] + dy[1:])
            worst = max(worst, float(np.max(np.abs(defect))))
        return worst

    # -- file format (tf_core.reference.table_io) ------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the table as CSV with a one-line JSON header (:func:`.table_io.save_table`)."""
        from .table_io import save_table

        return save_table(self, path)

    @classmethod
    def load(cls, path: str | Path) -> ReferenceTable:
        """Read a table written by :meth:`save` (:func:`.table_io.load_table`)."""
        from .table_io import load_table

        return load_table(path, cls)


def _piecewise_gradient(y: np.ndarray, X: np.ndarray) -> np.ndarray:
    """dy/dX by second-order differences within each run of increasing X (a switch splits runs)."""
    out = np.zeros_like(y)
    cuts = np.concatenate([[0], np.nonzero(np.diff(X) == 0.0)[0] + 1, [len(X)]])
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        if b - a >= 3:
            out[a:b] = np.gradient(y[a:b], X[a:b], edge_order=2)
        elif b - a == 2:
            out[a:b] = (y[a + 1] - y[a]) / (X[a + 1] - X[a])
    return out
