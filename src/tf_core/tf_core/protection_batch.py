"""Fly-up protection over a batch of flights (the campaigns' batch stepper).

:class:`ProtectedController` wraps a :class:`~tf_core.simulation.ControllerCore` so that
:func:`tf_core.stepper.simulate_batch` flies every flight of a batch with the fly-up monitor of
:mod:`tf_core.protection`: the same recovery prediction (on arrays) and the same rule,
:func:`tf_core.protection.decide`, as :meth:`FlyUpMonitor.step`, flight by flight. A campaign flies
with it through ``tf_core.campaign.run.fly_chunk`` (``fly_up: true`` or ``tf-campaign run --fly-up on``).
"""

from __future__ import annotations

import numpy as np

from .parameters import ACTUATORS, FLY_UP
from .protection import FlyUpMonitor, FlyUpParameters, decide
from .simulation import ControllerCore
from .tf_law import LawResult


class ProtectedController:
    """A batch controller: the law's solve, then the fly-up monitor on each flight (arrays)."""

    def __init__(self, core: ControllerCore, monitor: FlyUpMonitor, n: int, dt_s: float) -> None:
        self.core = core
        self.reference = core.reference
        self.monitor = monitor
        self.n = n
        self.dt_s = dt_s
        self.reset()

    def reset(self) -> None:
        self.core.reset()
        self.ids = np.arange(self.n)
        self.blend = np.zeros(self.n)
        self.fly_ups = np.zeros(self.n, int)
        self.engaged_periods = np.zeros(self.n, int)
        self.min_predicted_ft = np.full(self.n, np.inf)

    def take(self, keep) -> None:
        self.core.take(keep)
        self.ids = self.ids[keep]
        self.blend = self.blend[keep]

    def solve(self, X, h, V, gamma) -> LawResult:
        """The law's solve, then :func:`tf_core.protection.decide` on every flight of the batch."""
        law = self.core.solve(X, h, V, gamma)
        d = decide(self.monitor, X, h, V, gamma, law, self.blend, self.dt_s)
        ids = self.ids
        np.minimum.at(self.min_predicted_ft, ids, d.clearance_ft)
        self.fly_ups[ids[d.started]] += 1
        self.blend = d.blend
        if d.result is not law:
            self.engaged_periods[ids[d.blend > 0.0]] += 1
            self.core.applied(d.result.eta, d.result.alpha)  # (the model-error estimate's command)
        return d.result


def campaign_fly_up_parameters(spec) -> FlyUpParameters:
    """The monitor matched to a campaign's actuators: the slowest alpha loop (as a first-order lag of
    2 zeta / omega) and the slowest engine the campaign draws."""
    d = spec.distributions

    def worst(key, pick):
        dist = d.get(key)
        if dist is None:
            return None
        if dist.dist == "fixed":
            return float(dist.a)
        if dist.dist == "uniform":
            return float(pick(dist.a, dist.b))
        return float(pick(dist.a - 3.0 * dist.b, dist.a + 3.0 * dist.b))  # normal: 3 sigma

    omega = worst("actuators.alpha_frequency_rad_s", min)
    zeta = worst("actuators.alpha_damping", max) or ACTUATORS["alpha_damping"].default
    engine = worst("actuators.engine_lag_s", max)
    # A campaign may draw lags beyond what the monitor's prediction takes (its engine up to 100 s):
    # the prediction then flies its longest lag.
    kw = {}
    if omega:
        kw["alpha_lag_s"] = min(FLY_UP["alpha_lag_s"].hi, 2.0 * zeta / omega)
    if engine:
        kw["engine_lag_s"] = min(FLY_UP["engine_lag_s"].hi, engine)
    return FlyUpParameters(**kw)
