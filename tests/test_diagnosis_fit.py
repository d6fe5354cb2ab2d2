"""The fit's step: switched rows (ESC pressures) are left out of the columns that have motion content.

A forward difference of a modelled pressure is the jump of a switch that a parameter moved by
a whole controller step, not a slope. These tests build that situation in numbers: a linear
model whose motion rows are exact and whose switched rows carry, besides a small true slope,
jumps that have nothing to do with the residual.
"""

from __future__ import annotations

import numpy as np
import pytest

from validation.diagnosis.fit import (ATOL_CHI2, CONVERGED, MOTION_SHARE, NO_DESCENT, RETRY, RTOL, TRIAL_DAMPING,
                                      TRIAL_SCALES, _after_iteration, _step, _step_jacobian)


def _model(seed: int = 3, motion: int = 400, switched: int = 200, k: int = 3):
    rng = np.random.default_rng(seed)
    J_motion = rng.normal(size=(motion, k))
    J_slope = 0.05 * rng.normal(size=(switched, k))              # the pressures' true, small slope
    jumps = np.where(rng.random((switched, k)) < 0.05, 30.0, 0.0) * rng.choice([-1.0, 1.0], (switched, k))
    dz_true = np.array([0.3, -0.2, 0.1])
    J_true = np.vstack([J_motion, J_slope])
    r = -J_true @ dz_true                                       # the step dz_true takes the residual to zero
    smooth = np.concatenate([np.ones(motion, bool), np.zeros(switched, bool)])
    return J_true, np.vstack([J_motion, J_slope + jumps]), r, smooth, dz_true


def test_the_switched_rows_leave_the_columns_with_motion():
    J_true, J_fd, r, smooth, dz_true = _model()
    stepped = _step_jacobian(J_fd, smooth)
    assert np.array_equal(stepped[smooth], J_fd[smooth]) and not stepped[~smooth].any()
    # On the motion's rows the step is the true one; with the jumps in, every component falls short.
    assert _step(stepped, r, TRIAL_DAMPING) == pytest.approx(dz_true, rel=2e-3)
    short = _step(J_fd, r, TRIAL_DAMPING) / dz_true
    assert np.all(short < 0.5)


def test_a_column_of_the_pressures_alone_keeps_them():
    """Brake hydraulics moves the modelled pressures and no motion: its column is kept whole."""
    _, J_fd, _, smooth, _ = _model()
    hydraulics = np.where(smooth, 0.0, 1.0)
    faint = np.where(smooth, np.sqrt(MOTION_SHARE / 2 / smooth.sum()) * np.sqrt((~smooth).sum()), 1.0)
    J = np.column_stack([J_fd, hydraulics, faint])
    stepped = _step_jacobian(J, smooth)
    assert np.array_equal(stepped[:, 3], hydraulics) and np.array_equal(stepped[:, 4], faint)
    assert not stepped[~smooth, :3].any()


def test_no_switched_rows_is_the_plain_step():
    J_true, _, r, _, dz_true = _model()
    smooth = np.ones(J_true.shape[0], bool)
    assert _step_jacobian(J_true, smooth) is J_true
    assert _step(J_true, r, TRIAL_DAMPING) == pytest.approx(dz_true, rel=2e-3)


def test_a_probe_that_diverged_has_no_direction_and_is_not_asked_for():
    from validation.diagnosis.screen import probe_direction

    base = np.array([1.0, 2.0, np.nan, 4.0])   # a sample the reference has not either stays out
    assert probe_direction(np.array([1.5, 2.0, np.nan, 3.0]), base) == pytest.approx([0.5, 0.0, 0.0, -1.0])
    assert np.isnan(probe_direction(np.array([1.5, np.nan, np.nan, 3.0]), base)).tolist() == [False, True, False,
                                                                                              False]


SHORT = len(TRIAL_SCALES)   # the index of the first trial after the 1x/2x steps (a short one after an overshoot)


def test_a_search_stops_only_on_a_whole_jacobian():
    """On the reference's recalibration columns (stale away from its point), a failed or converged
    iteration is taken again on the whole Jacobian; on the whole one it stops. The bench's steering
    compliance case at seed 22: the 1x/2x steps overshot on the reference's columns, a quarter step won
    with a drop of 0.1 %, and the fit stopped there at 1.63e-5 rad/(N*m) (truth 3.0e-5) with a
    chi-square 36 times the optimum's."""
    cost = 4.255e5
    small = 0.5 * RTOL * cost
    assert _after_iteration(True, SHORT, small, cost) == (RETRY, False)     # the seed-22 stop
    assert _after_iteration(False, SHORT, small, cost) == (CONVERGED, False)
    assert _after_iteration(True, 0, 0.5 * ATOL_CHI2, 100.0) == (RETRY, False)
    assert _after_iteration(True, None, 0.0, cost) == (RETRY, False)
    assert _after_iteration(False, None, 0.0, cost) == (NO_DESCENT, False)


def test_the_reference_columns_serve_while_a_full_step_wins():
    cost, large = 4.255e5, 0.1 * 4.255e5
    assert _after_iteration(True, 0, large, cost) == (None, True)
    assert _after_iteration(True, 1, large, cost) == (None, True)
    assert _after_iteration(True, SHORT, large, cost) == (None, False)     # a short or long step: they mislead
    assert _after_iteration(False, 0, large, cost) == (None, False)
    assert _after_iteration(False, SHORT, large, cost) == (None, False)
