"""Explicit, exact, recorded repairs: only on request, always into a new run.

- despike: a spiked sample becomes the linear interpolation (in time) of its
  nearest unflagged neighbours;
- fill gaps: linearly interpolated samples at the channel's nominal interval;
- zero bias: subtract the mean over the quiet pre-maneuver part.

Every change is listed (channel, sample indices, method, old and new values)
in the new run's ``repairs`` metadata key, with the source run's sha256; the
source file is only read.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from replay.quality import maneuver
from replay.quality.checks import check_channel
from replay.quality.findings import GAP, SAMPLE_KINDS, SPIKE, Finding, findings_to_metadata, quality_mask
from replay.quality.limits import CheckOptions
from replay.quality.provenance import REPAIRS_KEY, interpolated_spans, repairs_from_metadata
from replay.quality.report import check_frame, options_for_config
from replay.quality.signals import nominal_interval, samples
from replay.runfile import open_run, write_run
from replay.runfile.writer import seconds_to_ns
from trackreplay import catalog
from trackreplay.errors import InputError, TrackreplayError, refuse_overwrite

FILL_METHODS = ("linear", "none")


class RepairError(TrackreplayError):
    """A requested repair cannot be done (no quiet pre-maneuver part to zero over, ...)."""


@dataclass
class RepairLog:
    """What the repairs changed, for the ``repairs`` metadata key."""

    source_sha256: str = ""
    source_run_id: str = ""
    changes: list[dict] = field(default_factory=list)

    def record(self) -> dict:
        return {"source_sha256": self.source_sha256, "source_run_id": self.source_run_id, "changes": self.changes}


def _per_channel(frame: pd.DataFrame, name: str, opts: CheckOptions) -> list[Finding]:
    t, x = samples(frame, name)
    times = np.asarray(frame.index, dtype=float)
    return check_channel(name, t, x, (float(times[0]), float(times[-1])), opts)[1]


def despike(frame: pd.DataFrame, channel: str, opts: CheckOptions, log: RepairLog) -> pd.DataFrame:
    """Replace each spike of ``channel`` by linear interpolation of its unflagged neighbours."""
    spikes = [f for f in _per_channel(frame, channel, opts) if f.kind == SPIKE]
    if not spikes:
        return frame
    t, x = samples(frame, channel)
    flagged = np.zeros(t.size, dtype=bool)
    for f in spikes:
        flagged |= (t >= f.t_start) & (t <= f.t_end)
    idx = np.flatnonzero(flagged)
    good = np.flatnonzero(~flagged)
    new = np.interp(t[idx], t[good], x[good])  # at the ends: the nearest neighbour
    rows = np.flatnonzero(frame[channel].notna().to_numpy())
    out = frame.copy()
    col = out[channel].to_numpy(copy=True)
    col[rows[idx]] = new
    out[channel] = col
    log.changes.append({"channel": channel, "method": "despike-linear", "indices": idx.tolist(),
                        "times_s": t[idx].tolist(), "old": x[idx].tolist(), "new": new.tolist()})
    return out


def fill_gaps(frame: pd.DataFrame, opts: CheckOptions, log: RepairLog) -> pd.DataFrame:
    """Insert linearly interpolated samples into every channel's gaps, at its nominal interval.

    Only gaps between two samples are filled (not a late start or early end).
    Inserted times are whole nanoseconds, as the run format stores them.
    """
    additions: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name in frame.columns:
        t, x = samples(frame, name)
        gaps = [f for f in _per_channel(frame, name, opts) if f.kind == GAP]
        inner = [f for f in gaps if f.t_start in t and f.t_end in t]
        if not inner:
            continue
        nominal = nominal_interval(t)
        new_t, new_x = [], []
        for f in inner:
            i = int(np.searchsorted(t, f.t_start))
            m = int(round((f.t_end - f.t_start) / nominal)) - 1
            ts = np.array([seconds_to_ns(f.t_start + k * nominal) for k in range(1, m + 1)]) / 1e9
            ts = ts[(ts > f.t_start) & (ts < f.t_end)]
            xs = x[i] + (x[i + 1] - x[i]) * (ts - t[i]) / (t[i + 1] - t[i])
            new_t.append(ts)
            new_x.append(xs)
            log.changes.append({"channel": name, "method": "fill-gaps-linear", "after_index": i,
                                "inserted": int(ts.size), "interval_s": nominal, "t_start": float(t[i]),
                                "t_end": float(t[i + 1])})
        additions[name] = (np.concatenate(new_t), np.concatenate(new_x))
    if not additions:
        return frame
    times = np.asarray(frame.index, dtype=float)
    all_new = np.unique(np.concatenate([a[0] for a in additions.values()]))
    index = np.union1d(times, all_new)
    out = frame.reindex(pd.Index(index, name=frame.index.name))
    for name, (ts, xs) in additions.items():
        col = out[name].to_numpy(copy=True)
        col[np.searchsorted(index, ts)] = xs
        out[name] = col
    return out


def zero_bias(frame: pd.DataFrame, channel: str, opts: CheckOptions, log: RepairLog) -> pd.DataFrame:
    """Subtract ``channel``'s mean over the quiet pre-maneuver part (unflagged samples) from all its samples."""
    ph = maneuver.phases(frame, opts)
    if ph is None or ph.quiet is None:
        raise RepairError(f"--zero-bias {channel}: the run has no quiet pre-maneuver part of at least "
                          f"{opts.quiet_min_s:g} s to take the zero from (needs steering_wheel_angle)")
    bad = [f for f in _per_channel(frame, channel, opts) if f.kind in SAMPLE_KINDS]
    mean, n = maneuver.window_mean(frame, channel, ph.quiet, quality_mask(frame, bad))
    if n == 0:
        raise RepairError(f"--zero-bias {channel}: no samples in the quiet part {ph.quiet[0]:.3f}-{ph.quiet[1]:.3f} s")
    out = frame.copy()
    out[channel] = frame[channel] - mean
    log.changes.append({"channel": channel, "method": "zero-bias", "indices": "all",
                        "samples": int(frame[channel].notna().sum()), "offset": mean,
                        "window_s": [ph.quiet[0], ph.quiet[1]], "window_samples": n})
    return out


def repair_frame(frame: pd.DataFrame, despike_channels: Sequence[str] = (), fill: str = "none",
                 zero_bias_channels: Sequence[str] = (), options: CheckOptions | None = None,
                 log: RepairLog | None = None) -> tuple[pd.DataFrame, RepairLog]:
    """Apply the requested repairs in a fixed order: despike, fill gaps, zero bias."""
    opts = options or CheckOptions()
    log = log if log is not None else RepairLog()
    if fill not in FILL_METHODS:
        raise ValueError(f"fill must be one of {FILL_METHODS}")
    for name in despike_channels:
        frame = despike(frame, name, opts, log)
    if fill == "linear":
        frame = fill_gaps(frame, opts, log)
    for name in zero_bias_channels:
        frame = zero_bias(frame, name, opts, log)
    return frame, log


def repair_run(src: str | Path, out: str | Path, despike_channels: Sequence[str] = (), fill: str = "none",
               zero_bias_channels: Sequence[str] = (), options: CheckOptions | None = None) -> RepairLog:
    """Read the run ``src``, repair as requested, write the new run ``out``.

    The new run keeps the source's metadata, measurement, configuration and
    extra units; its ``repairs`` key lists every change (appended to any
    earlier repairs) and its ``quality_findings`` are those of the repaired data.
    """
    src, out = Path(src), Path(out)
    refuse_overwrite(src, out, "the output would overwrite the source run; repairs always go to a new file")
    with open_run(src) as run:
        for name in (*despike_channels, *zero_bias_channels):
            if name not in run.channels:
                raise InputError(src, f"no channel {name!r} in the run; closest: {', '.join(catalog.closest(name))}")
        frame = run.to_pandas()
        meta, measurement, config = run.metadata, run.measurement, run.config_toml
        extra_units = {n: c.unit for n, c in run.channels.items() if c.topic == catalog.TOPIC_EXTRA}
        log = RepairLog(run.sha256, meta.run_id)
    opts = options_for_config(config, options)
    fixed, log = repair_frame(frame, despike_channels, fill, zero_bias_channels, opts, log)
    try:
        earlier = repairs_from_metadata(meta.extra)
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(src, f"unreadable 'repairs' metadata: {exc}", where="record 'run'") from None
    steps = earlier + [log.record()]
    extra = dict(meta.extra)
    extra[REPAIRS_KEY] = json.dumps(steps, sort_keys=True)
    found = check_frame(fixed, measurement, opts, interpolated=interpolated_spans(steps))
    extra.update(findings_to_metadata(found))
    write_run(out, fixed, meta.replace(extra=extra), measurement, config, extra_units or None)
    return log
