"""One Sine with Dwell run, from its DataFrame to its S5.2 numbers.

:func:`measure_swd` is the whole S7.11 chain, the same for a test-track
recording and a simulation:

1. channels on a uniform grid (:mod:`.signals`);
2. lateral acceleration corrected to the CG (:mod:`.lateral`);
3. filters: steering 10 Hz, yaw rate and lateral acceleration 6 Hz (:mod:`.filters`);
4. steering rate, zeroing range, zeroing (:mod:`.zeroing`);
5. BOS, reversal, COS, the first yaw-rate peak after the reversal (:mod:`.events`);
6. yaw rates at COS + 1.000 s and + 1.750 s, ratios, lateral displacement at BOS + 1.07 s;
7. validity (:mod:`.validity`).

:func:`judge` adds what depends on the series (A, the final amplitude,
GVWR): whether responsiveness applies and the pass/fail of each criterion.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from trackreplay.units import DEG
from validation.fmvss126 import criteria, events, validity
from validation.fmvss126 import signals as S
from validation.fmvss126.filters import phaseless_butterworth, steering_rate
from validation.fmvss126.lateral import corrected_lateral_acceleration, correction_inputs, lateral_displacement
from validation.fmvss126.settings import DEFAULT, Settings
from validation.fmvss126.zeroing import ZeroingRange, zero, zeroing_range

SWD_REQUIRED = (S.STEERING, S.YAW_RATE, S.LATERAL_ACCELERATION, S.SPEED)
SWD_MANEUVERS = ("swd", "replay", "unknown")
DIRECTION_OF_SIGN = {1.0: "ccw", -1.0: "cw"}
SIGN_OF_DIRECTION = {"ccw": 1.0, "cw": -1.0}


@dataclass(frozen=True)
class Traces:
    """Processed signals (filtered, zeroed), for plots: time s, angle deg, yaw rate rad/s, a_y m/s^2."""

    t: np.ndarray
    steering_deg: np.ndarray
    steering_rate_deg_s: np.ndarray
    yaw_rate: np.ndarray
    lateral_acceleration: np.ndarray


@dataclass(frozen=True)
class SwdMeasurement:
    """The S7.11 numbers of one run. Times in s of the run's time axis; rates rad/s, ISO sign.

    ``displacement_m`` is toward the first turn (positive when the vehicle
    moves the way it was first steered). ``reasons`` non-empty means invalid.
    """

    run_id: str
    amplitude_deg: float | None = None
    direction: str | None = None
    zeroing: ZeroingRange | None = None
    bos_s: float | None = None
    reversal_s: float | None = None
    cos_s: float | None = None
    entry_speed_kmh: float | None = None
    peak_time_s: float | None = None
    peak_yaw_rate: float | None = None
    yaw_rate_1: float | None = None
    yaw_rate_2: float | None = None
    ratio_1: float | None = None
    ratio_2: float | None = None
    displacement_m: float | None = None
    spin_out: bool = False
    features: validity.SteeringFeatures | None = None
    reasons: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    traces: Traces | None = field(default=None, repr=False, compare=False)

    @property
    def valid(self) -> bool:
        return not self.reasons


@dataclass(frozen=True)
class SwdResult:
    """A measured run judged against S5.2 for a given A, final amplitude and GVWR."""

    measurement: SwdMeasurement
    responsiveness_applies: bool | None
    pass_stability: bool | None
    pass_responsiveness: bool | None
    notes: tuple[str, ...]

    @property
    def valid(self) -> bool:
        return self.measurement.valid

    @property
    def failed(self) -> bool:
        return self.valid and (self.pass_stability is False or self.pass_responsiveness is False)


def _commanded(metadata, key: str, default: float) -> float:
    value = (metadata.parameters or {}).get(key) if metadata is not None else None
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else default


def usable(sig: S.RunSignals, settings: Settings) -> str | None:
    """Why the resampled run cannot be filtered (too slow, too short), or ``None``."""
    if sig.sample_rate_hz < settings.min_sample_rate_hz:
        return f"sample rate {sig.sample_rate_hz:.1f} Hz below {settings.min_sample_rate_hz:g} Hz"
    # sosfiltfilt pads 3 (2 sections + 1) samples at each end; a zeroing range needs 1 s anyway.
    padlen = 3 * (2 * ((settings.filter_order + 1) // 2) + 1)
    if sig.t.size * sig.dt < settings.zeroing_range_s or sig.t.size <= padlen:
        return f"record too short ({sig.t.size} samples, {sig.t.size * sig.dt:.3f} s)"
    return None


def measure_swd(frame: pd.DataFrame, metadata, measurement, settings: Settings = DEFAULT) -> SwdMeasurement:
    """Process one Sine with Dwell run.

    Parameters
    ----------
    frame : DataFrame
        The run (index time s, catalog channel names, SI, ISO signs).
    metadata : replay.runfile.RunMetadata
        Commanded amplitude, direction, maneuver, parameters.
    measurement : replay.runfile.Measurement
        How the lateral acceleration was measured.
    settings : Settings

    Returns
    -------
    SwdMeasurement
        Invalid runs carry their reasons and whatever could be measured.
    """
    run_id = metadata.run_id
    out = {"run_id": run_id, "amplitude_deg": metadata.amplitude_deg, "direction": metadata.direction}
    reasons: list[str] = []
    notes: list[str] = []

    def done(**kw):
        return SwdMeasurement(**{**out, **kw}, reasons=tuple(reasons), notes=tuple(notes))

    if metadata.maneuver not in SWD_MANEUVERS:
        reasons.append(f"run maneuver is {metadata.maneuver!r}, not a Sine with Dwell")
    sig = S.resample(frame, SWD_REQUIRED, S.CORRECTION_CHANNELS, settings.max_gap_s)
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
    yaw = phaseless_butterworth(sig[S.YAW_RATE], fs, settings.response_cutoff_hz, order)
    ay = phaseless_butterworth(a_cg, fs, settings.response_cutoff_hz, order)
    rate = steering_rate(t, angle, settings.steering_rate_window_s)

    zr, why = zeroing_range(t, rate, settings.zeroing_rate_deg_s, settings.zeroing_hold_s, settings.zeroing_range_s)
    if zr is None:
        reasons.append(why)
        return done()
    angle, yaw, ay = zero(t, angle, zr), zero(t, yaw, zr), zero(t, ay, zr)
    traces = Traces(t, angle, rate, yaw, ay)
    out.update(zeroing=zr, traces=traces)

    sign = events.first_turn_sign(t, angle, settings.bos_angle_deg, zr.end)
    if sign is None:
        reasons.append(f"the zeroed steering angle never reaches {settings.bos_angle_deg:g} deg after the zeroing range")
        return done()
    direction = DIRECTION_OF_SIGN[sign]
    if metadata.direction is None:
        notes.append(f"direction not in the run metadata: {direction} from the steering")
    elif metadata.direction != direction:
        reasons.append(f"first turn is {direction} in the data, {metadata.direction} in the run metadata")
    out["direction"] = direction

    bos = events.bos(t, angle, sign, settings.bos_angle_deg, zr.end)
    reversal = events.reversal(t, angle, sign, bos)
    cos = events.cos(t, angle, sign, settings.bos_angle_deg, reversal) if reversal is not None else None
    out.update(bos_s=bos, reversal_s=reversal, cos_s=cos)
    if reversal is None or cos is None:
        reasons.append("the steering never reverses and returns to zero: no COS (not a Sine with Dwell?)")
        return done()

    reasons.extend(quality_reasons(frame, metadata, measurement, zr.start, cos + settings.yaw_check_2_s,
                                   CRITERIA_CHANNELS + correction_inputs(sig, measurement)))

    amplitude = metadata.amplitude_deg
    if amplitude is None:
        amplitude = round(events.extreme_between(t, sign * angle, bos, reversal), 1)
        notes.append(f"commanded amplitude not in the run metadata: {amplitude:.1f} deg from the first peak")
        out["amplitude_deg"] = amplitude
    if amplitude <= settings.bos_angle_deg:
        reasons.append(f"commanded amplitude {amplitude:g} deg is not above the {settings.bos_angle_deg:g} deg BOS level")
        return done()
    frequency = _commanded(metadata, "frequency_hz", settings.swd_frequency_hz)
    dwell = _commanded(metadata, "dwell_s", settings.swd_dwell_s)
    features = validity.steering_features(t, angle, sign, bos, reversal, cos, amplitude, frequency, dwell,
                                          settings.bos_angle_deg)
    reasons.extend(validity.steering_reasons(features, amplitude, frequency, dwell, settings))
    speed = events.value_at(t, sig[S.SPEED], bos)
    speed_kmh = None if speed is None else speed * 3.6
    why = validity.entry_speed_reason(speed_kmh, settings)
    if why:
        reasons.append(why)
    out.update(features=features, entry_speed_kmh=speed_kmh)

    # psi_dot_peak: the first local peak of the yaw rate the reversal produces, i.e. of -sign * yaw after it.
    spin_out = False
    peak = events.first_local_peak(t, -sign * yaw, reversal)
    if peak is None:
        after = t > reversal
        k = int(np.argmax(-sign * yaw[after]))
        if -sign * yaw[after][k] <= 0.0:
            reasons.append("the yaw rate never turns the second lobe's way after the steering reversal: no peak")
            return done()
        # Still growing when the record ends: the vehicle spins out.
        peak = (float(t[after][k]), float(-sign * yaw[after][k]))
        spin_out = True
        notes.append("yaw rate still growing at the end of the record (spin-out): peak taken at its maximum")
    peak_time, peak_value = peak
    peak_yaw = -sign * peak_value
    r1 = events.value_at(t, yaw, cos + settings.yaw_check_1_s)
    r2 = events.value_at(t, yaw, cos + settings.yaw_check_2_s)
    if r1 is None or r2 is None:
        reasons.append(f"record ends at t={t[-1]:.3f} s, before COS + {settings.yaw_check_2_s:.3f} s")
    disp = lateral_displacement(t, ay, bos, settings.displacement_time_s)
    if disp is None:
        reasons.append(f"record ends before BOS + {settings.displacement_time_s:.2f} s")
    return done(peak_time_s=peak_time, peak_yaw_rate=peak_yaw, yaw_rate_1=r1, yaw_rate_2=r2,
                ratio_1=None if r1 is None else criteria.yaw_rate_ratio(r1, peak_yaw),
                ratio_2=None if r2 is None else criteria.yaw_rate_ratio(r2, peak_yaw),
                displacement_m=None if disp is None else sign * disp, spin_out=spin_out)


#: Channels whose samples the S5.2 criteria read, from the zeroing range to COS + 1.75 s.
CRITERIA_CHANNELS = (S.STEERING, S.YAW_RATE, S.LATERAL_ACCELERATION, S.SPEED)


#: Quality findings that make a run invalid: of a logged run, and of a simulation's responses.
LOGGED_FAULTS = ("gap", "spike", "rate_limit", "non_finite")
SIMULATION_FAULTS = ("gap", "rate_limit", "non_finite")


def quality_reasons(frame, metadata, measurement, t0: float, t1: float,
                    channels: tuple[str, ...] = CRITERIA_CHANNELS) -> list[str]:
    """A gap or spike inside the window the criteria read, on a channel they read (``channels``:
    the criteria channels and the lateral-acceleration correction's inputs), makes the run invalid
    (issue 10).

    Findings stored at import are used when present; otherwise the checks run
    on the frame here. The data are never changed. A simulation's responses went
    through no logger: a spike there is the model's own fast transient (an ESC
    pressure step through the anti-dive geometry reads as one on a noise-free
    channel), so only their gaps, impossible rates and non-finite samples count.
    Its steering is the replayed input, the recording's own trace (a spike let
    through with ``--accept-quality`` is still the logger's): checked in full.
    """
    from replay.quality import check_frame, findings_from_metadata, flags_in_window

    findings = findings_from_metadata(metadata.extra)
    if findings is None:
        findings = check_frame(frame.sort_index(), measurement)
    simulated = metadata.source == "simulation"
    out = []
    for channel in dict.fromkeys(channels):
        kinds = SIMULATION_FAULTS if simulated and channel != S.STEERING else LOGGED_FAULTS
        for f in flags_in_window(findings, channel, t0, t1, kinds=kinds):
            out.append(f"data quality: {f.kind} on {channel} at {f.t_start:.3f}-{f.t_end:.3f} s, inside the "
                       f"window the criteria read ({t0:.3f}-{t1:.3f} s): {f.reason}")
    return out


def judge(m: SwdMeasurement, a_deg: float | None, final_deg: float | None, gvwr_kg: float | None,
          settings: Settings = DEFAULT) -> SwdResult:
    """Apply S5.2 to a measured run.

    Invalid runs get ``None`` verdicts. Lateral stability applies to every
    valid run; a spin-out fails it. Responsiveness applies from 5A up to the
    final amplitude; ``None`` when A or GVWR is unknown.
    """
    notes = list(m.notes)
    if not m.valid:
        applies = (criteria.responsiveness_applies(m.amplitude_deg, a_deg, final_deg, settings)
                   if m.amplitude_deg is not None else None)
        return SwdResult(m, applies, None, None, tuple(notes))
    stable = criteria.lateral_stability(m.ratio_1, m.ratio_2, settings) and not m.spin_out
    applies = criteria.responsiveness_applies(m.amplitude_deg, a_deg, final_deg, settings)
    responsive = None
    if applies is None:
        notes.append("A unknown (no SIS runs): responsiveness not evaluated")
    elif applies:
        if gvwr_kg is None:
            notes.append("GVWR unknown: responsiveness not evaluated")
        else:
            responsive = criteria.responsiveness(m.displacement_m, gvwr_kg, settings)
    return SwdResult(m, applies, stable, responsive, tuple(notes))
