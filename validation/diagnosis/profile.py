"""Profile-likelihood confidence intervals of a fitted hypothesis's mechanism parameters.

The objective is the fit's own: the training chi-square ``chi2(x) = |rr(x)|^2`` with
``x = (z, delta)``, ``z`` the mechanisms' variables in their fit scale (log for a positive
parameter such as a mount stiffness, linear for a signed one such as a sensor offset) and
``delta`` the recalibration log factors, ``rr`` the normalised residual of the training runs
replayed with that vehicle followed by the recalibration prior rows ``delta / recal_sigma``
(as :mod:`.fit` builds it). The 95 % interval of a mechanism variable is the set of its
values where the *profile* (every other variable, recalibrations included, re-optimised)
stays within ``s2 * chi2.ppf(0.95, 1)`` (3.84 ``s2``) of the minimum, ``s2`` being the
over-dispersion (the best hypothesis's reduced chi-square, floored at 1) the caller
passes. Unlike the Gauss-Newton interval it follows the true, possibly asymmetric,
chi-square along the variable (a stiffness's interval is wider on the stiff side, where
its effect fades) and it needs no invertible Jacobian (two overlapping mechanisms).

Method, within a budget of replays of the training set (each probe replays every training
run; all the probes of a round are one :meth:`Evaluator.run` call, so they share the pool):

1. *The linear model*: the fit's final Jacobian of ``rr`` in ``x`` (``Fit.jacobian``; when
   the fit has none, forward differences, one batched call). It gives each variable's
   Gauss-Newton half-width (the first step) and the linearised inner optimisation: at a
   probe of variable ``i`` every other variable takes the Gauss-Newton step that answers
   the move of ``i`` (bounded by its range: a variable at its range limit stays there), and
   the true chi-square is replayed there. When the linear model says the fit stopped short of its
   optimum (a joint fit that ran out of iterations), its full Gauss-Newton step is replayed
   first and becomes the centre if it is lower.
2. Each side of each variable is bracketed and refined on ``g = sqrt(chi2 - chi2_centre)``,
   which is linear in the distance from the optimum for a quadratic chi-square: a secant
   through the outermost probes (aiming 5 % past the threshold) while unbracketed, never
   more than 4x the farthest probe; regula falsi once bracketed. A side is done when a probe
   lands within 5 % of the threshold in ``g`` (10 % in chi-square), when its bracket is that
   tight, or at the range limit. A probe lower than the centre by more than 5 % of the
   threshold becomes the centre (at most twice) and the sides start again from it.
3. The bound is the linear interpolation of ``g`` between the bracketing probes. When the
   chi-square stays below the threshold up to the variable's plausible range limit (or the
   fitted value is at the limit), the bound **is the range limit**: the data do not bound
   the parameter on that side. When the budget runs out unbracketed, the bound is the
   secant's extrapolation (an unprobed side: its Gauss-Newton half-width), clipped to the
   range limit.

The linearised inner optimisation can only overestimate the profile chi-square, so a
strongly nonlinear pair gets intervals somewhat narrower than the exact profile's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import lsq_linear
from scipy.stats import chi2 as chi2_dist

from validation.diagnosis.fit import MECH_FD_STEP, RECAL_FD_STEP, Fit
from validation.diagnosis.problem import Problem

G_TOL = 0.05            # a side is done when sqrt(delta chi2) is within this share of its threshold
AIM_PAST = 1.05         # unbracketed sides aim this far past the threshold (in g) to bracket it
MAX_EXPAND = 4.0        # an unbracketed step grows at most this much past the farthest probe
MAX_RECENTRES = 2       # a lower probe becomes the centre at most this often
AT_LIMIT_Z = 1e-6       # a value this close to its range limit (z units) is at the limit


@dataclass
class VariableProfile:
    """A variable's profile: interval (SI), probes, and whether a bound is the range limit.

    Attributes
    ----------
    key, unit : str
    value : float
        Fitted value, SI.
    centre : float
        Value at the profiles' centre, SI: the fitted value, or that of a lower point found
        on the way when the fit stopped short of its optimum.
    low, high : float
        The interval, SI.
    low_at_limit, high_at_limit : bool
        That bound is the variable's plausible range limit.
    points : list of (float, float)
        Probes from the final centre, as (value of the variable, SI; chi-square above the centre's).
    threshold : float
        The chi-square rise that bounds the interval (``s2 * chi2.ppf(level, 1)``).
    """

    key: str
    unit: str
    value: float
    centre: float
    low: float
    high: float
    low_at_limit: bool
    high_at_limit: bool
    points: list
    threshold: float


@dataclass
class ProfileResult:
    """All variables' profiles, the replays they used and the chi-squares.

    Attributes
    ----------
    variables : list of VariableProfile
    evaluations : int
        Replays of the training set (one per probed vehicle).
    chi2_fit, chi2_centre : float
        Chi-square at the fitted point and at the profiles' centre (lower when re-centred).
    recentred : int
        How often the centre moved to a lower point (0: the fit was at its optimum).
    """

    variables: list[VariableProfile]
    evaluations: int
    chi2_fit: float
    chi2_centre: float
    recentred: int = 0


def profile_intervals(problem: Problem, fit: Fit, s2: float, *, level: float = 0.95,
                      max_evals: int = 12) -> list[tuple[float, float]]:
    """95 % profile-likelihood interval (SI) of each variable of ``fit`` (``fit.variables()``, ``fit.values``).

    Parameters
    ----------
    problem : Problem
        The prepared problem the hypothesis was fitted on (training runs and evaluator).
    fit : Fit
        The fitted hypothesis (mechanisms and recalibrations).
    s2 : float
        Over-dispersion (the best hypothesis's reduced chi-square, floored at 1): the bound
        is where the chi-square rises ``s2 * chi2.ppf(level, 1)`` above its minimum.
    level : float, optional
        Confidence level (0.95: a rise of 3.84 ``s2``).
    max_evals : int, optional
        Replays of the training set for the whole call, all variables together.

    Returns
    -------
    list of (float, float)
        ``(low, high)`` per variable, SI. A bound the data do not constrain is the variable's
        plausible range limit; a fitted value at a range limit has that limit as its bound
        (details: :func:`profile_fit`).
    """
    return [(v.low, v.high) for v in profile_fit(problem, fit, s2, level=level, max_evals=max_evals).variables]


def profile_fit(problem: Problem, fit: Fit, s2: float, *, level: float = 0.95,
                max_evals: int = 12) -> ProfileResult:
    """The profiles behind :func:`profile_intervals`, with their probes (method: the module docstring).

    Raises
    ------
    ValueError
        ``max_evals`` below what the method needs before its first probe.
    """
    model = _Model(problem, fit)
    k = model.k
    if not k:
        return ProfileResult([], 0, fit.chi2, fit.chi2)
    if max_evals < 2 + (0 if _has_jacobian(fit, model) else k):
        raise ValueError(f"max_evals={max_evals} is too small to profile {k} variable(s)")
    threshold = float(max(s2, 1.0) * chi2_dist.ppf(level, 1))
    lo, hi = model.bounds()

    x_fit = model.x_of(fit.values, fit.delta)
    rr = fit.residual
    if rr is None or rr.size != model.rows or not np.isclose(float(rr @ rr), fit.chi2, rtol=1e-6):
        rr = model.run([x_fit])[0][0]
    centre = _Centre(x_fit, rr)
    chi2_fit = centre.chi2
    if _has_jacobian(fit, model):
        J = np.asarray(fit.jacobian, dtype=float)
    else:   # the recalibrations stay fixed when a full difference Jacobian would not leave two probes per side
        columns = range(model.size) if model.size + 4 * k <= max_evals else range(k)
        J = model.jacobian(centre, columns, hi)
    centre = _gauss_newton(model, J, centre, lo, hi, threshold)
    first = [_gn_half_width(J, i, threshold) for i in range(k)]

    recentred = 0
    sides = _sides(centre, J, first, lo, hi)
    while model.evaluations < max_evals:
        live = [s for s in sides if not s.done(threshold)]
        if not live:
            break
        live.sort(key=lambda s: -s.error(threshold))          # the worst sides first
        live = live[:max_evals - model.evaluations]
        steps = [s.next_step(threshold) for s in live]
        xs = [s.probe(dz, lo, hi) for s, dz in zip(live, steps)]
        rrs, chi2s = model.run(xs)
        for s, dz, c in zip(live, steps, chi2s):
            s.points.append((dz, c))
        j = int(np.argmin(chi2s))
        if chi2s[j] < centre.chi2 - G_TOL * threshold and recentred < MAX_RECENTRES:
            centre, recentred = _Centre(xs[j], rrs[j]), recentred + 1
            sides = _sides(centre, J, first, lo, hi)

    out = []
    for i, v in enumerate(model.variables):
        low, high = (s for s in sides if s.i == i)
        for s in (low, high):
            s.finish(threshold)
        zc = centre.x[i]
        points = sorted((v.from_z(zc + s.sign * dz), c - centre.chi2) for s in (low, high) for dz, c in s.points)
        out.append(VariableProfile(v.key, v.unit, fit.values[i], v.from_z(zc), v.from_z(max(zc - low.bound, lo[i])),
                                   v.from_z(min(zc + high.bound, hi[i])), low.at_limit, high.at_limit, points,
                                   threshold))
    return ProfileResult(out, model.evaluations, chi2_fit, centre.chi2, recentred)


# ------------------------------------------------------------------ the objective and its linear model


class _Model:
    """The fit's residual at ``x = (z, delta)`` (mechanism variables, recalibration log factors), counting replays."""

    def __init__(self, problem: Problem, fit: Fit):
        self.problem, self.fit = problem, fit
        self.variables = fit.variables()
        self.k, self.nR = len(self.variables), len(problem.recals)
        self.size = self.k + self.nR
        self.rows = sum(ob.t.size for ob in problem.train for c in problem.channels if c in ob.values) + self.nR
        self.evaluations = 0

    def x_of(self, values, delta) -> np.ndarray:
        delta = np.zeros(self.nR) if delta is None else np.asarray(delta, dtype=float)[:self.nR]
        return np.concatenate([[v.to_z(float(x)) for v, x in zip(self.variables, values)], delta])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        r_lo, r_hi = self.problem.recal_bounds
        lo = np.concatenate([[v.z_bounds[0] for v in self.variables], r_lo[:self.nR]])
        hi = np.concatenate([[v.z_bounds[1] for v in self.variables], r_hi[:self.nR]])
        return lo, hi

    def run(self, xs) -> tuple[list[np.ndarray], list[float]]:
        """Residuals (prior rows appended) and chi-squares at ``xs`` (one batched replay)."""
        p = self.problem
        vehicles = [dataclasses.replace(self.fit, values=[v.from_z(float(z)) for v, z in zip(self.variables, x)],
                                        delta=np.array(x[self.k:])).vehicle(p) for x in xs]
        self.evaluations += len(vehicles)
        rrs = [np.concatenate([p.vector(p.train, sims), np.asarray(x[self.k:]) / p.recal_sigma[:self.nR]])
               for x, sims in zip(xs, p.evaluator.run(vehicles, p.train))]
        return rrs, [float(rr @ rr) for rr in rrs]

    def jacobian(self, centre: _Centre, columns, hi) -> np.ndarray:
        """Forward differences in ``columns`` of ``x`` (one batch, toward the range's inside); other columns zero."""
        steps = {}
        for j in columns:
            if j < self.k:
                v = self.variables[j]
                h = MECH_FD_STEP if v.log else MECH_FD_STEP * max(abs(v.typical), 0.01)   # the fit's steps
            else:
                h = math.log1p(RECAL_FD_STEP)
            steps[j] = h if centre.x[j] + h <= hi[j] else -h
        rrs, _ = self.run([centre.x + np.eye(self.size)[j] * h for j, h in steps.items()])
        J = np.zeros((centre.rr.size, self.size))
        for (j, h), rr in zip(steps.items(), rrs):
            J[:, j] = (rr - centre.rr) / h
        return J


def _has_jacobian(fit: Fit, model: _Model) -> bool:
    J = getattr(fit, "jacobian", None)
    return (J is not None and fit.residual is not None and fit.residual.size == model.rows
            and J.shape == (model.rows, model.size) and bool(np.all(np.isfinite(J))))


@dataclass
class _Centre:
    x: np.ndarray
    rr: np.ndarray

    def __post_init__(self):
        self.chi2 = float(self.rr @ self.rr)


def _gauss_newton(model: _Model, J, centre: _Centre, lo, hi, threshold: float) -> _Centre:
    """The centre, or its bounded Gauss-Newton step (one replay) when the linear model predicts a real drop."""
    x = centre.x + _bounded_step(J, centre.rr, lo - centre.x, hi - centre.x)
    lin = centre.rr + J @ (x - centre.x)
    if centre.chi2 - float(lin @ lin) <= G_TOL * threshold:
        return centre
    rrs, chi2s = model.run([x])
    return _Centre(x, rrs[0]) if chi2s[0] < centre.chi2 else centre


def _bounded_step(J: np.ndarray, rr: np.ndarray, lower, upper) -> np.ndarray:
    """``argmin |rr + J d|`` with ``lower <= d <= upper`` over the columns that move (a zero column stays put)."""
    lower, upper = np.minimum(lower, 0.0), np.maximum(upper, 0.0)
    d = np.zeros(J.shape[1])
    free = (upper - lower > 0) & np.any(J != 0.0, axis=0)
    if free.any():
        d[free] = lsq_linear(J[:, free], -rr, bounds=(lower[free], upper[free]), method="bvls").x
    return np.clip(d, lower, upper)


def _others(J: np.ndarray, i: int, t: float, x: np.ndarray, lo, hi) -> np.ndarray:
    """Every other variable's bounded Gauss-Newton answer to moving ``x_i`` by ``t`` (zero in ``i``).

    Only the change that ``t`` causes is compensated (not the centre's own residual): at
    ``t = 0`` the probe is the centre, so a fit that stopped short of its optimum in a
    direction the linear model mispredicts (a near-limit run's recalibrations) does not
    shift every probe.
    """
    others = np.arange(J.shape[1]) != i
    d = np.zeros(J.shape[1])
    d[others] = _bounded_step(J[:, others], J[:, i] * t, (lo - x)[others], (hi - x)[others])
    return d


def _gn_half_width(J: np.ndarray, i: int, threshold: float) -> float:
    """Gauss-Newton half-width of variable ``i`` in ``z``: ``sqrt(threshold)`` over its column, others projected out."""
    others = np.arange(J.shape[1]) != i
    c = J[:, i]
    if others.any():
        c = c - J[:, others] @ np.linalg.lstsq(J[:, others], c, rcond=None)[0]
    norm = float(np.linalg.norm(c))
    return math.sqrt(threshold) / norm if norm > 0 else math.inf


def _sides(centre: _Centre, J, first, lo, hi) -> list[_Side]:
    sides = []
    for i in range(len(first)):
        for sign in (-1, +1):
            limit = max(0.0, float(centre.x[i] - lo[i] if sign < 0 else hi[i] - centre.x[i]))
            sides.append(_Side(i, sign, limit, min(first[i], limit), centre, J))
    return sides


# ------------------------------------------------------------------ one side of one variable


@dataclass
class _Side:
    """One side (``sign`` -1: low, +1: high) of variable ``i``'s profile, distances in z units.

    ``points`` are the probes as (distance from the centre, chi-square); ``bound`` the
    distance to the interval bound once :meth:`finish` ran.
    """

    i: int
    sign: int
    limit: float             # distance to the range limit
    step: float              # first step
    centre: _Centre
    J: np.ndarray            # the linear model of the residual in x (the inner optimisation)
    points: list = field(default_factory=list)
    bound: float = math.nan
    at_limit: bool = False

    def probe(self, dz: float, lo, hi) -> np.ndarray:
        """The point probed at ``dz``: variable ``i`` moved, the others one bounded Gauss-Newton step."""
        t = self.sign * dz
        x = self.centre.x + _others(self.J, self.i, t, self.centre.x, lo, hi)
        x[self.i] = self.centre.x[self.i] + t
        return np.clip(x, lo, hi)

    def g(self, chi2: float) -> float:
        return math.sqrt(max(chi2 - self.centre.chi2, 0.0))

    def bracket(self, threshold: float):
        """``(inner, outer)`` probes around the threshold nearest the centre, or ``(farthest, None)``."""
        target = math.sqrt(threshold)
        pts = [(0.0, self.centre.chi2)] + sorted(self.points)
        above = [p for p in pts if self.g(p[1]) >= target]
        if not above:
            return pts[-1], None
        outer = min(above)
        return max(p for p in pts if p[0] < outer[0]), outer

    def done(self, threshold: float) -> bool:
        if self.limit <= AT_LIMIT_Z:
            return True
        target = math.sqrt(threshold)
        if any(abs(self.g(c) - target) <= G_TOL * target for _, c in self.points):
            return True
        inner, outer = self.bracket(threshold)
        if outer is None:
            return inner[0] >= self.limit - AT_LIMIT_Z      # below the threshold at the range limit
        return outer[0] - inner[0] <= G_TOL * outer[0]

    def error(self, threshold: float) -> float:
        """How far the side is from done, in shares of the threshold's ``g`` (unprobed: infinite)."""
        if not self.points:
            return math.inf
        target = math.sqrt(threshold)
        return min(abs(self.g(c) - target) for _, c in self.points) / target

    def next_step(self, threshold: float, aim: float = AIM_PAST) -> float:
        """Distance of the next probe: the first step, a secant, or regula falsi."""
        target = math.sqrt(threshold)
        if not self.points:
            return min(self.step, self.limit)
        inner, outer = self.bracket(threshold)
        if outer is not None:
            return self._secant(inner, outer, target)
        pts = [(0.0, self.centre.chi2)] + sorted(self.points)
        far, near = pts[-1], pts[-2]
        g_far, g_near = self.g(far[1]), self.g(near[1])
        dz = MAX_EXPAND * far[0]
        if g_far > g_near:
            dz = min(dz, far[0] + (aim * target - g_far) * (far[0] - near[0]) / (g_far - g_near))
        return min(max(dz, 1.05 * far[0]), self.limit)

    def _secant(self, a, b, target: float) -> float:
        ga, gb = self.g(a[1]), self.g(b[1])
        if gb <= ga:
            return 0.5 * (a[0] + b[0])
        return a[0] + (target - ga) * (b[0] - a[0]) / (gb - ga)

    def finish(self, threshold: float) -> None:
        """Set ``bound``: interpolated between bracketing probes, else the range limit or an extrapolation."""
        if self.limit <= AT_LIMIT_Z:
            self.bound, self.at_limit = 0.0, True
            return
        inner, outer = self.bracket(threshold)
        if outer is not None:
            self.bound = min(self._secant(inner, outer, math.sqrt(threshold)), self.limit)
        elif inner[0] >= self.limit - AT_LIMIT_Z:
            self.bound = self.limit
        else:   # out of budget: the secant's extrapolation to the threshold itself
            self.bound = self.next_step(threshold, aim=1.0)
        self.at_limit = self.bound >= self.limit - AT_LIMIT_Z
