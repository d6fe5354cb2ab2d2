"""The CI part of the diagnosis proof (issue 9): the null case, the overlapping pair and the
out-of-library case, on the CI campaign (tests/diagnosis_ci.py)."""

from __future__ import annotations

import pytest

from diagnosis_ci import diagnosed, fitted_params, split_effect, stiffer_front_bar  # noqa: F401 (a fixture)
from validation.diagnosis import augment
from validation.diagnosis.verdict import EXPLAINED_S2

pytestmark = pytest.mark.start_first   # a quarter of make test's time (tests/conftest.py)

PAIR = ("body_mount_compliance.roll_stiffness=3e5", "accelerometer_gravity.gravity_scale=1.0")


def test_null_case_is_none(diagnosed):
    dx = diagnosed("null", [])
    assert dx.verdict == "none", dx.reasons
    assert not any(h.significant for h in dx.hypotheses)


def test_overlapping_pair_names_both(diagnosed):
    dx = diagnosed("pair", PAIR)
    named = {c.name for w in dx.winners for c in w.fit.candidates}
    assert named == {"body_mount_compliance", "accelerometer_gravity"}, dx.reasons
    assert dx.verdict == "identified"
    key, truth = split_effect(PAIR[0])
    assert abs(fitted_params(dx)[key] - truth) <= 0.25 * truth


def test_out_of_library_effect_is_not_confidently_misnamed(diagnosed):
    dx = diagnosed("out_of_library", [stiffer_front_bar()])
    assert dx.verdict in ("unexplained", "ambiguous"), (dx.verdict, dx.reasons)
    if dx.rejected:   # a model left above the floor is refitted before it is set aside, unless its search
                      # had already stopped on a whole Jacobian
        assert any("refitted with whole Jacobians at every iteration" in r or "on a whole Jacobian" in r
                   for r in dx.reasons), dx.reasons
        assert dx.rejected[-1].fit.reduced_chi2(len(dx.problem.recals)) > EXPLAINED_S2
    if dx.verdict == "unexplained":   # nor named in the augmented vehicle: it keeps the nominal's mechanisms
        assert not dx.winners and dx.model is dx.baseline
        assert set(augment.augmented_vehicle(dx).mechanisms) == set(dx.problem.nominal.mechanisms)
