"""The Foxglove layout of a flight: ``share/tf_live_view/layouts/flight.json``.

Built here with the foxglove-sdk's layout types so that every topic path it names is checked against
the served topics (``tf-live-view-layout --out FILE`` writes it; the test compares it with the file the
package ships). The same layout fits the live view and a recorded bag opened in Foxglove: both carry
the same topics.

Panels: altitude over terrain (aircraft, terrain and reference altitude against downrange x, m), angle
of attack (deg) and throttle over time, the controller's fixed-point iterations and saturation per
solve, and the flight's events (faults such as stale_command, controller_timeout, ground_contact,
diverged; fly-up starts and ends) with the last flight status.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import foxglove.layouts as fl

from tf_core.interface import (
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE_PATH,
    TOPIC_STATE,
    TOPIC_TERRAIN_PATH,
)

SOLVE = f"{TOPIC_DIAGNOSTICS}.status[0].values[:]"
STATUS = f"{TOPIC_FLIGHT_STATUS}.values[:]"


def _key(path: str, key: str) -> str:
    return f'{path}{{key=="{key}"}}.value'


def _along_x(topic: str, label: str, color: str, latest: bool) -> fl.PlotSeries:
    poses = f"{topic}.poses[:].pose.position" if latest else f"{topic}.pose.pose.position"
    return fl.PlotSeries(
        value=f"{poses}.z",
        x_value_path=f"{poses}.x",
        label=label,
        color=color,
        time_range="latest" if latest else "all",
    )


def flight_layout() -> fl.Layout:
    """The layout (see the module docstring)."""
    altitude = fl.PlotPanel(
        title="Altitude over terrain",
        config=fl.PlotConfig(
            x_axis_val="custom",
            x_axis_label="downrange x, m",
            y_axis_label="altitude, m",
            show_legend=True,
            paths=[
                _along_x(TOPIC_TERRAIN_PATH, "terrain", "#8c6d31", latest=True),
                _along_x(TOPIC_REFERENCE_PATH, "reference", "#1f77b4", latest=True),
                _along_x(TOPIC_STATE, "aircraft", "#d62728", latest=False),
            ],
        ),
    )
    alpha = fl.PlotPanel(
        title="Angle of attack",
        config=fl.PlotConfig(
            y_axis_label="alpha, deg",
            show_legend=True,
            paths=[
                fl.PlotSeries(
                    value=f"{TOPIC_COMMAND}.position[1].@degrees",
                    label="alpha command (deg)",
                    timestamp_method="headerStamp",
                )
            ],
        ),
    )
    throttle = fl.PlotPanel(
        title="Throttle",
        config=fl.PlotConfig(
            y_axis_label="eta",
            min_y_value=0.0,
            max_y_value=1.0,
            show_legend=True,
            paths=[
                fl.PlotSeries(
                    value=f"{TOPIC_COMMAND}.position[0]",
                    label="throttle eta",
                    timestamp_method="headerStamp",
                    line_interpolation="step",
                )
            ],
        ),
    )
    solver = fl.StateTransitionsPanel(
        title="Fixed-point iterations and saturation",
        config=fl.StateTransitionsConfig(
            show_points=True,
            paths=[
                fl.StateTransitionsSeries(value=_key(SOLVE, "iterations"), label="iterations"),
                fl.StateTransitionsSeries(value=_key(SOLVE, "converged"), label="converged"),
                fl.StateTransitionsSeries(value=_key(SOLVE, "eta_saturated"), label="throttle saturated"),
                fl.StateTransitionsSeries(value=_key(SOLVE, "alpha_saturated"), label="alpha saturated"),
            ],
        ),
    )
    events = fl.StateTransitionsPanel(
        title="Flight events: faults and fly-ups",
        config=fl.StateTransitionsConfig(
            show_points=True,
            paths=[
                fl.StateTransitionsSeries(value=_key(STATUS, "event"), label="flight status event"),
                fl.StateTransitionsSeries(value=_key(SOLVE, "fly_up"), label="fly-up"),
                fl.StateTransitionsSeries(value=_key(SOLVE, "rejected_messages"), label="rejected inputs"),
            ],
        ),
    )
    status = fl.RawMessagesPanel(
        title="Last flight status",
        config=fl.RawMessagesConfig(topic_path=TOPIC_FLIGHT_STATUS, expansion="all"),
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="column",
            items=[
                fl.SplitItem(proportion=2, content=altitude),
                fl.SplitItem(
                    proportion=1,
                    content=fl.SplitContainer(
                        direction="row", items=[fl.SplitItem(content=alpha), fl.SplitItem(content=throttle)]
                    ),
                ),
                fl.SplitItem(
                    proportion=1,
                    content=fl.SplitContainer(
                        direction="row",
                        items=[
                            fl.SplitItem(content=solver),
                            fl.SplitItem(content=events),
                            fl.SplitItem(content=status),
                        ],
                    ),
                ),
            ],
        )
    )


def layout_path() -> Path:
    """The shipped layout file: ``share/tf_live_view/layouts/flight.json`` of a colcon install, or the
    package's ``layouts/flight.json`` in a source tree (editable install)."""
    source = Path(__file__).resolve().parents[1] / "layouts" / "flight.json"
    if source.is_file():
        return source
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("tf_live_view")) / "layouts" / "flight.json"


def layout_json() -> str:
    """The layout as the indented JSON of the shipped file."""
    return json.dumps(json.loads(flight_layout().to_json()), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``tf-live-view-layout [--out FILE]``: print or write the layout JSON."""
    parser = argparse.ArgumentParser(prog="tf-live-view-layout", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="write the layout here (default: print it)")
    args = parser.parse_args(argv)
    if args.out is None:
        sys.stdout.write(layout_json())
    else:
        args.out.write_text(layout_json(), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
