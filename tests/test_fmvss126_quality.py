"""FMVSS 126 respects data quality: a gap or spike in a window the criteria read makes a run invalid."""

import numpy as np
import pandas as pd

from replay.runfile import Measurement
from validation.fmvss126 import judge, measure_swd
from validation.fmvss126 import synthetic as syn


def _logged(metadata):
    """The synthetic run as a logged one: its spikes are the logger's (a simulation's are the model's)."""
    return metadata.replace(source="test-track")


def _measure(frame, metadata):
    return judge(measure_swd(frame, metadata, Measurement.ideal()), None, None, 3200.0)


def test_clean_run_is_valid():
    frame, metadata, _ = syn.swd_run(120.0, "ccw")
    result = _measure(frame, metadata)
    assert result.measurement.valid, result.measurement.reasons


def test_steering_spike_inside_the_criteria_window_makes_the_run_invalid():
    frame, metadata, _ = syn.swd_run(120.0, "ccw")
    frame = frame.copy()
    i = int(np.searchsorted(frame.index.values, 3.0))  # between BOS and COS
    frame.iloc[i, frame.columns.get_loc("steering_wheel_angle")] += np.radians(27900.0)
    m = measure_swd(frame, metadata, Measurement.ideal())   # a simulation's steering: the replayed trace
    assert not m.valid
    assert any(r.startswith("data quality") and "steering_wheel_angle" in r for r in m.reasons), m.reasons
    assert judge(m, None, None, 3200.0).pass_stability is None  # invalid: never passed or failed


def test_yaw_rate_gap_inside_the_criteria_window_makes_the_run_invalid():
    frame, metadata, _ = syn.swd_run(120.0, "ccw")
    t = frame.index.values
    keep = ~((t > 4.2) & (t < 4.6))  # 0.4 s hole after COS, before COS + 1.75 s
    frame = frame.copy()
    frame.loc[~keep, "yaw_rate"] = np.nan
    m = measure_swd(frame, metadata, Measurement.ideal())
    assert not m.valid
    assert any("yaw_rate" in r for r in m.reasons), m.reasons


def _with_roll(frame):
    """The run as a body-fixed accelerometer reads it, with the roll angle that corrects it."""
    frame = frame.copy()
    phi = 0.01 * frame["lateral_acceleration"].to_numpy()   # about 0.57 deg per m/s^2
    frame["lateral_acceleration"] += 9.80665 * np.sin(phi)
    frame["roll_angle"] = phi
    return frame


def test_a_gap_in_the_roll_angle_that_corrects_a_y_makes_the_run_invalid():
    frame, metadata, _ = syn.swd_run(150.0, "ccw")
    frame = _with_roll(frame)
    body = Measurement(sensor_position_m=(0.0, 0.0, 0.0), accel_frame="body")
    clean = measure_swd(frame, metadata, body)
    assert clean.valid, clean.reasons
    t = frame.index.values
    frame.loc[(t > 2.3) & (t < 3.3), "roll_angle"] = np.nan   # 1 s inside BOS .. BOS + 1.07 s
    m = measure_swd(frame, metadata, body)
    # Bridged, the hole moved the displacement by 0.18 m (3.56 -> 3.74 m) and the run stayed valid.
    assert not m.valid
    assert any(r.startswith("data quality: gap on roll_angle") for r in m.reasons), m.reasons


def test_a_roll_angle_the_correction_does_not_read_is_not_checked():
    frame, metadata, _ = syn.swd_run(150.0, "ccw")
    frame = frame.copy()
    frame["roll_angle"] = 0.0
    t = frame.index.values
    frame.loc[(t > 2.3) & (t < 3.3), "roll_angle"] = np.nan
    # the recording states a corrected lateral acceleration: the roll angle is not used
    m = measure_swd(frame, metadata, Measurement.ideal())
    assert m.valid, m.reasons


def test_a_steering_spike_in_the_sis_regression_window_makes_the_run_invalid():
    from validation.fmvss126 import measure_sis
    frame, metadata, _ = syn.sis_run("ccw")
    clean = measure_sis(frame, metadata, Measurement.ideal())
    assert clean.valid, clean.reasons
    frame = frame.copy()
    # the middle of the 0.1-0.5 g regression window: A came from whatever the spike did to the fit
    angle = np.abs(frame["steering_wheel_angle"].to_numpy())
    i = int(np.argmax(angle >= np.radians(20.0)))   # about 0.22 g (A is 26.8 deg at 0.3 g)
    frame.iloc[i, frame.columns.get_loc("steering_wheel_angle")] += np.radians(300.0)
    assert metadata.source == "simulation"   # the replayed steering is the recording's trace: checked
    m = measure_sis(frame, metadata, Measurement.ideal())
    assert not m.valid
    assert any(r.startswith("data quality: spike on steering_wheel_angle") for r in m.reasons), m.reasons


def test_a_slower_roll_angle_that_ends_within_its_own_interval_still_corrects_a_y():
    from validation.fmvss126 import measure_sis
    frame, metadata, _ = syn.sis_run("ccw")
    frame = _with_roll(frame)
    body = Measurement(sensor_position_m=(0.0, 0.0, 0.0), accel_frame="body")
    at_200_hz = measure_sis(frame, metadata, body)
    # the roll angle at 100 Hz, its clock 2.5 ms early: its last sample is 7.5 ms before a_y's (a grid step is 5 ms)
    t = frame.index.to_numpy()
    roll = frame["roll_angle"].to_numpy()
    slow = pd.Series(np.interp(t[::2] - 0.0025, t, roll), index=t[::2] - 0.0025)
    slow = slow[slow.index >= 0.0]
    mixed = frame.drop(columns="roll_angle").join(slow.rename("roll_angle"), how="outer")
    mixed.index.name = frame.index.name
    m = measure_sis(mixed, metadata, body)
    # It was left out (and the roll correction with it): on the shipped dataset A moved 34.9 -> 30.0 deg.
    assert not any("roll_angle" in n for n in m.notes), m.notes
    assert abs(m.a_deg - at_200_hz.a_deg) <= 0.1, (m.a_deg, at_200_hz.a_deg)


def test_a_sharp_transient_is_a_logger_fault_in_a_recording_and_the_model_s_own_in_a_simulation():
    # An ESC brake step or release reaches the body's rates within a sample through the anti-dive
    # geometry; on a noise-free simulated channel the spike statistic reads it as an outlier.
    frame, metadata, _ = syn.swd_run(120.0, "ccw")
    frame = frame.copy()
    i = int(np.searchsorted(frame.index.values, 3.5))   # between BOS and COS + 1.75 s
    frame.iloc[i, frame.columns.get_loc("yaw_rate")] -= np.radians(5.0)   # above the 1 deg/s floor
    logged = measure_swd(frame, _logged(metadata), Measurement.ideal())
    assert not logged.valid
    assert any(r.startswith("data quality: spike on yaw_rate") for r in logged.reasons), logged.reasons
    simulated = measure_swd(frame, metadata, Measurement.ideal())
    assert metadata.source == "simulation" and simulated.valid, simulated.reasons
    # a gap in a simulation (a replay that stopped) still makes it invalid
    frame.loc[(frame.index > 4.2) & (frame.index < 4.6), "lateral_acceleration"] = np.nan
    assert not measure_swd(frame, metadata, Measurement.ideal()).valid
