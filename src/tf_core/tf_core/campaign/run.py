"""Running a campaign: chunks of flights as batches, in this process or on a dask.distributed cluster.

Flights are cut into chunks of ``batch_size`` (chunk c holds flights c*B .. c*B + B - 1); each chunk is
one batch of :func:`tf_core.stepper.simulate_batch` and is written to ``DIR/chunks/`` as soon as it is
done, so an interrupted run keeps every finished chunk and a new run on the same directory resumes
with the chunks that are missing. Every flight's values come from its own seed (see
:mod:`tf_core.campaign.spec`), and the batch arithmetic is elementwise, so a flight's row is the same
whichever chunk, process or worker flies it.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..aircraft import Aircraft
from ..errors import InputError
from ..parameters import NMPC, RUN, SIMULATION, Law
from ..reference import ReferenceTable
from ..simulation import ControllerCore, simulate_sampled
from ..stepper import simulate_batch
from ..terrain import Terrain
from .metrics import FlightStats
from .spec import PARAMS, BatchSetup, CampaignSpec, law_conflict, load_campaign

FORMAT = "tf-campaign/1"


@dataclass(frozen=True)
class World:
    """What every flight shares: the nominal aircraft, the terrain and the reference."""

    aircraft: Aircraft
    terrain: Terrain
    reference: ReferenceTable


def chunks(spec: CampaignSpec) -> list[tuple[int, int]]:
    """(first flight, count) of every chunk."""
    b = spec.batch_size
    return [(c, min(b, spec.flights - c)) for c in range(0, spec.flights, b)]


FLY_UP_COLUMNS = ("fly_ups", "fly_up_samples", "min_predicted_clearance_ft")
"""Per-flight fly-up columns: fly-ups started, control periods with the monitor's command (partly)
applied, lowest recovery clearance it predicted (ft; NaN when the campaign flies without it)."""


def with_options(
    spec: CampaignSpec,
    fly_up: bool | None = None,
    controller: dict | None = None,
    law: str | None = None,
    nmpc: dict | None = None,
):
    """The spec with the run's options: fly-up on or off (None: the file's ``fly_up``), the controller
    weights of an overlay (tf_core.overlay) laid over the scenario's, and the law (None: the file's
    ``law``) with its NMPC settings (``nmpc``: any of ``rate_hz``, ``clearance``, ``clearance_margin_ft``
    over the file's, else the defaults). The combination is checked as the file's is."""
    import dataclasses

    from ..overlay import apply_overlay

    law = spec.law if law is None else law
    RUN["law"].check(law)
    settings = {}
    if law == Law.NMPC:
        settings = {
            "rate_hz": None,
            "clearance": NMPC["clearance"].default,
            "clearance_margin_ft": NMPC["clearance_margin_ft"].default,
            **spec.nmpc,
            **(nmpc or {}),
        }
        if settings["rate_hz"] is not None:
            SIMULATION["rate_hz"].check(settings["rate_hz"], "nmpc", unit=True)
        NMPC["clearance"].check(settings["clearance"], "nmpc")
        NMPC["clearance_margin_ft"].check(settings["clearance_margin_ft"], "nmpc", unit=True)
    elif nmpc:
        raise InputError(f"NMPC settings {sorted(nmpc)}: only with law nmpc")
    out = dataclasses.replace(
        spec,
        fly_up=spec.fly_up if fly_up is None else bool(fly_up),
        scenario=apply_overlay(spec.scenario, controller),
        law=law,
        nmpc=settings,
    )
    if (why := law_conflict(out.law, out.fly_up)) is not None:
        raise InputError(f"fly-up on with law {out.law}: {why}")
    return out


def _monitor(spec: CampaignSpec, world: World):
    from ..protection import FlyUpMonitor
    from ..protection_batch import campaign_fly_up_parameters

    return FlyUpMonitor(world.aircraft, world.terrain, campaign_fly_up_parameters(spec))


def fly_chunk(
    spec: CampaignSpec, world: World, first: int, count: int, progress=None, solve_times=None
) -> dict:
    """Fly flights first .. first + count - 1 as one batch; returns their table columns and profiles.

    With ``law: nmpc`` the flights are flown one after another on the scalar path (the NMPC cannot
    batch): the same columns, plus its solve times and counts. ``solve_times``
    (:class:`tf_core.stepper.SolveTimes`) records every controller call of the chunk: one per period
    for the batch (with the flights in it), one per solve for the NMPC's flights.
    """
    if spec.law == Law.NMPC:
        return _fly_chunk_scalar(spec, world, first, count, solve_times)
    flights = [spec.flight(k) for k in range(first, first + count)]
    setup = BatchSetup(world.aircraft, world.reference, flights)
    sc = spec.scenario
    rate = sc.simulation.rate_hz
    stats = FlightStats(count, world.reference, world.terrain, rate, world.aircraft)
    ctl = ControllerCore(sc.controller_law(world.aircraft), world.reference)
    if spec.fly_up:
        from ..protection_batch import ProtectedController

        ctl = ProtectedController(ctl, _monitor(spec, world), count, 1.0 / rate)
    out = simulate_batch(
        setup.plant,
        ctl,
        world.terrain,
        setup.initial,
        rate,
        sc.simulation.substeps,
        spec.stop_on_ground_contact,
        spec.max_flight_time_s,
        setup.sensors,
        stats,
        progress,
        solve_times,
        spec.model_code,
    )
    cols = {"flight": np.arange(first, first + count)}
    for p in PARAMS:
        cols[p.column] = np.array([f.values[p.key] for f in flights], float)
    cols.update(stats.rows(out.ended, out.contact))
    # what ran the plant (compiled or python), so a table says whether auto fell back
    cols["plant_code"] = np.full(count, out.model_report.split(" ", 1)[0])
    if spec.fly_up:
        cols["fly_ups"] = ctl.fly_ups.copy()
        cols["fly_up_samples"] = ctl.engaged_periods.copy()
        cols["min_predicted_clearance_ft"] = ctl.min_predicted_ft.copy()
    else:
        cols["fly_ups"] = np.zeros(count, int)
        cols["fly_up_samples"] = np.zeros(count, int)
        cols["min_predicted_clearance_ft"] = np.full(count, np.nan)
    return {"columns": cols, "profile": stats.profile}


NMPC_COLUMNS = (
    "nmpc_solves",
    "nmpc_failures",
    "nmpc_held",
    "solve_time_median_us",
    "solve_time_p99_us",
    "solve_time_max_us",
)
"""The extra Parquet columns of a ``law: nmpc`` campaign (per flight)."""


def _fly_chunk_scalar(spec: CampaignSpec, world: World, first: int, count: int, solve_times=None) -> dict:
    rows, profiles = [], []
    for k in range(first, first + count):
        _log, row, stats, ctl = _fly_scalar(spec, world, k, solve_times)
        st = ctl.statistics()
        row.update(
            nmpc_solves=st["solves"],
            nmpc_failures=st["failures"],
            nmpc_held=st["held"],
            solve_time_median_us=st["solve_time_median_s"] * 1e6,
            solve_time_p99_us=st["solve_time_p99_s"] * 1e6,
            solve_time_max_us=st["solve_time_max_s"] * 1e6,
        )
        rows.append(row)
        profiles.append(stats.profile)
    flights = [spec.flight(k) for k in range(first, first + count)]
    cols = {"flight": np.arange(first, first + count)}
    for p in PARAMS:
        cols[p.column] = np.array([f.values[p.key] for f in flights], float)
    for key in rows[0]:
        cols[key] = (
            np.array([r[key] for r in rows]) if not isinstance(rows[0][key], str) else [r[key] for r in rows]
        )
    cols["plant_code"] = np.full(count, "python")  # one flight at a time: the core's steps
    return {"columns": cols, "profile": np.concatenate(profiles)}


def _controller(spec: CampaignSpec, world: World):
    """The campaign's controller and its rate (Hz): the scenario's law, or the NMPC peer."""
    sc = spec.scenario
    if spec.law != Law.NMPC:
        return ControllerCore(sc.controller_law(world.aircraft), world.reference), sc.simulation.rate_hz
    from ..nmpc import NmpcController, NmpcParameters, NmpcProblem

    params = NmpcParameters(
        clearance=spec.nmpc["clearance"], clearance_margin_ft=spec.nmpc["clearance_margin_ft"]
    )
    ctl = NmpcController(NmpcProblem(world.aircraft, params, world.terrain), world.reference)
    return ctl, spec.nmpc["rate_hz"] or sc.simulation.rate_hz


def replay_flight(spec: CampaignSpec, world: World, k: int):
    """Flight k alone on the scalar path (``simulate_sampled``); returns (FlightLog, its table row)."""
    log, row, _stats, _ctl = _fly_scalar(spec, world, k)
    return log, row


def _fly_scalar(spec: CampaignSpec, world: World, k: int, solve_times=None):
    setup = BatchSetup(world.aircraft, world.reference, [spec.flight(k)], scalar=True)
    sc = spec.scenario
    ctl, rate = _controller(spec, world)
    rate, substeps = sc.simulation.at_rate(rate)
    log = simulate_sampled(
        setup.plant,
        ctl,
        world.terrain,
        setup.initial,
        rate,
        substeps,
        spec.stop_on_ground_contact,
        spec.max_flight_time_s,
        sensors=setup.sensors,
        protection=_monitor(spec, world) if spec.fly_up else None,
        solve_times=solve_times,
    )
    stats = FlightStats(1, world.reference, world.terrain, rate, world.aircraft)
    a = log.arrays()
    idx = np.array([0])
    from ..simulation import PlantState, ground_clearance_ft
    from ..tf_law import LawResult

    # The reference and the clearance of every sample in one look-up each (elementwise: the values a
    # look-up per sample gives, at a fraction of the cost), handed to the observer as the batch does.
    refs = world.reference.at(a["X"])
    clearance = ground_clearance_ft(world.terrain, a["X"], a["h"])
    for j in range(len(a["X"])):
        s = PlantState(*(np.array([a[c][j]]) for c in ("X", "h", "V", "gamma", "t_s")))
        res = LawResult(
            np.array([a["eta"][j]]),
            np.array([a["alpha"][j]]),
            np.array([a["solve_iterations"][j]]),
            np.array([a["solve_converged"][j]]),
            np.array([a["eta_saturated"][j]]),
            np.array([a["alpha_saturated"][j]]),
        )
        ref = type(refs)(*(v[j : j + 1] for v in refs))
        stats(idx, s, res, j, ref=ref, clearance_ft=clearance[j : j + 1])
    row = stats.rows([log.ended], [log.ground_contact])
    row = {k2: (v[0] if not isinstance(v, list) else v[0]) for k2, v in row.items()}
    rep = log.protection or {}
    row["fly_ups"] = int(rep.get("fly_ups", 0))
    row["fly_up_samples"] = int(rep.get("engaged_periods", 0))
    mp = rep.get("min_predicted_clearance_ft")
    row["min_predicted_clearance_ft"] = float("nan") if mp is None else float(mp)
    return log, row, stats, ctl


def campaign_flight_plant(run_dir: str | Path, k: int, aircraft: Aircraft, reference: ReferenceTable):
    """(FlightPlant, initial PlantState) of flight k of a run directory, for a node to fly.

    The sensor errors of a flight are the controller's view, which a sim node cannot impose on the
    controller node, so such a flight is refused here (fly it with ``tf-campaign replay``).
    """
    spec = CampaignRun(Path(run_dir)).spec()
    setup = BatchSetup(aircraft, reference, [spec.flight(k)], scalar=True)
    if setup.sensors is not None:
        raise InputError(
            f"campaign flight {k}: has sensor errors, which the node suite does not model "
            "(the controller node reads the true state); use tf-campaign replay"
        )
    return setup.plant, setup.initial


def spec_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class CampaignRun:
    """A campaign directory: ``campaign.yaml`` (the file as run), ``reference.csv``, ``run.json``,
    ``chunks/`` (one Parquet table and one profile array per finished chunk) and, once assembled,
    ``flights.parquet``, ``profiles.npy``, ``summary.json``, ``summary.md`` and the figures."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.chunk_dir = self.out / "chunks"

    @classmethod
    def prepare(
        cls,
        spec_path: Path,
        out: Path,
        world_factory,
        fly_up: bool | None = None,
        controller: dict | None = None,
        law: str | None = None,
        nmpc: dict | None = None,
        terrain_file: str | Path | None = None,
    ) -> tuple[CampaignRun, CampaignSpec, World]:
        """Create (or reopen, to resume) a run directory for the campaign file, with the run's options
        (see :func:`with_options`; a resume must give the same). ``terrain_file``: fly over this
        terrain (a terrain YAML, e.g. from ``tf-terrain profile``) instead of the default, with a
        reference generated over it; the run keeps the file's path and content hash."""
        run = cls(out)
        spec = with_options(load_campaign(spec_path), fly_up, controller, law, nmpc)
        options = {"fly_up": spec.fly_up, "controller_overlay": dict(controller or {})}
        if spec.law != Law.PREDICTIVE:  # (the paper's law is what a run without the key flew)
            options.update(law=spec.law, nmpc=spec.nmpc)
        terrain_kw = {}
        if terrain_file is not None:  # (the default terrain is what a run without the key flew)
            path = Path(terrain_file).resolve()
            options["terrain"] = {"file": str(path)}  # and its hash, from the terrain the run loads
            terrain_kw = {"terrain_file": path}
        digest = spec_digest(Path(spec_path))
        meta_path = run.out / "run.json"
        if meta_path.is_file():
            meta = json.loads(meta_path.read_text())
            if meta.get("campaign_sha256") != digest:
                raise InputError(
                    f"{out}: holds a run of another campaign file "
                    f"(sha256 {meta.get('campaign_sha256', '?')[:12]}); "
                    "use a new --out directory"
                )
            had = meta.get("options", {"fly_up": False, "controller_overlay": {}})
            if "law" not in had and meta.get("spec", {}).get("law", Law.PREDICTIVE.value) != Law.PREDICTIVE:
                # a run directory from before the law was an option flew the file's law
                had = {**had, "law": meta["spec"]["law"], "nmpc": meta["spec"].get("nmpc", {})}
            if "terrain" in had:  # the same file; run.world below checks that it holds the same terrain
                had = {**had, "terrain": {"file": had["terrain"]["file"]}}
            if had != options:
                raise InputError(
                    f"{out}: holds a run with other options ({json.dumps(had)}; now {json.dumps(options)}); "
                    "give the same --fly-up, --overlay, --law and --terrain, or use a new --out directory"
                )
            world = run.world(spec, world_factory)
            return run, spec, world
        run.chunk_dir.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(spec_path, run.out / "campaign.yaml")
        world = world_factory(**terrain_kw)
        if terrain_file is not None:
            from ..flight_files import content_hash

            options["terrain"]["sha256"] = content_hash(world.terrain)
        world.reference.save(run.out / "reference.csv")
        meta = {
            "format": FORMAT,
            "campaign": spec.name,
            "campaign_sha256": digest,
            "spec": spec.to_dict(),
            "options": options,
        }
        meta_path.write_text(json.dumps(meta, indent=2) + "\n")
        return run, spec, world

    def world(self, spec: CampaignSpec, world_factory) -> World:
        """The run's aircraft, terrain (its ``--terrain``, checked against the hash the run kept) and
        reference table."""
        terrain = self.options().get("terrain")
        kw = {} if terrain is None else {"terrain_file": Path(terrain["file"])}
        base = world_factory(reference=False, **kw)
        if terrain is not None:
            from ..flight_files import content_hash

            if content_hash(base.terrain) != terrain["sha256"]:
                raise InputError(
                    f"{self.out}: flew the terrain {terrain['file']} with sha256 {terrain['sha256'][:12]}; "
                    f"that file now holds another terrain (sha256 {content_hash(base.terrain)[:12]})"
                )
        return World(base.aircraft, base.terrain, ReferenceTable.load(self.out / "reference.csv"))

    def spec(self) -> CampaignSpec:
        path = self.out / "campaign.yaml"
        if not path.is_file():
            raise InputError(f"{self.out}: not a campaign directory (no campaign.yaml)")
        from ..config import read_yaml
        from ..schema import Section
        from .spec import campaign_from_section

        doc, source = read_yaml(path)
        spec = campaign_from_section(Section(doc, source))
        o = self.options().get
        return with_options(spec, o("fly_up"), o("controller_overlay"), o("law"), o("nmpc"))

    def options(self) -> dict:
        """The run's options as ``run.json`` keeps them (``fly_up``, ``controller_overlay``, for
        another law than the paper's ``law`` and ``nmpc``, and for another terrain than the default
        ``terrain``: its file and content hash); empty where there is no ``run.json``."""
        meta_path = self.out / "run.json"
        return json.loads(meta_path.read_text()).get("options", {}) if meta_path.is_file() else {}

    def chunk_path(self, first: int) -> Path:
        return self.chunk_dir / f"flights-{first:09d}.parquet"

    def done(self, first: int) -> bool:
        return self.chunk_path(first).is_file() and self.chunk_path(first).with_suffix(".npy").is_file()

    def write_chunk(self, first: int, result: dict) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = self.chunk_path(first)
        tmp = path.with_suffix(".tmp")
        np.save(tmp, result["profile"])
        tmp.with_suffix(".tmp.npy").replace(path.with_suffix(".npy"))
        pq.write_table(pa.table(result["columns"]), tmp)
        tmp.replace(path)  # the table last: a chunk counts as done once both are in place

    def assemble(self):
        """All finished chunks as one table (pyarrow.Table) and the profiles (n, stations), by flight."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        paths = sorted(self.chunk_dir.glob("flights-*.parquet"))
        if not paths:
            return None, None
        tables = [pq.read_table(p) for p in paths]
        profiles = np.concatenate([np.load(p.with_suffix(".npy")) for p in paths])
        # chunks of a run resumed with a newer version may carry more columns: the older ones get nulls
        table = pa.concat_tables(tables, promote_options="default")
        order = np.argsort(table.column("flight").to_numpy(), kind="stable")
        table = table.take(pa.array(order))
        profiles = profiles[order]
        pq.write_table(table, self.out / "flights.parquet")
        np.save(self.out / "profiles.npy", profiles)
        return table, profiles


def local_cluster(workers: int, profiler: bool = False):
    """A dask ``LocalCluster`` of ``workers`` single-threaded processes, for flying chunks.

    Its workers run without dask's statistical profiler unless ``profiler``: it samples every worker
    thread's stack every 10 ms for a dashboard this cluster does not serve, and a chunk holds the GIL
    in numpy's small calls, so each sample is a GIL hand-over (measured: README, issue 13,
    ``benchmarks/cluster_overhead.py``).
    """
    from dask.distributed import LocalCluster

    return LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        # each nanny's own configuration, applied in every worker process it spawns (a restarted
        # worker too), over the configuration of the calling process, which it leaves alone
        config={"distributed.worker.profile.enabled": profiler},
    )


def execute(
    run: CampaignRun,
    spec: CampaignSpec,
    world: World,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> tuple[int, int]:
    """Fly the missing chunks; returns (flights done now, flights done in all). Ctrl-C propagates after
    the finished chunks are on disk."""
    from tqdm import tqdm

    todo = [(f, c) for f, c in chunks(spec) if not run.done(f)]
    already = spec.flights - sum(c for _, c in todo)
    bar = tqdm(total=spec.flights, initial=already, unit="flight", disable=not progress, desc=spec.name)
    done_now = 0
    try:
        if workers is None and scheduler is None:
            for first, count in todo:
                seen = [0]

                def tick(batch, seen=seen, count=count):
                    finished = count - len(batch.active)
                    if finished > seen[0]:
                        bar.update(finished - seen[0])
                        seen[0] = finished

                result = fly_chunk(spec, world, first, count, tick)
                bar.update(count - seen[0])
                run.write_chunk(first, result)
                done_now += count
        else:
            from dask.distributed import Client, as_completed

            cluster = None
            if scheduler is None:
                cluster = local_cluster(workers)
                client = Client(cluster)
            else:
                client = Client(scheduler)
            try:
                w = client.scatter(world, broadcast=True)
                s = client.scatter(spec, broadcast=True)
                futures = {client.submit(fly_chunk, s, w, f, c, pure=False): (f, c) for f, c in todo}
                for fut in as_completed(futures):
                    first, count = futures[fut]
                    run.write_chunk(first, fut.result())
                    bar.update(count)
                    done_now += count
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    finally:
        bar.close()
    return done_now, already + done_now
