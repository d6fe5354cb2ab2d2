"""The CI part of the diagnosis proof (issue 9) on concealed effects.

Each dataset is a proving-ground ``diagnosis`` campaign generated here
(:func:`replay.proving_ground.generate_campaign`: the test vehicle with only the given
effect on, ``--perturb default --noise default``, the full data-acquisition chain), into a
module-scoped tmp dir, and diagnosed through the real plant. The diagnosis never reads
``truth.toml``; the assertions compare against the magnitudes set in this file.
"""

from __future__ import annotations

import dataclasses
import json
from concurrent.futures import ProcessPoolExecutor

import pytest

from plant.vehicle import DEFAULT_VEHICLE, load_vehicle
from replay.proving_ground import generate_campaign
from replay.proving_ground.campaigns import diagnosis_runs
from trackreplay import catalog
from validation.diagnosis import augment, report
from validation.diagnosis.pipeline import diagnose

SEED = 11
CREATED_AT = "2025-01-15T00:00:00Z"  # pinned: the same arguments give the same recordings
# A smaller diagnosis campaign, so that `make test` stays within its 30 minutes on a slow 2-core
# machine (the proof, tests/test_diagnosis_proof.py, diagnoses all 12 runs as they are): no ESC runs
# (they are there for brake_hydraulics, which only the proof covers); two training runs, Sine with
# Dwell both ways at two speeds (80 km/h 140 deg ccw, 100 km/h 90 deg cw), so that a replay of the
# training set is one round of the 2-worker pool; the three held-out runs (SwD both ways at 80 and
# 100 km/h, and an SIS); 1.25 s of straight running before the steer (the shortest the FMVSS zeroing
# range allows; the noise floors come from 0.1-1.1 s of it) and at most 1 s of logging after it.
CI_TRAIN = {(80.0, 140.0, "ccw"), (100.0, 90.0, "cw")}   # (km/h, deg, first turn)
CI_RUNS = [dataclasses.replace(r, pre_steer_s=1.25, post_steer_s=min(r.post_steer_s, 1.0))
           for r in diagnosis_runs() if r.esc == "off"
           and (r.split == "holdout" or (r.entry_speed_kmh, r.amplitude_deg, r.direction) in CI_TRAIN)]

ROLL, ROLL_RATE, YAW_RATE, AY = (catalog.get(n).name for n in
                                 ("roll_angle", "roll_rate", "yaw_rate", "lateral_acceleration"))
BAR = "front.anti_roll_bar.torsional_rate_n_m_rad"

# mechanism -> (effect NAME.PARAM=VALUE, tolerance on the main parameter, affected channels).
# Two physical mechanisms and two of the measurement; steering compliance, the costliest single
# case to fit, is left to the proof, and body-mount compliance is in the overlapping pair too.
SINGLE = {
    "body_mount_compliance": ("body_mount_compliance.roll_stiffness=2.5e5", 0.25, (ROLL, ROLL_RATE)),
    "road": ("road.crossfall_angle=0.02", 0.25, (YAW_RATE, AY)),   # the slope's pull: a yaw and a lateral bias
    # The recording states accel_frame='corrected' while the sensor is body-fixed: the unstated
    # share of gravity in the readings is 1.
    "accelerometer_gravity": ("accelerometer_gravity.gravity_scale=1.0", 0.25, (AY,)),
    "sensor_offset": ("sensor_offset.offset_x=-0.8", 0.25, (AY,)),
}
PAIR = ("body_mount_compliance.roll_stiffness=3e5", "accelerometer_gravity.gravity_scale=1.0")


def _split(effect: str) -> tuple[str, float]:
    key, _, value = effect.partition("=")
    return key, float(value)


def _stiffer_front_bar() -> str:
    """A front anti-roll bar 1.8x the nominal: neither a library mechanism nor a recalibration."""
    rate = load_vehicle(DEFAULT_VEHICLE).front.anti_roll_bar.torsional_rate_n_m_rad
    return f"{BAR}={1.8 * rate!r}"


@pytest.fixture(scope="module")
def pool():
    with ProcessPoolExecutor(2) as p:
        yield p


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return tmp_path_factory.mktemp("diagnosis")


@pytest.fixture(scope="module")
def results():
    return {}


def _get(results, root, pool, name, effects):
    """The diagnosis of a CI campaign with ``effects`` (generated and diagnosed once per module)."""
    if name not in results:
        folder = root / name
        generate_campaign("diagnosis", folder, runs=CI_RUNS, effects=list(effects), perturb="default",
                          noise="default", seed=SEED, workers=2, progress=None, created_at=CREATED_AT)
        results[name] = diagnose([str(folder)], pool=pool, workers=2)
    return results[name]


def _params(dx):
    return {var.key: x for h in dx.winners for var, x in zip(h.fit.variables(), h.fit.values)}


@pytest.mark.parametrize("mechanism", sorted(SINGLE))
def test_single_mechanism_is_named_and_fitted(mechanism, results, root, pool):
    effect, tol, channels = SINGLE[mechanism]
    key, truth = _split(effect)
    dx = _get(results, root, pool, mechanism, [effect])
    assert dx.verdict == "identified", dx.reasons
    top = dx.winners[0]
    assert [c.name for c in top.fit.candidates] == [mechanism]
    value = _params(dx)[key]
    assert abs(value - truth) <= tol * abs(truth), (value, truth)
    for c in channels:  # held-out NRMSE of the affected channels at least halved
        assert dx.model.heldout_nrmse[c] <= 0.5 * dx.nominal_heldout_nrmse[c], (c, dx.model.heldout_nrmse[c],
                                                                               dx.nominal_heldout_nrmse[c])
    others = [h for h in dx.hypotheses if h.significant and h is not top]
    assert not others, [h.fit.name for h in others]


def test_null_case_is_none(results, root, pool):
    dx = _get(results, root, pool, "null", [])
    assert dx.verdict == "none", dx.reasons
    assert not any(h.significant for h in dx.hypotheses)


def test_overlapping_pair_names_both(results, root, pool):
    dx = _get(results, root, pool, "pair", PAIR)
    named = {c.name for w in dx.winners for c in w.fit.candidates}
    assert named == {"body_mount_compliance", "accelerometer_gravity"}, dx.reasons
    assert dx.verdict == "identified"
    key, truth = _split(PAIR[0])
    assert abs(_params(dx)[key] - truth) <= 0.25 * truth


def test_out_of_library_effect_is_not_confidently_misnamed(results, root, pool):
    dx = _get(results, root, pool, "out_of_library", [_stiffer_front_bar()])
    assert dx.verdict in ("unexplained", "ambiguous"), (dx.verdict, dx.reasons)


def test_outputs_json_html_rrd_and_augmented_vehicle(results, root, pool, tmp_path):
    effect, tol, _ = SINGLE["body_mount_compliance"]
    _, truth = _split(effect)
    dx = _get(results, root, pool, "body_mount_compliance", [effect])
    aug = augment.write_augmented(dx, tmp_path / "aug.toml", "test")
    v = load_vehicle(aug)
    assert abs(v.mechanisms["body_mount_compliance"].roll_stiffness - truth) <= tol * truth
    assert "identified by `trackreplay diagnose`" in aug.read_text()
    report.write_json(dx, tmp_path / "d.json", str(aug))
    doc = json.loads((tmp_path / "d.json").read_text())
    assert doc["verdict"] == "identified"
    assert {"channel", "window", "band_hz", "regime", "description"} <= set(doc["findings"][0])
    h = doc["hypotheses"][0]
    assert h["name"] == "body_mount_compliance" and h["kind"] == "mechanism" and h["significant"]
    assert set(h) >= {"params", "ci", "delta_ic", "heldout_nrmse_before", "heldout_nrmse_after"}
    assert doc["hypotheses"][-1]["kind"] == "recalibration"
    # the roll finding says the recordings roll more than the model, in phase
    roll = next(f for f in doc["findings"] if f["channel"] == ROLL)
    assert roll["numbers"]["gain"] > 1.05 and abs(roll["numbers"]["phase_deg"]) < 10
    report.write_html(dx, tmp_path / "d.html", "test")
    assert (tmp_path / "d.html").stat().st_size > 10_000
    report.write_rrd(dx, tmp_path / "d.rrd")
    assert (tmp_path / "d.rrd").stat().st_size > 1_000
