"""Tests of tf_core.reference.path_points: where /tf/reference_path and /tf/terrain_path are sampled.

What must hold: the reference path's poses are evenly spaced over the whole flight (first node to
x_f); the terrain path holds those points and every raw ground sample strictly inside the flight, so
the piecewise-linear curve through its poses *is* the raw ground there (what tf-bag report measures
clearance against); a terrain without raw samples (the analytic default) is sampled at the reference
points; ``poses`` outside [2, 100000] is refused naming ``path_poses``.
"""

from __future__ import annotations

import numpy as np
import pytest

from tf_core.errors import InputError
from tf_core.reference import PATH_POSES, path_points
from tf_core.terrain import PublishedTerrain, RawGround
from tf_core.units import dimensionless_to_ft

L_FT = 1114.9**2 / 32.174  # v_s^2 / g, ft (Eq. 20), retyped


def _ground_with_samples(reference_table, n_poses):
    """A raw ground whose samples start before the flight, end after it, include one pose point exactly
    and put sharp corners between poses (so a path through the poses alone would cut them)."""
    # through the core's converter so that one sample can sit on a pose point bit for bit
    x_poses_ft = dimensionless_to_ft(np.linspace(reference_table.X[0], reference_table.x_final, n_poses))
    step = x_poses_ft[1] - x_poses_ft[0]
    inside = x_poses_ft[0] + step * (np.arange(1, 3 * (n_poses - 1)) / 3.0 + 0.05)
    inside = inside[inside < x_poses_ft[-1]]
    x = np.concatenate(([x_poses_ft[0] - 500.0, x_poses_ft[0] - 100.0], inside, [x_poses_ft[-1] + 300.0]))
    x = np.union1d(x, [x_poses_ft[3]])  # one sample exactly on a pose point
    z = 100.0 + 400.0 * (np.arange(len(x)) % 2)  # a saw-tooth: every sample is a corner
    return RawGround(x, z, source="test saw-tooth"), x_poses_ft


def test_reference_points_evenly_over_the_whole_flight(reference_table, terrain):
    n = 37
    points = path_points(reference_table, terrain, n)
    X = points.reference_X
    assert X.shape == (n,)
    assert X[0] == reference_table.X[0]
    assert X[-1] == reference_table.x_final
    np.testing.assert_allclose(np.diff(X), (X[-1] - X[0]) / (n - 1), rtol=1e-12)


def test_analytic_terrain_path_at_the_reference_points(reference_table, terrain):
    # The default analytic terrain has no raw samples: both paths share their downrange.
    assert getattr(terrain, "ground", None) is None
    points = path_points(reference_table, terrain, 50)
    np.testing.assert_allclose(points.ground_x_ft, points.reference_X * L_FT, rtol=1e-12, atol=0.0)


def test_terrain_path_holds_every_raw_sample_inside_the_flight(reference_table):
    n = 40
    ground, x_poses_ft = _ground_with_samples(reference_table, n)
    terrain = PublishedTerrain(ground, reference_table, clearance_ft=200.0)
    x = path_points(reference_table, terrain, n).ground_x_ft
    samples = ground.downrange_ft
    strictly_inside = samples[(samples > x_poses_ft[0]) & (samples < x_poses_ft[-1])]
    assert np.all(np.diff(x) > 0.0)  # strictly increasing: a pose on a sample is not repeated
    assert np.isin(strictly_inside, x).all()
    np.testing.assert_allclose(x[[0, -1]], x_poses_ft[[0, -1]], rtol=1e-12)  # nothing outside the flight
    n_coinciding = 1  # the sample placed on a pose point
    assert len(x) == n + len(strictly_inside) - n_coinciding


def test_line_through_the_terrain_path_is_the_raw_ground(reference_table):
    # The reason the samples are there: linear interpolation between the published poses gives back
    # the raw ground everywhere inside the flight; through the reference points alone it would not.
    n = 30
    ground, x_poses_ft = _ground_with_samples(reference_table, n)
    terrain = PublishedTerrain(ground, reference_table, clearance_ft=200.0)
    x = path_points(reference_table, terrain, n).ground_x_ft
    z = terrain.ground_ft(x)
    grid = np.linspace(x_poses_ft[0], x_poses_ft[-1], 20_001)
    np.testing.assert_allclose(np.interp(grid, x, z), ground(grid), rtol=0.0, atol=1e-9)
    poses_only = np.interp(grid, x_poses_ft, ground(x_poses_ft))
    assert np.max(np.abs(poses_only - ground(grid))) > 100.0


def test_two_poses_are_the_ends(reference_table, terrain):
    points = path_points(reference_table, terrain, 2)
    np.testing.assert_array_equal(points.reference_X, [reference_table.X[0], reference_table.x_final])


def test_default_is_the_declared_one(reference_table, terrain):
    assert len(path_points(reference_table, terrain).reference_X) == PATH_POSES.default == 500


@pytest.mark.parametrize("poses", [1, 0, -3, 100_001, 2.5, True])
def test_poses_outside_the_range_refused(reference_table, terrain, poses):
    with pytest.raises(InputError, match=r"path_poses = .*: allowed range \[2, 100000\]"):
        path_points(reference_table, terrain, poses)
