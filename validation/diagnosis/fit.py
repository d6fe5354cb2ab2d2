"""Nonlinear least squares of candidate mechanisms together with the misfit parameters.

A hypothesis is fitted over its mechanisms' own parameters (log-scaled when positive,
bounded by their plausible ranges) *and* the recalibration log factors together, by a
Levenberg-Marquardt search whose Jacobian is a forward finite difference. The
recalibrations carry their priors (:meth:`Problem.recal_sigma`) as
extra residual rows. Fitting them jointly and nonlinearly is what keeps a misfit from
being mistaken for a mechanism: a recalibration linearised at the nominal vehicle
mispredicts a near-limit run by many noise floors, and the mechanism then soaks it up.

Every evaluation replays every training run; the Jacobian's columns and the trial
steps of one iteration each go to the evaluator in one batch, so they run in parallel.
The search stops when the chi-square falls by less than :data:`RTOL` (or
:data:`ATOL_CHI2`) in one iteration on a whole Jacobian (an iteration on the reference's
recalibration columns that fails or converges is taken again on the whole one, even past the
cap: :func:`_after_iteration`), or after :data:`MAX_ITERATIONS` unless it is still
falling fast above the floor (then up to :data:`EXTRA_ITERATIONS` more: a large effect
fitted from a baseline that had pushed a misfit to its limit walks a long valley back).

The step is taken on a Jacobian whose switched rows (the samples of an ESC run's modelled
pressures) are left out of every column that has motion content (:func:`_step_jacobian`):
a parameter moves a pressure switch by whole 1 ms controller steps, so a forward difference
there is mostly the jump of a switch, not a slope (on the 12-run bench campaign the
recalibrations' columns from steps of 0.5 %, 1 % and 2 % agree to a cosine of only 0.70-0.97
for four of the five, their motion rows alone to 0.98-0.9997; nearly all of the difference is
in the pressure rows, which hold 51-61 % of those four columns' square norm). Left in, that
jump inflates ``J'J`` and shortens every step: the fit crawled (the 4x and 8x steps won) and
stopped short. The chi-square that accepts a step keeps every row. So a column with motion
content replays an ESC run's motion alone (its pressure rows are left out anyway): a Jacobian
costs no closed-loop ESC replay except for brake hydraulics' columns. The final Jacobian's
columns are completed by the pressure replays at the same points (:meth:`_Model.completed`),
so the intervals and the profile read the whole forward difference. A measurement variable's
column (a sensor's offset, lag or gravity share) is the centre's replay seen through another
instrument: it is evaluated with every point (:meth:`_Model.evaluate`) and costs no replay.

The difference steps are 0.4 % of a mechanism variable and 0.2 % of a recalibration factor. Near
the limit the replay is smooth on a finer scale than steps of 1-2 % resolve: on the proof's pair
tire relaxation + aero drag, whose training runs spin, the fit with such steps crawled along a
valley (1.70e6 -> stopped), and from the same point whole Jacobians at a fifth of those steps
reached 1.8e4 in four iterations (the true vehicle's chi-square: 2.5e4). On the 12-run bench case
the finer steps reach the same optimum (body mounts 2.5003e5 against 2.5005e5) in fewer replays.
A hypothesis the verdict would reject only because its fit stayed above the floor, when its
search was cut short by the iteration cap, is :func:`refined` first: fitted again from where it
stopped with whole Jacobians at every iteration (no reference columns).

Confidence intervals here are the Gauss-Newton (linearised) ones from the final
Jacobian, with the recalibrations' directions projected out and the residual variance
scaled to the fit's reduced chi-square; :mod:`.profile` replaces them with profile-
likelihood intervals for the hypotheses the verdict names.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from validation.diagnosis.candidates import Candidate
from validation.diagnosis.dataset import SWITCHED_CHANNELS
from validation.diagnosis.evaluate import PRESSURE_PATH_MECHANISMS
from validation.diagnosis.problem import Problem
from validation.diagnosis.verdict import EXPLAINED_S2

MAX_ITERATIONS = 10
EXTRA_ITERATIONS = 10     # ... and up to this many more while the fit is still falling fast (the last step took
STILL_FALLING = 0.05      # more than this share of the chi-square) between the verdict's "explained" line and
EXTEND_BELOW_S2 = 100.0   # this reduced chi-square (farther, the hypothesis is wrong, not unfinished)
BASELINE_ITERATIONS = 2   # a misfit-only fit still far above the floor after this many is only the reference ...
BASELINE_FAR_S2 = 10.0    # ... (reduced chi-square above this); nearer, it goes on: "none" is decided on it
RTOL = 1e-3              # chi-square drop (relative, or absolute: ATOL_CHI2) below which the search stops
ATOL_CHI2 = 2.0
CI_Z = 1.96              # 95 %
CONVERGED, NO_DESCENT, ITERATION_CAP, FAR = "converged", "no descent", "iteration cap", "far"   # Fit.stopped
FINISHED = (CONVERGED, NO_DESCENT)   # stops on a whole Jacobian
RETRY = "retry"          # an iteration on the reference's columns to take again on the whole Jacobian
TRIAL_DAMPING = 1e-3     # Marquardt damping (relative to diag(J'J)) of the step
TRIAL_SCALES = (1.0, 2.0)        # multiples of the step tried per iteration, in one batch (a large residual
                                 # makes Gauss-Newton steps short: the curvature it leaves out is big)
SHORT_SCALES = (0.25, 0.5)       # ... and, when both overshoot, these
LONG_SCALES = (4.0, 8.0)         # ... and, when the longest wins, these (a step from the reference's stale
                                 # recalibration columns falls short all along a valley of correlated
                                 # parameters: steering compliance against cornering stiffness)
MECH_FD_STEP = 0.004     # forward-difference steps: small, since the replay is smooth in every parameter on a finer
RECAL_FD_STEP = 0.002    # scale than 1-2 % steps resolve near the limit, and curvature is large (module docstring)
TRUST_LOG = 0.5          # one step's trust region of a log-scaled mechanism variable
MOTION_SHARE = 0.01      # a Jacobian column with more than this share of its square norm in the motion's rows
                         # is stepped on those rows alone (see the module docstring)


@dataclass
class Fit:
    """A fitted hypothesis: one or more mechanisms plus the recalibrations."""

    candidates: list[Candidate]
    values: list[float]                    # SI, the variables of all candidates in order
    chi2: float                            # including the recalibration prior rows
    n: int                                 # residual samples (without the prior rows)
    delta: np.ndarray                      # recalibration log factors
    ci: list[tuple[float, float]] = field(default_factory=list)
    residual: np.ndarray | None = None
    evaluations: int = 0
    jacobian: np.ndarray | None = None     # d(residual)/d(z, delta) at the optimum (prior rows included)
    sims: list | None = None               # the training replays at the optimum
    refined: bool = False                  # the optimum is :func:`refined`'s (whole Jacobians), not the first fit's
    stopped: str = ITERATION_CAP           # why the search stopped: CONVERGED or NO_DESCENT (on a whole
                                           # Jacobian), ITERATION_CAP (the default: not known to be
                                           # finished), or FAR (``far_after``)

    @property
    def finished(self) -> bool:
        """The search stopped on a whole Jacobian: refitting would only continue a converged search."""
        return self.stopped in FINISHED

    @property
    def name(self) -> str:
        return " + ".join(c.name for c in self.candidates) or "recalibration only"

    @property
    def k(self) -> int:
        return len(self.values)

    def variables(self):
        return [v for c in self.candidates for v in c.variables]

    def vehicle(self, problem: Problem, *, recalibrated: bool = True):
        v = problem.nominal
        i = 0
        for c in self.candidates:
            n = len(c.variables)
            v = c.vehicle(v, self.values[i:i + n])
            i += n
        return problem.recalibrated(v, self.delta) if recalibrated else v

    def reduced_chi2(self, n_recal: int) -> float:
        return self.chi2 / max(self.n - self.k - n_recal, 1)


def baseline(problem: Problem) -> Fit:
    """The recalibration-only hypothesis (fitted nonlinearly like any other)."""
    return fit(problem, [], [], far_after=BASELINE_ITERATIONS)


def fit(problem: Problem, candidates: list[Candidate], start: list[float], *,
        delta0: np.ndarray | None = None, max_iterations: int = MAX_ITERATIONS,
        far_after: int | None = None, whole: bool = False) -> Fit:
    """Fit ``candidates`` jointly with the recalibrations from ``start`` (SI values of all their variables).

    Parameters
    ----------
    delta0 : ndarray, optional
        Starting recalibration log factors (default: the problem's reference, the
        recalibration-only fit when there is one).
    far_after : int, optional
        Stop after this many iterations while the reduced chi-square is above
        :data:`BASELINE_FAR_S2` (a fit only needed as a reference far from the floor).
    whole : bool
        Whole Jacobians at every iteration (no reference columns): :func:`refined`.
    """
    candidates, start = _library_order(candidates, start)
    variables = [v for c in candidates for v in c.variables]
    k, nR = len(variables), len(problem.recals)
    r_lo, r_hi = problem.recal_bounds
    lo = np.concatenate([[v.z_bounds[0] for v in variables], r_lo])
    hi = np.concatenate([[v.z_bounds[1] for v in variables], r_hi])
    d0 = problem.delta_ref if delta0 is None else np.asarray(delta0, dtype=float)
    z = np.clip(np.concatenate([[v.to_z(x) for v, x in zip(variables, start)], d0[:nR]]), lo + 1e-9, hi - 1e-9)
    steps = np.array([MECH_FD_STEP if v.log else MECH_FD_STEP * max(abs(v.typical), 0.01) for v in variables]
                     + [math.log1p(RECAL_FD_STEP)] * nR)
    # Trust region of one step: a mechanism's factor e^0.5 (or half its typical value), a recalibration's
    # prior sigma; a step from stale columns may otherwise fly to a range limit and crawl back.
    region = np.concatenate([[TRUST_LOG if v.log else TRUST_LOG * max(abs(v.typical), 0.01) for v in variables],
                             problem.recal_sigma])
    model = _Model(problem, candidates, variables, steps, hi)
    r, sims = model.evaluate([z])[0]
    cost = float(r @ r)
    J = None
    reference = _reference_columns(problem, k) if k and not whole else None
    falling = math.inf   # share of the chi-square the last accepted step took
    stopped, retry = ITERATION_CAP, False
    for iteration in range(max_iterations + EXTRA_ITERATIONS):
        s2 = cost / max(r.size - k - nR, 1)
        if far_after is not None and iteration >= far_after and s2 > BASELINE_FAR_S2:
            stopped = FAR
            break
        if iteration >= max_iterations and not retry and not (falling > STILL_FALLING
                                                              and EXPLAINED_S2 < s2 < EXTEND_BELOW_S2):
            break
        # The recalibrations' columns are the reference fit's while they serve (they hardly depend
        # on the mechanism): an iteration then costs a replay per mechanism variable, not per variable.
        on_reference = reference is not None
        J = model.jacobian(z, r, steps, hi, only=k if on_reference else None, rest=reference)
        J_step = _step_jacobian(J, model.smooth_rows)
        gn = _bounded(_step(J_step, r, TRIAL_DAMPING), region)
        trials = [np.clip(z + f * gn, lo, hi) for f in TRIAL_SCALES]
        results = model.evaluate(trials)
        costs = [float(rt @ rt) for rt, _ in results]
        if min(costs) >= cost:   # overshot: shorter and more damped steps before giving up
            trials += [np.clip(z + f * gn, lo, hi) for f in SHORT_SCALES] + [np.clip(z + _step(J_step, r, 1.0), lo, hi)]
        elif int(np.argmin(costs)) == len(costs) - 1:
            trials += [np.clip(z + _bounded(f * gn, region), lo, hi) for f in LONG_SCALES]
        if len(trials) > len(results):
            results = model.evaluate(trials)
            costs = [float(rt @ rt) for rt, _ in results]
        best = int(np.argmin(costs))
        won = best if costs[best] < cost else None
        drop = cost - costs[best] if won is not None else 0.0
        if won is not None:
            falling = drop / cost
            z, (r, sims), cost = trials[best], results[best], costs[best]
        stop, keep = _after_iteration(on_reference, won, drop, cost)
        if stop in FINISHED:
            stopped = stop
            break
        retry = stop == RETRY   # even past the iteration cap
        if not keep:
            reference = None
    J = model.completed(J)
    n = r.size - nR
    result = Fit(list(candidates), [v.from_z(float(x)) for v, x in zip(variables, z[:k])], cost, n,
                 np.array(z[k:]), [], r, model.count, J, sims, stopped=stopped)
    result.ci = intervals(result, variables, z, nR)
    return result


def _after_iteration(on_reference: bool, won: int | None, drop: float, cost: float) -> tuple[str | None, bool]:
    """What the search does after an iteration: (CONVERGED or NO_DESCENT: it stops; RETRY: it takes
    the iteration again on the whole Jacobian, even past the iteration cap; None: it goes on), and
    whether the reference's recalibration columns still serve the next Jacobian.

    ``won`` is the index of the trial step that lowered the chi-square (None: none did), ``drop``
    by how much, to ``cost``. A search stops only on a whole Jacobian: an iteration on the
    reference's stale columns that fails, or converges, is taken again on the whole one (a short
    step that won on them with a small drop once stopped a steering-compliance fit at half its value).
    """
    if won is None:
        return (RETRY if on_reference else NO_DESCENT), False
    if drop < RTOL * cost or drop < ATOL_CHI2:
        return (RETRY if on_reference else CONVERGED), False
    # A step other than 1x/2x won (a long one along a valley, or a short one after an overshoot):
    # the reference's columns mislead; take the whole Jacobian from here on.
    return None, on_reference and won < len(TRIAL_SCALES)


def refined(problem: Problem, f: Fit) -> Fit:
    """``f`` fitted again from its optimum with whole Jacobians at every iteration; the better of
    the two (its ``evaluations`` count both). A :attr:`Fit.finished` fit (its search stopped on a
    whole Jacobian) is returned as it is: a refit would only continue a converged search."""
    if f.finished:
        return f
    again = fit(problem, f.candidates, list(f.values), delta0=f.delta, whole=True)
    if again.chi2 < f.chi2:
        return dataclasses.replace(again, evaluations=f.evaluations + again.evaluations, refined=True)
    return dataclasses.replace(f, evaluations=f.evaluations + again.evaluations)


class _Model:
    """The residual of a hypothesis at ``z`` = (mechanism variables, recalibration log factors)."""

    def __init__(self, problem: Problem, candidates, variables, steps=None, upper=None):
        self.problem, self.candidates, self.variables = problem, candidates, variables
        self.k = len(variables)
        # A measurement variable's forward difference is the same replay seen through another
        # instrument: it rides along with every point evaluated (:meth:`evaluate`), at no replay.
        measured = [i for i, c in enumerate(c for c in candidates for _ in c.variables) if c.kind == "measurement"]
        self._free_columns = [] if steps is None else [(i, float(steps[i]), float(upper[i])) for i in measured]
        self.count = 0
        self._cache: dict = {}
        # the switched samples' rows, and the prior rows (smooth)
        self.smooth_rows = np.concatenate([~problem.switched_rows(problem.train), np.ones(len(problem.recals), bool)])
        # Columns whose variables act on the modelled pressures' path alone (brake hydraulics) need an
        # ESC run's pressure replay; every other column's pressure rows the step leaves out anyway.
        self.pressure_columns = [c.name in PRESSURE_PATH_MECHANISMS for c in candidates for _ in c.variables]
        self.pressure_columns += [False] * len(problem.recals)
        self._columns = None   # the last forward difference's points, parts, steps and centre
        if not candidates and problem.sims_reference_train and problem.delta_ref is not None:
            # the reference vehicle's training replays are known (the nominal's, before the baseline fit)
            self._cache[(_key(problem.delta_ref), "all")] = problem.sims_reference_train

    def vehicle(self, z):
        p, v, i = self.problem, self.problem.nominal, 0
        for c in self.candidates:
            n = len(c.variables)
            v = c.vehicle(v, [var.from_z(float(x)) for var, x in zip(c.variables, z[i:i + n])])
            i += n
        return p.recalibrated(v, np.asarray(z[self.k:]))

    def evaluate(self, zs) -> list[tuple[np.ndarray, list]]:
        """Residuals (with the prior rows) and training sims at each ``z``, new ones in one batch."""
        zs = [np.asarray(z, dtype=float) for z in zs]
        riders = [self._column_point(z, i, h, upper) for z in zs for i, h, upper in self._free_columns]
        own = {_key(z) for z in zs}
        free = {_key(z) for z in riders} - own
        free = {key for key in free if self._cached((key, "all")) is None}
        sims = self._replayed(zs + riders, ["all"] * (len(zs) + len(riders)))[:len(zs)]
        self.count -= len(free)   # no replay of their own
        return [(self._residual(z, s), s) for z, s in zip(zs, sims)]

    @staticmethod
    def _column_point(z, i: int, h: float, upper: float):
        """The point of ``z``'s forward difference in variable ``i`` (toward the range's inside)."""
        zi = np.array(z, dtype=float)
        zi[i] += h if zi[i] + h <= upper else -h
        return zi

    def _replayed(self, zs, parts) -> list[list[dict]]:
        """Training sims of each ``z`` (of its part of an ESC run, :data:`~.evaluate.PARTS`), new ones in one batch.

        An ESC run's motion is the same replay in ``all`` as in ``motion``: a ``motion`` request is
        served from an ``all`` one at the same point, unless one of that point's replays raised (an
        ``all`` job is then NaN in the motion too, where a ``motion`` job may not be)."""
        keys = [(_key(z), part) for z, part in zip(zs, parts)]
        new = list(dict.fromkeys(key for key in keys if self._cached(key) is None))
        if new:
            p = self.problem
            out = p.evaluator.run([self.vehicle(np.array(z)) for z, _ in new], p.train, parts=[q for _, q in new])
            self.count += len(new)
            self._cache.update(zip(new, out))
        return [self._cached(key) for key in keys]

    def _cached(self, key):
        if key in self._cache:
            return self._cache[key]
        whole = self._whole(key[0]) if key[1] == "motion" else None
        if whole is None:
            return None
        return [sims if ob.info.esc == "off" else {c: x for c, x in sims.items() if c not in SWITCHED_CHANNELS}
                for ob, sims in zip(self.problem.train, whole)]

    def _whole(self, key):
        """The ``all`` replays at ``key`` when they hold an ESC run's motion as a ``motion`` job would:
        none of its runs raised (every channel NaN, :func:`~.evaluate.replay_variants`)."""
        whole = self._cache.get((key, "all"))
        if whole is None or any(ob.info.esc != "off" and not any(np.isfinite(x).any() for x in sims.values())
                                for ob, sims in zip(self.problem.train, whole)):
            return None
        return whole

    def _residual(self, z, sims) -> np.ndarray:
        p = self.problem
        prior = np.asarray(_key(z)[self.k:]) / p.recal_sigma
        return np.concatenate([p.vector(p.train, sims), prior])

    def jacobian(self, z, r, steps, upper, only: int | None = None, rest: np.ndarray | None = None) -> np.ndarray:
        """Forward-difference Jacobian at ``z``; with ``only``, just the first ``only`` columns, the
        others taken from ``rest``. An ESC run's pressure rows are the centre's (a zero difference)
        in the columns that are not :attr:`pressure_columns`; :meth:`completed` replays them."""
        if only is not None:
            return np.column_stack([self.jacobian(z, r, steps[:only], upper, None, None)[:, :only], rest])
        points, hs = [], []
        for i, h in enumerate(steps):
            zi = np.array(z, dtype=float)
            h = h if zi[i] + h <= upper[i] else -h   # stay inside the plausible range
            zi[i] += h
            points.append(zi)
            hs.append(h)
        parts = ["all" if self.pressure_columns[i] else "motion" for i in range(len(points))]
        centre = self._replayed([z], ["all"])[0]
        columns = []
        for zi, part, h, sims in zip(points, parts, hs, self._replayed(points, parts)):
            full = sims if part == "all" else [{**c, **s} for c, s in zip(centre, sims)]
            columns.append((self._residual(zi, full) - r) / h)
        self._columns = (points, parts, hs, r)
        return np.column_stack(columns)

    def completed(self, J: np.ndarray | None) -> np.ndarray | None:
        """``J`` (the last :meth:`jacobian`) with the ESC runs' pressure rows of its motion columns
        replayed: the intervals and the profile's linear model read the whole Jacobian."""
        p = self.problem
        braked = [j for j, ob in enumerate(p.train) if ob.info.esc != "off"]
        if J is None or self._columns is None or not braked:
            return J
        points, parts, hs, r = self._columns
        motion = [i for i, part in enumerate(parts) if part == "motion"]
        whole = [i for i in motion if self._whole(_key(points[i])) is not None]
        motion = [i for i in motion if i not in whole]
        if not motion and not whole:
            return J
        pressures = p.evaluator.run([self.vehicle(np.array(_key(points[i]))) for i in motion], [p.train[j] for j in braked],
                                    parts="pressures") if motion else []
        self.count += len(motion)
        J = J.copy()
        for i in whole:   # replayed whole already (a measurement variable's column rode along with its centre)
            J[:, i] = (self._residual(points[i], self._cache[(_key(points[i]), "all")]) - r) / hs[i]
        for i, replayed in zip(motion, pressures):
            full = list(self._replayed([points[i]], ["motion"])[0])
            for j, sims in zip(braked, replayed):
                full[j] = {**full[j], **sims}
            J[:, i] = (self._residual(points[i], full) - r) / hs[i]
        return J


def _key(z) -> tuple:
    """``z`` as the replays see it (and the cache keys it): rounded to 1e-12."""
    return tuple(np.round(np.asarray(z, dtype=float), 12))


def _reference_columns(problem: Problem, k: int) -> np.ndarray | None:
    """d(residual)/d(recalibration) of the reference fit, prior rows included (None without one)."""
    if problem.J_R is None or not problem.J_R.size:
        return None
    nR = problem.J_R.shape[1]
    return np.vstack([-problem.J_R, np.diag(1.0 / problem.recal_sigma)])


def _step_jacobian(J: np.ndarray, smooth: np.ndarray) -> np.ndarray:
    """``J`` with the rows not ``smooth`` zeroed in each column that has motion content (more than
    :data:`MOTION_SHARE` of its square norm in the smooth rows); a column without (brake hydraulics:
    the pressures alone) keeps them."""
    if smooth.all():
        return J
    motion = np.einsum("ij,ij->j", J[smooth], J[smooth])
    total = np.einsum("ij,ij->j", J, J)
    cut = motion > MOTION_SHARE * total
    if not cut.any():
        return J
    out = J.copy()
    out[np.ix_(~smooth, cut)] = 0.0
    return out


def _bounded(dz: np.ndarray, region: np.ndarray) -> np.ndarray:
    """``dz`` shortened (direction kept) so that no variable moves more than its ``region``."""
    ratio = float(np.max(np.abs(dz) / region)) if dz.size else 0.0
    return dz / ratio if ratio > 1.0 else dz


def _step(J: np.ndarray, r: np.ndarray, damping: float) -> np.ndarray:
    """Marquardt step minimising ``|r + J dz|`` with damping ``damping * diag(J'J)``."""
    A = J.T @ J
    d = np.diag(A).copy()
    d[d <= 0] = 1.0
    try:
        return np.linalg.solve(A + damping * np.diag(d), -J.T @ r)
    except np.linalg.LinAlgError:
        return np.zeros(J.shape[1])


def _library_order(candidates, start):
    """Candidates (and their start values) in the library's order: the plant applies output models
    in stage order and refuses tables listed otherwise."""
    from plant.mechanisms import ORDER

    pieces, i = [], 0
    for c in candidates:
        n = len(c.variables)
        pieces.append((ORDER.index(c.name) if c.name in ORDER else len(ORDER), c, list(start[i:i + n])))
        i += n
    pieces.sort(key=lambda p: p[0])
    return [p[1] for p in pieces], [x for p in pieces for x in p[2]]


def intervals(result: Fit, variables, z, n_recal: int) -> list[tuple[float, float]]:
    """Gauss-Newton 95 % intervals (SI) of the mechanism variables from the final Jacobian.

    The recalibrations are free in the fit, so their columns are projected out
    (the interval of a mechanism parameter is the one left once the misfits have
    taken what they can).
    """
    k = len(variables)
    J, rr = result.jacobian, result.residual
    if J is None or k == 0:
        return [(math.nan, math.nan)] * k
    Jm, JR = J[:, :k], J[:, k:]
    if JR.shape[1]:
        coef, *_ = np.linalg.lstsq(JR, Jm, rcond=None)
        Jm = Jm - JR @ coef
    s2 = max(1.0, result.reduced_chi2(n_recal))
    try:
        cov = s2 * np.linalg.inv(Jm.T @ Jm)
    except np.linalg.LinAlgError:
        return [(math.nan, math.nan)] * k
    out = []
    for i, v in enumerate(variables):
        sd = math.sqrt(max(cov[i, i], 0.0))
        a, b = max(z[i] - CI_Z * sd, v.z_bounds[0]), min(z[i] + CI_Z * sd, v.z_bounds[1])
        out.append((v.from_z(a), v.from_z(b)))
    return out
