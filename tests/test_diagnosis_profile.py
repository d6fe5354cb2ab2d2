"""Profile-likelihood intervals of fitted mechanisms (issue 9, "Rank them"), on real replays.

Each dataset is three short Sine with Dwell runs generated here by the proving ground
(:func:`replay.proving_ground.generate_campaign` with a custom run list: the test vehicle
with the effects on, the data-acquisition chain at its default noise, ``perturb='none'``, so
the replay model is right and the interval's coverage claim is testable). The problem is built as the pipeline builds it, with two
recalibrations (mass and CG height: the misfits that trade with a roll stiffness) that the
profile re-optimises at every probe. Everything replays through the real plant.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from plant.vehicle import load_vehicle
from replay.proving_ground import RunPlan, generate_campaign
from replay.simulate import DEFAULT_VEHICLE
from validation.diagnosis import profile as P
from validation.diagnosis.candidates import mechanism_candidates, recalibrations
from validation.diagnosis.dataset import load_runs, observe
from validation.diagnosis.evaluate import Evaluator
from validation.diagnosis.fit import ATOL_CHI2, CONVERGED, ITERATION_CAP, NO_DESCENT, RTOL, Fit, fit, refined
from validation.diagnosis.locate import noise_floors
from validation.diagnosis.problem import Problem

ROLL = "body_mount_compliance.roll_stiffness"
STEER = "steering_compliance.compliance"
K_ROLL = 2.5e5      # N*m/rad, a compliant body mount (the proof's magnitude)
C_STEER = 3.0e-5    # rad/(N*m)
MAX_EVALS = 12


CREATED_AT = "2025-01-15T00:00:00Z"  # pinned: the same arguments give the same recordings


def _plan():
    swd = dict(pre_steer_s=1.25, post_steer_s=1.0)
    return [RunPlan("swd", "ccw", 80.0, amplitude_deg=120.0, **swd),
            RunPlan("swd", "cw", 80.0, amplitude_deg=90.0, **swd),
            RunPlan("swd", "ccw", 60.0, amplitude_deg=140.0, **swd)]


def _campaign(folder, effects: dict, seed: int):
    """Three training runs with ``effects`` on ({key: value}), no perturbation, default noise."""
    generate_campaign("profile", folder, runs=_plan(), effects=effects, perturb="none", noise="default", seed=seed,
                      workers=2, progress=None, created_at=CREATED_AT)
    return folder


@pytest.fixture(scope="module")
def pool():
    with ProcessPoolExecutor(2) as p:
        yield p


@pytest.fixture(scope="module")
def candidates():
    return {c.name: c for c in mechanism_candidates(load_vehicle(DEFAULT_VEHICLE))}


def _problem(folder, pool) -> Problem:
    observations = [observe(r) for r in load_runs([str(folder)])]
    nominal = load_vehicle(DEFAULT_VEHICLE)
    recals = [r for r in recalibrations(nominal) if r.name in ("mass", "cg_height")]
    problem = Problem([o for o in observations if o.info.split == "train"], [], noise_floors(observations),
                      nominal, Evaluator(2, pool), recals)
    problem.prepare()
    return problem


def _s2(f, problem) -> float:
    return max(1.0, f.reduced_chi2(len(problem.recals)))


def _profiled(problem, f):
    before = problem.evaluator.count
    result = P.profile_fit(problem, f, _s2(f, problem), max_evals=MAX_EVALS)
    jobs = problem.evaluator.count - before
    return result, jobs


@pytest.fixture(scope="module")
def roll_only(tmp_path_factory, pool, candidates):
    """Body-mount compliance alone: the single fit and its profile."""
    folder = _campaign(tmp_path_factory.mktemp("profile") / "roll", {ROLL: K_ROLL}, seed=3)
    problem = _problem(folder, pool)
    f = fit(problem, [candidates["body_mount_compliance"]], [2.0e5], delta0=np.zeros(len(problem.recals)))
    result, jobs = _profiled(problem, f)
    return problem, f, result, jobs


@pytest.fixture(scope="module")
def roll_and_steer(tmp_path_factory, pool, candidates):
    """Body-mount and steering compliance together: the pair fit and its profiles."""
    folder = _campaign(tmp_path_factory.mktemp("profile") / "pair", {ROLL: K_ROLL, STEER: C_STEER}, seed=5)
    problem = _problem(folder, pool)
    f = fit(problem, [candidates["body_mount_compliance"], candidates["steering_compliance"]], [2.0e5, 1.75e-5],
            delta0=np.zeros(len(problem.recals)))
    result, jobs = _profiled(problem, f)
    return problem, f, result, jobs


def _near_threshold(v: P.VariableProfile, bound: float) -> float:
    """Chi-square rise (share of the threshold) of the probe nearest ``bound``, and its distance (share)."""
    value, rise = min(v.points, key=lambda p: abs(math.log(p[0] / bound)))
    return rise / v.threshold, abs(value / bound - 1.0)


def test_single_interval_contains_truth_and_sits_on_the_threshold(roll_only):
    problem, f, result, jobs = roll_only
    (v,) = result.variables
    assert v.key == ROLL
    assert v.low < K_ROLL < v.high, (v.low, v.high)
    assert v.low < f.values[0] < v.high
    assert not v.low_at_limit and not v.high_at_limit
    # the data bound it tightly: a few percent, far inside the plausible range (5e4 .. 1e7)
    assert 1.001 < v.high / v.low < 1.2
    # the bounds are where the chi-square rises by the threshold: a probe within 2 % of each
    # bound rose by 75-125 % of it
    for bound in (v.low, v.high):
        share, distance = _near_threshold(v, bound)
        assert 0.75 <= share <= 1.25 and distance < 0.02, (bound, share, distance)
    # the same threshold as the Gauss-Newton interval (3.84 s2): a near-quadratic chi-square
    # gives about the same width
    lo_gn, hi_gn = f.ci[0]
    if math.isfinite(lo_gn) and math.isfinite(hi_gn):
        assert 0.6 < math.log(v.high / v.low) / math.log(hi_gn / lo_gn) < 1.6
    assert result.evaluations <= MAX_EVALS
    assert jobs == result.evaluations * len(problem.train)


def test_single_bounds_replayed_independently(roll_only):
    """Replayed afresh at each returned bound (the recalibrations re-optimised as the profile
    does it), the chi-square has risen by the threshold, within 25 %."""
    problem, f, result, _ = roll_only
    (v,) = result.variables
    model = P._Model(problem, f)
    lo, hi = model.bounds()
    centre = model.x_of(f.values, f.delta)
    xs = []
    for bound in (v.low, v.high):
        t = math.log(bound) - centre[0]
        x = centre + P._others(f.jacobian, 0, t, centre, lo, hi)
        x[0] = centre[0] + t
        xs.append(x)
    _, chi2s = model.run(xs)
    for c in chi2s:
        assert 0.75 <= (c - result.chi2_centre) / v.threshold <= 1.25, (c - result.chi2_centre, v.threshold)


def test_pair_gets_finite_intervals_containing_both_truths(roll_and_steer):
    problem, f, result, jobs = roll_and_steer
    roll, steer = result.variables
    assert (roll.key, steer.key) == (ROLL, STEER)
    for v, truth in ((roll, K_ROLL), (steer, C_STEER)):
        assert math.isfinite(v.low) and math.isfinite(v.high)
        assert v.low < truth < v.high, (v.key, v.low, v.high)
        assert v.low < v.centre < v.high
        assert not v.low_at_limit and not v.high_at_limit
        assert v.high / v.low < 1.5
    assert result.evaluations <= MAX_EVALS
    assert jobs == result.evaluations * len(problem.train)


def test_profile_intervals_is_deterministic(roll_only):
    """The plain API replays the same probes and returns the same numbers."""
    problem, f, result, _ = roll_only
    again = P.profile_intervals(problem, f, _s2(f, problem), max_evals=MAX_EVALS)
    assert again == [(v.low, v.high) for v in result.variables]


def test_parameter_at_its_range_limit_keeps_the_limit(roll_only, candidates):
    """Damper friction at its lower limit on data without it: the interval includes the limit.

    The hypothesis is given without a Jacobian (the no-Jacobian path: forward differences
    of every variable, recalibrations included, in one batch); the roll stiffness next to it
    keeps a finite interval around the truth.
    """
    problem, single, _, _ = roll_only
    friction = candidates["damper_friction"]
    pair = Fit([candidates["body_mount_compliance"], friction], [single.values[0], friction.main.lower], math.nan,
               single.n, np.array(single.delta))
    before = problem.evaluator.count
    result = P.profile_fit(problem, pair, _s2(single, problem), max_evals=MAX_EVALS)
    roll, damper = result.variables
    assert damper.low_at_limit and damper.low == pytest.approx(friction.main.lower, rel=1e-9)
    assert not damper.high_at_limit and friction.main.lower < damper.high < friction.main.upper
    assert roll.low < K_ROLL < roll.high and not (roll.low_at_limit or roll.high_at_limit)
    assert result.evaluations <= MAX_EVALS
    assert problem.evaluator.count - before == result.evaluations * len(problem.train)


# ------------------------------------------------------------------ the bracketing on known curves (no replay)


def _walk(chi2_of, limit: float, threshold: float = 3.84, evals: int = 6) -> P._Side:
    centre = P._Centre(np.zeros(1), np.zeros(1))
    side = P._Side(0, +1, limit, 0.1, centre, np.zeros((1, 1)))
    for _ in range(evals):
        if side.done(threshold):
            break
        dz = side.next_step(threshold)
        side.points.append((dz, chi2_of(dz)))
    side.finish(threshold)
    return side


def test_side_finds_a_quadratic_bound_in_three_probes():
    # chi2 = (dz / 0.02)^2: the bound is 0.02 * sqrt(3.84) = 0.0392 in z
    side = _walk(lambda dz: (dz / 0.02) ** 2, limit=5.0)
    assert len(side.points) <= 3
    assert side.bound == pytest.approx(0.02 * math.sqrt(3.84), rel=0.03)
    assert not side.at_limit


def test_side_follows_an_asymmetric_profile():
    # A stiffness k = k_hat e^z whose effect goes as 1/k: the residual is A (e^-z - 1), so the
    # chi-square rises fast on the soft side and fades on the stiff side.
    A = 3.0
    soft = _walk(lambda dz: (A * (math.exp(dz) - 1.0)) ** 2, limit=3.0)
    stiff = _walk(lambda dz: (A * (1.0 - math.exp(-dz))) ** 2, limit=3.0)
    assert soft.bound == pytest.approx(math.log(1.0 + math.sqrt(3.84) / A), rel=0.03)
    assert stiff.bound == pytest.approx(-math.log(1.0 - math.sqrt(3.84) / A), rel=0.03)
    assert stiff.bound > 2.0 * soft.bound


def test_side_stops_at_the_range_limit_when_the_data_do_not_bound_it():
    # the effect saturates below the threshold: the bound is the range limit and says so
    side = _walk(lambda dz: (0.5 * (1.0 - math.exp(-dz))) ** 2, limit=1.5, evals=12)
    assert side.at_limit and side.bound == 1.5
    assert len(side.points) <= 4


def test_fitted_value_at_the_range_limit_keeps_the_limit():
    side = P._Side(0, -1, 0.0, 0.1, P._Centre(np.zeros(1), np.zeros(1)), np.zeros((1, 1)))
    assert side.done(3.84)
    side.finish(3.84)
    assert side.at_limit and side.bound == 0.0



def test_refined_finishes_a_fit_stopped_short(roll_only, candidates):
    """A fit stopped after one iteration from a far start, refined (whole Jacobians at every iteration),
    reaches the full fit's optimum: the step the verdict takes before calling a model unexplained."""
    problem, f, _, _ = roll_only
    short = fit(problem, [candidates["body_mount_compliance"]], [8.0e5], delta0=np.zeros(len(problem.recals)),
                max_iterations=1)
    assert short.chi2 > 2.0 * f.chi2   # really stopped short
    better = refined(problem, short)
    assert better.chi2 <= 1.01 * f.chi2
    assert abs(better.values[0] / f.values[0] - 1.0) < 0.03
    assert abs(better.values[0] / K_ROLL - 1.0) < 0.1
    assert better.refined and not f.refined
    assert short.stopped == ITERATION_CAP and f.stopped in (CONVERGED, NO_DESCENT) and f.finished
    # a finished fit is not refitted (no replay); refitting it would gain no more than a converged search's last step
    count = problem.evaluator.count
    assert refined(problem, f) is f and problem.evaluator.count == count
    again = fit(problem, f.candidates, list(f.values), delta0=f.delta, whole=True)
    assert again.chi2 >= f.chi2 - max(2 * RTOL * f.chi2, 2 * ATOL_CHI2)
