"""Model-error-aware prediction: the rates the nominal model misses, estimated from the state history,
in the law's prediction and in its reference control (not in the paper; off by default).

The law predicts with the nominal model, but a plant with other C_Lalpha, C_D0, thrust or weight
(Eq. 55's model error, a campaign's plant factors) flies

    V' = f_V(x, u) + b_V,    gamma' = f_gamma(x, u) + b_gamma        (Eqs. 18-19 plus rates b)

On the reference the law then predicts e = delta (f(x*, u) - f(x*, u*)) where the plant gets
delta (f(x*, u) + b - f(x*, u*)), and the weight R (u - u*) of Eq. 9 holds u off the control that
would cancel b: the flight settles off the reference (Sec. IV's model error ends 6.9 ft low and
31 ft/s slow with the paper's gains). Three additions, with ``bias_time_constant_s`` = tau > 0:

* **Estimate.** Between consecutive samples the plant held the applied command u over the period, so
  b = (Delta V, Delta gamma) / Delta X - f(x_mid, u) at the mid-point of the two states (the
  finite-difference rate is the mid-point rate to second order), low-pass filtered per sample with
  gain 1 - exp(-Delta t / tau), Delta t = Delta X / (V cos gamma) (dimensionless time, then s).
* **Prediction.** The errors gain delta b_V, delta b_gamma, and the ½ delta² b_gamma / cos² gamma* that
  b_gamma adds to h'' = gamma' / cos² gamma (:func:`tf_core.tf_law.error_shifted_reference`).
* **Feedforward.** The reference control moves to u* + Delta u with G Delta u = -b (G of Eqs. 50-51 at
  the reference point), clipped to Eqs. 43-44's bounds. To first order in b, u = u* + Delta u then
  makes every predicted error zero on the reference with no control penalty: the reference is again
  the closed loop's equilibrium, and the terminal offset goes.

A disturbance that changes faster than tau (a gust) is followed too, which is not always better: the
README's table gives both the model error and the wind cases.
"""

from __future__ import annotations

import math

import numpy as np

from .dynamics import control_sensitivities, path_rates, specific_forces
from .elementary import clip_float, ops_for
from .reference import ReferencePoint
from .tf_law import error_shifted_reference
from .units import TIME_SCALE_S


class RateBias:
    """The estimate of (b_V, b_gamma) of one flight (floats) or a batch (arrays), per unit X.

    :meth:`update` takes the state of a new sample and updates the estimate from the previous sample
    and the command applied over the period between them; :meth:`shifted` gives the reference point
    the law solves against; :meth:`solved` and :meth:`applied` give it the sample's state and the
    command applied from it (:class:`~tf_core.simulation.ControllerCore` makes these calls).
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.b: tuple | None = None
        self._last: tuple | None = None  # (X, h, V, gamma) of the previous sample
        self._u: tuple | None = None  # the command applied from it

    @property
    def started(self) -> bool:
        """Whether a sample has been seen since the last :meth:`reset`."""
        return self._last is not None

    def take(self, keep) -> None:
        """Keep the flights ``keep`` (index or mask) of a batch."""
        for name in ("b", "_last", "_u"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, tuple(v[keep] for v in value))

    def solved(self, X, h, V, gamma, eta, alpha) -> None:
        """The sample's state and the law's command (the applied one unless :meth:`applied` follows)."""
        self._last, self._u = (X, h, V, gamma), (eta, alpha)

    def applied(self, eta, alpha) -> None:
        """The command actually applied over the coming period (a fly-up's, say), if not the law's."""
        self._u = (eta, alpha)

    def update(self, aircraft, X, h, V, gamma, tau_s: float) -> None:
        """The estimate from the previous sample to this one (module docstring)."""
        if self._last is None:
            return
        X0, h0, V0, g0 = self._last
        eta, alpha = self._u
        hm, Vm, gm = 0.5 * (h + h0), 0.5 * (V + V0), 0.5 * (gamma + g0)
        f = path_rates(aircraft.state_terms(hm, Vm), Vm, gm, eta, alpha)  # Eqs. 18-19 at the mid-point
        dX = X - X0
        if isinstance(dX, np.ndarray):
            with np.errstate(all="ignore"):
                step = dX > 0.0
                safe = np.where(step, dX, 1.0)
                raw_v, raw_g = (V - V0) / safe - f.f_v, (gamma - g0) / safe - f.f_gamma
                gain = np.where(step, -np.expm1(-safe / (Vm * np.cos(gm)) * TIME_SCALE_S / tau_s), 0.0)
        else:
            if not dX > 0.0:
                return
            raw_v, raw_g = (V - V0) / dX - f.f_v, (gamma - g0) / dX - f.f_gamma
            gain = -math.expm1(-dX / (Vm * math.cos(gm)) * TIME_SCALE_S / tau_s)
        b_v, b_g = self.b if self.b is not None else (0.0 * raw_v, 0.0 * raw_g)
        self.b = (b_v + gain * (raw_v - b_v), b_g + gain * (raw_g - b_g))

    def shifted(self, law, ref: ReferencePoint) -> ReferencePoint:
        """``ref`` with the estimate in the law's predicted errors and its control fed forward."""
        if self.b is None:
            return ref
        b_v, b_g = self.b
        ac, delta = law.aircraft, law.params.delta
        batch = isinstance(ref.gamma, np.ndarray)
        ops = ops_for(ref.h, ref.V, ref.gamma, ref.eta, ref.alpha)
        terms = ac.state_terms(ref.h, ref.V)
        a_t, _, _, ca, sa, cg, _, _, _ = specific_forces(terms, ref.gamma, ref.eta, ref.alpha, ops)
        v_cg = ref.V * cg
        g11, g12, g21, g22 = control_sensitivities(terms, ref.alpha, a_t, ca, sa, v_cg, ref.V * v_cg)
        det = g11 * g22 - g12 * g21  # Eqs. 50-51's G; G Δu = -b
        d_eta = -(g22 * b_v - g12 * b_g) / det
        d_alpha = -(g11 * b_g - g21 * b_v) / det
        (e_lo, a_lo), (e_hi, a_hi) = ac.control_lower, ac.control_upper
        if batch:
            eta, alpha = np.clip(ref.eta + d_eta, e_lo, e_hi), np.clip(ref.alpha + d_alpha, a_lo, a_hi)
        else:
            eta, alpha = clip_float(ref.eta + d_eta, e_lo, e_hi), clip_float(ref.alpha + d_alpha, a_lo, a_hi)
        de_h = 0.5 * delta * delta * b_g / (cg * cg)  # (γ' / cos²γ in ½δ²h'')
        moved = error_shifted_reference(ref, delta, de_h, delta * b_v, delta * b_g)
        return moved._replace(eta=eta, alpha=alpha)
