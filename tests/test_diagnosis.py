"""The CI part of the diagnosis proof (issue 9): single mechanisms, and the outputs.

Four single mechanisms, each generated and diagnosed on the CI campaign
(tests/diagnosis_ci.py), with the proof's assertions; the null, pair and
out-of-library cases are in tests/test_diagnosis_cases.py.
"""

from __future__ import annotations

import json

import pytest

from diagnosis_ci import diagnosed, fitted_params, split_effect  # noqa: F401 (diagnosed: a fixture)
from plant.vehicle import load_vehicle
from trackreplay import catalog
from validation.diagnosis import augment, report

pytestmark = pytest.mark.start_first   # a quarter of make test's time (tests/conftest.py)

ROLL, ROLL_RATE, YAW_RATE, AY = (catalog.get(n).name for n in
                                 ("roll_angle", "roll_rate", "yaw_rate", "lateral_acceleration"))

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


@pytest.mark.parametrize("mechanism", sorted(SINGLE))
def test_single_mechanism_is_named_and_fitted(mechanism, diagnosed):
    effect, tol, channels = SINGLE[mechanism]
    key, truth = split_effect(effect)
    dx = diagnosed(mechanism, [effect])
    assert dx.verdict == "identified", dx.reasons
    top = dx.winners[0]
    assert [c.name for c in top.fit.candidates] == [mechanism]
    value = fitted_params(dx)[key]
    assert abs(value - truth) <= tol * abs(truth), (value, truth)
    for c in channels:  # held-out NRMSE of the affected channels at least halved
        assert dx.model.heldout_nrmse[c] <= 0.5 * dx.nominal_heldout_nrmse[c], (c, dx.model.heldout_nrmse[c],
                                                                               dx.nominal_heldout_nrmse[c])
    others = [h for h in dx.hypotheses if h.significant and h is not top]
    assert not others, [h.fit.name for h in others]


def test_outputs_json_html_rrd_and_augmented_vehicle(diagnosed, tmp_path):
    effect, tol, _ = SINGLE["body_mount_compliance"]
    _, truth = split_effect(effect)
    dx = diagnosed("body_mount_compliance", [effect])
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
    # the recalibration-only entry is that hypothesis; the model's recalibrations, fitted with it, under "model"
    assert doc["hypotheses"][-1]["factors"] == pytest.approx(dx.problem.recal_factors(dx.baseline.fit.delta))
    assert doc["model"]["name"] == "body_mount_compliance"
    assert doc["model"]["recalibrations"] == pytest.approx(report.recalibrated_params(dx, dx.model.fit.delta))
    # the roll finding says the recordings roll more than the model, in phase
    roll = next(f for f in doc["findings"] if f["channel"] == ROLL)
    assert roll["numbers"]["gain"] > 1.05 and abs(roll["numbers"]["phase_deg"]) < 10
    report.write_html(dx, tmp_path / "d.html", "test")
    assert (tmp_path / "d.html").stat().st_size > 10_000
    report.write_rrd(dx, tmp_path / "d.rrd")
    assert (tmp_path / "d.rrd").stat().st_size > 1_000
