"""Wind-aware prediction: the law's one-horizon prediction with a known vertical wind (Eqs. 56-58).

The paper's controller knows nothing of the wind and remarks that knowing it would reduce the
undershoot (Sec. IV). With the wind terms of Eqs. 56-58 in the controller's model, the predicted
errors of the law (NOTES.md's restatement of Eqs. 47-48) gain, to the order the law keeps:

    Δe_h = δ W / (V cos γ)            (h' = tan γ + W / (V cos γ); in ½δ²h'' the W_X terms of
                                        d/dX[W / (V cos γ)] and of γ' cancel)
    Δe_V = −δ W_X sin γ               (V' = f_V − W_X sin γ)
    Δe_γ = −δ W_X cos γ / V           (γ' = f_γ − W_X cos γ / V)

None of them depends on the controls, so the sensitivities G (Eqs. 50-51) and the fixed-point
iteration are unchanged: the law is solved as it is, against a reference point shifted so that its
errors carry these terms (e_V holds V − V*, e_γ holds −δγ*' and e_h holds h − h* and ½δ²γ*'/cos²γ*).
One equation of the law stays in one place, :mod:`tf_core.tf_law`.

The wind comes from the scenario (the Eq. 59 model the plant flies) or from an estimate out of the
state history: with consecutive states, W = (Δh/ΔX − tan γ̄) V̄ cos γ̄ (Eq. 56 solved for W), and W_X
by differencing those estimates in X.
"""

from __future__ import annotations

import math

from .dynamics import path_wind_terms
from .reference import ReferencePoint, ReferenceTable
from .simulation import ControllerCore
from .tf_law import LawResult, TerrainFollowingLaw, error_shifted_reference
from .wind import VerticalWind

WIND_SOURCES = ("none", "scenario", "estimate")


def wind_shifted_reference(ref: ReferencePoint, delta: float, V: float, gamma: float, w: float, w_x: float):
    """``ref`` shifted so the law's predicted errors include the wind terms (module docstring)."""
    w_h, w_v, w_g = path_wind_terms(V, gamma, w, w_x)  # Eqs. 56-58's wind terms, one horizon ahead
    return error_shifted_reference(ref, delta, delta * w_h, delta * w_v, delta * w_g)


class WindEstimator:
    """Vertical wind (W, W_X) estimated from consecutive states (Eq. 56 solved for W)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._last: tuple[float, float, float, float] | None = None
        self._w: tuple[float, float] | None = None  # (X, W) of the previous estimate

    def update(self, X: float, h: float, V: float, gamma: float) -> tuple[float, float]:
        last = self._last
        self._last = (X, h, V, gamma)
        if last is None or X <= last[0]:
            return 0.0, 0.0
        Vm, gm = 0.5 * (V + last[2]), 0.5 * (gamma + last[3])
        w = ((h - last[1]) / (X - last[0]) - math.tan(gm)) * Vm * math.cos(gm)
        xm = 0.5 * (X + last[0])
        prev = self._w
        self._w = (xm, w)
        w_x = 0.0 if prev is None or xm <= prev[0] else (w - prev[1]) / (xm - prev[0])
        return w, w_x


class WindAwareController(ControllerCore):
    """A :class:`ControllerCore` whose law predicts with a vertical wind.

    Parameters
    ----------
    law : TerrainFollowingLaw
    reference : ReferenceTable
    source : str
        "scenario" (``wind`` given: the model the plant flies), "estimate" (from the states), or "none".
    wind : VerticalWind, optional
    """

    def __init__(
        self,
        law: TerrainFollowingLaw,
        reference: ReferenceTable,
        source: str = "scenario",
        wind: VerticalWind | None = None,
    ) -> None:
        if source not in WIND_SOURCES:
            raise ValueError(f"wind source {source!r}: one of {', '.join(WIND_SOURCES)}")
        if source != "none" and law.params.bias_time_constant_s > 0.0:
            # The model-error estimate is taken against the wind-free model: it holds the wind's rates
            # already, and the wind shift would add them a second time.
            raise ValueError(
                f"wind source {source!r} with bias_time_constant_s = {law.params.bias_time_constant_s!r}: "
                "the model-error estimate already follows the wind; use one of them"
            )
        if source != "none" and law.params.scheduled:
            # The wind shift moves the reference by the near law's horizon; the far law's differs.
            raise ValueError(
                f"wind source {source!r} with a gain schedule (schedule_far_ft = "
                f"{law.params.schedule_far_ft!r}): not supported together; use one of them"
            )
        super().__init__(law, reference)
        self.source = source
        self.wind = wind
        self.estimator = WindEstimator()

    def reset(self) -> None:
        super().reset()
        self.estimator.reset()

    def solve(self, X, h, V, gamma, ref: ReferencePoint | None = None) -> LawResult:
        ref = self.reference.at(X) if ref is None else ref
        if self.source == "scenario" and self.wind is not None:
            w, w_x = self.wind(X)
        elif self.source == "estimate":
            w, w_x = self.estimator.update(X, h, V, gamma)
        else:
            w = w_x = 0.0
        if w != 0.0 or w_x != 0.0:
            ref = wind_shifted_reference(ref, self.law.params.delta, V, gamma, w, w_x)
        return super().solve(X, h, V, gamma, ref)
