"""The six scenarios over sampled ground, with and without the fly-up, paper and tuned gains.

Flies the scenarios of Sec. IV over a terrain file (default: config/terrain_profiles/ridges_profile.yaml,
the lowest safe profile over the synthetic ridge-and-valley ground of ridges.csv) with a reference
generated over it, in sampled mode (100 Hz, 2 RK4 sub-steps per period, as the README's protected
tables), with the paper's gains and with the tuned overlay's entry for each scenario, each without and
with fly-up protection, and prints one Markdown table: contact, the lowest height over the raw ground
and above the reference, fly-ups. ``test/core/test_protection_handback.py`` asserts the protected
flights' clearance::

    python benchmarks/sampled_terrain_protection.py [--terrain FILE] [--overlay FILE] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tqdm import tqdm

from tf_core.config import config_dir, load_aircraft, load_reference_problem, load_terrain
from tf_core.overlay import apply_overlay, load_overlay
from tf_core.paper import PAPER_SCENARIOS
from tf_core.protection import FlyUpParameters
from tf_core.reference import ReferenceGenerator
from tf_core.scenarios import load_scenario
from tf_core.tuning import TuningFlight, fly

SUBSTEPS = 2


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--terrain", type=Path, default=config_dir() / "terrain_profiles" / "ridges_profile.yaml")
    p.add_argument("--overlay", type=Path, default=config_dir() / "overlays" / "tuned.yaml")
    p.add_argument("--out", type=Path, default=Path("out/sampled_terrain_protection"))
    args = p.parse_args(argv)
    aircraft, terrain = load_aircraft(), load_terrain(args.terrain)
    reference = ReferenceGenerator(aircraft, terrain, load_reference_problem()).generate()
    rows = []
    cases = [(g, pr, n) for g in ("paper", "tuned") for pr in (False, True) for n in PAPER_SCENARIOS]
    for gains, protected, name in tqdm(cases, desc="flights", file=sys.stderr):
        sc = load_scenario(name)
        if gains == "tuned":
            sc = apply_overlay(sc, load_overlay(args.overlay, name))
        prot = FlyUpParameters() if protected else None
        m = fly(TuningFlight(name, sc), None, aircraft, terrain, reference, prot, SUBSTEPS)
        rows.append(
            {
                "gains": gains,
                "protection": protected,
                "scenario": name,
                **{k: m[k] for k in ("crashed", "ended", "min_ground_clearance_ft", "min_dh_ft", "fly_ups")},
            }
        )
    lines = [
        f"Over {args.terrain.name}: sampled, 100 Hz, {SUBSTEPS} RK4 sub-steps per period",
        "",
        "| gains | protection | scenario | contact | lowest over the raw ground, ft | lowest below ref, ft "
        "| fly-ups |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['gains']} | {'on' if r['protection'] else 'off'} | {r['scenario']} "
            f"| {'**yes**' if r['crashed'] else 'no'} | {r['min_ground_clearance_ft']:.1f} "
            f"| {r['min_dh_ft']:.1f} | {'-' if r['fly_ups'] is None else r['fly_ups']} |"
        )
    text = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(text, encoding="utf-8")
    (args.out / "results.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
