"""Where the published paths sample the reference and the ground: /tf/reference_path, /tf/terrain_path.

The reference path is for looking at: ``path_poses`` points spaced evenly over the flight. The terrain
path is also the record of the ground a flight was measured against (``tf-bag report`` rebuilds the raw
ground from it, :class:`tf_core.terrain.PublishedTerrain`), so for a terrain with raw ground samples it
holds every sample inside the flight as well; between its poses the ground is linear, exactly as
:class:`tf_core.terrain.RawGround` interpolates it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ..parameters import Field
from ..units import dimensionless_to_ft
from .table import ReferenceTable

PATH_POSES = Field(
    "path_poses",
    500,
    description="poses in each of the two visualisation paths",
    lo=2,
    hi=100_000,
)
"""Evenly spaced poses of the reference path (and the least the terrain path has): both ends need 2."""


class PathPoints(NamedTuple):
    """Downrange of the poses of the two published paths.

    Attributes
    ----------
    reference_X : ndarray, shape (n,)
        Dimensionless downrange X (Eq. 20) of the reference path's poses, ``n = poses``, evenly spaced
        from the table's first node to ``x_final``.
    ground_x_ft : ndarray, shape (m,)
        Downrange of the terrain path's poses, ft, strictly increasing, ``m >= n``: the reference
        path's points in ft, plus every raw ground sample strictly between the first and the last.
    """

    reference_X: npt.NDArray[np.float64]
    ground_x_ft: npt.NDArray[np.float64]


def path_points(table: ReferenceTable, terrain, poses: int = PATH_POSES.default) -> PathPoints:
    """The downrange points at which the reference path and the terrain path are published.

    Parameters
    ----------
    table : ReferenceTable
        The reference the paths show (its X from ``table.X[0]`` to ``table.x_final``, dimensionless).
    terrain : Terrain
        The terrain the reference was built on; where it has a raw ground (``terrain.ground``, a
        :class:`~tf_core.terrain.RawGround` of a sampled or lowest-safe-profile terrain), its samples
        inside the flight are added to the terrain path so the path holds the ground itself. The
        analytic terrain has none and its terrain path is sampled at the reference path's points.
    poses : int
        Evenly spaced poses, in :data:`PATH_POSES`'s range [2, 100000].

    Returns
    -------
    PathPoints
        ``reference_X`` (dimensionless) and ``ground_x_ft`` (ft).

    Raises
    ------
    InputError
        ``poses`` outside its range (names ``path_poses`` and the range).
    """
    PATH_POSES.check(poses)
    X = np.linspace(table.X[0], table.x_final, poses)
    x_ft = dimensionless_to_ft(X)
    ground = getattr(terrain, "ground", None)
    if ground is None:
        return PathPoints(X, x_ft)
    xs = ground.downrange_ft
    return PathPoints(X, np.union1d(x_ft, xs[(xs > x_ft[0]) & (xs < x_ft[-1])]))
