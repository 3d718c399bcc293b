"""tf_core's own fast tests (run by ``colcon test``): the installed configuration and paper numbers.

They use what is installed (the configuration in share/tf_core/config when colcon built the package),
so they also show that a copied package carries everything it needs.
"""

from __future__ import annotations

import pytest

from tf_core.config import config_dir, load_aircraft, load_reference_problem, load_terrain
from tf_core.reference import ReferenceGenerator
from tf_core.scenarios import list_scenarios, load_scenario

L_FT = 1114.9**2 / 32.174  # length scale v_s^2 / g of Eq. 20, ft (retyped, not imported)


def test_the_configuration_ships_with_the_package():
    where = config_dir()
    for name in ("aircraft.yaml", "terrain.yaml", "reference.yaml", "nodes.yaml"):
        assert (where / name).is_file(), f"{where / name} not installed"
    assert {"nominal", "case1", "case2", "model_error", "wind0", "wind600"} <= set(list_scenarios())


@pytest.mark.parametrize("name", ["nominal", "case1", "case2", "model_error", "wind0", "wind600"])
def test_every_paper_scenario_loads(name):
    assert load_scenario(name).name == name


def test_reference_meets_eqs_45_46_with_one_throttle_switch():
    # Eqs. 45-46: y(0) = 200 ft, y(x_f) = 640 ft at x_f = 65,000 ft, gamma = 0 at both ends, Mach 1 at
    # x_f (V is scaled by the speed of sound, Eq. 20); one throttle switch 0.7 -> 0.3 near 13,800 ft.
    table = ReferenceGenerator(load_aircraft(), load_terrain(), load_reference_problem()).generate()
    assert table.X[-1] * L_FT == pytest.approx(65_000.0, abs=1e-9)
    assert table.h[0] * L_FT == pytest.approx(200.0, abs=1e-9)
    assert table.h[-1] * L_FT == pytest.approx(640.0, abs=1e-9)
    assert abs(table.gamma[0]) < 1e-12 and abs(table.gamma[-1]) < 1e-12
    assert abs(table.V[-1] - 1.0) <= 1e-6
    assert table.switch_points.shape == (1,)
    assert table.switch_points[0] * L_FT == pytest.approx(13_800.0, abs=300.0)
    assert table.eta[0] == pytest.approx(0.7) and table.eta[-1] == pytest.approx(0.3)
    assert table.flight_time_s == pytest.approx(70.0, rel=0.02)
