"""Figures (matplotlib, PNG). Computation lives elsewhere; these functions only draw.

The Agg back end is selected on import so that plots work on machines with no display.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .units import LENGTH_SCALE_FT  # noqa: E402


def plot_reference(table, terrain, path: str | Path, title: str = "Terrain-following reference") -> Path:
    """Terrain, ground, reference altitude, Mach, alpha* and eta* against downrange (one PNG).

    Parameters
    ----------
    table : ReferenceTable
    terrain : Terrain
    path : str or Path
        Output PNG.
    """
    path = Path(path)
    x_ft = table.X * LENGTH_SCALE_FT
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True, constrained_layout=True)
    ax = axes[0]
    ground = terrain.ground_ft(x_ft)
    ax.fill_between(x_ft, np.minimum(ground.min(), 0.0), ground, color="0.8", label="ground")
    ax.plot(
        x_ft, ground + terrain.clearance_ft, "k--", lw=1, label=f"F = ground + {terrain.clearance_ft:g} ft"
    )
    ax.plot(x_ft, table.h * LENGTH_SCALE_FT, "C0", lw=1.5, label="reference y*")
    ax.set_ylabel("altitude, ft")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title)
    axes[1].plot(x_ft, table.V, "C1")
    axes[1].set_ylabel("Mach V*")
    axes[2].plot(x_ft, np.degrees(table.alpha), "C2")
    axes[2].set_ylabel("alpha*, deg")
    axes[3].plot(x_ft, table.eta, "C3")
    axes[3].set_ylabel("throttle eta*")
    axes[3].set_ylim(-0.05, 1.05)
    axes[3].set_xlabel("downrange x, ft")
    for sw in table.switch_points:
        for a in axes:
            a.axvline(sw * LENGTH_SCALE_FT, color="0.5", lw=0.8, ls=":")
    for a in axes:
        a.grid(True, alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def degrees(x):
    """Radians to degrees for floats or arrays."""
    return np.degrees(x) if isinstance(x, np.ndarray) else math.degrees(x)
