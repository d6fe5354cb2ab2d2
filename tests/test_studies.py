"""The seed's ESC and CES studies end to end on the real plant (numbers, not "it ran").

ESC: without ESC the nominal Expedition recovers at 80-140 deg and loses
control at 160 deg (the seed's validation result); with the seed's ESC it
recovers at every amplitude up to 300 deg, and the first brake pulse is on
the front wheel that is OUTER in the first turn. Why front-outer: in the
first lobe the rear builds its slip angle after the front, so the yaw rate
runs ahead of a_y / V (YR_d = r - a_y / V has the turn's sign: "oversteer"
in the seed's logic), and oversteer brakes the front outer wheel; the
decision falls in the first lobe (0-0.71 s after steer start), so with the
0.35 s delay the pulse starts 0.35-1.07 s after BOS. A counterclockwise
(left) first turn makes the right wheels outer: front-right; clockwise:
front-left.

Kept short for CI: a few amplitudes, module-scoped fixtures, 2 workers.
"""

import csv

import numpy as np
import pytest

from replay.runfile import open_run
from trackreplay.cli import main
from trackreplay.units import DEG
from validation.compare.pulses import detect_pulses
from validation.fmvss126 import measure_swd
from validation.studies import DEFAULT as SETTINGS
from validation.studies.ces_study import CES, PASSIVE, describe_change, run_ces_study, verdict
from validation.studies.esc_study import OFF, THESIS, run_esc_study
from validation.studies.measures import RunMeasures, wheel_position
from validation.studies.plan import parse_amplitudes

ESC_AMPLITUDES = (80.0, 100.0, 120.0, 140.0, 160.0, 240.0, 300.0)
MIRROR = {"fl": "fr", "fr": "fl", "rl": "rr", "rr": "rl"}


@pytest.fixture(scope="module")
def esc(tmp_path_factory):
    out = tmp_path_factory.mktemp("study-esc")
    return run_esc_study(out, amplitudes=ESC_AMPLITUDES, workers=2, progress=None)


@pytest.fixture(scope="module")
def ces(tmp_path_factory):
    out = tmp_path_factory.mktemp("study-ces")
    return run_ces_study(out, amplitudes=(160.0, 300.0), directions=("ccw",), workers=2, progress=None)


def _get(result, configuration, direction, amplitude) -> RunMeasures:
    (m,) = [m for m in result.measures if m.configuration == configuration and m.direction == direction
            and m.amplitude_deg == amplitude]
    return m


def _ratios(result, configuration):
    return {(m.direction, m.amplitude_deg): (round(m.yaw_rate_ratio_1_00, 3), round(m.yaw_rate_ratio_1_75, 3))
            for m in result.measures if m.configuration == configuration}


# --- ESC study --------------------------------------------------------------------------------------


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_without_esc_recovers_up_to_140_and_loses_control_at_160(esc, direction):
    ratios = _ratios(esc, OFF)
    for amp in (80.0, 100.0, 120.0, 140.0):
        m = _get(esc, OFF, direction, amp)
        assert m.valid, m.reasons
        assert m.lost_control is False, (amp, ratios)
        assert abs(m.yaw_rate_ratio_1_75) <= 0.20 and not m.spin
    m = _get(esc, OFF, direction, 160.0)
    assert m.lost_control is True, ratios
    assert m.yaw_rate_ratio_1_75 > 0.20 or m.spin


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_with_the_seeds_esc_recovers_at_every_amplitude_up_to_300(esc, direction):
    ratios = _ratios(esc, THESIS)
    for amp in ESC_AMPLITUDES:
        m = _get(esc, THESIS, direction, amp)
        assert m.valid, m.reasons
        assert m.lost_control is False, (amp, ratios)
        assert m.pass_stability is True, (amp, ratios)  # FMVSS 126 S5.2.1 and S5.2.2 as well
        assert m.peak_sideslip_deg < 15.0
        assert m.time_to_zero_yaw_rate_s is not None and m.time_to_zero_yaw_rate_s < 1.75


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_first_pulse_is_front_outer_in_the_first_turn(esc, direction):
    outer_front = "fr" if direction == "ccw" else "fl"
    for amp in ESC_AMPLITUDES:
        m = _get(esc, THESIS, direction, amp)
        first = m.first_pulse
        assert first is not None, amp
        assert (first.corner, first.position) == (outer_front, "front-outer"), (amp, first)
        # Decided in the first lobe (0-0.714 s after steer start), applied 0.35 s later.
        assert 0.35 - 0.03 <= first.onset_s <= 0.714 + 0.35, (amp, first)
        # Anything earlier is a minor blip (the steer-onset understeer: a_y leads r), not a real intervention.
        for p in m.pulses:
            if p.onset_s < first.onset_s:
                assert not p.significant and p.impulse_mpa_s < SETTINGS.pulse_min_impulse_mpa_s
                assert p.position == "rear-inner" and p.duration_s < 0.1, (amp, p)


def test_seed_pulse_pattern_front_outer_of_the_second_turn_and_rear_right_above_240(esc):
    # ccw: the second turn is to the right; its front-outer wheel is FL. The seed's model: one FL pulse about
    # 1.5 s into the maneuver, smaller FR pulses; above 240 deg a rear-right pulse (inner in the right turn,
    # understeer after the steer) about 2 s in. Ours (see esc-thesis.toml): the main FL pulse starts
    # 1.2-1.3 s after BOS and is the run's largest front pulse; RR starts about 2 s in.
    for amp in ESC_AMPLITUDES:
        m = _get(esc, THESIS, "ccw", amp)
        fl, fr = m.significant_pulses("fl"), m.significant_pulses("fr")
        assert fl and 1.0 <= fl[0].onset_s <= 1.8 and fl[0].peak_time_s <= 2.2, (amp, fl)
        assert fl[0].peak_mpa == max(p.peak_mpa for p in fl) > max(p.peak_mpa for p in fr), (amp, fl, fr)
        assert all(p.onset_s < 0.9 for p in fr), (amp, fr)  # FR pulses only in the first turn
    for amp in (240.0, 300.0):
        rr = _get(esc, THESIS, "ccw", amp).significant_pulses("rr")
        assert rr and 1.6 <= rr[0].onset_s <= 2.6 and rr[0].peak_mpa > 5.0, (amp, rr)


def test_counterclockwise_and_clockwise_mirror_each_other(esc):
    for cfg in (OFF, THESIS):
        for amp in ESC_AMPLITUDES:
            a, b = _get(esc, cfg, "ccw", amp), _get(esc, cfg, "cw", amp)
            assert b.peak_yaw_rate_deg_s == pytest.approx(-a.peak_yaw_rate_deg_s, abs=0.3)
            assert b.yaw_rate_ratio_1_00 == pytest.approx(a.yaw_rate_ratio_1_00, abs=0.02)
            assert b.yaw_rate_ratio_1_75 == pytest.approx(a.yaw_rate_ratio_1_75, abs=0.02)
            pa, pb = a.significant_pulses(), b.significant_pulses()
            assert [MIRROR[p.corner] for p in pa] == [p.corner for p in pb], (cfg, amp)
            for p, q in zip(pa, pb):
                assert q.onset_s == pytest.approx(p.onset_s, abs=0.02)
                assert q.peak_mpa == pytest.approx(p.peak_mpa, abs=0.2)
                assert q.position == p.position


def test_no_pulse_without_esc(esc):
    for m in esc.measures:
        if m.configuration == OFF:
            assert m.pulses == ()


def test_summary_csv_holds_the_numbers_of_the_written_runs(esc):
    with open(esc.out_dir / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(esc.runs) == 2 * 2 * len(ESC_AMPLITUDES)
    header = list(rows[0])
    for col in ("amplitude[deg]", "yaw_rate_ratio_1_00[1]", "yaw_rate_ratio_1_75[1]", "peak_yaw_rate[deg/s]",
                "first_pulse_onset_fl[s]", "peak_brake_pressure_rr[MPa]", "pulses_fr[1]", "lost_control"):
        assert col in header
    row = next(r for r in rows if r["configuration"] == OFF and r["direction"] == "cw"
               and r["amplitude[deg]"] == "160")
    assert row["lost_control"] == "true"
    # Re-measure that run straight from its MCAP file: the table is the file's numbers.
    plan = next(p for p in esc.runs if p.run_id == row["run_id"])
    with open_run(plan.path) as run:
        meta = run.metadata
        m = measure_swd(run.to_pandas(), meta, run.measurement)
    assert float(row["yaw_rate_ratio_1_75[1]"]) == pytest.approx(m.ratio_2, rel=1e-5)
    assert float(row["peak_yaw_rate[deg/s]"]) == pytest.approx(m.peak_yaw_rate / DEG, rel=1e-5)
    assert (meta.maneuver, meta.amplitude_deg, meta.direction) == ("swd", 160.0, "cw")
    assert meta.extra["study"] == "esc" and meta.extra["configuration"] == OFF
    assert meta.parameters["esc"] == "off" and meta.parameters["dwell_s"] == 0.5


def test_pulses_csv_matches_the_recorded_brake_pressure(esc):
    with open(esc.out_dir / "pulses.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    plan = next(p for p in esc.runs if p.configuration.label == THESIS and p.amplitude_deg == 240.0
                and p.direction == "ccw")
    mine = [r for r in rows if r["run_id"] == plan.run_id and r["wheel"] == "fl"]
    with open_run(plan.path) as run:
        frame = run.to_pandas()
    bos = _get(esc, THESIS, "ccw", 240.0).bos_s
    pulses = detect_pulses(frame.index.to_numpy(), frame["brake_pressure_fl"].to_numpy(), 0.2e6, 0.1e6)
    assert len(mine) == len(pulses) >= 1
    for r, p in zip(mine, pulses):
        assert float(r["onset_after_bos[s]"]) == pytest.approx(p.onset_s - bos, abs=1e-3)
        assert float(r["peak_pressure[MPa]"]) == pytest.approx(p.peak_pa / 1e6, abs=0.01)
        assert r["position_in_first_turn"] == "front-inner"


def test_summary_md_and_figures(esc):
    text = (esc.out_dir / "summary.md").read_text()
    for d in ("ccw", "cw"):
        assert f"- esc-off, first turn {d}: loses control at 160, 240, 300 deg; recovers at 80, 100, 120, 140 deg." \
            in text
        assert f"- esc-thesis, first turn {d}: loses control at none; recovers at 80, 100, 120, 140, 160, 240, " \
               "300 deg." in text
    assert "| 160 | " in text and "**LOST**" in text
    pngs = [f for f in esc.files if f.suffix == ".png"]
    assert len(pngs) == 5
    for f in pngs:
        head = f.read_bytes()[:24]
        assert head[:8] == b"\x89PNG\r\n\x1a\n"
        width, height = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
        assert width >= 600 and height >= 300
    assert len(list((esc.out_dir / "runs").rglob("*.mcap"))) == len(esc.runs)


def test_wheel_position_names_follow_the_first_turn():
    assert [wheel_position(c, "ccw") for c in ("fl", "fr", "rl", "rr")] == \
        ["front-inner", "front-outer", "rear-inner", "rear-outer"]
    assert [wheel_position(c, "cw") for c in ("fl", "fr", "rl", "rr")] == \
        ["front-outer", "front-inner", "rear-outer", "rear-inner"]


def test_parse_amplitudes():
    assert parse_amplitudes("80:300:20") == tuple(float(a) for a in range(80, 301, 20))
    assert parse_amplitudes("160, 80,160") == (80.0, 160.0)
    assert parse_amplitudes("45.9:61.2:15.3") == (45.9, 61.2)
    for bad in ("80:300:0", "300:80:20", "80:300", "abc", "0", "80,-5", "nan"):
        with pytest.raises(ValueError):
            parse_amplitudes(bad)
    # two amplitudes that round to one run name would write one file over the other
    with pytest.raises(ValueError, match="80 and 80.04 deg name one run"):
        parse_amplitudes("80,80.04,120")
    assert parse_amplitudes("50.8,50.9") == (50.8, 50.9)


# --- CES study --------------------------------------------------------------------------------------


def test_ces_measures_are_the_recorded_peaks(ces):
    for plan, m in zip(ces.runs, ces.measures):
        with open_run(plan.path) as run:
            frame = run.to_pandas()
        after = frame.index.to_numpy() >= m.bos_s
        assert m.peak_roll_angle_deg == pytest.approx(np.max(np.abs(frame["roll_angle"][after])) / DEG, rel=1e-9)
        assert m.peak_roll_rate_deg_s == pytest.approx(np.max(np.abs(frame["roll_rate"][after])) / DEG, rel=1e-9)
        assert m.peak_pitch_rate_deg_s == pytest.approx(np.max(np.abs(frame["pitch_rate"][after])) / DEG, rel=1e-9)
        assert m.peak_damper_force_n["fr"] == pytest.approx(np.max(np.abs(frame["damper_force_fr"][after])))
        assert 1.0 < m.peak_roll_angle_deg < 12.0 and m.peak_pitch_rate_deg_s > 0.5


def test_ces_time_to_zero_yaw_rate_is_where_the_filtered_yaw_rate_settles(ces):
    for m in ces.measures:
        assert m.lost_control is False
        tr, t0 = m.fmvss.traces, m.time_to_zero_yaw_rate_s
        assert t0 is not None and 0.0 < t0 < 1.75
        back = m.cos_s + t0
        r = np.abs(np.interp(back, tr.t, tr.yaw_rate)) / DEG
        assert r == pytest.approx(SETTINGS.zero_yaw_rate_deg_s, abs=1e-6)
        later = tr.t > back + 0.01
        assert np.all(np.abs(tr.yaw_rate[later]) / DEG <= SETTINGS.zero_yaw_rate_deg_s)
        assert np.abs(np.interp(back - 0.01, tr.t, tr.yaw_rate)) / DEG > SETTINGS.zero_yaw_rate_deg_s


def test_ces_dampers_give_more_force_than_stock(ces):
    # The seed: CES dampers are stiffer for most of the maneuver, up to about twice the stock force.
    for amp in (160.0, 300.0):
        stock = max(_get(ces, PASSIVE, "ccw", amp).peak_damper_force_n.values())
        semi = max(_get(ces, CES, "ccw", amp).peak_damper_force_n.values())
        assert 1.2 * stock < semi < 3.0 * stock, (amp, stock, semi)


def test_ces_outputs(ces):
    text = (ces.out_dir / "summary.md").read_text()
    assert "## Verdict" in text and "Seed (thesis ch. 6)" in text and "Verdict: ours" in text
    assert len([f for f in ces.files if f.suffix == ".png"]) == 12
    with open(ces.out_dir / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["configuration"] for r in rows} == {PASSIVE, CES} and len(rows) == 4
    assert "peak_roll_angle[deg]" in rows[0] and "time_to_zero_yaw_rate[s]" in rows[0]
    assert "peak_damper_force_rr[N]" in rows[0]


def _pair(amp, roll, roll_rate, pitch, t0, d_roll, d_roll_rate, d_pitch, d_t0):
    def m(cfg, k):
        return RunMeasures(run_id=f"{cfg}-{amp}", configuration=cfg, amplitude_deg=amp, direction="ccw",
                           esc="thesis", ces=cfg == CES, valid=True, reasons=(), bos_s=2.0, cos_s=3.9,
                           peak_yaw_rate_deg_s=-30.0, yaw_rate_ratio_1_00=0.0, yaw_rate_ratio_1_75=0.0,
                           lateral_displacement_m=3.0, pass_stability=True, spin=False, lost_control=False,
                           peak_sideslip_deg=3.0, heading_change_deg=20.0,
                           time_to_zero_yaw_rate_s=t0 + k * d_t0, peak_roll_angle_deg=roll * (1 + k * d_roll),
                           peak_roll_rate_deg_s=roll_rate * (1 + k * d_roll_rate),
                           peak_pitch_rate_deg_s=pitch * (1 + k * d_pitch))
    return [m(PASSIVE, 0), m(CES, 1)]


def test_ces_verdict_follows_the_numbers():
    seedlike = [x for a in (80, 160, 240) for x in _pair(a, 5.0, 30.0, 8.0, 0.6, -0.04, -0.05, +0.06, 0.02)]
    lines = verdict(seedlike)
    assert "- peak roll angle: slightly lower (in 3 of 3 runs), mean change -4.0 %." in lines
    assert "- peak pitch rate: slightly higher (in 3 of 3 runs), mean change +6.0 %." in lines
    assert "- time to zero yaw rate: slightly higher (in 3 of 3 runs), mean change +0.02 s." in lines
    assert lines[-1].startswith("Verdict: ours agrees with the seed in 4 of 4 points")
    assert lines[-1].endswith("As in the seed, CES is no consistent improvement of the handling.")
    mixed = (_pair(80, 5.0, 30.0, 8.0, 0.6, -0.04, -0.05, -0.02, 0.3)
             + _pair(160, 5.0, 30.0, 8.0, 0.6, +0.04, -0.05, -0.02, 0.3))
    last = verdict(mixed)[-1]
    assert "agrees with the seed in 1 of 4 points (peak roll rate lower)" in last
    assert "peak roll angle lower in the seed, mixed here" in last
    assert "peak pitch rate higher in the seed, lower here" in last
    assert "time to zero yaw rate unchanged in the seed, later by 0.30 s here" in last
    better = [x for a in (80, 160) for x in _pair(a, 5.0, 30.0, 8.0, 0.6, -0.2, -0.2, -0.2, -0.2)]
    assert verdict(better)[-1].endswith("CES is a consistent improvement here, unlike in the seed.")
    assert describe_change([]) == ("not measured", None)
    assert describe_change([-0.3, -0.2, -0.25])[0] == "clearly lower (in 3 of 3 runs)"


# --- CLI --------------------------------------------------------------------------------------------


def test_cli_study_esc_writes_runs_tables_and_figures(tmp_path, capsys):
    out = tmp_path / "study"
    code = main(["study", "esc", "-o", str(out), "--amplitudes", "80", "--jobs", "2"])
    stdout = capsys.readouterr().out
    assert code == 0
    assert "esc-off, first turn ccw: loses control at none; recovers at 80 deg." in stdout
    assert len(list((out / "runs").rglob("*.mcap"))) == 4
    assert (out / "summary.csv").read_text().startswith("configuration,direction,amplitude[deg],")


@pytest.mark.parametrize("argv, message", [
    (["--amplitudes", "80:300:0"], "--amplitudes"),
    (["--amplitudes", "80", "--vehicle", "no/such/vehicle.toml"], "no/such/vehicle.toml"),
    (["--amplitudes", "80", "--jobs", "0"], "--jobs"),
])
def test_cli_study_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "study"
    code = main(["study", "ces", "-o", str(out), *argv])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_plotted_channel_the_catalog_does_not_have_is_an_error_not_an_empty_plot():
    from validation.studies import plots

    with pytest.raises(KeyError, match="closest catalog names: yaw_rate"):
        plots.channel("yaw_rat")
    assert plots.channel("damper_force_fl") is not None
