"""Comparison numbers on synthetic Sine-with-Dwell runs written as real MCAP files.

Each perturbation has a known answer: zero residual against itself, a 50 ms
shift found by the alignment, a roll gain of 1.2 with its closed-form NRMSE
and corridor fraction, a brake pulse moved by 100 ms, and mixed 100/200 Hz.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from replay.runfile.reader import file_sha256
from test_compare_synth import (AY_GAIN, BRAKE_PULSES, OMEGA, PERIOD, ROLL_GAIN, SWD, YAW_GAIN,
                                Perturbation, analytic_bos, steering, threshold_onset, write_synthetic)
from trackreplay.cli import main
from trackreplay.units import DEG
from validation.compare import CompareParams, Corridors, Tolerance, compare_files, metrics, pulses
from validation.compare.alignment import xcorr_offset
from validation.compare.pairing import pair_folders
from validation.compare.result import dumps

AMP = SWD.amplitude_deg * DEG


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("compare")
    rec = write_synthetic(d / "rec.mcap")
    out = {"dir": d, "rec": rec}
    sims = {
        "self": Perturbation(),
        "shift": Perturbation(time_shift_s=0.050),
        "roll": Perturbation(gains={"roll_angle": 1.2}),
        "brake": Perturbation(brake_shift_s={"fl": 0.100}),
    }
    for name, p in sims.items():
        out[name] = write_synthetic(d / f"sim_{name}.mcap", source="simulation", run_id=f"sim-{name}",
                                    perturbation=p, replays=rec)
    out["sim200"] = out["self"]
    out["rec100"] = write_synthetic(d / "rec100.mcap", rate_hz=100.0, run_id="rec-100")
    return out


def steering_energy(a: float, b: float) -> float:
    """Closed form of the integral of the SwD hand-wheel angle squared from a to b (run time), rad^2 s."""
    t0, dwell = SWD.pre_steer_s, SWD.dwell_s

    def sine_part(u0, u1):  # integral of sin^2(w u) du
        f = lambda u: u / 2.0 - math.sin(2.0 * OMEGA * u) / (4.0 * OMEGA)  # noqa: E731
        return f(u1) - f(u0)

    def clip(lo, hi):
        return max(a, lo), min(b, hi)

    total = 0.0
    lo, hi = clip(t0, t0 + 0.75 * PERIOD)
    if hi > lo:
        total += sine_part(lo - t0, hi - t0)
    lo, hi = clip(t0 + 0.75 * PERIOD, t0 + 0.75 * PERIOD + dwell)
    if hi > lo:
        total += hi - lo
    lo, hi = clip(t0 + 0.75 * PERIOD + dwell, t0 + PERIOD + dwell)
    if hi > lo:
        total += sine_part(lo - t0 - dwell, hi - t0 - dwell)
    return AMP ** 2 * total


# --- self, shift, gain, pulse, rates ------------------------------------------------------------


def test_a_run_against_itself_has_zero_residual_and_matches_every_pulse(runs):
    c = compare_files(runs["rec"], runs["self"])
    r = c.result
    assert r.alignment.method == "bos" and r.alignment.offset_s == 0.0
    assert len(r.channels) == 9
    for m in r.channels:
        assert m.rmse == 0.0 and m.max_abs_error == 0.0, m.channel
        assert m.corridor_fraction == 1.0
        if m.channel != "speed":
            assert m.gain == pytest.approx(1.0, abs=1e-12) and m.phase_deg == pytest.approx(0.0, abs=1e-9)
            assert m.correlation == pytest.approx(1.0, abs=1e-12)
        for p in m.peaks:
            assert p.time_error_s == 0.0 and p.value_error == 0.0
    for name in c.resampled:
        assert np.all(c.residual(name) == 0.0)
    assert {w.wheel: len(w.matches) for w in r.pulses} == {"fl": 1, "fr": 0, "rl": 1, "rr": 0}
    for w in r.pulses:
        assert w.missed == () and w.extra == ()
        for m in w.matches:
            assert (m.onset_delay_s, m.end_delay_s, m.duration_error_s, m.peak_error_pa) == (0.0, 0.0, 0.0, 0.0)
            assert m.integral_error_pa_s == 0.0
    # Yaw rate: two prominent peaks (first lobe, dwell), at the analytic value 0.40 rad/s.
    yaw = r.channel("yaw_rate")
    assert [p.polarity for p in yaw.peaks] == [1, -1]
    assert yaw.peaks[0].rec_value == pytest.approx(YAW_GAIN * AMP, rel=1e-4)


def test_default_window_is_bos_to_cos_plus_2_s(runs):
    r = compare_files(runs["rec"], runs["self"]).result
    al = r.alignment
    assert r.window_s[0] == 0.0
    assert r.window_s[1] == pytest.approx(al.rec_cos_s - al.rec_origin_s + 2.0, abs=1e-12)
    # The FMVSS BOS (10 Hz phaseless filter) sits within 3 ms of the unfiltered 5 deg crossing,
    # COS within 20 ms of the commanded end of steer.
    assert al.rec_origin_s == pytest.approx(analytic_bos(), abs=3e-3)
    assert al.rec_cos_s == pytest.approx(SWD.steer_end_s, abs=2e-2)
    assert r.rate_hz == 200.0


@pytest.mark.parametrize("align", ["bos", "xcorr"])
def test_a_50_ms_shift_is_found_and_removed(runs, align):
    c = compare_files(runs["rec"], runs["shift"], CompareParams(alignment=align))
    assert c.result.alignment.method == align
    assert c.result.alignment.offset_s == pytest.approx(0.050, abs=1e-3)
    assert c.result.alignment.offset_s == pytest.approx(0.050, abs=1e-5)  # much better than asked
    yaw = c.result.channel("yaw_rate")
    assert yaw.nrmse < 1e-4 and yaw.phase_deg == pytest.approx(0.0, abs=0.01)
    for m in c.result.pulses:
        for pm in m.matches:
            assert pm.onset_delay_s == pytest.approx(0.0, abs=1e-5)


def test_simple_bos_finds_the_same_shift(runs):
    r = compare_files(runs["rec"], runs["shift"], CompareParams(bos_method="simple")).result
    assert r.alignment.offset_s == pytest.approx(0.050, abs=1e-9)
    assert r.alignment.rec_origin_s == pytest.approx(analytic_bos(), abs=1e-4)


def test_cross_correlation_is_sub_sample_for_any_shift():
    t_rec, t_sim = np.arange(0.0, 7.0, 0.01), np.arange(0.0, 7.0, 0.005)
    for shift in (0.0373, -0.0219, 0.3141):
        found = xcorr_offset(t_rec, steering(t_rec), t_sim, steering(t_sim - shift), 1000.0, 2.0)
        assert found == pytest.approx(shift, abs=1e-4)


def test_a_non_swd_recording_is_aligned_by_cross_correlation(tmp_path):
    rec = write_synthetic(tmp_path / "rec.mcap", maneuver="unknown")
    sim = write_synthetic(tmp_path / "sim.mcap", source="simulation", run_id="s", maneuver="unknown",
                          perturbation=Perturbation(time_shift_s=0.050))
    r = compare_files(rec, sim).result
    assert r.alignment.method == "xcorr"
    assert r.alignment.offset_s == pytest.approx(0.050, abs=1e-3)
    assert r.fmvss126 is None
    # Whole common span: the recording's span less the 50 ms the simulation starts late.
    assert r.window_s[1] - r.window_s[0] == pytest.approx(SWD.duration_s - 0.050, abs=0.006)
    # Dominant frequency of the steering from its spectrum: near the SwD's 0.7 Hz.
    assert 0.4 < r.channels[0].frequency_hz < 0.8


def test_roll_gain_of_1_2_gives_gain_1_2_and_the_closed_form_nrmse(runs):
    window = (0.0, 3.5)
    corridor = Tolerance(absolute=0.3 * DEG, relative=0.05)
    params = CompareParams(window=window, corridors=Corridors(roll_angle=corridor))
    r = compare_files(runs["rec"], runs["roll"], params).result
    roll = r.channel("roll_angle")
    assert roll.gain == pytest.approx(1.2, abs=1e-9)
    assert roll.phase_deg == pytest.approx(0.0, abs=1e-7)
    assert roll.correlation == pytest.approx(1.0, abs=1e-12)
    # sim - rec = 0.2 roll: RMSE = 0.2 rms(roll) over the window, range = 2 * ROLL_GAIN * A.
    bos = r.alignment.rec_origin_s
    rms = ROLL_GAIN * math.sqrt(steering_energy(bos + window[0], bos + window[1]) / (window[1] - window[0]))
    assert roll.rmse == pytest.approx(0.2 * rms, rel=1e-3)
    assert roll.nrmse == pytest.approx(0.2 * rms / (2.0 * ROLL_GAIN * AMP), rel=1e-3)
    # Corridor: 0.2|phi| <= 0.3 deg + 0.05|phi|  <=>  |phi| <= 2 deg  <=>  |steering| <= 0.4 A.
    # With s = asin(0.4)/w, the steering is inside for s - tau_b on the way up from BOS, 2 s around
    # the sign change, s before it returns to zero, and all the time from the end of steer on.
    s = math.asin(0.4) / OMEGA
    tau_b = bos - SWD.pre_steer_s
    inside = (s - tau_b) + 2 * s + s + (window[1] - (PERIOD + SWD.dwell_s - tau_b))
    assert roll.corridor_fraction == pytest.approx(inside / (window[1] - window[0]), abs=0.005)
    # Peaks: same times, values 20 % larger.
    assert [p.time_error_s for p in roll.peaks] == pytest.approx([0.0, 0.0], abs=1e-9)
    assert [p.value_error / p.rec_value for p in roll.peaks] == pytest.approx([0.2, 0.2], rel=1e-9)
    # The other channels are untouched.
    assert r.channel("yaw_rate").rmse == 0.0


def test_a_brake_pulse_moved_by_100_ms_shows_a_100_ms_onset_delay(runs):
    r = compare_files(runs["rec"], runs["brake"]).result
    fl = r.wheel("fl")
    assert len(fl.matches) == 1 and fl.missed == () and fl.extra == ()
    m = fl.matches[0]
    assert m.onset_delay_s == pytest.approx(0.100, abs=1e-9)
    assert m.end_delay_s == pytest.approx(0.100, abs=1e-9)
    assert m.duration_error_s == pytest.approx(0.0, abs=1e-9)
    assert m.peak_error_pa == pytest.approx(0.0, abs=1e-3)
    # The onset is where the sin^2 pulse crosses 0.1 MPa, on the shared timeline.
    onset, duration, peak = BRAKE_PULSES["fl"][0]
    expected = threshold_onset(onset, duration, peak, 0.1e6) - r.alignment.rec_origin_s
    assert fl.rec[0].onset_s == pytest.approx(expected, abs=2e-4)
    assert r.wheel("rl").matches[0].onset_delay_s == 0.0


def test_recording_at_100_hz_against_simulation_at_200_hz(runs):
    r = compare_files(runs["rec100"], runs["sim200"]).result
    assert r.rate_hz == 200.0
    assert r.alignment.offset_s == pytest.approx(0.0, abs=1e-4)
    # The analytic roll and pitch rates jump where the SwD angle has kinks (steer start, COS);
    # between 10 ms samples linear interpolation cannot follow a jump, so they get a wider bound.
    jumps = {"roll_rate", "pitch_rate"}
    for m in r.channels:
        jump = m.channel in jumps
        assert m.nrmse < (1e-2 if jump else 2e-3), m.channel
        assert m.correlation > (0.999 if jump else 0.99999)
        if m.channel != "speed":
            assert m.gain == pytest.approx(1.0, abs=5e-3 if jump else 1e-3), m.channel
            assert abs(m.phase_deg) < (0.5 if jump else 0.05)  # 0.05 deg at 0.7 Hz is 0.2 ms
        for p in m.peaks:
            assert abs(p.time_error_s) < 5e-3
    for w in r.pulses:
        assert w.missed == () and w.extra == ()
        for m in w.matches:
            assert abs(m.onset_delay_s) < 5e-4
            assert abs(m.integral_error_pa_s) < 1e-3 * w.rec[m.rec_index].integral_pa_s


def test_missed_and_extra_pulses(tmp_path, runs):
    sim = write_synthetic(tmp_path / "sim.mcap", source="simulation", run_id="s",
                          perturbation=Perturbation(gains={"brake_pressure_fl": 0.0}))  # FL never braked
    r = compare_files(runs["rec"], sim).result
    fl = r.wheel("fl")
    assert fl.matches == () and fl.missed == (0,) and fl.extra == ()
    far = write_synthetic(tmp_path / "far.mcap", source="simulation", run_id="f",
                          perturbation=Perturbation(brake_shift_s={"rl": -0.8}))  # farther than 0.5 s
    rl = compare_files(runs["rec"], far).result.wheel("rl")
    assert rl.matches == () and rl.missed == (0,) and rl.extra == (0,)


# --- building blocks -----------------------------------------------------------------------------


def test_gain_and_phase_of_a_pure_sinusoid():
    tau = np.arange(0.0, 10.0, 0.005)
    f = 0.7
    rec = np.sin(2 * np.pi * f * tau)
    sim = 0.8 * np.sin(2 * np.pi * f * (tau - 0.1)) + 0.3  # 100 ms late, an offset the fit absorbs
    gain, phase = metrics.gain_phase(tau, rec, sim, f)
    assert gain == pytest.approx(0.8, rel=1e-9)
    assert phase == pytest.approx(-360.0 * f * 0.1, abs=1e-6)  # negative: the simulation lags


def test_pulse_hysteresis_and_integral():
    t = np.arange(0.0, 2.0, 0.0005)
    onset, duration, peak = 0.5, 0.6, 4e6
    p = np.where((t >= onset) & (t <= onset + duration), peak * np.sin(np.pi * (t - onset) / duration) ** 2, 0.0)
    chatter = p + np.where((t > 1.5) & (t < 1.6), 0.08e6 + 0.03e6 * np.sin(2 * np.pi * 80 * t), 0.0)
    found = pulses.detect_pulses(t, chatter, 0.1e6, 0.05e6)
    assert len(found) == 2  # the pulse, and one chattering pulse (crosses 0.1 MPa, stays above 0.05 MPa)
    q = found[0]
    t1 = threshold_onset(onset, duration, peak, 0.1e6)
    t2 = onset + duration - duration / math.pi * math.asin(math.sqrt(0.05e6 / peak))
    assert q.onset_s == pytest.approx(t1, abs=1e-6) and q.end_s == pytest.approx(t2, abs=1e-6)
    assert q.peak_pa == pytest.approx(peak, rel=1e-6)
    w = math.pi / duration
    integral = peak * ((t2 - t1) / 2 - (math.sin(2 * w * (t2 - onset)) - math.sin(2 * w * (t1 - onset))) / (4 * w))
    assert q.integral_pa_s == pytest.approx(integral, rel=1e-6)
    assert found[1].onset_s > 1.5 and found[1].end_s < 1.61


# --- JSON, pairing, CLI --------------------------------------------------------------------------


def test_json_has_one_object_per_channel_and_wheel_and_the_offset(runs, tmp_path):
    out = tmp_path / "cmp.json"
    assert main(["compare", str(runs["rec"]), str(runs["brake"]), "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["alignment"]["offset_s"] == 0.0 and doc["alignment"]["method"] == "bos"
    assert set(doc["channels"]) == {"yaw_rate", "lateral_acceleration", "roll_angle", "roll_rate", "pitch_angle",
                                    "pitch_rate", "speed", "sideslip_angle", "steering_wheel_angle"}
    assert doc["channels"]["lateral_acceleration"]["rec_max"] == pytest.approx(AY_GAIN * AMP, rel=1e-3)
    assert set(doc["brake_pulses"]) == {"fl", "fr", "rl", "rr"}
    assert doc["brake_pulses"]["fl"]["matches"][0]["onset_delay_s"] == pytest.approx(0.1, abs=1e-9)
    assert doc["fmvss126"]["rec"]["pass_lateral_stability"] is True
    assert doc["recording"]["sha256"] == file_sha256(runs["rec"])
    assert json.loads(dumps({"x": float("nan")})) == {"x": None}
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]   # no staging file left


def test_folders_are_paired_by_the_metadata_link(runs, tmp_path):
    recs, sims = tmp_path / "recs", tmp_path / "sims"
    recs.mkdir()
    sims.mkdir()
    rec_a = write_synthetic(recs / "a.mcap", run_id="rec-a")
    write_synthetic(recs / "b.mcap", run_id="rec-b")  # no simulation replays it
    write_synthetic(sims / "sa.mcap", source="simulation", run_id="sim-a", replays=rec_a,
                    perturbation=Perturbation(brake_shift_s={"fl": 0.1}))
    write_synthetic(sims / "orphan.mcap", source="simulation", run_id="sim-x")  # no link
    stale = write_synthetic(tmp_path / "old.mcap", run_id="rec-a", perturbation=Perturbation(gains={"speed": 1.01}))
    write_synthetic(sims / "stale.mcap", source="simulation", run_id="sim-stale", replays=stale)  # wrong sha256
    pairing = pair_folders(recs, sims)
    assert [(p.rec_path.name, p.sim_path.name) for p in pairing.pairs] == [("a.mcap", "sa.mcap")]
    assert {u.path.name: u.reason for u in pairing.unpaired_recordings} == {"b.mcap": "no simulation replays it"}
    reasons = {u.path.name: u.reason for u in pairing.unpaired_simulations}
    assert reasons["orphan.mcap"] == "metadata has no replays_run_id"
    assert "sha256" in reasons["stale.mcap"]
    out = tmp_path / "all.json"
    assert main(["compare", str(recs), str(sims), "--json", str(out), "--rrd", str(tmp_path / "rrd")]) == 0
    doc = json.loads(out.read_text())
    assert len(doc["comparisons"]) == 1 and len(doc["pairing"]["unpaired_simulations"]) == 2
    delay = doc["comparisons"][0]["brake_pulses"]["fl"]["matches"][0]["onset_delay_s"]
    assert delay == pytest.approx(0.1, abs=1e-9)
    assert [p.name for p in (tmp_path / "rrd").iterdir()] == ["rec-a__sim-a.rrd"]


def test_cli_errors_are_one_line_and_leave_no_output(runs, tmp_path, capsys):
    out = tmp_path / "x.json"
    assert main(["compare", str(runs["rec"]), str(tmp_path), "--json", str(out)]) == 2
    assert main(["compare", str(runs["rec"]), str(runs["self"]), "--set", "peak_prominance=0.3",
                 "--json", str(out)]) == 2
    assert main(["compare", str(runs["rec"]), str(runs["self"]), "--set", "brake_off_pa=2e5",
                 "--json", str(out)]) == 2
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap")
    assert main(["compare", str(runs["rec"]), str(bad), "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("trackreplay compare: error:") for line in err)
    assert "peak_prominence" in err[1]
    assert not out.exists()


def test_cli_set_and_window_reach_the_comparison(runs, tmp_path):
    out = tmp_path / "w.json"
    assert main(["compare", str(runs["rec"]), str(runs["roll"]), "--window", "0.2", "1.5",
                 "--set", "corridors.roll_angle.relative=0.25", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["window_s"] == [0.2, 1.5]
    assert doc["channels"]["roll_angle"]["corridor_fraction"] == 1.0  # 0.2|phi| inside 0.25|phi|
    assert doc["parameters"]["corridors"]["roll_angle"]["relative"] == 0.25


def test_two_simulations_of_one_recording_get_their_own_rrd_files():
    from types import SimpleNamespace as NS

    from trackreplay.commands.compare import pair_file_names

    def comparison(rec, sim):
        return NS(result=NS(recording=NS(run_id=rec), simulation=NS(run_id=sim)))

    # the default run id of a replay names the recording and the modes, not the vehicle file
    comparisons = [comparison("r1", "replay-r1-esc-off-passive")] * 2 + [comparison("r2", "replay-r2-esc-off-passive")]
    pairs = [NS(sim_path=Path("sims/r1-stiff.mcap")), NS(sim_path=Path("sims/r1-soft.mcap")),
             NS(sim_path=Path("sims/r2.mcap"))]
    assert pair_file_names(pairs, comparisons) == ["r1__replay-r1-esc-off-passive__r1-stiff.rrd",
                                                   "r1__replay-r1-esc-off-passive__r1-soft.rrd",
                                                   "r2__replay-r2-esc-off-passive.rrd"]


def test_cli_outputs_land_all_or_none(runs, tmp_path, capsys):
    # The report's place cannot be written (its parent is a file): the JSON asked for before it is
    # not left behind, and nothing half-written is either.
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    out = tmp_path / "cmp.json"
    assert main(["compare", str(runs["rec"]), str(runs["self"]), "--json", str(out),
                 "--report", str(blocker / "r.html")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "file.txt/r.html" in err[0] and "cannot write" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]
    assert main(["compare", str(runs["rec"]), str(runs["self"]), "--json", str(out)]) == 0
    assert json.loads(out.read_text())["channels"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cmp.json", "file.txt"]
