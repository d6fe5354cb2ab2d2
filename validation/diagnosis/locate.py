"""Locate the mismatch: noise floors, and the structured residual by channel, window, band and regime.

The residual is ``recording - simulation`` on the comparison base of each run. A channel's
*noise floor* is the standard deviation of its recording over the straight running before the
steer (linear trend removed): what the sensor gives when nothing happens. A residual is
*structured* where its RMS stands well above that floor.

Findings are numbers: the recording-over-simulation gain and phase at the maneuver frequency
(with their spread across runs), the RMS residual per maneuver window in noise-floor units, the
transfer ratio and coherence per frequency band, and the residual per lateral-acceleration level,
speed and braking state. The runs whose recordings go past the limit (:func:`limit_findings`) are a
finding of their own: the replay past the tires' limit is where the model is least certain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from trackreplay import catalog
from validation.compare.metrics import gain_phase, nrmse
from validation.diagnosis.dataset import EVAL_RATE_HZ, LATERAL_ACCELERATION, SPEED, Observation

# Floors below which a noise estimate is not trusted (quantisation and numerics), per unit.
MIN_FLOOR = {"rad/s": 2e-4, "rad": 1e-4, "m/s^2": 4e-3, "m/s": 2e-3, "Pa": 2e3}
STRUCTURED_SIGMAS = 2.0        # a residual RMS this many noise floors above zero is structured
BANDS_HZ = ((0.0, 1.2), (1.2, 3.0), (3.0, 8.0))
AY_LEVELS = ((0.0, 3.0), (3.0, 6.0), (6.0, math.inf))   # m/s^2
SWD_FREQUENCY_HZ = 0.7
BRAKING_PA = 1e5
# Past the limit: |sideslip| above 20 deg held 0.1 s (the proof's stable ESC runs reach 0.25 rad; the
# studies count a spin only from 45 deg, validation.studies.settings, but a fit is uncertain well before)
LIMIT_SIDESLIP_RAD = 0.35
LIMIT_HOLD_S = 0.1
LIMIT_MIN_SPEED_MPS = 5.0
SIDESLIP = catalog.get("sideslip_angle").name
RESIDUAL, LIMIT = "residual", "limit"   # Finding.kind


@dataclass
class Finding:
    """One localised piece of the mismatch (the JSON ``findings[]`` entry)."""

    channel: str
    window: str
    band_hz: list
    regime: str
    description: str
    size_sigmas: float = 0.0
    numbers: dict = field(default_factory=dict)
    kind: str = RESIDUAL        # or LIMIT: the runs past the limit (:func:`limit_findings`), not a residual

    def to_json(self) -> dict:
        return {"channel": self.channel, "window": self.window, "band_hz": self.band_hz, "regime": self.regime,
                "description": self.description, "kind": self.kind, "size_sigmas": round(self.size_sigmas, 2),
                "numbers": self.numbers}


def noise_floors(observations: list[Observation]) -> dict[str, float]:
    """Per-channel noise floor, SI: median over runs of the detrended quiet-window std."""
    per = {}
    for ob in observations:
        for name, (t, x) in ob.native.items():
            m = (t >= ob.quiet[0]) & (t <= ob.quiet[1])
            if m.sum() < 10:
                continue
            tt, xx = t[m], x[m]
            coef = np.polyfit(tt - tt[0], xx, 1)
            per.setdefault(name, []).append(float(np.std(xx - np.polyval(coef, tt - tt[0]))))
    out = {}
    for name, values in per.items():
        unit = catalog.get(name).unit
        out[name] = max(float(np.median(values)), MIN_FLOOR.get(unit, 1e-6))
    return out


def windows(ob: Observation) -> dict[str, tuple[float, float]]:
    """Named maneuver windows (recording time, s) for a run."""
    s = ob.steer_start
    end = float(ob.t[-1])
    if ob.info.maneuver == "swd":
        half = 0.5 / SWD_FREQUENCY_HZ
        cos = s + 1.0 / SWD_FREQUENCY_HZ + 0.5
        return {"first half-cycle": (s, s + half), "dwell": (s + half, cos), "after COS": (cos, end)}
    return {"steer": (s, end)}


def _phase_gain(ob: Observation, name: str, sim: np.ndarray):
    if ob.info.maneuver != "swd" or name not in ob.values:
        return None
    m = (ob.t >= ob.steer_start) & (ob.t <= ob.steer_start + 1.0 / SWD_FREQUENCY_HZ + 0.5)
    rec, s = ob.values[name][m], sim[m]
    if m.sum() < 20 or not np.all(np.isfinite(s)):
        return None
    g, ph = gain_phase(ob.t[m] - ob.steer_start, rec, s, SWD_FREQUENCY_HZ)
    if not math.isfinite(g) or g <= 0:
        return None
    return 1.0 / g, -ph   # recording over simulation


def band_transfer(rec: np.ndarray, sim: np.ndarray, band: tuple[float, float]) -> tuple[float, float]:
    """|recording/simulation| transfer ratio and the coherence of the residual with the simulation in ``band``."""
    n = rec.size
    nper = min(128, n)
    if n < 32:
        return math.nan, math.nan
    f, pxy = signal.csd(sim, rec, fs=EVAL_RATE_HZ, nperseg=nper)
    _, pxx = signal.welch(sim, fs=EVAL_RATE_HZ, nperseg=nper)
    with np.errstate(invalid="ignore", divide="ignore"):  # a flat residual has no coherence (NaN)
        _, coh = signal.coherence(sim, rec - sim, fs=EVAL_RATE_HZ, nperseg=nper)
    coh = np.nan_to_num(coh)
    m = (f >= band[0]) & (f < band[1]) & (f > 0)
    if not m.any() or np.sum(pxx[m]) <= 0:
        return math.nan, math.nan
    ratio = abs(np.sum(pxy[m])) / float(np.sum(pxx[m]))
    return float(ratio), float(np.mean(coh[m]))


def locate(observations: list[Observation], sims: list[dict], floors: dict[str, float]) -> list[Finding]:
    """Findings of the residual ``recording - sims`` (one dict per observation), largest first."""
    findings = []
    channels = sorted({c for ob in observations for c in ob.values if c in floors})
    for name in channels:
        sigma = floors[name]
        res, gains, phases, band_ratios = [], [], [], {b: [] for b in BANDS_HZ}
        win_res, regime_res = {}, {}
        nr = []
        for ob, sim in zip(observations, sims):
            if name not in ob.values:
                continue
            s = sim[name]
            ok = np.isfinite(s)
            if ok.sum() <= 2:
                continue   # the replay diverged at once: nothing to compare (the fit counts it as a misfit)
            r = ob.values[name][ok] - s[ok]
            res.append(r)
            nr.append(nrmse(ob.values[name][ok], s[ok]))
            pg = _phase_gain(ob, name, s)
            if pg:
                gains.append(pg[0])
                phases.append(pg[1])
            for b in BANDS_HZ:
                band_ratios[b].append(band_transfer(ob.values[name][ok], s[ok], b))
            for wname, (a, z) in windows(ob).items():
                m = (ob.t[ok] >= a) & (ob.t[ok] < z)
                win_res.setdefault(wname, []).append(r[m])
            if LATERAL_ACCELERATION in ob.values:
                ay = np.abs(ob.values[LATERAL_ACCELERATION][ok])
                for lo, hi in AY_LEVELS:
                    m = (ay >= lo) & (ay < hi)
                    regime_res.setdefault(f"|a_y| {lo:g}-{hi:g} m/s^2", []).append(r[m])
            v = ob.info.entry_speed_kmh
            if v is not None:
                regime_res.setdefault(f"{v:g} km/h", []).append(r)
        if not res:
            continue
        allr = np.concatenate(res)
        size = float(np.sqrt(np.mean(allr ** 2)) / sigma)
        if size < STRUCTURED_SIGMAS:
            continue
        unit = catalog.get(name).unit
        nums = {"rms_residual": float(np.sqrt(np.mean(allr ** 2))), "unit": unit, "noise_floor": sigma,
                "nrmse": float(np.nanmean(nr))}
        desc = f"{name}: residual RMS {nums['rms_residual']:.3g} {unit} = {size:.1f}x the noise floor"
        if gains:
            g = np.asarray(gains)
            gm, gs = float(np.mean(g)), float(np.std(g) / math.sqrt(len(g))) if len(g) > 1 else 0.0
            pm = float(np.mean(phases))
            nums.update(gain=gm, gain_se=gs, phase_deg=pm)
            desc += (f"; recording/simulation gain {100 * (gm - 1):+.1f} % (±{100 * gs:.1f} %) across "
                     f"{len(g)} Sine with Dwell runs, phase {pm:+.1f} deg")
        # windows
        wsz = {w: float(np.sqrt(np.mean(np.concatenate(v) ** 2)) / sigma) for w, v in win_res.items()
               if sum(x.size for x in v) > 5}
        worst_w = max(wsz, key=wsz.get) if wsz else "all"
        nums["window_sigmas"] = {w: round(v, 2) for w, v in wsz.items()}
        # bands
        bsz = {}
        for b, vals in band_ratios.items():
            arr = np.asarray([v for v in vals if math.isfinite(v[0])])
            if arr.size:
                bsz[b] = (float(np.median(arr[:, 0])), float(np.median(arr[:, 1])))
        worst_b = max(bsz, key=lambda b: abs(bsz[b][0] - 1.0) * (1 + bsz[b][1])) if bsz else (0.0, 8.0)
        nums["bands"] = {f"{b[0]:g}-{b[1]:g} Hz": {"transfer_ratio": round(v[0], 3), "coherence": round(v[1], 3)}
                         for b, v in bsz.items()}
        # regimes
        rsz = {k: float(np.sqrt(np.mean(np.concatenate(v) ** 2)) / sigma) for k, v in regime_res.items()
               if sum(x.size for x in v) > 10}
        worst_r = max(rsz, key=rsz.get) if rsz else "all"
        nums["regime_sigmas"] = {k: round(v, 2) for k, v in rsz.items()}
        if worst_b in bsz:
            desc += (f"; transfer ratio {bsz[worst_b][0]:.2f} at {worst_b[0]:g}-{worst_b[1]:g} Hz "
                     f"(coherence {bsz[worst_b][1]:.2f})")
        desc += f"; largest in the {worst_w} window ({wsz.get(worst_w, size):.1f}x) and at {worst_r}"
        findings.append(Finding(name, worst_w, [worst_b[0], worst_b[1]], worst_r, desc, size, nums))
    findings.sort(key=lambda f: -f.size_sigmas)
    return findings


def limit_findings(observations: list[Observation]) -> list[Finding]:
    """One finding naming the runs whose recording goes past the limit (empty if none does).

    Past the limit: the recorded sideslip stays above :data:`LIMIT_SIDESLIP_RAD` for at least
    :data:`LIMIT_HOLD_S` after the steer starts, at more than :data:`LIMIT_MIN_SPEED_MPS` (a
    single spike, or atan(vy/vx) at walking pace, is not a slide). Such a run is fitted like any
    other, but its replay leans on the tires past saturation, where a small misfit of grip becomes
    a large one of heading, and it weighs heavily in the fit. Runs without a recorded sideslip are
    not counted (many track logs have no optical or INS sideslip).
    """
    measured = [ob for ob in observations if SIDESLIP in ob.values]
    past = [p for p in (_past_limit(ob) for ob in measured) if p is not None]
    if not past:
        return []
    runs = "; ".join(f"{p['run']} ({p['split']}) {abs(p['peak_rad']):.2f} rad {p['t_after_steer_s']:.1f} s after "
                     f"the steer start, in the {p['window']} window" for p in past)
    desc = (f"{len(past)} of {len(measured)} runs with a recorded sideslip go past the limit (|sideslip| above "
            f"{LIMIT_SIDESLIP_RAD:g} rad for {LIMIT_HOLD_S:g} s or more): {runs}; their replays lean on the tires "
            "past saturation, where the model is least certain and a small misfit of grip becomes a large one "
            "of heading")
    worst = max(past, key=lambda p: abs(p["peak_rad"]))
    return [Finding(SIDESLIP, worst["window"], [BANDS_HZ[0][0], BANDS_HZ[-1][1]],
                    f"|sideslip| > {LIMIT_SIDESLIP_RAD:g} rad (past the limit)", desc, 0.0,
                    {"threshold_rad": LIMIT_SIDESLIP_RAD, "hold_s": LIMIT_HOLD_S, "runs": past}, kind=LIMIT)]


def _past_limit(ob: Observation) -> dict | None:
    """The run's largest sustained sideslip past the limit after the steer start, or None."""
    beta = ob.values[SIDESLIP]
    speed = ob.values.get(SPEED)
    hold = max(int(round(LIMIT_HOLD_S * EVAL_RATE_HZ)), 1)
    above = np.isfinite(beta) & (np.abs(np.nan_to_num(beta)) > LIMIT_SIDESLIP_RAD) & (ob.t >= ob.steer_start)
    if speed is not None:
        above &= np.nan_to_num(speed) > LIMIT_MIN_SPEED_MPS
    # samples that end a stretch of ``hold`` samples all above the limit
    sustained = np.convolve(above.astype(int), np.ones(hold, int), mode="full")[:above.size] >= hold
    if not sustained.any():
        return None
    inside = np.convolve(sustained.astype(int), np.ones(hold, int), mode="full")[hold - 1:hold - 1 + above.size] > 0
    i = int(np.argmax(np.where(inside, np.abs(np.nan_to_num(beta)), -1.0)))
    t = float(ob.t[i])
    starts = [(a, w) for w, (a, _z) in windows(ob).items() if a <= t]
    return {"run": ob.info.label, "path": ob.info.path, "split": ob.info.split, "peak_rad": round(float(beta[i]), 4),
            "t_after_steer_s": round(t - ob.steer_start, 3), "window": max(starts)[1] if starts else "all"}
