"""The runs a diagnosis reads: a dataset folder (``manifest.toml``) or MCAP files.

A manifest names each run's file, its split (``train`` or ``holdout``) and its ESC
state. Plain MCAP files get a deterministic split: every third run (sorted by file
name), starting with the second, is held out. Nothing here opens ``truth.toml``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from replay.replaying import read_recording, speed_plan
from replay.runfile import open_run
from trackreplay import catalog
from trackreplay.errors import InputError
from trackreplay.params import read_toml

#: Channels the diagnosis compares, when the recording has them (catalog names).
DIAGNOSIS_CHANNELS = tuple(catalog.get(n).name for n in (
    "yaw_rate", "lateral_acceleration", "roll_rate", "roll_angle", "pitch_rate", "pitch_angle",
    "longitudinal_acceleration", "sideslip_angle", "speed",
    "brake_pressure_fl", "brake_pressure_fr", "brake_pressure_rl", "brake_pressure_rr"))
STEERING = catalog.get("steering_wheel_angle").name
LATERAL_ACCELERATION = catalog.get("lateral_acceleration").name
SPEED = catalog.get("speed").name

#: Channels zeroed per run over the straight running before the steer, in the recording and in every
#: simulation alike: their instruments are zeroed before each run on the track (ride-height roll and
#: pitch on a pad that is never quite flat, caliper pressure transducers), so their offset is not motion.
ZEROED_CHANNELS = tuple(catalog.get(n).name for n in (
    "roll_angle", "pitch_angle", "brake_pressure_fl", "brake_pressure_fr", "brake_pressure_rl", "brake_pressure_rr"))

#: Channels switched by the model's ESC: where they step, a switch :data:`SWITCH_TIMING_S` earlier
#: or later is within what a closed-loop replay can reproduce (the model's ESC crosses its thresholds
#: near, not at, the instants the car's did), so the residual there is weighted by
#: ``sqrt(floor^2 + (SWITCH_TIMING_S * slope)^2)``, slope recorded.
SWITCHED_CHANNELS = tuple(catalog.get(n).name for n in (
    "brake_pressure_fl", "brake_pressure_fr", "brake_pressure_rl", "brake_pressure_rr"))
SWITCH_TIMING_S = 0.01

#: An ESC run's motion is replayed from the recorded caliper pressures, which say where a pressure
#: switched only to within a sample (a model ESC steps 90 bar in 1 ms, the DAQ logs 200 Hz): the
#: motion's residual there is weighted by ``sqrt(floor^2 + reconstruction^2)``, ``reconstruction``
#: the change in the replayed motion when every pressure is read this share of a sample later.
PRESSURE_TIMING_SAMPLES = 1.0

EVAL_RATE_HZ = 50.0      # the residual is compared on this uniform base (dynamics below 10 Hz)

LEAD_IN_S = 0.5          # the comparison starts this long before the steer start
QUIET_MARGIN_S = 0.15    # the noise floor uses the straight running up to this long before the steer
ESC_REPLAY = "thesis"    # a run recorded with ESC on is replayed with the model's ESC, closed loop


@dataclass(frozen=True)
class RunInfo:
    """One recording and how it is used.

    Attributes
    ----------
    path : str
    split : {'train', 'holdout'}
    esc : str
        ESC mode the replay uses (``off`` or :data:`ESC_REPLAY`).
    maneuver, direction : str or None
    amplitude_deg, entry_speed_kmh : float or None
    """

    path: str
    split: str
    esc: str
    maneuver: str | None
    direction: str | None
    amplitude_deg: float | None
    entry_speed_kmh: float | None

    @property
    def label(self) -> str:
        return Path(self.path).stem


@dataclass
class Observation:
    """What the diagnosis reads off one recording (recording time, s).

    Attributes
    ----------
    info : RunInfo
    t : ndarray
        The comparison base (uniform, :data:`EVAL_RATE_HZ`), recording time, s.
    t0 : float
        Recording time of the replay's ``t = 0`` (its first steering sample), s.
    steer_start : float
        Recording time of the steer start, s.
    values : dict
        Channel -> recorded values on ``t`` (resampled linearly), SI.
    native : dict
        Channel -> (times, values) at the recording's own rate.
    quiet : tuple of float
        The straight running before the steer (the noise-floor window), s.
    measurement : replay.runfile.Measurement
        How the recording was measured (stated sensor position, frame, latencies).
    entry_speed_mps : float or None
        Mean recorded speed over ``quiet`` (the held entry speed; averaging
        keeps one sample's noise out of a near-limit run), m/s.
    zero_offsets : dict
        Channel -> the recorded mean over ``quiet`` taken off ``values``
        (:data:`ZEROED_CHANNELS`), SI.
    slopes : dict
        Channel -> recorded rate of change on ``t`` (:data:`SWITCHED_CHANNELS`), SI/s.
    reconstruction : dict
        Channel -> how far the replayed motion moves, on ``t``, when the recorded caliper
        pressures are read :data:`PRESSURE_TIMING_SAMPLES` of a sample later (ESC runs only;
        set by :meth:`~validation.diagnosis.problem.Problem.prepare`), SI.
    """

    info: RunInfo
    t: np.ndarray
    t0: float
    steer_start: float
    values: dict
    native: dict
    quiet: tuple[float, float]
    measurement: object = None
    entry_speed_mps: float | None = None
    zero_offsets: dict = None
    slopes: dict = None
    reconstruction: dict = None

    def sigma(self, channel: str, floor: float) -> np.ndarray | float:
        """The residual's standard deviation per base sample: the noise floor, widened where a
        switched channel steps (:data:`SWITCHED_CHANNELS`) and where an ESC run's motion depends on
        when, within a sample, its recorded pressures switched (:attr:`reconstruction`)."""
        slope = (self.slopes or {}).get(channel)
        if slope is not None:
            return np.sqrt(floor * floor + (SWITCH_TIMING_S * slope) ** 2)
        shift = (self.reconstruction or {}).get(channel)
        if shift is not None:
            return np.sqrt(floor * floor + shift * shift)
        return floor

    @property
    def pressure_interval_s(self) -> float | None:
        """Median sample interval of the recorded caliper pressures (None without them), s."""
        steps = [np.median(np.diff(self.native[c][0])) for c in SWITCHED_CHANNELS
                 if c in self.native and self.native[c][0].size > 2]
        return float(max(steps)) if steps else None

    def sample_times(self) -> dict[str, np.ndarray]:
        """Channel -> the recording's own sample times that bracket the base (for reading a simulation alike)."""
        out = {}
        for name, (tt, _) in self.native.items():
            if name in self.values:
                i = max(int(np.searchsorted(tt, self.t[0])) - 1, 0)
                j = min(int(np.searchsorted(tt, self.t[-1])) + 1, tt.size)
                out[name] = tt[i:j]
        return out


def load_runs(paths: list[str]) -> list[RunInfo]:
    """The runs of a dataset folder or a list of MCAP files, with their split.

    Raises
    ------
    InputError
        A missing file, a manifest without runs, or fewer than two runs.
    """
    if len(paths) == 1 and Path(paths[0]).is_dir():
        return _from_manifest(Path(paths[0]))
    files = sorted(Path(p) for p in paths)
    for f in files:
        if not f.is_file():
            raise InputError(f, "no such recording")
    runs = []
    for i, f in enumerate(files):
        split = "holdout" if i % 3 == 1 and len(files) >= 3 else "train"
        runs.append(_info(f, split, None))
    return _checked(runs, files[0] if files else "<none>")


def _from_manifest(folder: Path) -> list[RunInfo]:
    manifest = folder / "manifest.toml"
    if not manifest.is_file():
        files = sorted(folder.glob("*.mcap"))
        if not files:
            raise InputError(folder, "neither a manifest.toml nor MCAP files in this folder")
        return load_runs([str(f) for f in files])
    doc = read_toml(manifest)
    entries = doc.get("runs") or doc.get("run") or []
    if not isinstance(entries, list) or not entries:
        raise InputError(manifest, "no [[runs]] entries")
    runs = []
    for k, e in enumerate(entries):
        if not isinstance(e, dict) or "file" not in e:
            raise InputError(manifest, "a run entry without 'file'", where=f"runs[{k}]")
        split = str(e.get("split", "train"))
        if split not in ("train", "holdout"):
            raise InputError(manifest, f"split must be 'train' or 'holdout', got {split!r}", where=f"runs[{k}]")
        f = folder / e["file"]
        if not f.is_file():
            raise InputError(manifest, f"run file {e['file']} is missing", where=f"runs[{k}]")
        esc = e.get("esc")
        runs.append(_info(f, split, None if esc is None else bool(esc) if isinstance(esc, bool) else str(esc)))
    return _checked(runs, manifest)


def _info(path: Path, split: str, esc) -> RunInfo:
    with open_run(path) as run:
        meta = run.metadata
        present = set(run.channels)
    params = dict(meta.parameters or {})
    if esc is None:
        esc = params.get("esc", "off")
    on = esc not in (False, "off", "none", "false", None)
    missing = [catalog.corner("brake_pressure", c) for c in catalog.CORNERS
               if catalog.corner("brake_pressure", c) not in present]
    if on and missing:
        # An ESC run's motion is replayed from the calipers' recorded pressures (open loop): without
        # them every replay of it would fail, and the run would count as a misfit in every hypothesis.
        raise InputError(path, f"a run with ESC on ({esc!r}) needs its recorded caliper pressures; missing "
                               f"{', '.join(missing)} (give esc = \"off\" in the manifest only if its ESC "
                               "never braked)")
    return RunInfo(str(path), split, ESC_REPLAY if on else "off", meta.maneuver, meta.direction,
                   meta.amplitude_deg, meta.entry_speed_kmh)


def _checked(runs: list[RunInfo], where) -> list[RunInfo]:
    if len(runs) < 2:
        raise InputError(where, f"a diagnosis needs at least two runs, got {len(runs)}")
    if not any(r.split == "train" for r in runs):
        raise InputError(where, "no run in the 'train' split")
    return runs


def with_holdout(runs: list[RunInfo], paths: list[str]) -> list[RunInfo]:
    """``runs``, refused without a held-out run: a diagnosis names a hypothesis only when it also improves
    runs it was not fitted on (the steps themselves run on a training set alone)."""
    if not any(r.split == "holdout" for r in runs):
        folder = Path(paths[0]) if len(paths) == 1 else None
        where = folder / "manifest.toml" if folder is not None and (folder / "manifest.toml").is_file() else paths[0]
        raise InputError(where, "no run in the 'holdout' split: a hypothesis is confirmed on held-out runs "
                                "(give three or more recordings, of which the second, fifth, ... in name order "
                                "are held out, or a manifest with split = \"holdout\" on some runs)")
    return runs


def observe(info: RunInfo) -> Observation:
    """Read the recorded channels of ``info`` onto the comparison base."""
    rec = read_recording(info.path)
    plan = speed_plan(rec)
    with open_run(info.path) as run:
        present = [n for n in DIAGNOSIS_CHANNELS if n in run.channels]
        cols = run.columns(sorted({run.channels[n].topic for n in present}))
        measurement = run.measurement
    native = {}
    for name in present:
        ns, x = cols[name]
        ns = np.asarray(ns, dtype=np.int64)
        x = np.asarray(x, dtype=float)
        ok = np.isfinite(x)
        if ok.sum() > 10:
            native[name] = (ns[ok] / 1e9, x[ok])
    t_first = rec.t0
    t_last = rec.t0 + float(rec.steering_t[-1])
    start = rec.t0 + (plan.steer_start_s if plan.steer_start_s is not None else 0.0)
    begin = max(t_first + 0.05, start - LEAD_IN_S)
    n = int(math.floor((t_last - 0.02 - begin) * EVAL_RATE_HZ)) + 1
    t = begin + np.arange(n) / EVAL_RATE_HZ
    values = {name: np.interp(t, tt, xx) for name, (tt, xx) in native.items()}
    quiet = (t_first + 0.1, max(t_first + 0.3, start - QUIET_MARGIN_S))
    offsets = {}
    for name in ZEROED_CHANNELS:
        if name in values:
            offsets[name] = quiet_mean(t, values[name], quiet)
            values[name] = values[name] - offsets[name]
    entry = None
    if SPEED in native:
        ts, vs = native[SPEED]
        held = (ts >= quiet[0]) & (ts <= quiet[1])
        entry = float(np.mean(vs[held])) if held.sum() >= 5 else None
    slopes = {name: np.interp(t, native[name][0], np.gradient(native[name][1], native[name][0]))
              for name in SWITCHED_CHANNELS if name in native and native[name][0].size > 2}
    return Observation(info, t, rec.t0, start, values, native, quiet, measurement, entry, offsets, slopes)


def quiet_mean(t: np.ndarray, x: np.ndarray, quiet: tuple[float, float]) -> float:
    """Mean of ``x`` over the quiet window (0 when the window holds fewer than 3 samples)."""
    m = (t >= quiet[0]) & (t <= quiet[1]) & np.isfinite(x)
    return float(np.mean(x[m])) if m.sum() >= 3 else 0.0
