"""Cheap screening: output sensitivities and a linearised least-squares projection.

Each mechanism is switched on once at its typical value (the *probe*) on the reference
vehicle (the nominal with the recalibration-only fit's factors) and replayed on the
training runs; its output change ``d`` (in noise floors) is the mechanism's direction
in residual space. The reference residual ``r`` is projected on ``[J_R, d]`` together
with the recalibration sensitivities ``J_R``: the coefficient ``alpha`` is how much of
the probe the data ask for, and the drop in chi-square against the recalibration-only
fit is the candidate's score. ``alpha`` gives the first estimate of the main parameter
(``alpha * typical``, or ``typical / alpha`` for a stiffness). A probe of a mechanism that acts
on the vehicle replays an ESC run's motion alone (:func:`probe_part`), as the fit's columns do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from validation.diagnosis.candidates import Candidate
from validation.diagnosis.evaluate import PRESSURE_PATH_MECHANISMS
from validation.diagnosis.problem import Problem

MIN_ALPHA = 0.02   # a projected amount below this is "not asked for"


@dataclass
class Screen:
    """A candidate's screening result."""

    candidate: Candidate
    direction: np.ndarray       # output change of the probe, noise floors (train vector)
    alpha: float
    chi2: float                 # projected chi-square with the candidate
    gain: float                 # chi-square drop against recalibration only
    start: tuple                # first parameter estimate (SI)
    delta: np.ndarray | None = None   # recalibration log factors the projection asks for with it

    def to_json(self) -> dict:
        return {"name": self.candidate.name, "alpha": self.alpha, "projected_chi2_drop": self.gain,
                "start": {v.key: x for v, x in zip(self.candidate.variables, self.start)}}


def first_estimate(c: Candidate, alpha: float) -> tuple:
    """Main parameter from the projected amount ``alpha`` of the probe (within its bounds)."""
    var = c.main
    a = max(alpha, MIN_ALPHA) if var.log else alpha
    x = var.typical * a if c.grows > 0 else var.typical / a
    return (float(min(max(x, var.lower), var.upper)),)


def screen(problem: Problem, candidates: list[Candidate], residual: np.ndarray) -> tuple[float, list[Screen]]:
    """Project ``residual`` (train vector) on each candidate's direction with the recalibrations.

    Returns
    -------
    chi2_recal : float
        Chi-square with the recalibrations only.
    screens : list of Screen
        Sorted by chi-square drop, largest first.
    """
    r0, _ = problem.profile(residual)
    chi2_recal = float(r0 @ r0)
    reference = problem.reference_vehicle()
    vehicles = [c.vehicle(reference, c.probe()) for c in candidates]
    parts = [probe_part(c) for c in candidates]
    out = problem.evaluator.run(vehicles, problem.train, parts=parts)
    ref = problem.sims_reference_train
    base = problem.sim_vector(problem.train, ref, diverged=np.nan)
    screens = []
    for c, part, sims in zip(candidates, parts, out):
        if part == "motion":   # the modelled pressures as the reference's: no change there
            sims = [{**r, **s} for r, s in zip(ref, sims)]
        d = probe_direction(problem.sim_vector(problem.train, sims, diverged=np.nan), base)
        screens.append(project(problem, c, d, residual, chi2_recal))
    screens.sort(key=lambda s: -s.gain)
    return chi2_recal, screens


def probe_part(c: Candidate) -> str:
    """What a probe replays of an ESC run: its motion alone, as the fit's Jacobian columns do
    (:mod:`.fit`: a forward difference of the modelled pressures is mostly a switch's jump), except
    for a mechanism on the pressures' path and a measurement mechanism (the measurement probes
    share one whole replay of the reference plant, seen through each one's instrument)."""
    return "all" if c.kind == "measurement" or c.name in PRESSURE_PATH_MECHANISMS else "motion"


def probe_direction(probe: np.ndarray, base: np.ndarray) -> np.ndarray:
    """The probe's output change; NaN where its replay diverged and the reference's did not (it then has
    no direction: read as 0, a diverged sample made the direction minus the reference, and it projected)."""
    return np.where(np.isnan(probe) & ~np.isnan(base), np.nan, np.nan_to_num(probe) - np.nan_to_num(base))


def project(problem: Problem, c: Candidate, d: np.ndarray, residual: np.ndarray, chi2_ref: float,
            at: np.ndarray | None = None) -> Screen:
    """Linearised projection of ``residual`` (evaluated at recalibration ``at``) on ``d``."""
    if not np.any(d) or not np.all(np.isfinite(d)):
        return Screen(c, d, 0.0, chi2_ref, 0.0, c.probe())
    rr, delta = problem.profile(residual, d[:, None], at=at)
    alpha = float(delta[-1])
    if c.main.log and alpha <= MIN_ALPHA:
        # A positive-only mechanism asked for "less than none": it explains nothing.
        return Screen(c, d, alpha, chi2_ref, 0.0, c.probe())
    chi2 = float(rr @ rr)
    gain = chi2_ref - chi2
    return Screen(c, d, alpha, chi2, gain if math.isfinite(gain) else 0.0, first_estimate(c, alpha),
                  delta[:-1])
