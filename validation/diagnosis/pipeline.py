"""The diagnosis, step by step: locate, screen, fit, rank, verdict.

:func:`diagnose` returns a :class:`Diagnosis` that :mod:`.report` writes and
:mod:`.augment` turns into a vehicle file. It reads the recordings and the nominal
vehicle only (never ``truth.toml``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from plant.vehicle import load_vehicle
from replay.simulate import DEFAULT_VEHICLE
from validation.diagnosis import verdict as V
from validation.diagnosis.candidates import mechanism_candidates, recalibrations
from validation.diagnosis.dataset import load_runs, observe, with_holdout
from validation.diagnosis.evaluate import Evaluator
from validation.diagnosis.fit import Fit, baseline, fit, refined
from validation.diagnosis.locate import Finding, limit_findings, locate, noise_floors
from validation.diagnosis.problem import Problem
from validation.diagnosis.profile import profile_fit
from validation.diagnosis.rank import Scored, channel_nrmse, delta_ic, heldout, overdispersion
from validation.diagnosis.screen import project, screen

TOP_FITS = 3              # candidates refitted fully after screening
MIN_SCREEN_SHARE = 0.02   # ... when they project at least this share of the recalibrated chi-square away
CLOSE_SHARE = 0.5         # ... and at least this share of the best candidate's projected drop (rivals only)
SECOND_FITS = 2           # second mechanisms refitted jointly with the first (when the projection scores them alike)
PROFILE_EVALS = 10        # replays of the training set for a named hypothesis's profile-likelihood intervals


@dataclass
class Diagnosis:
    """Everything the report needs."""

    verdict: str
    findings: list[Finding]
    hypotheses: list[Scored]            # ranked; the model's winners first
    winners: list[Scored]
    baseline: Scored
    screens: list
    problem: Problem
    nominal_heldout_nrmse: dict
    suggested_runs: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    vehicle_file: str = DEFAULT_VEHICLE
    s2: float = 1.0
    rejected: list[Scored] = field(default_factory=list)   # winners set aside: their fit stayed above the floor

    @property
    def model(self) -> Scored:
        return self.winners[-1] if self.winners else self.baseline


def diagnose(paths: list[str], vehicle_file: str = DEFAULT_VEHICLE, *, workers: int | None = None,
             pool=None, log=None) -> Diagnosis:
    """Diagnose the recordings ``paths`` (a dataset folder or MCAP files) against ``vehicle_file``."""
    say = log or (lambda msg: None)
    t_start = time.perf_counter()
    runs = with_holdout(load_runs(list(paths)), list(paths))
    observations = [observe(r) for r in runs]
    train = [o for o in observations if o.info.split == "train"]
    hold = [o for o in observations if o.info.split == "holdout"]
    floors = noise_floors(observations)
    nominal = load_vehicle(vehicle_file)
    timings = {}
    with Evaluator(workers, pool) as ev:
        problem = Problem(train, hold, floors, nominal, ev, recalibrations(nominal))
        say(f"diagnose: replaying {len(observations)} runs with the nominal model")
        problem.prepare()
        findings = nominal_findings(problem)
        timings["locate_s"] = time.perf_counter() - t_start
        say("diagnose: fitting the recalibrations alone")
        base = baseline(problem)
        problem.set_reference(base)
        r0 = base.residual[:base.n]
        cands = mechanism_candidates(nominal)
        say(f"diagnose: screening {len(cands)} mechanisms")
        chi2_recal, screens = screen(problem, cands, r0)
        timings["screen_s"] = time.perf_counter() - t_start
        top = screens[0].gain if screens else 0.0
        chosen = [s for s in screens[:TOP_FITS]
                  if s.gain > MIN_SCREEN_SHARE * chi2_recal and s.gain >= CLOSE_SHARE * top]
        say(f"diagnose: fitting {', '.join(s.candidate.name for s in chosen) or 'nothing'}")
        fits = [fit(problem, [s.candidate], list(s.start), delta0=s.delta) for s in chosen]
        timings["fit_s"] = time.perf_counter() - t_start
        # forward step: a second mechanism on top of the best one
        pair = None
        if fits:
            best = min(fits, key=lambda f: f.chi2)
            # A second mechanism is sought only while the residual is still above the floor.
            pair = _second(problem, best, screens) if best.reduced_chi2(len(problem.recals)) > V.EXPLAINED_S2 else None
            if pair is not None:
                say(f"diagnose: fitting {pair.name}")
        all_fits = fits + ([pair] if pair is not None else [])
        s2 = overdispersion([base] + all_fits)
        ho = heldout(problem, [base] + all_fits)
        timings["heldout_s"] = time.perf_counter() - t_start
        nominal_nrmse = channel_nrmse(problem, hold, problem.sims_nominal_holdout) if hold else {}
        scored_base = Scored(base, 0.0, ho[0][0], 0.0, ho[0][1], ho[0][2])
        scored = [_scored(f, held, scored_base, s2) for f, held in zip(all_fits, ho[1:])]
        dx = _decide(problem, scored_base, scored, s2)
        if dx.rejected:   # once: a refined model still above the floor stays rejected
            dx = _refine_rejected(problem, dx, scored_base, scored, say)
        timings["refine_s"] = time.perf_counter() - t_start
        dx.findings, dx.screens, dx.nominal_heldout_nrmse = findings, screens, nominal_nrmse
        dx.vehicle_file = vehicle_file
        say(f"diagnose: profile-likelihood intervals of {', '.join(h.fit.name for h in named(dx)) or 'nothing'}")
        for h in named(dx):
            h.profile = profile_fit(problem, h.fit, dx.s2, max_evals=PROFILE_EVALS)
            # A profile that found a lower point moves the interval there; it still covers the fitted value.
            h.fit.ci = [(min(v.low, x), max(v.high, x)) for v, x in zip(h.profile.variables, h.fit.values)]
            if h.profile.recentred:
                dx.reasons.append(f"{h.fit.name}: the profile found a lower chi-square "
                                  f"({h.profile.chi2_centre:.1f} against {h.profile.chi2_fit:.1f}) at "
                                  + ", ".join(f"{v.key} {v.centre:.4g}" for v in h.profile.variables)
                                  + ": the fit stopped short; the intervals are around that point")
        timings["profile_s"] = time.perf_counter() - t_start
    timings["total_s"] = time.perf_counter() - t_start
    timings["replays"] = ev.count
    dx.timings = timings
    return dx


def _scored(f: Fit, held: tuple, base: Scored, s2: float) -> Scored:
    """``f`` scored against the recalibration-only ``base``: BIC drop and held-out gain (``held``:
    :func:`~.rank.heldout`'s chi-square, NRMSE and sims of ``f``)."""
    chi2_h, nr, sims = held
    gain = 1.0 - chi2_h / base.heldout_chi2 if base.heldout_chi2 > 0 else math.nan
    return Scored(f, delta_ic(f, base.fit, s2), chi2_h, gain, nr, sims)


def _refine_rejected(problem: Problem, dx: Diagnosis, base: Scored, scored: list[Scored], say) -> Diagnosis:
    """Before a model is called unexplained for a fit that stayed above the floor, that fit, if its search
    was cut short (its iteration cap), is :func:`~.fit.refined`, re-scored, and the verdict decided again
    on it. A :attr:`~.fit.Fit.finished` fit is left as it is: a refit would only continue a converged search."""
    h = dx.rejected[-1]
    before = h.fit.reduced_chi2(len(problem.recals))
    if h.fit.finished:
        dx.reasons.insert(1, f"{h.fit.name}: its fit stopped at a reduced chi-square of {before:.2f} on a whole "
                             f"Jacobian ({h.fit.stopped}); not refitted")
        return dx
    say(f"diagnose: refining {h.fit.name} (reduced chi-square {before:.2f})")
    better = refined(problem, h.fit)
    after = better.reduced_chi2(len(problem.recals))
    if not better.refined:
        dx.reasons.insert(1, f"{h.fit.name}: its fit stopped at a reduced chi-square of {before:.2f}; refitted "
                             "with whole Jacobians at every iteration, it found no lower point")
        return dx
    note = (f"{h.fit.name}: its fit stopped at a reduced chi-square of {before:.2f}; refitted with whole "
            f"Jacobians at every iteration: {after:.2f}")
    s2 = overdispersion([base.fit] + [better if s is h else s.fit for s in scored])
    rescored = [_scored(better, heldout(problem, [better])[0], base, s2) if s is h
                else dataclasses.replace(s, delta_ic=delta_ic(s.fit, base.fit, s2), significant=False)
                for s in scored]
    out = _decide(problem, base, rescored, s2)
    out.reasons.insert(1, note)
    return out


def nominal_findings(problem: Problem) -> list[Finding]:
    """Where the nominal replays miss, each recording against its own replay (the splits of a file
    list or a manifest interleave: the replays are held train first, then held out), and the runs
    past the limit."""
    observations = problem.train + problem.holdout
    return (locate(observations, problem.sims_nominal_train + problem.sims_nominal_holdout, problem.floors)
            + limit_findings(observations))


def named(dx: Diagnosis) -> list[Scored]:
    """The hypotheses the verdict names (the model's members, or the ambiguous pair)."""
    return [h for h in dx.hypotheses if h.significant]


def _second(problem: Problem, best: Fit, screens) -> Fit | None:
    """The best second mechanism on top of ``best`` by linear projection, fitted jointly when it helps."""
    r = best.residual[:best.n]
    rr, _ = problem.profile(r, at=best.delta)
    chi2_a = float(rr @ rr)
    s2 = max(1.0, chi2_a / max(r.size - best.k - problem.J_R.shape[1], 1))
    names = {c.name for c in best.candidates}
    options = [project(problem, s.candidate, s.direction, r, chi2_a, at=best.delta) for s in screens
               if s.candidate.name not in names]
    options = sorted((o for o in options if o.gain / s2 - math.log(r.size) > V.SIGNIFICANT_DIC),
                     key=lambda o: -o.gain)
    if not options:
        return None
    # The projection is linear about the first mechanism's optimum; two options it scores alike are
    # both fitted (it ranks a second mechanism on a residual the pair's joint fit will move).
    close = [o for o in options[:SECOND_FITS] if o.gain >= CLOSE_SHARE * options[0].gain]
    fits = [fit(problem, best.candidates + [o.candidate], list(best.values) + list(o.start), delta0=o.delta)
            for o in close]
    return min(fits, key=lambda f: f.chi2)


def _decide(problem: Problem, base: Scored, scored: list[Scored], s2: float) -> Diagnosis:
    s2_base = base.fit.reduced_chi2(len(problem.recals))
    reasons = [f"recalibration only: reduced chi-square {s2_base:.2f} (noise floor = 1)"]
    singles = sorted([s for s in scored if len(s.fit.candidates) == 1], key=lambda s: -s.delta_ic)
    for s in singles:
        s.significant = s.delta_ic > V.SIGNIFICANT_DIC and s.heldout_gain >= V.HELDOUT_MIN_GAIN
    winners: list[Scored] = []
    pairs = [s for s in scored if len(s.fit.candidates) == 2]
    if singles and singles[0].significant:
        winners.append(singles[0])
        if pairs:
            p = pairs[0]
            a = singles[0]
            gain_over_a = 1.0 - p.heldout_chi2 / a.heldout_chi2 if a.heldout_chi2 > 0 else 0.0
            dic = delta_ic(p.fit, a.fit, s2)
            reasons.append(f"{p.fit.name}: BIC drop {dic:.1f} over {a.fit.name}, held-out chi-square "
                           f"{100 * gain_over_a:+.1f} %")
            if dic > V.SIGNIFICANT_DIC and gain_over_a >= V.PAIR_HELDOUT_MIN_GAIN:
                p.significant = True
                winners.append(p)
    elif pairs:
        # Neither mechanism alone holds up on the held-out runs, the two together may: two effects
        # that each distort the other's fit (a single fit pushes the misfits far to mimic the other).
        p = pairs[0]
        reasons.append(f"{p.fit.name}: BIC drop {p.delta_ic:.1f} over recalibration only, held-out chi-square "
                       f"{100 * p.heldout_gain:+.1f} %, where no single mechanism is significant")
        if p.delta_ic > V.SIGNIFICANT_DIC and p.heldout_gain >= V.HELDOUT_MIN_GAIN:
            p.significant = True
            winners.append(p)
    rejected: list[Scored] = []
    final = winners[-1].fit if winners else base.fit
    s2_final = final.reduced_chi2(len(problem.recals))
    reasons.append(f"final model {final.name}: reduced chi-square {s2_final:.2f}")
    suggested = []
    if not winners:
        verdict = "none" if s2_base <= V.EXPLAINED_S2 else "unexplained"
    elif s2_final > V.EXPLAINED_S2:
        verdict = "unexplained"
        reasons.append(f"the best hypothesis leaves the residual at {s2_final:.2f}x the noise variance "
                       f"(> {V.EXPLAINED_S2}): it is not named as the explanation")
        for w in winners:
            w.significant = False
        rejected, winners = winners, []   # the model stays the recalibrations: the augmented vehicle names no rejected mechanism
    else:
        verdict = "identified"
        a = winners[0]
        for other in singles[1:]:
            close = a.delta_ic - other.delta_ic < max(V.AMBIGUOUS_DIC, V.AMBIGUOUS_FRACTION * a.delta_ic)
            if close and other.significant and len(winners) == 1 and len(a.fit.candidates) == 1:
                verdict = "ambiguous"
                suggested += V.separating_runs(a.fit.candidates[0].signature, other.fit.candidates[0].signature)
                reasons.append(f"{a.fit.name} and {other.fit.name} explain the data equally well "
                               f"(BIC {a.delta_ic:.1f} vs {other.delta_ic:.1f})")
    # Only the model's members (or the ambiguous pair) are significant.
    keep = {id(w) for w in winners}
    for s in scored:
        if id(s) not in keep and not (verdict == "ambiguous" and s.significant and len(s.fit.candidates) == 1):
            s.significant = False
    ranked = sorted(scored, key=lambda s: (-(id(s) in keep), -s.delta_ic))
    return Diagnosis(verdict, [], ranked, winners, base, [], problem, {}, list(dict.fromkeys(suggested)),
                     reasons, s2=s2, rejected=rejected)
