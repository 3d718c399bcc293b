"""Campaign figures (matplotlib PNG): altitude fan chart, histogram of minimum clearance, minimum
clearance against each dispersed parameter."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..units import LENGTH_SCALE_FT
from .metrics import PROFILE_STATIONS


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fan_chart(path: Path, profiles: np.ndarray, reference, terrain, title: str) -> Path:
    """Percentile bands of the flown altitude over downrange, with the ground and the reference."""
    plt = _plt()
    X = np.linspace(float(reference.X[0]), reference.x_final, PROFILE_STATIONS)
    x_ft = X * LENGTH_SCALE_FT
    fig, ax = plt.subplots(figsize=(10, 4.8))
    ax.fill_between(x_ft, 0, terrain.ground_ft(x_ft), color="0.75", label="ground")
    ax.plot(x_ft, reference.at(X).h * LENGTH_SCALE_FT, "k--", lw=1, label="reference")
    with np.errstate(all="ignore"):
        for (lo, hi), alpha in (((0.1, 99.9), 0.15), ((5, 95), 0.3), ((25, 75), 0.5)):
            a = np.nanpercentile(profiles, lo, axis=0)
            b = np.nanpercentile(profiles, hi, axis=0)
            ax.fill_between(x_ft, a, b, color="tab:blue", alpha=alpha, lw=0, label=f"{lo:g}-{hi:g} %")
        ax.plot(x_ft, np.nanmedian(profiles, axis=0), color="tab:blue", lw=1.2, label="median")
    ax.set_xlabel("downrange x, ft")
    ax.set_ylabel("altitude y, ft")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def clearance_histogram(path: Path, clearance_ft: np.ndarray, title: str) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.hist(clearance_ft, bins=min(100, max(10, len(clearance_ft) // 10)), color="tab:blue")
    ax.axvline(0.0, color="r", lw=1, label="ground")
    ax.set_xlabel("minimum clearance over the ground, ft")
    ax.set_ylabel("flights")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def clearance_scatter(path: Path, table: dict, dispersed: list[str], title: str) -> Path | None:
    """Minimum clearance against each dispersed parameter (one panel each)."""
    if not dispersed:
        return None
    plt = _plt()
    n = len(dispersed)
    ncol = min(3, n)
    nrow = (n + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(4 * ncol, 3.2 * nrow), squeeze=False)
    y = table["min_clearance_ft"]
    contact = table["contact"].astype(bool)
    for ax, key in zip(axes.flat, dispersed, strict=False):
        col = key.replace(".", "_")
        ax.scatter(table[col][~contact], y[~contact], s=4, alpha=0.5, label="no contact")
        ax.scatter(table[col][contact], y[contact], s=6, color="r", label="contact")
        ax.axhline(0.0, color="r", lw=0.8)
        ax.set_xlabel(key)
        ax.set_ylabel("min clearance, ft")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
