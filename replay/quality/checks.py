"""Per-channel checks: sampling, gaps, spikes, physical limits, flat lines, clipping.

Each check reads one channel's samples (``t`` in s, ``x`` in SI) and returns
:class:`~replay.quality.findings.Finding` records; none changes data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from replay.quality import findings as fk
from replay.quality.findings import Finding
from replay.quality.limits import DISCRETE_CHANNELS, CheckOptions, ChannelLimits
from replay.quality.signals import MAD_TO_SIGMA, display, edge_padded_median, mad_sigma, nominal_interval, runs
from trackreplay import catalog

SPIKE_MEDIAN_WINDOW = 5  # samples: removes excursions of up to 2 samples
FLAT_JUMP_STEPS = 10     # typical steps a frozen quiet channel jumps by when it resumes
NOISE_D2_RATIO = 1.2     # second over first differences of a noise-dominated channel (white noise: 1.73)
MAX_SPIKE_PASSES = 5     # detect, interpolate out, re-detect (spikes hiding behind bigger ones)
AT_REST_CHANNELS = frozenset({"speed", *(f"wheel_speed_{c}" for c in catalog.CORNERS)})


@dataclass(frozen=True)
class ChannelStats:
    """Sampling of one channel.

    Attributes
    ----------
    name : str
    unit : str
    samples : int
    rate_hz : float
        1 / nominal (median) interval.
    interval_s : float
        Nominal interval, s.
    jitter_s : float
        RMS deviation of the intervals from the nominal one, gaps left out, s.
    t_first, t_last : float
        First and last sample, s.
    """

    name: str
    unit: str
    samples: int
    rate_hz: float
    interval_s: float
    jitter_s: float
    t_first: float
    t_last: float

    def to_dict(self) -> dict:
        return {"name": self.name, "unit": self.unit, "samples": self.samples, "rate_hz": self.rate_hz,
                "interval_s": self.interval_s, "jitter_s": self.jitter_s, "t_first": self.t_first,
                "t_last": self.t_last}


def unit_of(name: str) -> str:
    return catalog.CHANNELS[name].unit if name in catalog.CHANNELS else "?"


def sampling(name: str, t: np.ndarray, run_span: tuple[float, float],
             opts: CheckOptions) -> tuple[ChannelStats, list[Finding]]:
    """Rate, jitter and gaps of one channel (including a late start or early end)."""
    unit = unit_of(name)
    n = t.size
    if n < 2:
        t0 = float(t[0]) if n else math.nan
        return ChannelStats(name, unit, n, math.nan, math.nan, math.nan, t0, t0), []
    dt = np.diff(t)
    nominal = nominal_interval(t)
    is_gap = dt > opts.gap_factor * nominal
    regular = dt[~is_gap]
    jitter = float(np.sqrt(np.mean((regular - nominal) ** 2))) if regular.size else 0.0
    stats = ChannelStats(name, unit, n, 1.0 / nominal, nominal, jitter, float(t[0]), float(t[-1]))
    out = []
    for j in np.flatnonzero(is_gap):
        missing = int(round(dt[j] / nominal)) - 1
        out.append(Finding(name, fk.GAP, float(t[j]), float(t[j + 1]), float(dt[j]), "s", missing,
                           missing / (n + missing),
                           f"no samples for {dt[j]:.3f} s ({missing} missing at the nominal "
                           f"{nominal * 1e3:.4g} ms interval)"))
    lead, trail = t[0] - run_span[0], run_span[1] - t[-1]
    if lead > opts.gap_factor * nominal:
        missing = int(round(lead / nominal))
        out.append(Finding(name, fk.GAP, float(run_span[0]), float(t[0]), float(lead), "s", missing,
                           missing / (n + missing), f"starts {lead:.3f} s after the run's other channels"))
    if trail > opts.gap_factor * nominal:
        missing = int(round(trail / nominal))
        out.append(Finding(name, fk.GAP, float(t[-1]), float(run_span[1]), float(trail), "s", missing,
                           missing / (n + missing), f"ends {trail:.3f} s before the run's other channels"))
    return stats, out


def non_finite(name: str, t: np.ndarray, x: np.ndarray) -> list[Finding]:
    """Samples that are +-inf (NaN means "not sampled" in a run and is not a sample)."""
    out = []
    for i0, i1 in runs(~np.isfinite(x)):
        k = i1 - i0 + 1
        out.append(Finding(name, fk.NON_FINITE, float(t[i0]), float(t[i1]), float(x[i0]), unit_of(name), k,
                           k / x.size, f"{k} sample(s) are {x[i0]:+}"))
    return out


def spike_statistic(t: np.ndarray, x: np.ndarray, lim: ChannelLimits, opts: CheckOptions
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Deviation from the running median and its size in robust sigmas.

    sigma is 1.4826 * MAD of the first differences: the larger of the whole
    channel's and a local (``spike_scale_window_s``) one, floored at the
    channel's resolution and, for a quantised channel whose MAD is zero, at
    its smallest step. The local MAD keeps fast but smooth motion (a steering
    peak) from reading as a spike.

    Returns
    -------
    deviation : ndarray
        ``x - running_median(x)``, SI.
    z : ndarray
        ``|deviation| / sigma``.
    """
    deviation = x - edge_padded_median(x, SPIKE_MEDIAN_WINDOW)
    d = np.diff(x)
    s_global = mad_sigma(d)
    nominal = nominal_interval(t)
    w = max(SPIKE_MEDIAN_WINDOW, int(round(opts.spike_scale_window_s / nominal)))
    ds = pd.Series(d)
    local_med = ds.rolling(w, center=True, min_periods=1).median()
    local = MAD_TO_SIGMA * (ds - local_med).abs().rolling(w, center=True, min_periods=1).median().to_numpy()
    # Sample i sits between differences i-1 and i.
    per_sample = np.maximum(np.concatenate(([local[0]], local)), np.concatenate((local, [local[-1]])))
    floor = max(lim.resolution, 1e-12 * (1.0 + float(np.max(np.abs(x)))))
    if s_global == 0.0:
        steps = np.abs(d[d != 0])
        if steps.size:
            floor = max(floor, float(steps.min()))
    sigma = np.maximum(np.maximum(per_sample, s_global), floor)
    return deviation, np.abs(deviation) / sigma


#: A spike smaller than this share of the channel's 1-99 % range is ripple, not a fault.
SPIKE_MIN_RANGE_FRACTION = 0.02


def spikes(name: str, t: np.ndarray, x: np.ndarray, lim: ChannelLimits, opts: CheckOptions) -> list[Finding]:
    """Single-sample (up to ``spike_max_samples``) outliers by the robust statistic."""
    if x.size < SPIKE_MEDIAN_WINDOW or name in DISCRETE_CHANNELS:
        return []
    unit = unit_of(name)
    work = x.copy()
    flagged = np.zeros(x.size, dtype=bool)
    events = []
    # Too small to matter: the channel's own floor, or 2 % of its robust range when it has none.
    min_size = lim.min_spike
    if min_size <= 0.0:
        lo, hi = np.percentile(x, [1.0, 99.0])
        min_size = SPIKE_MIN_RANGE_FRACTION * float(hi - lo)
    # A big spike shifts its neighbours' running median by a sample step, which on a
    # steep flank reads as a small outlier. So: accept only the strongest outlier of
    # each neighbourhood, interpolate the accepted ones out, recompute, repeat.
    for _ in range(MAX_SPIKE_PASSES):
        deviation, z = spike_statistic(t, work, lim, opts)
        candidates = []
        for i0, i1 in runs(z > opts.spike_threshold):
            i0, i1 = _outlier_span(i0, i1, deviation, min_size, opts.spike_max_samples)
            if i0 >= 0 and not flagged[i0:i1 + 1].any():
                j = i0 + int(np.argmax(z[i0:i1 + 1]))
                if abs(deviation[j]) >= min_size:
                    candidates.append((i0, i1, j))
        accepted = [c for c in candidates
                    if not any(o is not c and abs(o[2] - c[2]) <= SPIKE_MEDIAN_WINDOW // 2 and z[o[2]] > z[c[2]]
                               for o in candidates)]
        if not accepted:
            break
        for i0, i1, j in accepted:
            flagged[i0:i1 + 1] = True
            events.append((i0, i1, float(deviation[j]), float(z[j])))
        good = ~flagged
        work = x.copy()
        work[flagged] = np.interp(t[flagged], t[good], x[good])
    out = []
    for i0, i1, dev, zj in sorted(events):
        k = i1 - i0 + 1
        out.append(Finding(name, fk.SPIKE, float(t[i0]), float(t[i1]), dev, unit, k, k / x.size,
                           f"{'single-sample' if k == 1 else f'{k}-sample'} outlier "
                           f"{display(dev, unit)} from the running median "
                           f"({zj:.3g} robust sigmas > {opts.spike_threshold:g})"))
    return out


def _outlier_span(i0: int, i1: int, deviation: np.ndarray, min_size: float, max_samples: int) -> tuple[int, int]:
    """The outlier in the run ``i0..i1`` of samples above the threshold, or (-1, -1).

    A run up to ``max_samples`` long is the outlier. A longer one still holds one when all
    but up to ``max_samples`` adjacent samples of it are below the floor: on a steep, smooth
    flank a spike shifts its neighbours' running median by a sample step, many sigmas of a
    noise-free channel but not a fault. A ring or a decay has more samples above the floor.
    """
    if i1 - i0 + 1 <= max_samples:
        return i0, i1
    big = i0 + np.flatnonzero(np.abs(deviation[i0:i1 + 1]) >= min_size)
    if 0 < big.size <= max_samples and big[-1] - big[0] + 1 == big.size:
        return int(big[0]), int(big[-1])
    return -1, -1


def physical_limits(name: str, t: np.ndarray, x: np.ndarray, lim: ChannelLimits) -> list[Finding]:
    """Values and rates of change no passenger vehicle can produce."""
    unit = unit_of(name)
    out = []
    if math.isfinite(lim.max_abs):
        for i0, i1 in runs(np.abs(x) > lim.max_abs):
            j = i0 + int(np.argmax(np.abs(x[i0:i1 + 1])))
            k = i1 - i0 + 1
            out.append(Finding(name, fk.RANGE_LIMIT, float(t[i0]), float(t[i1]), float(x[j]), unit, k, k / x.size,
                               f"reads {display(x[j], unit)}, beyond the {display(lim.max_abs, unit)} "
                               f"physically possible"))
    if math.isfinite(lim.max_rate) and x.size >= 2:
        rate = np.diff(x) / np.diff(t)
        rate_unit = f"{unit}/s"
        for j0, j1 in runs(np.abs(rate) > lim.max_rate):
            j = j0 + int(np.argmax(np.abs(rate[j0:j1 + 1])))
            k = j1 - j0 + 2
            out.append(Finding(name, fk.RATE_LIMIT, float(t[j0]), float(t[j1 + 1]), float(rate[j]), rate_unit, k,
                               k / x.size, f"changes at {display(rate[j], rate_unit)}, faster than the "
                               f"{display(lim.max_rate, rate_unit)} physically possible"))
    return out


def fold_into_spikes(spike_list: list[Finding], limit_list: list[Finding], t: np.ndarray,
                     lim: ChannelLimits) -> tuple[list[Finding], list[Finding]]:
    """Merge limit violations a spike explains into that spike's reason.

    A 27,900 deg one-sample spike is also out of range and implies two
    impossible rates; it is one fault and is reported once.
    """
    if not spike_list:
        return spike_list, limit_list
    index = {float(v): i for i, v in enumerate(t)}
    spiked = [(index[s.t_start], index[s.t_end]) for s in spike_list]
    merged = {i: [] for i in range(len(spike_list))}
    rest = []
    for f in limit_list:
        a, b = index[f.t_start], index[f.t_end]
        owner = None
        for i, (s0, s1) in enumerate(spiked):
            if s0 - 1 <= a and b <= s1 + 1 and (f.kind == fk.RATE_LIMIT or (s0 <= a and b <= s1)):
                owner = i
                break
        if owner is None:
            rest.append(f)
        else:
            merged[owner].append(f)
    out = []
    for i, s in enumerate(spike_list):
        kinds = {f.kind for f in merged[i]}
        limits = ([f"|value| <= {display(lim.max_abs, s.unit)}"] if fk.RANGE_LIMIT in kinds else []) + \
                 ([f"|rate| <= {display(lim.max_rate, s.unit + '/s')}"] if fk.RATE_LIMIT in kinds else [])
        if limits:
            s = Finding(s.channel, s.kind, s.t_start, s.t_end, s.size, s.unit, s.samples, s.share,
                        f"{s.reason}; physically impossible ({', '.join(limits)})", s.related)
        out.append(s)
    return out, rest


def flat_lines(name: str, t: np.ndarray, x: np.ndarray, lim: ChannelLimits, opts: CheckOptions) -> list[Finding]:
    """Runs of identical values in a free-running sensor channel; at its extreme: clipping.

    A run is reported only if it is at least ``flat_min_samples`` and
    ``flat_min_s`` long, and either

    - the channel is noisy (every sample moves) and, given how often it
      repeats a value anyway (share p of zero first differences), a run that
      long would happen by chance less often than ``flat_false_alarm``:
      ``n * p**(L - 1) < flat_false_alarm``; or
    - the channel is quiet or coarsely quantised (it reads one exact value
      whenever the vehicle is quiet) and jumps by ``FLAT_JUMP_STEPS`` typical
      steps where the run starts or ends: a frozen sensor that resumes.
    """
    if not lim.sensor or x.size < opts.flat_min_samples:
        return []
    same = np.diff(x) == 0
    nominal = nominal_interval(t)
    min_len = max(opts.flat_min_samples, int(math.ceil(opts.flat_min_s / nominal - 1e-9)))
    candidates = [(a, b + 1) for a, b in runs(same) if b + 2 - a >= min_len]  # sample index ranges
    # Noisy: a fine resolution (step < a quarter of the noise) and second differences as
    # large as the first (white noise: sqrt(3) times). The repeat rate counts every repeat,
    # the candidate runs' too: a channel held between updates (10 Hz GNSS logged at 100 Hz)
    # repeats 90 % of the time, and then only a run of ~85 samples is unlikely.
    steps = np.abs(np.diff(x))
    positive = steps[steps > 0]
    quantum = float(positive.min()) if positive.size else 0.0
    moving = np.diff(x)[~same]
    noisy = (quantum > 0 and mad_sigma(moving) > 4 * quantum
             and mad_sigma(np.diff(moving)) > NOISE_D2_RATIO * mad_sigma(moving))
    p_repeat = float(same.mean())
    if noisy and 0 < p_repeat < 1:
        # n * p^(L-1) < false_alarm  ->  L > 1 + log(false_alarm / n) / log(p)
        chance_len = 1 + math.log(opts.flat_false_alarm / x.size) / math.log(p_repeat)
        min_len = max(min_len, int(math.ceil(chance_len)))
    hi, lo = float(np.max(x)), float(np.min(x))
    unit = unit_of(name)
    out = []
    for a, b in candidates:
        k = b - a + 1
        if k < min_len:
            continue
        jump = _edge_jump(steps, a, b)
        if not noisy and jump < FLAT_JUMP_STEPS:
            continue
        why = "in a noisy sensor channel" if noisy else f"then a jump of {jump:.3g} typical steps"
        v = float(x[a])
        if v == 0.0 and name in AT_REST_CHANNELS:
            continue  # a vehicle at rest reads exactly zero
        span = (float(t[a]), float(t[b]))
        if v in (hi, lo) and hi != lo:
            side = "maximum" if v == hi else "minimum"
            out.append(Finding(name, fk.CLIPPING, *span, v, unit, k, k / x.size,
                               f"{k} samples ({span[1] - span[0]:.3f} s) stuck at the channel's {side} "
                               f"{display(v, unit)}: clipped at the sensor's range"))
        else:
            out.append(Finding(name, fk.FLAT_LINE, *span, v, unit, k, k / x.size,
                               f"{k} samples ({span[1] - span[0]:.3f} s) identical at {display(v, unit)} "
                               f"{why}: the sensor stopped updating"))
    return out


def _edge_jump(steps: np.ndarray, a: int, b: int, around: int = 50) -> float:
    """Largest step into or out of the run ``a..b`` (samples) in units of the typical
    non-zero step near it (within ``around`` steps outside the run; the channel's own
    typical non-zero step if there is none nearby); 0 for a run without a boundary."""
    moving = steps[steps > 0]
    overall = float(np.median(moving)) if moving.size else 0.0
    jumps = []
    if a > 0:
        jumps.append((steps[a - 1], steps[max(0, a - 1 - around):a - 1]))
    if b < steps.size:
        jumps.append((steps[b], steps[b + 1:b + 1 + around]))
    out = 0.0
    for jump, near in jumps:
        near = near[near > 0]
        typical = float(np.median(near)) if near.size else overall
        if typical > 0:
            out = max(out, jump / typical)
    return out


def check_channel(name: str, t: np.ndarray, x: np.ndarray, run_span: tuple[float, float],
                  opts: CheckOptions) -> tuple[ChannelStats, list[Finding]]:
    """All per-channel checks of one channel."""
    stats, out = sampling(name, t, run_span, opts)
    out += non_finite(name, t, x)
    finite = np.isfinite(x)
    tf, xf = t[finite], x[finite]
    if xf.size >= 2:
        lim = opts.channel(name)
        spike_list = spikes(name, tf, xf, lim, opts)
        spike_list, limit_list = fold_into_spikes(spike_list, physical_limits(name, tf, xf, lim), tf, lim)
        out += spike_list + limit_list + flat_lines(name, tf, xf, lim, opts)
    return stats, out
