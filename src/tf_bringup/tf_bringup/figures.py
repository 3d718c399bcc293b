"""The flight figure of ``tf-fly --out``: altitude, angle of attack and throttle against downrange.

Drawing only (matplotlib, Agg back end, PNG); the numbers come from the monitor's log arrays.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tf_core.units import LENGTH_SCALE_FT  # noqa: E402


def plot_flight(arrays, reference, terrain, path: str | Path, title: str) -> Path:
    """Flown altitude over the ground and the reference, and the commands against their reference values.

    Parameters
    ----------
    arrays : dict
        ``FlightLog.arrays()`` columns (dimensionless X, h; alpha in rad).
    reference : ReferenceTable
    terrain : Terrain
    path : str or Path
        Output PNG.
    title : str
    """
    path = Path(path)
    x = np.asarray(arrays["X"])
    x_ft = x * LENGTH_SCALE_FT
    ref = reference.at(x)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True, constrained_layout=True)
    ground = terrain.ground_ft(x_ft)
    axes[0].fill_between(x_ft, np.minimum(ground.min(), 0.0), ground, color="0.8", label="ground")
    axes[0].plot(x_ft, ref.h * LENGTH_SCALE_FT, "k--", lw=1, label="reference y*")
    axes[0].plot(x_ft, np.asarray(arrays["h"]) * LENGTH_SCALE_FT, "C0", lw=1.5, label="flown y")
    axes[0].set_ylabel("altitude, ft")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(title)
    axes[1].plot(x_ft, np.degrees(ref.alpha), "k--", lw=1, label="alpha*")
    axes[1].plot(x_ft, np.degrees(np.asarray(arrays["alpha"])), "C2", label="alpha command")
    axes[1].set_ylabel("alpha, deg")
    axes[1].legend(loc="upper right", fontsize=8)
    axes[2].plot(x_ft, ref.eta, "k--", lw=1, label="eta*")
    axes[2].plot(x_ft, np.asarray(arrays["eta"]), "C3", label="throttle command")
    axes[2].set_ylabel("throttle eta")
    axes[2].set_ylim(-0.05, 1.05)
    axes[2].set_xlabel("downrange x, ft")
    axes[2].legend(loc="upper right", fontsize=8)
    for a in axes:
        a.grid(True, alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
