"""S7.6 Slowly Increasing Steer: the steering amplitude A that gives 0.3 g.

Per run: the hand-wheel angle (10 Hz filter) and the corrected lateral
acceleration (S7.11.3, 6 Hz filter) are zeroed over the 1.0 s before the
ramp starts (the regulation gives no zeroing rule for SIS: ours reuses the
S7.11.4 one with a 5 deg/s threshold held 200 ms, well above sensor noise and
below the 13.5 deg/s ramp). On the ramp (steer start to the largest angle),
the samples whose lateral acceleration toward the turn lies in the
regression window (a parameter, default 0.1 g to 0.5 g, centred on 0.3 g so
that mild tire non-linearity biases the 0.3 g point least; a strongly
saturating vehicle, a_y = 0.8 g tanh(angle / 60 deg), reads 0.7 deg high with
it and 0.16 deg with 0.2 g to 0.4 g, at twice the noise) are fitted by
least squares with a_y = c0 + c1 * angle: the angle, commanded by a robot, is
the precise regressor and a_y the noisy response. The run's A is the angle
where the fit gives 0.3 g, rounded to 0.1 deg; the final A is the mean of
the six absolute values, rounded to 0.1 deg (halves round up).
"""

from __future__ import annotations

from dataclasses import dataclass
from decimal import ROUND_HALF_UP, Decimal

import numpy as np
import pandas as pd

from trackreplay.units import DEG, STANDARD_GRAVITY
from validation.fmvss126 import signals as S
from validation.fmvss126.filters import phaseless_butterworth, steering_rate
from validation.fmvss126.lateral import corrected_lateral_acceleration, correction_inputs
from validation.fmvss126.settings import DEFAULT, Settings
from validation.fmvss126.swd import DIRECTION_OF_SIGN, quality_reasons, usable
from validation.fmvss126.zeroing import zero, zeroing_range

SIS_REQUIRED = (S.STEERING, S.LATERAL_ACCELERATION, S.SPEED)
SIS_OPTIONAL = (S.YAW_RATE,) + S.CORRECTION_CHANNELS
#: What A is computed from, from the zeroing range to the end of the regression window: a gap or spike
#: in them there (or in the lateral-acceleration correction's inputs) makes the run invalid.
SIS_CRITERIA_CHANNELS = SIS_REQUIRED
SIS_MANEUVERS = ("sis", "unknown")


def round_to_tenth(x: float) -> float:
    """Round to 0.1 with halves away from zero (``round`` would round 30.25 to 30.2)."""
    return float(Decimal(repr(float(x))).quantize(Decimal("0.1"), rounding=ROUND_HALF_UP))


@dataclass(frozen=True)
class SisResult:
    """A of one SIS run (deg, signed: + counterclockwise), or the reasons it is invalid."""

    run_id: str
    direction: str | None = None
    a_deg: float | None = None
    a_unrounded_deg: float | None = None
    slope_g_per_deg: float | None = None
    window_samples: int = 0
    reasons: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def valid(self) -> bool:
        return not self.reasons


def measure_sis(frame: pd.DataFrame, metadata, measurement, settings: Settings = DEFAULT) -> SisResult:
    """A of one Slowly Increasing Steer run (see the module docstring).

    Parameters
    ----------
    frame : DataFrame
        The run (index time s, catalog channels, SI, ISO signs).
    metadata : replay.runfile.RunMetadata
    measurement : replay.runfile.Measurement
    settings : Settings
        ``sis_window_low_g``, ``sis_window_high_g``: the regression window.
    """
    reasons: list[str] = []
    notes: list[str] = []
    base = {"run_id": metadata.run_id, "direction": metadata.direction}

    def done(**kw):
        return SisResult(**{**base, **kw}, reasons=tuple(reasons), notes=tuple(notes))

    if metadata.maneuver not in SIS_MANEUVERS:
        reasons.append(f"run maneuver is {metadata.maneuver!r}, not a Slowly Increasing Steer")
    sig = S.resample(frame, SIS_REQUIRED, SIS_OPTIONAL, settings.max_gap_s)
    if sig.problems:
        reasons.extend(sig.problems)
        return done()
    why = usable(sig, settings)
    if why:
        reasons.append(why)
        return done()
    t, fs, order = sig.t, sig.sample_rate_hz, settings.filter_order
    a_cg, correction_notes = corrected_lateral_acceleration(sig, measurement, settings.response_cutoff_hz, order)
    notes.extend(correction_notes)
    angle = phaseless_butterworth(sig[S.STEERING] / DEG, fs, settings.steering_cutoff_hz, order)
    ay = phaseless_butterworth(a_cg, fs, settings.response_cutoff_hz, order)
    rate = steering_rate(t, angle, settings.steering_rate_window_s)
    zr, why = zeroing_range(t, rate, settings.sis_start_rate_deg_s, settings.zeroing_hold_s, settings.zeroing_range_s)
    if zr is None:
        reasons.append(why.replace("not a Sine with Dwell", "not a Slowly Increasing Steer"))
        return done()
    angle, ay = zero(t, angle, zr), zero(t, ay, zr)

    ramp = t >= zr.end
    k_end = int(np.argmax(np.abs(angle) * ramp))
    sign = 1.0 if angle[k_end] > 0 else -1.0
    direction = DIRECTION_OF_SIGN[sign]
    if metadata.direction is not None and metadata.direction != direction:
        reasons.append(f"steering is {direction} in the data, {metadata.direction} in the run metadata")
    base["direction"] = direction
    ramp &= t <= t[k_end]
    ay_g = sign * ay / STANDARD_GRAVITY
    if not np.any(ay_g[ramp] >= settings.sis_target_g):
        reasons.append(f"lateral acceleration reaches only {np.max(ay_g[ramp]):.3f} g, "
                       f"below the {settings.sis_target_g:g} g target")
        return done()
    if np.max(ay_g[ramp]) < settings.sis_window_high_g:
        notes.append(f"lateral acceleration peaks at {np.max(ay_g[ramp]):.3f} g, inside the regression window "
                     f"(up to {settings.sis_window_high_g:g} g)")
    window = ramp & (ay_g >= settings.sis_window_low_g) & (ay_g <= settings.sis_window_high_g)
    n = int(np.count_nonzero(window))
    if n < settings.sis_min_samples:
        reasons.append(f"{n} samples in the regression window, fewer than {settings.sis_min_samples}")
        return done()
    reasons.extend(quality_reasons(frame, metadata, measurement, zr.start, float(t[window][-1]),
                                   SIS_CRITERIA_CHANNELS + correction_inputs(sig, measurement)))
    x, y = sign * angle[window], ay_g[window]
    slope, intercept = np.polyfit(x, y, 1)
    if slope <= 0.0:
        reasons.append("lateral acceleration does not grow with the steering angle in the regression window")
        return done()
    a_run = (settings.sis_target_g - intercept) / slope

    ramp_rate = float(np.polyfit(t[window], x, 1)[0])
    if abs(ramp_rate - settings.sis_rate_deg_s) > settings.sis_rate_rel_tol * settings.sis_rate_deg_s:
        reasons.append(f"steering ramp {ramp_rate:.2f} deg/s, commanded {settings.sis_rate_deg_s:g} deg/s "
                       f"(tolerance {settings.sis_rate_rel_tol:.0%})")
    speed_kmh = sig[S.SPEED][window] * 3.6
    lo = settings.entry_speed_kmh - settings.entry_speed_tol_kmh
    hi = settings.entry_speed_kmh + settings.entry_speed_tol_kmh
    if speed_kmh.min() < lo - 1e-9 or speed_kmh.max() > hi + 1e-9:
        reasons.append(f"speed {speed_kmh.min():.2f}..{speed_kmh.max():.2f} km/h in the regression window, "
                       f"outside {lo:g}..{hi:g} km/h")
    return done(a_deg=sign * round_to_tenth(a_run), a_unrounded_deg=sign * float(a_run),
                slope_g_per_deg=float(slope), window_samples=n)


@dataclass(frozen=True)
class AmplitudeA:
    """A from the SIS runs, deg, and what keeps it from being the regulation's A."""

    a_deg: float | None
    runs: tuple[SisResult, ...]
    notes: tuple[str, ...]

    @property
    def complete(self) -> bool:
        return self.a_deg is not None and not self.notes


def amplitude_a(results: list[SisResult], settings: Settings = DEFAULT) -> AmplitudeA:
    """S7.6: A = mean of the valid runs' |A|, rounded to 0.1 deg.

    The regulation asks for three valid runs in each direction; fewer (or
    invalid ones) are named in the notes and make the series incomplete.
    """
    valid = [r for r in results if r.valid]
    notes = [f"SIS run {r.run_id} invalid: {'; '.join(r.reasons)}" for r in results if not r.valid]
    for direction in ("ccw", "cw"):
        n = sum(1 for r in valid if r.direction == direction)
        if n != settings.sis_runs_per_direction:
            notes.append(f"{n} valid {direction} SIS runs, S7.6 needs {settings.sis_runs_per_direction}")
    if not valid:
        return AmplitudeA(None, tuple(results), tuple(notes))
    # The run values are tenths: average them in decimal so a mean of exactly x.x5 rounds up.
    mean = sum(Decimal(repr(float(abs(r.a_deg)))) for r in valid) / len(valid)
    a_deg = float(mean.quantize(Decimal("0.1"), rounding=ROUND_HALF_UP))
    return AmplitudeA(a_deg, tuple(results), tuple(notes))

