"""The one downrange loop (tf_core.simulation.fly_downrange) of paper mode and Theorem 2.

* its hand-unrolled RK4 step gives the same bits as the generic :func:`tf_core.numerics.rk4_step`
  on the same stages (the predictive law and Theorem 2's, calm air and the Eq. 59 wind);
* its ends: a node's event stops it at that node, ``valid`` turning False ends it as diverged,
  otherwise it ends at the last node, recorded with a stage-0 solve there.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tf_core.dynamics import downrange_rates, dtau_dx
from tf_core.events import FlightEvent
from tf_core.numerics import rk4_step
from tf_core.simulation import fly_downrange, state_is_valid
from tf_core.tf_law import TerrainFollowingLaw
from tf_core.theorem2 import Theorem2Law, Theorem2Parameters
from tf_core.units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS
from tf_core.wind import SinusoidalVerticalWind

STEP = 1e-4


def _recorder(law, reference):
    """controls/node callbacks that warm-start each stage from its last solution and log everything."""
    warm = [None] * 4
    solves, nodes = [], []

    def controls(k, stage, X, h, V, g):
        res = law.solve(h, V, g, reference(X), warm[stage])
        warm[stage] = (res.eta, res.alpha)
        solves.append((k, stage, X, h, V, g, *res))
        return res

    def node(k, X, h, V, g, tau, res):
        nodes.append((k, X, h, V, g, tau, res.eta, res.alpha))

    return controls, node, solves, nodes


def _generic_loop(plant, wind, xs, state, controls, node):
    """The same loop on numerics.rk4_step (the stage points X, X + s/2, X + s/2, X + s)."""
    X, y = xs[0], list(state)
    for k in range(len(xs) - 1):
        u0 = controls(k, 0, X, y[0], y[1], y[2])
        node(k, X, *y, u0)
        s = xs[k + 1] - X
        stage_x = (X, X + 0.5 * s, X + 0.5 * s, xs[k + 1])

        def rates(i, yy, k=k, u0=u0, stage_x=stage_x):
            u = u0 if i == 0 else controls(k, i, stage_x[i], yy[0], yy[1], yy[2])
            d = downrange_rates(plant, stage_x[i], yy[0], yy[1], yy[2], u.eta, u.alpha, wind)
            return d[0], d[1], d[2], dtau_dx(yy[1], yy[2])

        y = rk4_step(rates, y, s)
        X = xs[k + 1]
    node(len(xs) - 1, X, *y, controls(len(xs) - 1, 0, X, y[0], y[1], y[2]))


def _start(reference_table, X0, dy_ft, dv_fps, dgamma_deg):
    r = reference_table.at(X0)
    return (
        r.h + dy_ft / LENGTH_SCALE_FT,
        r.V + dv_fps / SPEED_OF_SOUND_FTPS,
        r.gamma + math.radians(dgamma_deg),
        0.0,
    )


@pytest.mark.parametrize("law_kind", ["predictive", "theorem2"])
@pytest.mark.parametrize("wind", [None, SinusoidalVerticalWind(60.0, 3500.0)])
def test_unrolled_step_gives_the_bits_of_rk4_step(aircraft, reference_table, law_kind, wind):
    if law_kind == "predictive":  # case 1's errors (Eq. 53): both controls saturate at first
        law, X0, start = TerrainFollowingLaw(aircraft), 0.0, (600.0, 557.5 * 0.25, 10.0)
    else:  # small errors, Theorem 2 unsaturated
        law, X0, start = Theorem2Law(aircraft, Theorem2Parameters()), 0.05, (20.0, 2.0, 0.3)
    xs = [X0 + k * STEP for k in range(300)] + [X0 + 300.5 * STEP]  # a shorter last step too
    state = _start(reference_table, X0, *start)
    got, want = _recorder(law, reference_table.at), _recorder(law, reference_table.at)
    end = fly_downrange(aircraft, wind, xs, X0, state, got[0], got[1], state_is_valid)
    _generic_loop(aircraft, wind, xs, state, want[0], want[1])
    assert end == FlightEvent.X_FINAL
    assert len(got[3]) == len(xs) and len(got[2]) == 4 * (len(xs) - 1) + 1
    for a, b in ((got[2], want[2]), (got[3], want[3])):
        assert np.array_equal(np.array(a, float), np.array(b, float))  # bit for bit


def test_ends_at_a_node_event_on_divergence_or_at_the_last_node(aircraft, reference_table):
    law = TerrainFollowingLaw(aircraft)
    xs = [k * STEP for k in range(50)]
    state = _start(reference_table, 0.0, 100.0, 0.0, 0.0)
    controls, node, solves, nodes = _recorder(law, reference_table.at)

    def stop_at_10(k, *rest):
        node(k, *rest)
        return FlightEvent.GROUND_CONTACT if k == 10 else None

    reports = []
    end = fly_downrange(aircraft, None, xs, 0.0, state, controls, stop_at_10, report=reports.append, every=4)
    assert end == FlightEvent.GROUND_CONTACT
    assert [n[0] for n in nodes] == list(range(11))  # node 10 recorded, no step from it
    assert len(solves) == 4 * 10 + 1
    assert reports == [xs[k + 1] for k in range(0, 10, 4)]

    controls, node, solves, nodes = _recorder(law, reference_table.at)
    end = fly_downrange(aircraft, None, xs, 0.0, state, controls, node, lambda X, h, V, g: X < xs[5])
    assert end == FlightEvent.DIVERGED
    assert [n[0] for n in nodes] == list(range(5))  # the state at xs[5] is not recorded

    controls, node, solves, nodes = _recorder(law, reference_table.at)
    assert fly_downrange(aircraft, None, xs, 0.0, state, controls, node) == FlightEvent.X_FINAL
    assert [n[0] for n in nodes] == list(range(50)) and solves[-1][:3] == (49, 0, xs[-1])
    # tau integrates dtau/dX = 1 / (V cos gamma): the trapezoidal rule on the nodes agrees to O(step^2)
    a = np.array(nodes)
    rate = 1.0 / (a[:, 3] * np.cos(a[:, 4]))
    trapezoid = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(a[:, 1]))])
    assert np.allclose(a[:, 5], trapezoid, rtol=1e-7, atol=0.0)
