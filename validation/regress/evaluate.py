"""One run of a dataset: replay it with the nominal model, compare, and measure both sides per FMVSS 126.

The simulation is seen through the sensor the recording's ``measurement``
record states (:func:`replay.proving_ground.stated_sensor_readings`: lever
arm to the stated position, gravity through roll and pitch for a body-fixed
accelerometer), so recorded and simulated accelerations are compared like
with like, and both sides are processed per FMVSS 126 with the same
measurement record (S7.11.3 corrects both to the CG the same way).

The result is a flat ``{metric: value}`` map (floats, bools, strings; None
where a metric does not exist) plus the FMVSS 126 measurements as plain
dicts, from which the series verdicts are formed (:mod:`.series`):

- ``<channel>.<score>``: the comparison's ``nrmse``, ``rmse``, ``max_abs_error``,
  ``correlation``, ``gain``, ``phase_deg``, ``corridor_fraction`` per channel;
- ``brakes.<wheel>.rec_pulses|sim_pulses|matched``: brake pulse counts;
- ``fmvss.rec|sim.<field>``: a Sine with Dwell run's S7.11 numbers;
- ``sis.rec|sim.<field>``: a Slowly Increasing Steer run's A.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from replay.proving_ground.daq import stated_sensor_readings
from replay.replaying import ReplayOptions, replay

SCORES = ("nrmse", "rmse", "max_abs_error", "correlation", "gain", "phase_deg", "corridor_fraction")
SWD_FIELDS = ("bos_s", "cos_s", "entry_speed_kmh", "peak_yaw_rate", "ratio_1", "ratio_2", "displacement_m",
              "spin_out")
SWD_KEEP = ("run_id", "amplitude_deg", "direction", "bos_s", "reversal_s", "cos_s", "entry_speed_kmh", "peak_time_s",
            "peak_yaw_rate", "yaw_rate_1", "yaw_rate_2", "ratio_1", "ratio_2", "displacement_m", "spin_out",
            "reasons", "notes")
SIS_FIELDS = ("a_deg", "a_unrounded_deg", "slope_g_per_deg")


@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run (plain data)."""

    run_id: str
    path: str
    campaign: str
    maneuver: str
    esc: str
    ces: bool
    vehicle_file: str
    overrides: tuple[tuple[str, str], ...] = ()


def _num(x):
    if x is None:
        return None
    if isinstance(x, bool):
        return x
    x = float(x)
    return x if math.isfinite(x) else None


def comparison_metrics(result) -> dict:
    """Flat metrics of a :class:`validation.compare.ComparisonResult`."""
    out = {}
    for c in result.channels:
        for score in SCORES:
            out[f"{c.channel}.{score}"] = _num(getattr(c, score))
    for w in result.pulses:
        out[f"brakes.{w.wheel}.rec_pulses"] = len(w.rec)
        out[f"brakes.{w.wheel}.sim_pulses"] = len(w.sim)
        out[f"brakes.{w.wheel}.matched"] = len(w.matches)
    return out


def swd_record(m) -> dict:
    """The fields of an SwdMeasurement that judging needs, as JSON types."""
    d = {k: getattr(m, k) for k in SWD_KEEP}
    d["reasons"], d["notes"] = list(m.reasons), list(m.notes)
    for k in SWD_FIELDS + ("reversal_s", "peak_time_s", "yaw_rate_1", "yaw_rate_2", "amplitude_deg"):
        d[k] = _num(d[k])
    return d


def swd_from_summary(summary: dict, metadata) -> dict:
    """:func:`swd_record` from the comparison's FMVSS side-by-side summary of the same measurement."""
    d = {k: summary.get(k) for k in SWD_KEEP if k in summary}
    # The measured amplitude and direction (from the steering where the metadata has none), as judging reads them.
    d.update(run_id=metadata.run_id, amplitude_deg=_num(summary.get("amplitude_deg", metadata.amplitude_deg)),
             direction=summary.get("direction") or metadata.direction)
    for k in SWD_FIELDS + ("reversal_s", "peak_time_s", "yaw_rate_1", "yaw_rate_2"):
        d[k] = _num(summary.get(k))
    d["spin_out"] = bool(summary.get("spin_out", False))
    reasons = summary.get("reasons") or ""
    d["reasons"] = [reasons] if (reasons or not summary.get("valid", True)) else []
    d["notes"] = []
    return d


def sis_record(r) -> dict:
    d = asdict(r)
    d["reasons"], d["notes"] = list(r.reasons), list(r.notes)
    for k in SIS_FIELDS:
        d[k] = _num(d[k])
    return d


def simulation_metadata(recording, run_id: str):
    """The recording's metadata for its simulation, without the recording's stored quality findings:
    they flag the recording's samples, on its clock, not the replay's."""
    from replay.quality.findings import METADATA_KEY

    extra = {k: v for k, v in (recording.extra or {}).items() if k != METADATA_KEY}
    return recording.replace(run_id=run_id, source="simulation", extra=extra)


def evaluate(task: RunTask) -> dict:
    """Replay, compare and measure one run; the JSON-ready result (see the module docstring)."""
    from validation.compare import LoadedRun, compare
    from validation.fmvss126 import measure_sis, measure_swd

    started = time.perf_counter()
    rec = LoadedRun.read(task.path)
    options = ReplayOptions(vehicle_file=task.vehicle_file, esc=task.esc, ces=task.ces, overrides=task.overrides,
                            accept_quality=True)
    sim = replay(task.path, options).simulation
    frame = stated_sensor_readings(sim.frame, rec.measurement)
    # The simulation takes the recording's metadata (maneuver, amplitude, direction) and measurement record,
    # so that the comparison and FMVSS 126 process both sides the same way.
    sim_meta = simulation_metadata(rec.metadata, f"{task.run_id}/sim")
    sim_run = LoadedRun(Path(f"<replay of {task.run_id}>"), sim_meta, frame, rec.measurement)
    result = compare(rec, sim_run).result
    metrics = comparison_metrics(result)
    fm = {}
    if task.maneuver == "swd":
        for side, f, meta in (("rec", rec.frame, rec.metadata), ("sim", frame, sim_meta)):
            # The comparison measured both sides already (its FMVSS side by side); else measure here.
            shown = (result.fmvss126 or {}).get(side)
            fm[side] = (swd_from_summary(shown, meta) if shown is not None
                        else swd_record(measure_swd(f, meta, rec.measurement)))
            for k in SWD_FIELDS:
                metrics[f"fmvss.{side}.{k}"] = fm[side][k]
            metrics[f"fmvss.{side}.valid"] = not fm[side]["reasons"]
    elif task.maneuver == "sis":
        for side, f, meta in (("rec", rec.frame, rec.metadata), ("sim", frame, sim_meta)):
            r = measure_sis(f, meta, rec.measurement)
            fm[side] = sis_record(r)
            for k in SIS_FIELDS:
                metrics[f"sis.{side}.{k}"] = fm[side][k]
            metrics[f"sis.{side}.valid"] = r.valid
    return {"run_id": task.run_id, "campaign": task.campaign, "maneuver": task.maneuver,
            "metrics": dict(sorted(metrics.items())), "fmvss": fm, "gvwr_kg": rec.metadata.gvwr_kg,
            "notes": list(result.notes), "wall_time_s": time.perf_counter() - started}

