"""Data-quality checks: every fault of a real track log, built into a small real
run file, is found with the right channel, span, size and reason; a clean
recording with realistic noise gives no findings.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from replay.quality import (check_frame, check_report, findings_from_metadata, findings_to_metadata, flags_in_window,
                            options_for_config, quality_mask)
from replay.quality import findings as fk
from replay.quality.limits import CheckOptions
from replay.runfile import Measurement, RunMetadata, open_run, write_run
from test_quality_data import swd_frame, write
from trackreplay.cli import main
from trackreplay.units import DEG

REPO = Path(__file__).resolve().parents[1]
STEER, AY, YAW, SPEED = "steering_wheel_angle", "lateral_acceleration", "yaw_rate", "speed"


def check_run(tmp_path, frame, name="run.mcap", **kw):
    """Write ``frame`` as a run file, read it back, check it: (frame read back, findings)."""
    back = write(tmp_path / name, frame, **kw)
    return back, check_frame(back)


def sample_times(frame, name):
    return frame[name].dropna().index.to_numpy()


# --- no false positives -------------------------------------------------------

@pytest.mark.parametrize("seed,amplitude,rate", [(0, 80, 100), (1, 120, 100), (2, 40, 200), (3, 100, 50)])
def test_clean_sine_with_dwell_has_no_findings(tmp_path, seed, amplitude, rate):
    back = write(tmp_path / "clean.mcap", swd_frame(seed, rate_hz=rate, amplitude_deg=amplitude))
    report = check_report(back, Measurement(accel_frame="body"))
    assert report.findings == ()
    cross = {c.name: c for c in report.cross_checks}
    # The cross-checks ran on real evidence and found the channels consistent. A Sine with Dwell has
    # no steady part: the lateral-velocity term keeps a_y / (v r) near 0.8 for this vehicle.
    assert 0.75 < cross["lateral_vs_yaw"].value < 0.9 and cross["lateral_vs_yaw"].samples >= 10
    for wheel in ("road_wheel_angle_fl", "road_wheel_angle_fr"):
        assert abs(cross[f"steering_ratio:{wheel}"].value - 20.11) < 0.2
    assert abs(cross["roll_vs_rate"].value - 1.0) < 0.02
    assert all(c.note == "ok" for c in report.cross_checks)
    # The steer start is found where the maneuver's sine has reached 5 deg (+ the 2-sample median lag).
    reach = 2.0 + np.arcsin(5 / amplitude) / (2 * np.pi * 0.7)
    assert reach - 0.005 <= report.steer_start_s <= reach + 0.025


@pytest.mark.parametrize("name", ["sample_swd.csv", "sample_swd.vbo"])
def test_bundled_samples_are_clean(name):
    """The importers' samples come from another generator (datasets/samples/make_samples.py):
    3-decimal roll angle that reads exactly 0 before the steer, GNSS position ramps, a 20 Hz speed."""
    from replay.importers import read_recording
    rec = read_recording(REPO / "datasets" / "samples" / name)
    report = check_report(rec.frame, rec.measurement)
    assert report.findings == ()
    cross = {c.name: c for c in report.cross_checks}
    assert 0.6 < cross["lateral_vs_yaw"].value < 0.7  # their a_y has no g*sin(roll) but imports as body-fixed
    assert abs(cross["roll_vs_rate"].value - 1) < 0.01


def test_quantised_and_held_channels_are_not_flat_lines():
    """CAN-quantised channels (LSB up to 5x the noise) and a 10 Hz speed held to 100 Hz are clean."""
    lsb = {STEER: 0.1 * DEG, YAW: 0.5 * DEG, "roll_rate": 0.5 * DEG, "pitch_rate": 0.5 * DEG, AY: 0.05,
           "roll_angle": 0.1 * DEG, SPEED: 0.01 / 3.6}
    frame = swd_frame(4)
    for name, q in lsb.items():
        frame[name] = np.round(frame[name] / q) * q
    held = frame[SPEED].to_numpy()
    frame[SPEED] = held[(np.arange(held.size) // 10) * 10]
    assert check_frame(frame) == []


def test_channels_at_different_rates_are_reported_not_faults(tmp_path):
    back = write(tmp_path / "rates.mcap", swd_frame(5, speed_rate_hz=20.0))
    report = check_report(back)
    assert report.findings == ()
    stats = {c.name: c for c in report.channels}
    assert stats[SPEED].rate_hz == pytest.approx(20.0, abs=1e-6) and stats[SPEED].samples == 139
    assert stats[YAW].rate_hz == pytest.approx(100.0, rel=1e-3) and stats[YAW].samples == 693
    # +-50 us uniform time-stamp jitter: intervals deviate by 50 us * sqrt(2/3) = 41 us RMS.
    assert stats[YAW].jitter_s == pytest.approx(41e-6, rel=0.15)
    assert stats[SPEED].jitter_s < 1e-9


# --- per-channel faults ---------------------------------------------------------

@pytest.mark.parametrize("index", [150, 260])  # t = 1.5 s (straight) and 2.6 s (mid-steer, a steep flank)
def test_steering_spike_of_27900_deg(tmp_path, index):
    frame = swd_frame(1)
    col = frame[STEER].to_numpy(copy=True)
    col[index] += 27900 * DEG
    frame[STEER] = col
    back, found = check_run(tmp_path, frame)
    assert len(found) == 1
    f = found[0]
    t = sample_times(back, STEER)[index]
    assert (f.kind, f.channel, f.samples) == (fk.SPIKE, STEER, 1)
    assert f.t_start == f.t_end == t
    assert f.size / DEG == pytest.approx(27900, abs=10)
    assert f.share == pytest.approx(1 / 693)
    assert "single-sample outlier" in f.reason and "physically impossible" in f.reason
    assert "3000 deg/s" in f.reason


def test_small_spike_found_by_the_robust_statistic_alone():
    """A 2 deg one-sample glitch is far inside the physical limits; the MAD statistic finds it."""
    frame = swd_frame(2)
    col = frame[STEER].to_numpy(copy=True)
    col[100] += 2.0 * DEG  # straight running, noise 0.05 deg
    frame[STEER] = col
    found = check_frame(frame)
    assert [(f.kind, f.channel, f.t_start) for f in found] == [(fk.SPIKE, STEER, frame.index[100])]
    assert "physically impossible" not in found[0].reason


def test_spike_on_a_steep_smooth_flank_is_found():
    """A 2 m/s^2 one-sample glitch on the flank of a smooth, steep a_y (8 m/s^2 in 0.5 s, no noise):
    the glitch shifts its neighbours' running median by a sample step (up to 0.16 m/s^2), many
    sigmas of a noise-free channel but below its 0.2 m/s^2 floor; they are not part of it (they
    made the outlier three samples long, and it was dropped)."""
    t = np.arange(0.0, 3.0, 0.005)
    ay = 8.0 * np.clip((t - 1.0) / 0.5, 0.0, 1.0) ** 2
    frame = pd.DataFrame({AY: ay}, index=pd.Index(t, name="time"))
    i = int(np.searchsorted(t, 1.4))
    frame.iloc[i, 0] -= 2.0
    found = check_frame(frame)
    assert [(f.kind, f.channel, f.t_start) for f in found] == [(fk.SPIKE, AY, t[i])]
    assert found[0].size == pytest.approx(-2.0, abs=0.2)


def test_steering_sensor_losing_a_turn_is_an_impossible_rate():
    """A multi-turn sensor that jumps 360 deg between two samples: not a spike (it stays), but no hand turns that fast."""
    frame = swd_frame(1)
    t = frame.index.to_numpy()
    frame.loc[t >= 3.0, STEER] += 360 * DEG
    rate = [f for f in check_frame(frame) if f.kind == fk.RATE_LIMIT]
    assert [(f.channel, f.t_start, f.t_end, f.samples) for f in rate] == [(STEER, t[t < 3.0][-1], t[t >= 3.0][0], 2)]
    assert rate[0].size / DEG == pytest.approx(360 / 0.01, rel=0.05) and "3000 deg/s" in rate[0].reason


def test_lateral_acceleration_beyond_2_g(tmp_path):
    """m/s^2 values converted from g a second time: beyond 2 g, and 9.81 x speed*yaw_rate."""
    frame = swd_frame(1)
    frame[AY] = frame[AY] * 9.80665
    back, found = check_run(tmp_path, frame)
    ranges = [f for f in found if f.kind == fk.RANGE_LIMIT]
    assert {f.channel for f in found} == {AY} and len(ranges) == 2
    ay = back[AY].dropna()
    beyond = ay[ay.abs() > 2 * 9.80665]
    assert sum(f.samples for f in ranges) == len(beyond)
    assert (ranges[0].t_start, ranges[-1].t_end) == (beyond.index[0], beyond.index[-1])
    assert ranges[1].size == beyond.min() and "19.61 m/s^2" in ranges[1].reason
    unit = [f for f in found if f.kind == fk.UNIT_ERROR]
    assert len(unit) == 1 and "converted from g a second time" in unit[0].reason
    assert unit[0].size == pytest.approx(0.81 * 9.80665, rel=0.1)


def test_two_second_gap(tmp_path):
    frame = swd_frame(1)
    t = frame.index.to_numpy()
    frame = frame[(t < 4.5) | (t > 6.5)]
    back, found = check_run(tmp_path, frame)
    assert {f.kind for f in found} == {fk.GAP}
    assert sorted(f.channel for f in found) == sorted(frame.columns)
    times = sample_times(back, STEER)
    before, after = times[times < 4.5][-1], times[times > 6.5][0]
    for f in found:
        assert (f.t_start, f.t_end) == (before, after)
        assert f.size == pytest.approx(2.0, abs=0.02) and f.samples == 199
        assert f.reason.startswith("no samples for 2.0")


def test_gap_in_one_channel_only():
    frame = swd_frame(1)
    t = frame.index.to_numpy()
    frame.loc[(t > 1.0) & (t < 1.3), STEER] = np.nan
    found = check_frame(frame)
    assert [(f.kind, f.channel) for f in found] == [(fk.GAP, STEER)]
    assert found[0].size == pytest.approx(0.3, abs=0.02)


def test_clipping_at_the_sensor_range(tmp_path):
    frame = swd_frame(1)
    frame[AY] = frame[AY].clip(-3.0, 3.0)  # a +-3 m/s^2 accelerometer on a run that reaches +3.5 / -5.7
    back, found = check_run(tmp_path, frame)
    clip = [f for f in found if f.kind == fk.CLIPPING]
    assert [f.channel for f in found] == [AY, AY] and len(clip) == 2
    assert [f.size for f in clip] == [3.0, -3.0]
    assert "maximum" in clip[0].reason and "minimum" in clip[1].reason and "sensor's range" in clip[0].reason
    ay = back[AY].dropna()
    for f in clip:  # the span is exactly the run of identical values
        inside = ay[(ay.index >= f.t_start) & (ay.index <= f.t_end)]
        assert (inside == f.size).all() and len(inside) == f.samples
        before, after = ay[ay.index < f.t_start].iloc[-1], ay[ay.index > f.t_end].iloc[0]
        assert before != f.size and after != f.size
    assert clip[0].samples > 20 and clip[1].samples > 60


@pytest.mark.parametrize("lsb_deg_s", [None, 0.5])  # float noise, or a CAN LSB 5x the noise (exact 0 when quiet)
def test_stuck_sensor_mid_maneuver(lsb_deg_s):
    frame = swd_frame(3)
    if lsb_deg_s is not None:
        frame[YAW] = np.round(frame[YAW] / (lsb_deg_s * DEG)) * lsb_deg_s * DEG
    t = frame.index.to_numpy()
    frozen = (t >= 2.5) & (t <= 3.0)
    frame.loc[frozen, YAW] = frame[YAW].to_numpy()[np.flatnonzero(frozen)[0]]
    found = [f for f in check_frame(frame) if f.channel == YAW]
    assert [f.kind for f in found] == [fk.FLAT_LINE]
    # The span is the whole run of identical values (with an LSB it may start a sample early).
    values = frame[YAW].to_numpy()
    first, last = np.flatnonzero(frozen)[[0, -1]]
    while values[first - 1] == values[first]:
        first -= 1
    assert (found[0].t_start, found[0].t_end, found[0].samples) == (t[first], t[last], last - first + 1)
    assert first >= np.flatnonzero(frozen)[0] - 1
    assert "stopped updating" in found[0].reason
    if lsb_deg_s is not None:  # quantised: found by the jump where it resumes, 47 typical steps
        assert "then a jump of" in found[0].reason


def test_gyro_bias_before_the_run(tmp_path):
    frame = swd_frame(1)
    frame[YAW] = frame[YAW] + 0.8 * DEG
    back, found = check_run(tmp_path, frame)
    assert [(f.kind, f.channel) for f in found] == [(fk.BIAS, YAW)]
    f = found[0]
    assert f.size / DEG == pytest.approx(0.8, abs=0.03)  # noise 0.1 deg/s over 150 samples
    steer_start = check_report(back).steer_start_s
    assert f.t_start == 0.0 and f.t_end == pytest.approx(steer_start - 0.5)
    assert "0.3 deg/s" in f.reason and "sensor offset" in f.reason


def test_hand_driven_maneuver_not_returning_to_zero(tmp_path):
    back, found = check_run(tmp_path, swd_frame(1, end_offset_deg=4.0))
    assert [(f.kind, f.channel) for f in found] == [(fk.NO_RETURN, STEER)]
    f = found[0]
    assert f.size / DEG == pytest.approx(4.0, abs=0.05)
    assert f.t_start == pytest.approx(3.93, abs=0.05)  # the steer ends at 2 + 1/0.7 + 0.5 s
    assert f.t_end == sample_times(back, STEER)[-1]
    assert "never returns to zero" in f.reason


# --- cross-channel faults -------------------------------------------------------

def test_flipped_sign_on_lateral_acceleration(tmp_path):
    frame = swd_frame(1)
    frame[AY] = -frame[AY]
    back, found = check_run(tmp_path, frame)
    assert [(f.kind, f.channel) for f in found] == [(fk.SIGN_FLIP, AY)]
    f = found[0]
    assert -1.0 < f.size < -0.8 and YAW in f.related
    assert f.share == 1.0 and (f.t_start, f.t_end) == (back.index[0], back.index[-1])
    assert "flipped axis convention on lateral_acceleration" in f.reason


def test_flipped_sign_on_yaw_rate_blames_yaw_rate():
    frame = swd_frame(1)
    frame[YAW] = -frame[YAW]
    found = check_frame(frame)
    assert [(f.kind, f.channel) for f in found] == [(fk.SIGN_FLIP, YAW)]


def test_speed_in_kmh_labelled_m_s(tmp_path):
    frame = swd_frame(1)
    frame[SPEED] = frame[SPEED] * 3.6
    _, found = check_run(tmp_path, frame)
    assert [(f.kind, f.channel) for f in found] == [(fk.UNIT_ERROR, SPEED)]
    assert found[0].size == pytest.approx(0.81 / 3.6, rel=0.05)
    assert "km/h values labelled m/s" in found[0].reason


def test_flipped_roll_rate_and_road_wheel():
    frame = swd_frame(1)
    frame["roll_rate"] = -frame["roll_rate"]
    frame["road_wheel_angle_fl"] = -frame["road_wheel_angle_fl"]
    found = check_frame(frame)
    assert sorted((f.kind, f.channel) for f in found) == [(fk.SIGN_FLIP, "road_wheel_angle_fl"),
                                                           (fk.SIGN_FLIP, "roll_rate")]


def test_steering_ratio_from_the_config_attachment(tmp_path):
    """A vehicle with ratio 15 makes the 20.11 recording inconsistent; the config says so."""
    config = "[vehicle.steering]\nsteering_ratio = 15.0\n"
    write(tmp_path / "r.mcap", swd_frame(1), config_toml=config)
    with open_run(tmp_path / "r.mcap") as run:
        opts = options_for_config(run.config_toml)
        found = check_frame(run.to_pandas(), run.measurement, opts)
    assert opts.steering_ratio == 15.0
    assert sorted((f.kind, f.channel) for f in found) == [(fk.INCONSISTENT, "road_wheel_angle_fl"),
                                                           (fk.INCONSISTENT, "road_wheel_angle_fr")]
    # The vehicle file's own keys: the measured ratio when the vehicle says to use it.
    vehicle = (REPO / "datasets" / "vehicles" / "expedition-2003.toml").read_text()
    assert options_for_config(vehicle).steering_ratio == 20.11
    measured = vehicle.replace('use_ratio = "model"', 'use_ratio = "measured"')
    assert options_for_config(measured).steering_ratio == 19.71


# --- the API consumers use --------------------------------------------------------

def _spiked_and_gapped():
    frame = swd_frame(6)
    col = frame[STEER].to_numpy(copy=True)
    col[150] += 27900 * DEG
    frame[STEER] = col
    t = frame.index.to_numpy()
    frame.loc[(t > 5.0) & (t < 5.5), STEER] = np.nan
    return frame


def test_check_never_changes_the_frame():
    frame = _spiked_and_gapped()
    before = frame.copy()
    check_frame(frame)
    pd.testing.assert_frame_equal(frame, before)


def test_findings_travel_in_the_run_metadata(tmp_path):
    frame = _spiked_and_gapped()
    found = check_frame(frame)
    meta = RunMetadata(run_id="r", source="test-track", extra=findings_to_metadata(found))
    write_run(tmp_path / "r.mcap", frame, meta, Measurement())
    with open_run(tmp_path / "r.mcap") as run:
        assert findings_from_metadata(run.metadata.extra) == found
        assert json.loads(run.metadata.extra[fk.METADATA_KEY])[0]["channel"] == STEER
    assert findings_from_metadata({}) is None
    assert findings_to_metadata([]) == {fk.METADATA_KEY: "[]"}


def test_quality_mask_and_flags_in_window():
    frame = _spiked_and_gapped()
    found = check_frame(frame)
    assert [f.kind for f in found] == [fk.SPIKE, fk.GAP]
    mask = quality_mask(frame, found)
    steer = frame[STEER].dropna()
    flagged = mask[STEER][frame[STEER].notna()]
    # The spike's sample and the two samples that bound the gap; nothing else, no other channel.
    assert list(steer.index[flagged.to_numpy()]) == [frame.index[150], found[1].t_start, found[1].t_end]
    assert not mask.drop(columns=STEER).to_numpy().any()
    assert flags_in_window(found, STEER, 1.4, 1.6) == [found[0]]
    assert flags_in_window(found, STEER, 2.0, 4.9) == []
    assert flags_in_window(found, STEER, 5.2, 5.3) == [found[1]]  # inside the gap
    assert flags_in_window(found, YAW, 0.0, 10.0) == []
    assert flags_in_window(found, None, 0.0, 10.0) == found


def test_thresholds_are_parameters():
    frame = swd_frame(2)
    col = frame[STEER].to_numpy(copy=True)
    col[100] += 2.0 * DEG
    frame[STEER] = col
    assert check_frame(frame, options=CheckOptions(spike_threshold=1e6)) == []


# --- the CLI -------------------------------------------------------------------------

def test_check_cli_exit_codes_and_json(tmp_path, capsys):
    write(tmp_path / "clean.mcap", swd_frame(0))
    frame = swd_frame(1)
    frame[AY] = -frame[AY]
    write(tmp_path / "flipped.mcap", frame)
    assert main(["check", str(tmp_path / "clean.mcap")]) == 0
    out = tmp_path / "report.json"
    assert main(["check", str(tmp_path / "clean.mcap"), str(tmp_path / "flipped.mcap"), "--json", str(out)]) == 1
    text = capsys.readouterr().out
    assert "sign_flip" in text and "lateral_acceleration" in text
    report = json.loads(out.read_text())["inputs"]
    assert report[0]["findings"] == [] and report[1]["findings"][0]["channel"] == AY
    assert {c["name"]: c["rate_hz"] for c in report[0]["channels"]}[YAW] == pytest.approx(100, rel=1e-3)
    # Unreadable input: exit 2, one line naming the file, no JSON written.
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    out2 = tmp_path / "r2.json"
    assert main(["check", str(tmp_path / "junk.mcap"), "--json", str(out2)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "junk.mcap" in err[0] and "not an MCAP file" in err[0]
    assert not out2.exists()


def test_check_cli_reads_a_source_recording_in_memory(tmp_path, capsys):
    frame = swd_frame(1)
    frame[SPEED] = frame[SPEED] * 3.6  # km/h values written under an m/s header
    table = pd.DataFrame({"time[s]": frame.index, f"{STEER}[deg]": frame[STEER] / DEG,
                          f"{YAW}[deg/s]": frame[YAW] / DEG, f"{AY}[m/s^2]": frame[AY], f"{SPEED}[m/s]": frame[SPEED]})
    src = tmp_path / "track.csv"
    table.to_csv(src, index=False, float_format="%.9g")
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["check", str(src)]) == 1
    assert "speed looks like km/h values labelled m/s" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written
