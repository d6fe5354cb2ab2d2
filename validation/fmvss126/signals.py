"""A run's channels on one uniform time grid, the form the S7.11 filters need.

A run's DataFrame may carry channels at different rates (NaN where a channel
was not sampled). :func:`resample` puts the channels that the processing asks
for on a uniform grid at the finest median sample interval of the required
channels, by linear interpolation between each channel's own samples (slower
channels are interpolated up, never decimated without a filter); a run whose
channels already share a uniform time base comes through unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from trackreplay import catalog

STEERING = catalog.get("steering_wheel_angle").name
YAW_RATE = catalog.get("yaw_rate").name
LATERAL_ACCELERATION = catalog.get("lateral_acceleration").name
SPEED = catalog.get("speed").name
ROLL_ANGLE = catalog.get("roll_angle").name
PITCH_ANGLE = catalog.get("pitch_angle").name
ROLL_RATE = catalog.get("roll_rate").name
PITCH_RATE = catalog.get("pitch_rate").name
YAW_ACCELERATION = catalog.get("yaw_acceleration").name
ROLL_ACCELERATION = catalog.get("roll_acceleration").name

# Channels the lateral-acceleration correction uses when they are present.
CORRECTION_CHANNELS = (ROLL_ANGLE, PITCH_ANGLE, ROLL_RATE, PITCH_RATE, YAW_ACCELERATION, ROLL_ACCELERATION)


@dataclass(frozen=True)
class RunSignals:
    """Channels on a uniform grid.

    Attributes
    ----------
    t : ndarray
        Time, s (the run's time axis), uniform.
    dt : float
        Sample interval, s.
    values : dict of str to ndarray
        Channel name -> SI values on ``t``.
    problems : list of str
        Why a requested required channel is unusable (absent, too few samples, gaps).
    """

    t: np.ndarray
    dt: float
    values: dict[str, np.ndarray] = field(default_factory=dict)
    problems: tuple[str, ...] = ()

    @property
    def sample_rate_hz(self) -> float:
        return 1.0 / self.dt

    def has(self, name: str) -> bool:
        return name in self.values

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]


def _own_samples(frame: pd.DataFrame, name: str) -> tuple[np.ndarray, np.ndarray]:
    col = frame[name].to_numpy(dtype=float)
    ok = np.isfinite(col)
    return np.asarray(frame.index, dtype=float)[ok], col[ok]


def resample(frame: pd.DataFrame, required: tuple[str, ...], optional: tuple[str, ...] = (),
             max_gap_s: float = 0.05) -> RunSignals:
    """Put ``required`` and (where present) ``optional`` channels on one uniform grid.

    Parameters
    ----------
    frame : DataFrame
        Index time in s, columns catalog channel names, SI values.
    required : tuple of str
        Channels the processing needs. A missing one, or one with a gap
        longer than ``max_gap_s``, is listed in :attr:`RunSignals.problems`
        (the run is then invalid, not an error) and nothing is resampled.
    optional : tuple of str
        Channels used when present (absent ones are simply not in ``values``).
    max_gap_s : float
        Longest sampling gap accepted in a required channel, s.
    """
    problems = []
    own = {}
    if not frame.index.is_monotonic_increasing:
        frame = frame.sort_index()
    for name in required + optional:
        if name not in frame.columns:
            if name in required:
                problems.append(f"missing channel {name}")
            continue
        t, x = _own_samples(frame, name)
        if t.size < 2:
            if name in required:
                problems.append(f"channel {name} has {t.size} samples")
            continue
        if name in required:
            gap = float(np.max(np.diff(t)))
            if gap > max_gap_s:
                at = float(t[int(np.argmax(np.diff(t)))])
                problems.append(f"channel {name} has a {gap:.3f} s gap at t={at:.3f} s")
        own[name] = (t, x)
    if problems or not own:
        return RunSignals(np.zeros(0), 1.0, {}, tuple(problems) or ("no samples",))
    present_required = [n for n in required if n in own]
    dt = min(float(np.median(np.diff(own[n][0]))) for n in present_required)
    t0 = max(own[n][0][0] for n in present_required)
    t1 = min(own[n][0][-1] for n in present_required)
    n = int(np.floor((t1 - t0) / dt + 1e-6)) + 1
    if n < 2:
        problems.append("the required channels do not overlap in time")
        return RunSignals(np.zeros(0), dt, {}, tuple(problems))
    t = t0 + dt * np.arange(n)
    values = {}
    for name, (tc, xc) in own.items():
        # An optional channel logged slower than the grid may start or end up to one of its own intervals
        # inside it (a 100 Hz roll angle ends up to 10 ms before a 200 Hz a_y): it covers the run. It was
        # dropped when that was more than one grid step, and the roll correction with it (A moved 14 %).
        reach = max(dt, float(np.median(np.diff(tc))))
        if name in required or (tc[0] <= t[0] + reach and tc[-1] >= t[-1] - reach):
            values[name] = np.interp(t, tc, xc)
    return RunSignals(t, dt, values, tuple(problems))
