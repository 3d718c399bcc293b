"""Wind-aware prediction (tf_core.wind_aware): Eqs. 56-58 in the law's prediction; the wind estimate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tf_core.metrics import flight_metrics
from tf_core.scenarios import load_scenario
from tf_core.simulation import ControllerCore, Plant, PlantState, simulate_sampled
from tf_core.tf_law import LawParameters, TerrainFollowingLaw
from tf_core.units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS
from tf_core.wind import SinusoidalVerticalWind
from tf_core.wind_aware import WindAwareController, WindEstimator, wind_shifted_reference


def test_shifted_reference_adds_the_wind_terms_to_the_predicted_errors(aircraft, reference_table):
    d = 0.0025
    law = TerrainFollowingLaw(aircraft, LawParameters(delta=d))
    r = reference_table.at(0.5)
    h, V, g, eta, alpha = r.h + 0.003, r.V + 0.02, r.gamma - 0.05, 0.5, 0.03
    w, w_x = 0.04, 0.7
    base = law.predicted_errors(h, V, g, r, eta, alpha)
    wind = law.predicted_errors(h, V, g, wind_shifted_reference(r, d, V, g, w, w_x), eta, alpha)
    # Eq. 56: h' gains W / (V cos g); Eq. 57: V' loses W_X sin g; Eq. 58: g' loses W_X cos g / V.
    assert wind.e_h - base.e_h == pytest.approx(d * w / (V * math.cos(g)), rel=1e-9)
    assert wind.e_v - base.e_v == pytest.approx(-d * w_x * math.sin(g), rel=1e-9)
    assert wind.e_gamma - base.e_gamma == pytest.approx(-d * w_x * math.cos(g) / V, rel=1e-9)


def test_estimator_recovers_the_plant_wind_from_its_states(aircraft):
    wind = SinusoidalVerticalWind(60.0, 3500.0)
    plant = Plant(aircraft, wind)
    s = PlantState(0.1, 800.0 / LENGTH_SCALE_FT, 0.8, 0.02, 0.0)
    est = WindEstimator()
    errs, errs_x = [], []
    prev_x = None
    for k in range(300):
        w_hat, wx_hat = est.update(s.X, s.h, s.V, s.gamma)
        if prev_x is not None and k > 2:
            xm = 0.5 * (s.X + prev_x)
            errs.append(w_hat - wind(xm)[0])
            errs_x.append(wx_hat - wind(xm)[1])
        prev_x = s.X
        s = plant.advance(s, 0.01, 0.5, 0.03, 10)
    w0 = 60.0 / SPEED_OF_SOUND_FTPS
    k = 2 * math.pi * LENGTH_SCALE_FT / 3500.0
    assert np.max(np.abs(errs)) < 0.01 * w0  # within 1 % of the amplitude (0.6 ft/s)
    assert np.max(np.abs(errs_x)) < 0.1 * w0 * k  # the gradient lags half a sample: within 10 %


def test_without_wind_it_is_the_paper_controller(aircraft, reference_table):
    law = TerrainFollowingLaw(aircraft)
    plain, aware = ControllerCore(law, reference_table), WindAwareController(law, reference_table, "scenario")
    r = reference_table.at(0.3)
    for dh in (0.0, 0.004, -0.002):
        assert aware.solve(0.3, r.h + dh, r.V, r.gamma) == plain.solve(0.3, r.h + dh, r.V, r.gamma)


@pytest.mark.slow
@pytest.mark.parametrize("source", ["scenario", "estimate"])
def test_knowing_the_wind_reduces_the_wind0_undershoot(source, aircraft, terrain, reference_table):
    """Sec. IV's remark: the law that knows the wind undershoots less (sampled mode, 100 Hz)."""
    sc = load_scenario("wind0")

    def fly(ctl):
        log = simulate_sampled(sc.plant(aircraft), ctl, terrain, sc.initial_state(reference_table))
        return flight_metrics(log.arrays(), reference_table, terrain, log.ended, log.ground_contact)

    blind = fly(sc.controller(aircraft, reference_table))
    aware = fly(WindAwareController(sc.controller_law(aircraft), reference_table, source, sc.wind))
    assert blind["min_dh_ft"] < -20.0  # README: -24.6 ft
    assert aware["min_dh_ft"] > 0.7 * blind["min_dh_ft"]  # measured -13.8 / -13.9 ft
