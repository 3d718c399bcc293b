"""Figures (matplotlib, PNG). Computation lives elsewhere; these functions only draw.

The Agg back end is selected on import so that plots work on machines with no display.
"""

from __future__ import annotations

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
    ax.plot(x_ft, ground + terrain.clearance_ft, "k:", lw=1, label=f"ground + {terrain.clearance_ft:g} ft")
    ax.plot(x_ft, terrain.profile_ft(x_ft)[0], "k--", lw=1, label="profile F")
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


# -- Sec. IV figures (Figs. 1-9) ----------------------------------------------------------------------
ZOOM_FT = 12_000.0
"""Right edge of the zoomed panel of the flight-history figures (the initial transient), ft."""


def plot_altitude_histories(histories, reference, ground, path, title: str) -> Path:
    """Altitude against downrange for several flights, with terrain and reference (Figs. 1, 4, 7).

    Parameters
    ----------
    histories : list of (label, dict)
        Each dict holds ``x_ft`` and ``y_ft`` arrays (ft).
    reference : dict
        ``x_ft``, ``y_ft`` of the reference altitude (terrain plus clearance).
    ground : dict
        ``x_ft``, ``ground_ft`` of the ground (terrain without clearance).
    path : str or Path
    title : str

    Two panels: the whole flight, and its first :data:`ZOOM_FT` ft where the transient is.
    """
    path = Path(path)
    fig, axes = plt.subplots(2, 1, figsize=(9, 8), constrained_layout=True)
    for ax, zoom in zip(axes, (False, True), strict=True):
        gx, gy = ground["x_ft"], ground["ground_ft"]
        ax.fill_between(gx, np.minimum(gy.min(), 0.0) - 300.0, gy, color="0.82", label="ground")
        ax.plot(
            reference["x_ft"], reference["y_ft"], "k--", lw=1.0, label="reference y* (terrain + clearance)"
        )
        for i, (label, s) in enumerate(histories):
            ax.plot(s["x_ft"], s["y_ft"], color=f"C{i}", lw=1.4, label=label)
        if zoom:
            ax.set_xlim(0.0, ZOOM_FT)
            ax.set_title(f"first {ZOOM_FT:,.0f} ft", fontsize=9)
        else:
            ax.set_xlim(0.0, float(reference["x_ft"][-1]))
            ax.set_title(title)
        ax.set_ylabel("altitude y, ft")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
        top = max(float(np.max(s["y_ft"])) for _, s in histories)
        ax.set_ylim(
            min(float(gy.min()), min(float(np.min(s["y_ft"])) for _, s in histories)) - 150.0, top + 200.0
        )
    axes[-1].set_xlabel("downrange x, ft")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_control_histories(
    histories,
    key: str,
    ylabel: str,
    path,
    title: str,
    reference=None,
    bounds=None,
    extra: str | None = None,
    extra_label: str = "",
) -> Path:
    """A control history against downrange for several flights (Figs. 2-3, 5-6, 8-9).

    Parameters
    ----------
    histories : list of (label, dict)
        Each dict holds ``x_ft`` and the column ``key`` (and ``extra`` if given).
    key : str
        Column to draw (e.g. ``alpha_deg`` or ``eta``).
    ylabel : str
    path : str or Path
    title : str
    reference : dict, optional
        ``x_ft`` and the same ``key`` for the reference control (dashed).
    bounds : (float, float), optional
        Control bounds, drawn as dotted lines.
    extra : str, optional
        A second column per flight (Fig. 5's pitch theta), drawn dash-dotted.
    extra_label : str
    """
    path = Path(path)
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), constrained_layout=True)
    for ax, zoom in zip(axes, (False, True), strict=True):
        if reference is not None and key in reference:
            ax.plot(reference["x_ft"], reference[key], "k--", lw=1.0, label="reference")
        for i, (label, s) in enumerate(histories):
            ax.plot(s["x_ft"], s[key], color=f"C{i}", lw=1.2, label=label)
            if extra is not None:
                ax.plot(
                    s["x_ft"], s[extra], color=f"C{i + 2}", lw=1.2, ls="-.", label=f"{label}: {extra_label}"
                )
        if bounds is not None:
            for b in bounds:
                ax.axhline(b, color="0.4", lw=0.8, ls=":")
        last = float(histories[0][1]["x_ft"][-1])
        ax.set_xlim(0.0, ZOOM_FT if zoom else last)
        ax.set_title(f"first {ZOOM_FT:,.0f} ft" if zoom else title, fontsize=9 if zoom else None)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("downrange x, ft")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def flight_series(arrays: dict) -> dict[str, np.ndarray]:
    """Plotting columns in the paper's reporting units (ft, deg) from flight arrays (core units)."""
    X = np.asarray(arrays["X"], float)
    return {
        "x_ft": X * LENGTH_SCALE_FT,
        "y_ft": np.asarray(arrays["h"], float) * LENGTH_SCALE_FT,
        "alpha_deg": np.degrees(np.asarray(arrays["alpha"], float)),
        "theta_deg": np.degrees(np.asarray(arrays["alpha"], float) + np.asarray(arrays["gamma"], float)),
        "eta": np.asarray(arrays["eta"], float),
    }


def _shade_fly_ups(axes, x_ft, arrays: dict) -> None:
    """Shade where the fly-up protection's command was applied (``fly_up`` column), on every panel."""
    if "fly_up" not in arrays:
        return
    flags = np.asarray(arrays["fly_up"], bool)
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
    for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
        for ax in axes:
            ax.axvspan(x_ft[a], x_ft[b], color="C3", alpha=0.15, lw=0, label="fly-up" if k == 0 else None)
    if len(starts):
        axes[0].legend(loc="upper right", fontsize=8)


def plot_flight(arrays: dict, reference, terrain, out: str | Path, title: str = "flight") -> list[Path]:
    """One flight in one figure, ``out/flight.png``: altitude over the ground and the reference, angle of
    attack with pitch theta = alpha + gamma, and throttle, against downrange (reference values dashed);
    with fly-up protection, where its command was applied is shaded.

    Returns ``[out / "flight.png"]``.
    """
    out = Path(out)
    s = flight_series(arrays)
    x_ref = reference.X * LENGTH_SCALE_FT
    ground = terrain.ground_ft(x_ref)
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True, constrained_layout=True)
    ax = axes[0]
    ax.fill_between(x_ref, np.minimum(ground.min(), 0.0) - 300.0, ground, color="0.82", label="raw ground")
    ax.plot(x_ref, ground + terrain.clearance_ft, "k:", lw=0.8, label=f"ground + {terrain.clearance_ft:g} ft")
    ax.plot(x_ref, reference.h * LENGTH_SCALE_FT, "k--", lw=1.0, label="reference y* = profile F")
    ax.plot(s["x_ft"], s["y_ft"], "C0", lw=1.3, label="flown")
    ax.set_ylabel("altitude y, ft")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[1]
    ax.plot(x_ref, np.degrees(reference.alpha), "k--", lw=1.0, label="reference alpha*")
    ax.plot(s["x_ft"], s["alpha_deg"], "C1", lw=1.2, label="alpha")
    ax.plot(s["x_ft"], s["theta_deg"], "C2", lw=1.0, ls="-.", label="pitch theta = alpha + gamma")
    for b in (-10.0, 20.0):
        ax.axhline(b, color="0.4", lw=0.8, ls=":")
    ax.set_ylabel("deg")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[2]
    ax.plot(x_ref, reference.eta, "k--", lw=1.0, label="reference eta*")
    ax.plot(s["x_ft"], s["eta"], "C3", lw=1.2, label="throttle eta")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("throttle")
    ax.set_xlabel("downrange x, ft")
    ax.legend(loc="upper right", fontsize=8)
    _shade_fly_ups(axes, s["x_ft"], arrays)
    for a in axes:
        a.grid(True, alpha=0.3)
    path = out / "flight.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return [path]


def plot_terrain_profile(terrain, path: str | Path, title: str = "lowest safe profile") -> Path:
    """Raw ground, ground + clearance and the profile F over it, with the extra height F - (g + c)
    and where the slope and curvature limits bind (for an :class:`EnvelopeTerrain`)."""
    path = Path(path)
    x = np.linspace(0.0, terrain.x_final_ft, 20001)
    ground = terrain.ground_ft(x)
    f, _, d2 = terrain.profile_ft(x)
    c = terrain.clearance_ft
    fig, axes = plt.subplots(
        2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True, gridspec_kw={"height_ratios": [3, 1]}
    )
    ax = axes[0]
    ax.fill_between(x, min(float(ground.min()), 0.0) - 200.0, ground, color="0.8", label="raw ground")
    ax.plot(x, ground + c, "k:", lw=0.9, label=f"ground + {c:g} ft clearance")
    ax.plot(x, f, "C0", lw=1.4, label="lowest safe profile F")
    ax.set_ylabel("elevation, ft")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8)
    ax = axes[1]
    ax.plot(x, f - ground - c, "C1", lw=1.0, label="extra height F - (ground + clearance)")
    cost = terrain.smoothing_cost() if hasattr(terrain, "smoothing_cost") else None
    if cost:
        for key, colour in (("slope", "C2"), ("pull_up", "C3"), ("push_over", "C4")):
            for i, (a, b) in enumerate(cost["binding_ft"][key]):
                label = f"{key.replace('_', '-')} limit binds" if i == 0 else None
                ax.axvspan(a, max(b, a + 20.0), color=colour, alpha=0.25, lw=0, label=label)
        ax.set_title(
            f"mean extra {cost['mean_extra_ft']:.1f} ft, max {cost['max_extra_ft']:.1f} ft", fontsize=9
        )
    ax.set_ylabel("ft")
    ax.set_xlabel("downrange x, ft")
    ax.legend(loc="upper right", fontsize=7)
    for a in axes:
        a.grid(True, alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_end_of_flight(flights: dict, reference, path: str | Path, title: str = "") -> Path:
    """Δy and Δγ over the last :data:`tf_core.metrics.END_FRACTION` of the downrange, one line per
    flight, the last sample (x_f) marked.

    ``flights`` maps a label to ``(arrays, wind)``: a flight's sampled arrays and the vertical wind it
    flew (None: calm). The Δγ panel also draws, dashed, the Δγ that holds the altitude in the first
    flight's wind (:func:`tf_core.wind.altitude_holding_dgamma`, Eq. 56), where it has one.
    """
    from .metrics import end_window
    from .wind import altitude_holding_dgamma

    path = Path(path)
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, constrained_layout=True)
    for i, (label, (arrays, wind)) in enumerate(flights.items()):
        X = np.asarray(arrays["X"], float)
        keep = end_window(X)
        X = X[keep]
        ref = reference.at(X)
        x_ft = X * LENGTH_SCALE_FT
        dy = (np.asarray(arrays["h"], float)[keep] - ref.h) * LENGTH_SCALE_FT
        dg = np.degrees(np.asarray(arrays["gamma"], float)[keep] - ref.gamma)
        c = f"C{i}"
        axes[0].plot(x_ft, dy, c, lw=1.3, label=label)
        axes[0].plot(x_ft[-1:], dy[-1:], "o", color=c)
        axes[1].plot(x_ft, dg, c, lw=1.3, label=label)
        axes[1].plot(x_ft[-1:], dg[-1:], "o", color=c)
        if wind is not None and i == 0:
            hold = altitude_holding_dgamma(wind(X)[0], np.asarray(arrays["V"], float)[keep], ref.gamma)
            axes[1].plot(x_ft, np.degrees(hold), "k--", lw=1, label="holds the altitude (Eq. 56)")
    axes[0].axhline(0.0, color="0.5", lw=0.8)
    axes[0].set_ylabel("Δy = y − y*, ft")
    axes[0].legend(fontsize=8, loc="best")
    axes[1].axhline(0.0, color="0.5", lw=0.8)
    axes[1].set_ylabel("Δγ = γ − γ*, deg")
    axes[1].set_xlabel("downrange x, ft (dots: x_f)")
    axes[1].legend(fontsize=8, loc="best")
    for a in axes:
        a.grid(True, alpha=0.3)
    if title:
        axes[0].set_title(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
