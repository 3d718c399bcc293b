"""The terrain-following reference trajectory (Sec. III, Eqs. 24-27, 45-46), by concern:

* :mod:`.problem`: :class:`ReferenceProblem`, the boundary conditions and the throttle band;
* :mod:`.generator`: :class:`ReferenceGenerator`, the inverse-dynamics generation (h* = F, alpha* by
  trim, V* by RK4 passes, the least-J one-switch bang-bang throttle);
* :mod:`.table`: :class:`ReferenceTable`, the validated table and its look-up :meth:`~ReferenceTable.at`;
* :mod:`.interpolation`: :class:`ReferencePoint` and the Hermite interpolation between nodes;
* :mod:`.table_io`: the file format ``tf-reference-table/1``;
* :mod:`.paths`: :func:`path_points`, where the published reference and terrain paths are sampled;
* :mod:`.check`: :func:`direct_piecewise_optimum`, the independent check by direct optimisation.
"""

from .check import direct_piecewise_optimum, piecewise_flight
from .generator import (
    GENERATION_BYTES_PER_STEP,
    GENERATION_MEMORY_LIMIT_BYTES,
    Candidate,
    ReferenceGenerator,
    trim_alpha,
)
from .interpolation import ReferencePoint
from .paths import PATH_POSES, PathPoints, path_points
from .problem import BOUNDARY_FIELDS, GAMMA_TOLERANCE_RAD, ReferenceProblem
from .table import TABLE_COLUMNS, TABLE_FORMAT, ReferenceTable
from .table_io import load_table, save_table

__all__ = [
    "BOUNDARY_FIELDS",
    "GAMMA_TOLERANCE_RAD",
    "GENERATION_BYTES_PER_STEP",
    "GENERATION_MEMORY_LIMIT_BYTES",
    "PATH_POSES",
    "TABLE_COLUMNS",
    "TABLE_FORMAT",
    "Candidate",
    "PathPoints",
    "ReferenceGenerator",
    "ReferencePoint",
    "ReferenceProblem",
    "ReferenceTable",
    "direct_piecewise_optimum",
    "load_table",
    "path_points",
    "piecewise_flight",
    "save_table",
    "trim_alpha",
]
