"""Fly-up protection over a batch of flights (the campaigns' batch stepper).

:class:`ProtectedController` wraps a :class:`~tf_core.simulation.ControllerCore` so that
:func:`tf_core.stepper.simulate_batch` flies every flight of a batch with the fly-up monitor of
:mod:`tf_core.protection`: the same recovery prediction (on arrays), the same trigger, hand-back and
blend as :meth:`FlyUpMonitor.step`, flight by flight. A campaign flies with it through
``tf_core.campaign.run.fly_chunk`` (``fly_up: true`` or ``tf-campaign run --fly-up on``).
"""

from __future__ import annotations

import numpy as np

from .protection import FlyUpMonitor, FlyUpParameters, _mix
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
        law = self.core.solve(X, h, V, gamma)
        mon, p = self.monitor, self.monitor.params
        ac = mon.aircraft
        clearance = np.asarray(
            mon.predict(X, h, V, gamma, law.eta, law.alpha, need=p.min_clearance_ft).min_clearance_ft
        )
        ids = self.ids
        np.minimum.at(self.min_predicted_ft, ids, clearance)
        was = self.blend
        starts = (was == 0.0) & (clearance < p.min_clearance_ft)
        self.fly_ups[ids[starts]] += 1
        blend = np.where(starts, 1.0, was)
        engaged = was > 0.0
        a_rec = None
        if engaged.any():
            # The hand-back test of FlyUpMonitor.step, on the flights in a fly-up only.
            a_rec = mon.recovery_alpha(h, V, gamma)
            e = np.nonzero(engaged)[0]
            Xe, he, Ve, ge = (np.asarray(v)[e] for v in (X, h, V, gamma))
            le, la, re, we = np.asarray(law.eta)[e], np.asarray(law.alpha)[e], a_rec[e], was[e]
            step = 1.0 if p.release_time_s <= self.dt_s else self.dt_s / p.release_time_s
            b_next = np.maximum(0.0, we - step)
            eta_n, alpha_n = _mix(le, la, ac.eta_max, re, b_next)
            margin = p.min_clearance_ft + p.release_margin_ft
            c_next = np.asarray(
                mon.predict(Xe, he, Ve, ge, eta_n, alpha_n, release=True, need=margin).min_clearance_ft
            )
            release = c_next >= margin
            new = np.where(release, b_next, we)
            partial = ~release & (we < 1.0)
            if partial.any():
                q = np.nonzero(partial)[0]
                eta_b, alpha_b = _mix(le[q], la[q], ac.eta_max, re[q], we[q])
                c_b = np.asarray(
                    mon.predict(
                        Xe[q], he[q], Ve[q], ge[q], eta_b, alpha_b, need=p.min_clearance_ft
                    ).min_clearance_ft
                )
                new[q] = np.where(c_b < p.min_clearance_ft, 1.0, new[q])
            blend = blend.copy()
            blend[e] = new
        self.blend = blend
        if not (blend > 0.0).any():
            return law
        self.engaged_periods[ids[blend > 0.0]] += 1
        if a_rec is None:
            a_rec = mon.recovery_alpha(h, V, gamma)
        eta, alpha = _mix(law.eta, law.alpha, ac.eta_max, a_rec, blend)
        return law._replace(eta=eta, alpha=alpha)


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
    zeta = worst("actuators.alpha_damping", max) or 0.7
    engine = worst("actuators.engine_lag_s", max)
    kw = {}
    if omega:
        kw["alpha_lag_s"] = min(20.0, 2.0 * zeta / omega)
    if engine:
        kw["engine_lag_s"] = min(20.0, engine)
    return FlyUpParameters(**kw)
