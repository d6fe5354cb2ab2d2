"""Rank hypotheses: information criterion on the training runs, held-out improvement, intervals.

The criterion is BIC with the noise floor as sigma, ``chi2 / s2 + k ln N``, where ``s2``
is the best hypothesis's reduced chi-square when it exceeds 1 (a quasi-likelihood
correction: residual that is still structured, or correlated samples, must not make
every small improvement look decisive). ``delta_ic`` is the drop against the
recalibration-only hypothesis (positive = better). The held-out score is the chi-square
of the held-out runs replayed with each hypothesis's full vehicle (mechanisms at their
fitted values, recalibrations applied), against the recalibration-only vehicle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from validation.compare.metrics import nrmse
from validation.diagnosis.fit import Fit
from validation.diagnosis.problem import Problem


@dataclass
class Scored:
    """A fitted hypothesis with its scores."""

    fit: Fit
    delta_ic: float = 0.0
    heldout_chi2: float = math.nan
    heldout_gain: float = math.nan          # 1 - chi2 / chi2(recalibration only), held out
    heldout_nrmse: dict = field(default_factory=dict)
    heldout_sims: list = field(default_factory=list)
    significant: bool = False
    profile: object = None                  # profile.ProfileResult of a named hypothesis (its intervals)


def overdispersion(fits: list[Fit]) -> float:
    best = min(fits, key=lambda f: f.chi2)
    return max(1.0, best.chi2 / max(best.n - best.k, 1))


def delta_ic(f: Fit, ref: Fit, s2: float) -> float:
    """BIC drop of ``f`` against ``ref`` (positive: ``f`` is better)."""
    return (ref.chi2 - f.chi2) / s2 - (f.k - ref.k) * math.log(max(f.n, 2))


def heldout(problem: Problem, fits: list[Fit]) -> list[tuple[float, dict, list]]:
    """Held-out chi-square, per-channel NRMSE and sims of each fit's full vehicle."""
    if not problem.holdout:
        return [(math.nan, {}, []) for _ in fits]
    vehicles = [f.vehicle(problem) for f in fits]
    out = problem.evaluator.run(vehicles, problem.holdout)
    result = []
    for sims in out:
        r = problem.vector(problem.holdout, sims)
        result.append((float(r @ r), channel_nrmse(problem, problem.holdout, sims), sims))
    return result


def channel_nrmse(problem: Problem, observations, sims) -> dict[str, float]:
    """Mean over runs of each channel's NRMSE (recording range), fraction."""
    out = {}
    for c in problem.channels:
        vals = []
        for ob, sim in zip(observations, sims):
            if c in ob.values:
                s = sim[c]
                ok = np.isfinite(s)
                vals.append(nrmse(ob.values[c][ok], s[ok]) if ok.sum() > 2 else math.inf)
        if vals:
            out[c] = float(np.mean(vals))
    return out
