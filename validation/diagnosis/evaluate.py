"""Replay recordings through a vehicle object, in process, over a process pool.

:func:`replay_on_base` does what :func:`replay.replaying.replay` does (the recorded
hand-wheel angle drives the plant, with the same hold-or-coast plan and input lead),
but with a :class:`plant.vehicle.Vehicle` given as an object, from the mean held
entry speed, and it returns the simulated channels as the recording's instruments
would have logged them (:mod:`.sensor`: stated sensor position and frame, the
hypothesis's measurement mechanisms, the stated latencies), zeroed like the
recording (:data:`~validation.diagnosis.dataset.ZEROED_CHANNELS`), on the
recording's comparison base (no files). Jobs cross process boundaries as plain data
(the vehicle as its TOML dict). Vehicles of one batch that differ in measurement
mechanisms alone are one replay per run, seen through each one's instrument.

A replay that diverges (a candidate at an extreme value can spin the car) returns
NaN: the fit treats it as a very poor fit, not as an error.
"""

from __future__ import annotations

import dataclasses
import json
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from plant.vehicle import to_dict
from replay.batch import default_jobs
from replay.replaying import RecordedBrakes, ReplayedSteering, read_recording, speed_plan
from replay.simulate import DEFAULT_VEHICLE, SimulationSetup, simulate
from trackreplay import catalog
from trackreplay.errors import TrackreplayError
from validation.diagnosis.dataset import SWITCHED_CHANNELS, ZEROED_CHANNELS, quiet_mean
from validation.diagnosis.sensor import (as_filtered, butterworth_delay_s, measurement_mechanisms,
                                         road_gravity_of, seen, without_mechanisms)

# The simulation is logged at 200 Hz and read at the recording's own sample times, then onto the
# base exactly as the recording was (a 100 Hz log moves a near-limit run's roll rate by noise
# floors); a closed-loop ESC replay's pressures are logged at every 1 ms step: a coarser log
# would move a pressure switch by milliseconds, which is megapascals.
OUTPUT_RATE_HZ = 200.0
SWITCHED_OUTPUT_RATE_HZ = 1000.0
#: What the sensor model needs besides the compared channels (lever arm, gravity, sideslip).
SENSOR_INPUTS = tuple(catalog.get(n).name for n in (
    "roll_rate", "pitch_rate", "yaw_rate", "roll_acceleration", "pitch_acceleration", "yaw_acceleration",
    "roll_angle", "pitch_angle", "heading", "speed", "lateral_velocity", "vertical_velocity",
    "longitudinal_acceleration", "lateral_acceleration", "vertical_acceleration", "sideslip_angle"))
#: Mechanisms an ESC run's replayed motion leaves out (its recorded caliper pressures have been through
#: the real ones): their parameters move the modelled pressures alone.
PRESSURE_PATH_MECHANISMS = ("brake_hydraulics",)
#: What a job replays of an ESC run: both, the motion alone (from the recorded pressures) or the
#: modelled pressures alone. An ESC-off run is replayed whole for "motion".
PARTS = ("all", "motion", "pressures")


@dataclass(frozen=True)
class ReplayJob:
    """One replay: the recording, the ESC mode, the vehicle as data and the base to sample on."""

    path: str
    esc: str
    vehicle: dict
    base_dir: str
    t0: float
    times: tuple
    channels: tuple
    measurement: object = None
    entry_speed_mps: float | None = None
    quiet: tuple = ()
    sample_times: dict | None = None     # channel -> the recording's own sample times (s) over the base
    pressure_delay_s: float = 0.0        # the recorded caliper pressures read this much later (motion only)
    part: str = "all"                    # one of PARTS
    variants: tuple = ()                 # more vehicles (as data) that differ from ``vehicle`` in measurement
                                         # mechanisms alone: one replay, seen through each one's instrument


def replay_frame(path: str, esc: str, vehicle, vehicle_file: str = DEFAULT_VEHICLE,
                 entry_speed_mps: float | None = None, record: tuple[str, ...] | None = None,
                 measurement=None, quiet: tuple = (), output_rate_hz: float = OUTPUT_RATE_HZ,
                 pressure_delay_s: float = 0.0):
    """The simulated frame of the recording at ``path`` replayed through ``vehicle``.

    ``entry_speed_mps`` replaces the replay's own entry-speed rule; ``record``
    limits the logged channels. With ``esc='recorded'`` the recorded caliper
    pressures drive the brakes (:func:`caliper_pressures`: zeroed over ``quiet``
    and advanced by the stated filter's delay from ``measurement``, then delayed by
    ``pressure_delay_s``).

    Returns
    -------
    frame : pandas.DataFrame
        Indexed by simulation time (s from the recording's first steering sample).
    t0 : float
        Recording time of the simulation's ``t = 0``, s.
    """
    rec = read_recording(path, need_brakes=esc == "recorded")
    plan = speed_plan(rec)
    if entry_speed_mps is not None:
        plan = dataclasses.replace(plan, entry_speed_mps=float(entry_speed_mps))
    setup = SimulationSetup(vehicle_file=vehicle_file, esc=esc, output_rate_hz=output_rate_hz)
    maneuver = ReplayedSteering(
        time_s=tuple((rec.steering_ns / 1e9).tolist()), angle_rad=tuple(rec.steering.tolist()),
        entry_speed_kmh=plan.entry_speed_mps * 3.6, speed_hold_until_s=plan.hold_until_s,
        steer_start_s=plan.steer_start_s if plan.steer_start_s is not None else 0.0,
        lead_s=setup.communication_interval_s)
    brakes = None
    if esc == "recorded":
        brakes = RecordedBrakes(caliper_pressures(rec, measurement, quiet, pressure_delay_s),
                                setup.communication_interval_s,
                                {"recording": str(path)})
    return simulate(maneuver, setup, vehicle=vehicle, record=record, brake_controller=brakes).frame, rec.t0


def caliper_pressures(rec, measurement, quiet: tuple, delay_s: float = 0.0) -> dict:
    """The recorded wheel brake pressures as the calipers had them: each zeroed over the straight
    running before the steer (its transducer's offset is no brake torque) and advanced by its stated
    anti-alias filter's delay (the low-frequency inverse of the filter), non-negative; ``delay_s``
    reads them that much later (the reconstruction's sensitivity, :mod:`.problem`)."""
    out = {}
    for name, (ns, x) in rec.brakes.items():
        t = rec.t0 + ns / 1e9
        x = x - quiet_mean(t, x, quiet) if quiet else x
        spec = measurement.filter_of(name) if measurement is not None else None
        shift = (butterworth_delay_s(*spec) if spec else 0.0) - delay_s
        out[name] = (ns - int(round(shift * 1e9)), np.maximum(x, 0.0))
    return out


def replay_on_base(job: ReplayJob) -> dict:
    """Simulated values of the channels :func:`returned_channels` names on ``job.times`` (recording
    time); NaN on divergence."""
    return replay_variants(job)[0]


def replay_variants(job: ReplayJob) -> list[dict]:
    """:func:`replay_on_base` of ``job.vehicle`` and of each of ``job.variants``, from one replay: a
    measurement mechanism acts on what the instrument reads, not on the plant (:mod:`.sensor`)."""
    from plant.vehicle import from_dict

    times = np.asarray(job.times, dtype=float)
    returned = returned_channels(job)
    try:
        seen_by = [measurement_mechanisms(from_dict(data, base_dir=job.base_dir)) for data in (job.vehicle,) + job.variants]
        vehicle = seen_by[0][0]
        if job.esc == "off":
            return _seen_each(_simulated(job, "off", vehicle), job, seen_by, returned)
        # An ESC run: the motion from the recorded caliper pressures (open loop, so the
        # comparison tests the vehicle and not where the model's ESC crosses its thresholds:
        # a 1 ms earlier switch moves the whole run), the pressures from the model's ESC.
        motion = [c for c in returned if c not in SWITCHED_CHANNELS]
        pressures = [c for c in returned if c in SWITCHED_CHANNELS]
        out = [{} for _ in seen_by]
        if motion:
            for o, m in zip(out, _seen_each(_simulated(job, "recorded", without_hydraulics(vehicle)), job, seen_by, motion)):
                o.update(m)
        if pressures:
            for o, m in zip(out, _seen_each(_simulated(job, job.esc, vehicle, pressures), job, seen_by, pressures)):
                o.update(m)
        return out
    except (TrackreplayError, RuntimeError, ValueError, FloatingPointError):
        return [{c: np.full(times.size, np.nan) for c in returned} for _ in (job.vehicle,) + job.variants]


def returned_channels(job: ReplayJob) -> tuple:
    """The channels ``job`` replays: all of an ESC-off run; of an ESC run, those of ``job.part``
    (the motion alone for the pressure reconstruction's sensitivity, ``pressure_delay_s``)."""
    if job.esc == "off" or job.part == "all" and not job.pressure_delay_s:
        return job.channels
    if job.part == "pressures":
        return tuple(c for c in job.channels if c in SWITCHED_CHANNELS)
    return tuple(c for c in job.channels if c not in SWITCHED_CHANNELS)


def without_hydraulics(vehicle):
    """``vehicle`` without ``brake_hydraulics``: recorded caliper pressures have been through the real ones."""
    return without_mechanisms(vehicle, PRESSURE_PATH_MECHANISMS)


def _simulated(job: ReplayJob, esc: str, vehicle, switched: list | None = None):
    """The replay's ideal frame and its ``t0``; ``switched``: log only these, every step."""
    record = tuple(switched) if switched else tuple(dict.fromkeys(job.channels + SENSOR_INPUTS))
    rate = SWITCHED_OUTPUT_RATE_HZ if switched else OUTPUT_RATE_HZ
    return replay_frame(job.path, esc, vehicle, entry_speed_mps=job.entry_speed_mps, record=record,
                        measurement=job.measurement, quiet=job.quiet, output_rate_hz=rate,
                        pressure_delay_s=job.pressure_delay_s if esc == "recorded" else 0.0)


def _seen_each(simulated, job: ReplayJob, seen_by, channels) -> list[dict]:
    """The simulated ``channels`` logged on the base as each hypothesised sensor of ``seen_by``
    (``(vehicle, measurement mechanisms)`` pairs) reads them."""
    frame, t0 = simulated
    out = []
    for vehicle, measured in seen_by:
        read = seen(frame, job.measurement, measured, road_gravity_of(vehicle)) if job.measurement is not None else frame
        out.append(_logged((read, t0), job, channels))
    return out


def _logged(simulated, job: ReplayJob, channels) -> dict:
    """The simulated ``channels`` as logged on the base (NaN where the replay stopped early)."""
    frame, t0 = simulated
    times = np.asarray(job.times, dtype=float)
    t_sim = np.asarray(frame.index, dtype=float) + t0
    out = {}
    for c in channels:
        if c not in frame.columns:
            out[c] = np.full(times.size, np.nan)
            continue
        x = frame[c].to_numpy(dtype=float)
        ok = np.isfinite(x)
        y = _as_logged(times, t_sim[ok], x[ok], job, c) if ok.sum() > 1 else np.full(times.size, np.nan)
        if t_sim[ok].size and times[-1] > t_sim[ok][-1] + 0.05:
            y[times > t_sim[ok][-1] + 0.05] = np.nan  # stopped early (diverged): no extrapolation
        if c in ZEROED_CHANNELS and job.quiet:
            y = y - quiet_mean(times, y, job.quiet)
        out[c] = y
    return out


def _as_logged(times: np.ndarray, t_sim: np.ndarray, x: np.ndarray, job: ReplayJob, channel: str) -> np.ndarray:
    """The simulated channel read as the recording was: through its stated anti-alias filter, at its
    sample times, then linearly onto the base ``times``."""
    native = (job.sample_times or {}).get(channel)
    if native is None or native.size < 2:
        native = times
    if job.measurement is not None:
        t_sim, x = as_filtered(t_sim, x, job.measurement, channel)
    return np.interp(times, native, np.interp(native, t_sim, x))


class Evaluator:
    """Replays observations through vehicles over a process pool (results in job order).

    Parameters
    ----------
    workers : int, optional
        Pool size; default the machine's cores (``TRACKREPLAY_JOBS``).
    pool : ProcessPoolExecutor, optional
        Share an existing pool (the tests share one across datasets).
    """

    def __init__(self, workers: int | None = None, pool: ProcessPoolExecutor | None = None):
        self.workers = default_jobs() if workers is None else workers
        self._own = pool is None and self.workers > 1
        self._pool = pool if pool is not None else (ProcessPoolExecutor(self.workers) if self._own else None)
        self.count = 0

    def close(self) -> None:
        if self._own and self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def run(self, vehicles: list, observations: list, pressure_delays_s: list[float] | None = None,
            parts: str | list[str] = "all") -> list[list[dict]]:
        """``out[i][j]``: vehicle ``i`` replayed on observation ``j`` (channel -> values on its base).

        ``pressure_delays_s`` (one per observation, ESC runs): the recorded caliper pressures are
        read that much later, and only the motion is replayed. ``parts`` (one of :data:`PARTS`, or
        one per vehicle): what of an ESC run is replayed, and returned.
        """
        delays = pressure_delays_s or [0.0] * len(observations)
        parts = [parts] * len(vehicles) if isinstance(parts, str) else list(parts)
        if len(parts) != len(vehicles) or not set(parts) <= set(PARTS):
            raise ValueError(f"parts must be one of {PARTS}, or one per vehicle: {parts!r}")
        groups = _plant_groups(vehicles, parts)
        jobs = []
        for members in groups:
            v, part = vehicles[members[0]], parts[members[0]]
            data = [to_dict(vehicles[i]) for i in members]
            for ob, delay in zip(observations, delays):
                jobs.append(ReplayJob(ob.info.path, ob.info.esc, data[0], v.base_dir, ob.t0,
                                      tuple(ob.t.tolist()), tuple(ob.values), ob.measurement,
                                      ob.entry_speed_mps, tuple(ob.quiet), ob.sample_times(), float(delay), part,
                                      tuple(data[1:])))
        self.count += len(jobs)
        if self._pool is None:
            flat = [replay_variants(j) for j in jobs]
        else:
            # Longest first: a batch then ends on short replays, not on an ESC run's two while the
            # other workers idle (the results are the same in any order).
            order = sorted(range(len(jobs)), key=lambda i: -_expected_cost(jobs[i]))
            flat = [None] * len(jobs)
            for i, out in zip(order, self._pool.map(replay_variants, [jobs[i] for i in order])):
                flat[i] = out
        n = len(observations)
        result = [None] * len(vehicles)
        for g, members in enumerate(groups):
            for m, i in enumerate(members):
                result[i] = [flat[g * n + j][m] for j in range(n)]
        return result


def _plant_groups(vehicles: list, parts: list[str]) -> list[list[int]]:
    """Indices of ``vehicles`` grouped by what the plant replays (the vehicle without its measurement
    mechanisms, and the part of an ESC run), in first-seen order: each group is one replay per run."""
    groups: dict = {}
    for i, (v, part) in enumerate(zip(vehicles, parts)):
        # not sorted: the plant applies mechanisms of one stage in the order the vehicle lists them
        plant = json.dumps(to_dict(measurement_mechanisms(v)[0]))
        groups.setdefault((plant, str(v.base_dir), part), []).append(i)
    return list(groups.values())


def _expected_cost(job: ReplayJob) -> float:
    """A replay's relative cost: its span (s), twice for an ESC run's motion and pressures."""
    span = job.times[-1] - job.times[0] if job.times else 0.0
    both = job.esc != "off" and job.part == "all" and not job.pressure_delay_s
    return span * (2.0 if both else 1.0)
