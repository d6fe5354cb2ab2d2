"""The regression machinery on a tiny proving-ground dataset: pool, cache, resume, baseline, tolerances, CLI."""

from __future__ import annotations

import json

import pytest

from replay.proving_ground import RunPlan, generate_campaign
from trackreplay.cli import main
from validation.regress import baseline as B
from validation.regress import regress
from validation.regress.cache import code_version, configuration, run_key

SHORT = dict(pre_steer_s=1.5, post_steer_s=2.0)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    plans = [RunPlan("swd", "ccw", 80.0, amplitude_deg=120.0, **SHORT),
             RunPlan("swd", "cw", 80.0, amplitude_deg=200.0, esc="thesis", **SHORT),
             RunPlan("sis", "ccw", 80.0, variant="fmvss", pre_steer_s=1.5, post_steer_s=0.5, dwell_s=1.0)]
    out = tmp_path_factory.mktemp("tiny")
    generate_campaign("tiny", out, runs=plans, effects=["body_mount_compliance.roll_stiffness=4e5"], seed=5,
                      workers=2, progress=None, created_at="2025-01-15T00:00:00Z")
    return out


@pytest.fixture(scope="module")
def serial(tiny):
    return regress(tiny, jobs=1, use_cache=False, progress=None)


def test_serial_and_pool_give_identical_numbers(tiny, serial):
    pooled = regress(tiny, jobs=2, use_cache=False, progress=None)
    assert pooled.runs == serial.runs and pooled.campaigns == serial.campaigns
    assert serial.computed == 3 and serial.cached == 0
    m = serial.runs["tiny-001"]
    # the concealed body-mount compliance: the recording rolls more than the nominal model
    assert m["roll_angle.gain"] < 0.98 and 0.0 < m["roll_angle.nrmse"] < 0.5
    assert m["fmvss.rec.valid"] is True and m["fmvss.sim.valid"] is True
    assert isinstance(m["fmvss.sim.peak_yaw_rate"], float)
    assert serial.runs["tiny-002"]["brakes.fl.rec_pulses"] + serial.runs["tiny-002"]["brakes.fr.rec_pulses"] > 0
    assert serial.runs["tiny-003"]["sis.rec.a_deg"] > 0
    c = serial.campaigns["tiny"]
    assert c["rec.verdict"] == "incomplete"  # one SIS run and two SwD runs are not the procedure


def test_cache_resumes_an_interrupted_regression_and_reproduces_it(tiny, serial, tmp_path):
    cache = tmp_path / "cache"
    part = regress(tiny, jobs=1, cache_dir=cache, run_ids=["tiny-002"], progress=None)  # "interrupted" after one run
    assert part.computed == 1 and len(list(cache.glob("*.json"))) == 1
    full = regress(tiny, jobs=2, cache_dir=cache, progress=None)
    assert (full.computed, full.cached) == (2, 1)
    again = regress(tiny, jobs=2, cache_dir=cache, progress=None)
    assert (again.computed, again.cached) == (0, 3)
    assert again.runs == full.runs == serial.runs and again.campaigns == serial.campaigns
    assert again.wall_time_s < 5.0


def test_cache_key_covers_recording_configuration_and_code():
    from plant.vehicle import DEFAULT_VEHICLE

    base = configuration(str(DEFAULT_VEHICLE), "off", False, ())
    assert configuration(str(DEFAULT_VEHICLE), "thesis", False, ()) != base
    assert configuration(str(DEFAULT_VEHICLE), "off", False, (("geometry.cg_height_m", "0.75"),)) != base
    code = code_version()
    assert len(code) == 64
    k = run_key("a" * 64, base, code)
    assert k != run_key("b" * 64, base, code) and k != run_key("a" * 64, base + " ", code)
    assert k != run_key("a" * 64, base, "0" * 64)
    # the run's identity: one file listed twice, or an entry whose maneuver was edited, is its own result
    own = run_key("a" * 64, base, code, ("r1", "c", "swd"))
    assert own != run_key("a" * 64, base, code, ("r2", "c", "swd"))
    assert own != run_key("a" * 64, base, code, ("r1", "c", "sis"))
    assert own != run_key("a" * 64, base, code, ("r1", "d", "swd"))


def test_update_baseline_given_the_manifest_writes_beside_it(tiny, serial, tmp_path):
    path = tiny / B.BASELINE_FILE
    kept = path.read_bytes() if path.is_file() else None
    try:
        assert main(["regress", str(tiny / "manifest.toml"), "--update-baseline", "--jobs", "1"]) == 0
        assert json.loads(path.read_text())["runs"] == serial.runs
    finally:
        if kept is None:
            path.unlink(missing_ok=True)
        else:
            path.write_bytes(kept)


def test_baseline_tolerances_and_exit_codes(tiny, serial, capsys):
    path = tiny / B.BASELINE_FILE
    assert main(["regress", str(tiny), "--update-baseline", "--jobs", "1"]) == 0
    doc = json.loads(path.read_text())
    assert doc["tolerances"]["nrmse"] == {"abs": 0.002, "rel": 0.01} and doc["runs"] == serial.runs
    capsys.readouterr()
    assert main(["regress", str(tiny)]) == 0
    assert "nothing moved" in capsys.readouterr().out
    then = doc["runs"]["tiny-001"]["yaw_rate.nrmse"]
    doc["runs"]["tiny-001"]["yaw_rate.nrmse"] = then + 0.001  # within 0.002 + 1 %
    path.write_text(json.dumps(doc))
    assert main(["regress", str(tiny)]) == 0
    doc["runs"]["tiny-001"]["yaw_rate.nrmse"] = then + 0.01
    doc["campaigns"]["tiny"]["sim.verdict"] = "pass"
    path.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["regress", str(tiny), "--json", str(tiny / "out.json")]) == 1
    out = capsys.readouterr().out
    assert "tiny-001" in out and "yaw_rate.nrmse" in out and "sim.verdict" in out
    moved = json.loads((tiny / "out.json").read_text())["moved"]
    assert {(m["scope"], m["metric"]) for m in moved} == {("tiny-001", "yaw_rate.nrmse"),
                                                          ("campaign tiny", "sim.verdict")}
    # a per-metric tolerance stored in the baseline wins over the kind's
    doc["campaigns"]["tiny"]["sim.verdict"] = serial.campaigns["tiny"]["sim.verdict"]
    doc["metric_tolerances"] = {"yaw_rate.nrmse": {"abs": 0.02}}
    path.write_text(json.dumps(doc))
    assert main(["regress", str(tiny)]) == 0
    capsys.readouterr()
    assert main(["regress", str(tiny), "--update-baseline"]) == 0
    text = capsys.readouterr().out
    assert "1 value(s) changed" in text and "yaw_rate.nrmse" in text
    assert json.loads(path.read_text())["metric_tolerances"] == {"yaw_rate.nrmse": {"abs": 0.02}}


def test_moved_compares_by_kind_and_names_absent_metrics():
    base = {"tolerances": B.DEFAULT_TOLERANCES, "runs": {"r": {"x.gain": 1.0, "x.rec_pulses": 2, "v.valid": True}},
            "campaigns": {}}
    same = {"runs": {"r": {"x.gain": 1.004, "x.rec_pulses": 2, "v.valid": True}}, "campaigns": {}}
    assert B.moved(same, base) == []
    worse = {"runs": {"r": {"x.gain": 1.006, "x.rec_pulses": 3, "v.valid": False, "new.nrmse": 0.1}}, "campaigns": {}}
    got = {(m.metric, m.tolerance) for m in B.moved(worse, base)}
    assert got == {("x.gain", "0.005"), ("x.rec_pulses", "exact"), ("v.valid", "exact"), ("new.nrmse", "exact")}
    assert B.moved({"runs": {}, "campaigns": {}}, base)[0].metric == "(all)"
    assert B.moved(same, base, changed_only=True)[0].delta == pytest.approx(0.004)


def test_regress_rejects_a_changed_recording(tiny, tmp_path):
    import shutil

    from trackreplay.errors import InputError

    copy = tmp_path / "copy"
    shutil.copytree(tiny, copy)
    victim = next((copy / "tiny").glob("*.mcap"))
    data = bytearray(victim.read_bytes())
    data[-100] ^= 1
    victim.write_bytes(bytes(data))
    with pytest.raises(InputError, match="sha256"):
        regress(copy, use_cache=False, progress=None)
    assert main(["regress", str(copy)]) == 2


def test_the_regression_judges_the_measured_amplitude_and_direction():
    from replay.runfile import RunMetadata
    from validation.regress.evaluate import swd_from_summary

    # an imported run whose metadata states neither: the measurement read them from the steering
    meta = RunMetadata(run_id="imported", source="test-track", maneuver="swd")
    d = swd_from_summary({"amplitude_deg": 152.3, "direction": "cw", "valid": True, "ratio_1": 0.2}, meta)
    assert (d["amplitude_deg"], d["direction"]) == (152.3, "cw")
    stated = RunMetadata(run_id="r", source="test-track", maneuver="swd", amplitude_deg=150.0, direction="cw")
    assert swd_from_summary({"valid": True}, stated)["amplitude_deg"] == 150.0


def test_the_simulation_does_not_carry_the_recordings_quality_findings():
    from replay.quality import Finding, findings_from_metadata, findings_to_metadata
    from replay.runfile import RunMetadata
    from validation.regress.evaluate import simulation_metadata

    spike = Finding("yaw_rate", "spike", 2.0, 2.0, 0.5, "rad/s", 1, 0.001, "one sample")
    rec = RunMetadata(run_id="r", source="test-track", maneuver="swd", extra={**findings_to_metadata([spike]), "rig": "A"})
    assert findings_from_metadata(rec.extra)
    sim = simulation_metadata(rec, "r/sim")
    assert (sim.run_id, sim.source, sim.maneuver) == ("r/sim", "simulation", "swd")
    assert findings_from_metadata(sim.extra) is None and sim.extra["rig"] == "A"
