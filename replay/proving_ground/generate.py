"""Drive a campaign with the test vehicle and record it: the runs, the manifest and the truth.

Each run is simulated with the test vehicle (:mod:`.testvehicle`), the
steering robot (:mod:`.robot`) and the vehicle's ESC, logging the ideal
outputs every 1 ms; the data-acquisition chain (:mod:`.daq`) makes the
recording. Runs are plain-data jobs and fan out over a process pool
(:func:`replay.batch.default_jobs` workers) with a progress bar; every
random draw comes from ``numpy.random.default_rng`` seeded from ``seed``
(the perturbations from ``default_rng(seed)``, the instruments' campaign
state from ``default_rng([seed, 1])``, run ``k`` of campaign ``c`` from
``default_rng([seed, 2, c, k])``), so the same arguments give the same bytes
(pin ``created_at`` with ``SOURCE_DATE_EPOCH``), serially or in parallel.

What a recording carries: source ``test-track``, the maneuver as planned
(maneuver, amplitude, direction, target entry speed, frequency and dwell),
the GVWR, a neutral run id, the test site and programme, and the
``measurement`` record (stated sensor position, ``accel_frame = 'body'``).
No configuration attachment, no seed, nothing of the effects or
perturbations: those go to ``truth.toml`` only.

Test conduct: with perturbations on, the driver reaches the entry speed
within a normal scatter of 0.3 km/h (clipped at 0.8 km/h; FMVSS 126 allows
2 km/h) [assumed]; with ``perturb='none'`` exactly.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from replay.batch import default_jobs, run_ordered
from replay.proving_ground import campaigns as C
from replay.proving_ground import daq as D
from replay.proving_ground.dataset import ManifestRun, write_manifest, write_truth
from replay.proving_ground.robot import RobotParams, SteeringRobot
from replay.proving_ground.testvehicle import Perturbations, TestVehicle, parse_effects, sprung_cg
from replay.runfile import Measurement, RunMetadata, write_run
from replay.runfile.reader import file_sha256
from trackreplay import __version__
from trackreplay.errors import TrackreplayError, atomic_directory

DEFAULT_GVWR_KG = 3266.0  # 7200 lb, a full-size 4x4 SUV door-placard class value [unverified]; < 3500 kg either way
DEFAULT_SITE = "TRC"      # Transportation Research Center, East Liberty OH (NHTSA VRTC's track; the seed's data)
SPEED_SCATTER_KMH = 0.3
SPEED_SCATTER_CLIP_KMH = 0.8
SWD_PARAMETERS = ("frequency_hz", "dwell_s")
SIS_PARAMETERS = {"fmvss": ("rate_deg_s", "stop_lateral_acceleration_g"),
                  "seed": ("rate_deg_s", "final_angle_deg", "dwell_s", "return_s")}


@dataclass(frozen=True)
class RunJob:
    """One run to drive and record (plain data: crosses process boundaries)."""

    plan: C.RunPlan
    campaign: str
    campaign_index: int
    index: int
    output: str
    run_id: str
    vehicle: TestVehicle
    noise: float
    seed: int
    sensor_position_m: tuple[float, float, float]
    daq_state: Mapping
    created_at: str
    gvwr_kg: float
    site: str
    speed_scatter: bool


@dataclass(frozen=True)
class RecordedRun:
    """What a finished job reports back."""

    output: str
    sha256: str
    duration_s: float
    wall_time_s: float
    true_sensor_position_m: tuple[float, float, float]
    entry_speed_kmh: float


def _run_rng(job: RunJob) -> np.random.Generator:
    return np.random.default_rng([job.seed, 2, job.campaign_index, job.index])


def simulate_test_vehicle(job: RunJob, vehicle, rng: np.random.Generator):
    """The test vehicle's ideal 1 ms outputs of one run, the entry speed driven (km/h) and gravity in the road frame."""
    from plant import Bus, Plant
    from plant.mechanisms.common import gravity_world

    from replay.maneuvers import Driver
    from replay.simulate import Recorder, SimulationSetup, build_controllers, run_loop

    plan = job.plan
    maneuver = plan.maneuver_object()
    setup = SimulationSetup(esc=plan.esc, ces=plan.ces, output_rate_hz=D.SIMULATION_RATE_HZ)
    controllers = build_controllers(setup, vehicle)
    robot = SteeringRobot(Driver(maneuver), setup.communication_interval_s, RobotParams())
    scatter = float(np.clip(rng.normal(0.0, SPEED_SCATTER_KMH), -SPEED_SCATTER_CLIP_KMH, SPEED_SCATTER_CLIP_KMH))
    speed_kmh = plan.entry_speed_kmh + (scatter if job.speed_scatter else 0.0)
    plant = Plant(vehicle, semi_active_dampers=plan.ces, step_s=setup.plant_step_s)
    try:
        bus = Bus(plant, [robot, *controllers], communication_interval_s=setup.communication_interval_s)
        bus.reset(entry_speed_mps=speed_kmh / 3.6, speed_hold_until_s=maneuver.speed_hold_until_s)
        names = [n for n in D.IDEAL_CHANNELS if n in plant.outputs or n in robot.states]
        recorder = Recorder(names, int(maneuver.duration_s * D.SIMULATION_RATE_HZ) + 2)
        run_loop(bus, robot, recorder, maneuver.duration_s, setup.output_every, [robot.states])
        g = gravity_world(plant)
    finally:
        plant.close()
    return recorder.frame(), speed_kmh, g


def run_metadata(job: RunJob) -> RunMetadata:
    """The ``run`` record a test-track import would carry (nothing of the truth)."""
    plan = job.plan
    m = plan.maneuver_object()
    keys = SWD_PARAMETERS if plan.maneuver == "swd" else SIS_PARAMETERS[plan.variant]
    parameters = {k: getattr(m, k) for k in keys}
    parameters["esc"] = "on" if plan.esc != "off" else "off"
    parameters["ces"] = "on" if plan.ces else "off"
    if plan.maneuver == "sis":
        parameters["procedure"] = "FMVSS 126 S7.6" if plan.variant == "fmvss" else "0-270 deg in 20 s, held speed"
    else:
        parameters["procedure"] = "FMVSS 126 S7.9"
    from replay.simulate import vehicle_id

    return RunMetadata(run_id=job.run_id, source="test-track", vehicle=vehicle_id(job.vehicle.vehicle_file),
                       maneuver=plan.maneuver, amplitude_deg=plan.amplitude_deg, direction=plan.direction,
                       entry_speed_kmh=plan.entry_speed_kmh, gvwr_kg=job.gvwr_kg, created_at=job.created_at,
                       software_version=__version__, parameters=parameters,
                       extra={"test_site": job.site, "test_programme": job.campaign,
                              "driver": "steering robot"})


def record_run(job: RunJob) -> RecordedRun:
    """Drive and record one run; write its MCAP (atomically)."""
    from plant.vehicle import load_vehicle

    started = time.perf_counter()
    rng = _run_rng(job)
    effects = _by_mechanism(job.vehicle.measurement_effects)
    try:
        nominal_cg = sprung_cg(load_vehicle(job.vehicle.vehicle_file))
        with job.vehicle.build() as vehicle:
            true_cg = sprung_cg(vehicle)
            ideal, speed_kmh, g = simulate_test_vehicle(job, vehicle, rng)
        model = D.true_sensor_model(job.sensor_position_m, nominal_cg, true_cg, effects, g)
        chain = D.DaqChain(noise=job.noise)
        frame = chain.record(ideal, model, job.daq_state, rng)
        measurement = Measurement(sensor_position_m=tuple(job.sensor_position_m),
                                  accel_frame=D.stated_accel_frame(effects), convention="iso",
                                  antialias=chain.stated_antialias())
        write_run(job.output, frame, run_metadata(job), measurement)
    except TrackreplayError as exc:
        from replay.batch import JobError

        raise JobError(f"{job.run_id}: {exc}") from None
    return RecordedRun(job.output, file_sha256(job.output), float(frame.index[-1]), time.perf_counter() - started,
                       model.position_m, speed_kmh)


def _by_mechanism(pairs) -> dict[str, dict[str, object]]:
    out: dict[str, dict[str, object]] = {}
    for key, value in pairs:
        name, _, param = key.partition(".")
        out.setdefault(name, {})[param] = value
    return out


def _run_jobs(jobs: list[RunJob], workers: int, label: str, progress) -> list[RecordedRun]:
    for job in jobs:
        Path(job.output).parent.mkdir(parents=True, exist_ok=True)
    return run_ordered(record_run, jobs, workers=workers, label=label, progress=progress)


def generate_campaign(campaign: str | Sequence[str], out_dir, *, effects: Sequence = (), perturb: str = "default",
                      noise="default", seed: int = 0, vehicle_file: str | None = None,
                      dataset_name: str | None = None,
                      swd_series: Callable[[Sequence[Path]], Sequence[float]] | None = None,
                      runs: Sequence[C.RunPlan] | None = None,
                      sensor_position_m: Sequence[float] = D.DEFAULT_SENSOR_POSITION_M,
                      gvwr_kg: float = DEFAULT_GVWR_KG, site: str = DEFAULT_SITE, workers: int | None = None,
                      progress=sys.stderr, created_at: str | None = None):
    """Drive one or more campaigns with a test vehicle; write the runs, ``manifest.toml`` and ``truth.toml``.

    Parameters
    ----------
    campaign : str or list of str
        ``fmvss126``, ``validation``, ``diagnosis`` (:data:`~replay.proving_ground.campaigns.CAMPAIGNS`);
        several campaigns go into one dataset, each in its own subdirectory,
        driven with the same test vehicle and instruments.
    out_dir : path
        Dataset directory (created).
    effects : list of str or (key, value)
        ``NAME.PARAM=VALUE`` (see :mod:`replay.proving_ground.testvehicle`).
    perturb : {'default', 'none'}
    noise : {'default', 'none'} or 'xK' or float
    seed : int
    vehicle_file : path, optional
        The nominal vehicle (default ``datasets/vehicles/expedition-2003.toml``).
    dataset_name : str, optional
        Default: the directory's name.
    swd_series : callable, optional
        Recorded SIS files -> Sine with Dwell amplitudes (deg) of the series.
        Needed by ``fmvss126``: A is the regulation's, computed from the
        recordings by ``validation.fmvss126`` (the CLI passes
        :func:`trackreplay.commands.proving_ground.fmvss126_series`).
    runs : list of RunPlan, optional
        A custom run list instead of the named campaign (``campaign`` is then its label).
    sensor_position_m : 3 floats
        Stated inertial-sensor position from the nominal sprung CG, m.
    gvwr_kg, site : float, str
        Recorded in every run's metadata.
    workers : int, optional
        Parallel runs (default: the machine's cores).
    created_at : str, optional
        ISO 8601 creation time of the recordings (default now, or ``SOURCE_DATE_EPOCH``).

    Returns
    -------
    replay.proving_ground.dataset.Manifest
        The dataset as written (read back from ``manifest.toml``).
    """
    from plant.vehicle import DEFAULT_VEHICLE

    from replay.proving_ground.dataset import load_manifest

    names = [campaign] if isinstance(campaign, str) else list(campaign)
    if runs is None:
        for name in names:
            if name not in C.CAMPAIGNS:
                raise TrackreplayError(f"unknown campaign {name!r} (campaigns: {', '.join(C.CAMPAIGNS)})")
        if "fmvss126" in names and swd_series is None:
            raise TrackreplayError("the fmvss126 campaign needs swd_series= (recorded SIS runs -> series "
                                   "amplitudes; the CLI passes validation.fmvss126's)")
    elif len(names) != 1:
        raise TrackreplayError("a custom run list is one campaign: give one campaign label")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise TrackreplayError(f"--seed must be a non-negative integer, got {seed!r}")
    try:
        k = D.noise_scale(noise)
        perturbations = Perturbations.draw(perturb, seed)
    except ValueError as exc:
        raise TrackreplayError(str(exc)) from None
    vehicle_file = str(Path(vehicle_file or DEFAULT_VEHICLE).resolve())
    test_vehicle = TestVehicle(vehicle_file, parse_effects(effects), perturbations)
    final = Path(out_dir).resolve()
    with atomic_directory(final) as stage:
        _generate(names, stage, final, dataset_name or final.resolve().name, vehicle_file,
                  test_vehicle, runs, swd_series, perturb, noise, k, seed, sensor_position_m, gvwr_kg, site, workers,
                  progress, created_at)
    return load_manifest(final)


def _generate(names, out: Path, final: Path, dataset_name: str, vehicle_file: str, test_vehicle: TestVehicle, runs,
              swd_series, perturb, noise, k, seed, sensor_position_m, gvwr_kg, site, workers, progress,
              created_at) -> None:
    """Drive the campaigns into ``out`` (the staging directory of ``final``) and write its manifest and truth."""
    from replay.simulate import created_at as now

    daq_state = D.DaqChain(noise=k).campaign_state(np.random.default_rng([seed, 1]))
    stamp = created_at or now()
    workers = default_jobs() if workers is None else max(1, int(workers))
    common = dict(vehicle=test_vehicle, noise=k, seed=int(seed), sensor_position_m=tuple(map(float, sensor_position_m)),
                  daq_state=daq_state, created_at=stamp, gvwr_kg=float(gvwr_kg), site=site,
                  speed_scatter=perturb != "none")

    def jobs_for(ci: int, name: str, plans: Sequence[C.RunPlan], start: int) -> list[RunJob]:
        return [RunJob(plan=p, campaign=name, campaign_index=ci, index=start + i,
                       output=str(out / name / f"{start + i + 1:03d}-{p.label()}.mcap"),
                       run_id=f"{name}-{start + i + 1:03d}", **common) for i, p in enumerate(plans)]

    all_jobs: list[RunJob] = []
    results: list[RecordedRun] = []
    first: list[RunJob] = []
    for ci, name in enumerate(names):
        plans = list(runs) if runs is not None else C.campaign_plan(name)
        first += jobs_for(ci, name, plans, 0)
    results += _run_jobs(first, workers, f"proving ground {'+'.join(names)}", progress)
    all_jobs += first
    if runs is None and "fmvss126" in names:
        ci = names.index("fmvss126")
        sis = [Path(j.output) for j in first if j.campaign == "fmvss126"]
        amplitudes = [round(float(a), 6) for a in swd_series(sis)]
        second = jobs_for(ci, "fmvss126", C.fmvss126_swd(amplitudes), len(sis))
        results += _run_jobs(second, workers, "proving ground fmvss126 Sine with Dwell", progress)
        all_jobs += second
    order = sorted(range(len(all_jobs)), key=lambda i: (names.index(all_jobs[i].campaign), all_jobs[i].index))
    manifest_runs = [_manifest_run(all_jobs[i], results[i], out) for i in order]
    write_manifest(out, dataset_name, vehicle_file, manifest_runs, names,
                   description=f"proving-ground campaign(s) {', '.join(names)} of {Path(vehicle_file).stem}",
                   final_root=final)
    write_truth(out, _truth(test_vehicle, perturb, noise, k, seed, sensor_position_m, all_jobs, results, order,
                            daq_state, out, names))


def _manifest_run(job: RunJob, rec: RecordedRun, root: Path) -> ManifestRun:
    p = job.plan
    return ManifestRun(file=Path(job.output).relative_to(root).as_posix(), sha256=rec.sha256, campaign=job.campaign,
                       maneuver=p.maneuver, direction=p.direction, entry_speed_kmh=p.entry_speed_kmh, esc=p.esc,
                       ces=p.ces, split=p.split, run_id=job.run_id, amplitude_deg=p.amplitude_deg,
                       variant=p.variant if p.maneuver == "sis" else None, root=str(root))


def _truth(tv: TestVehicle, perturb, noise, k, seed, stated, jobs, results, order, daq_state, root: Path,
           names) -> dict:
    vehicle = tv.truth()
    positions = {tuple(round(v, 9) for v in results[i].true_sensor_position_m) for i in order}
    return {
        "generated_by": f"trackreplay {__version__} proving ground",
        "campaigns": list(names),
        "seed": int(seed),
        "perturb": perturb,
        "noise": str(noise),
        "noise_scale": k,
        "vehicle_file": str(Path(tv.vehicle_file).name),
        "effects": vehicle["effects"],
        "perturbations": vehicle["perturbations"],
        "sensor": {"stated_position_m": [float(v) for v in stated],
                   "true_position_m": [list(p) for p in sorted(positions)],
                   "note": "true = stated + (nominal - test vehicle) sprung CG + sensor_offset effect"},
        # the biases as applied (scaled by the noise level); each run adds its own part on top
        "daq": {"phases_s": dict(daq_state["phases"]),
                "campaign_biases": {n: float(v) * k for n, v in daq_state["biases"].items()},
                "note": "campaign_biases are applied x noise_scale; each run adds 0.5 x the channel's bias "
                        "level x noise_scale x N(0, 1)"},
        "runs": [{"file": Path(jobs[i].output).relative_to(root).as_posix(),
                  "entry_speed_kmh_driven": results[i].entry_speed_kmh} for i in order],
    }
