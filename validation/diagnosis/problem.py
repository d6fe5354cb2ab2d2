"""The least-squares problem shared by screening, fitting and ranking.

The residual of a run set is ``(recording - simulation) / sigma`` (the noise floor,
widened where an ESC pressure switches and where an ESC run's motion depends on when, within a
sample, its recorded pressures switched: :meth:`Observation.sigma`) on every
comparison-base sample of every compared channel, concatenated in a fixed order (run,
then channel). Recalibrations (plain misfits: mass, CG height, yaw inertia, friction,
cornering stiffness) are log factors with a prior of a few percent
(each its own, :data:`~validation.diagnosis.candidates.RECALIBRATIONS`). Every hypothesis is fitted with them, nonlinearly
(:mod:`.fit`); the recalibration-only fit is the reference. Its Jacobian ``J_R`` (the
output sensitivities per unit log factor at the reference) lets the cheap steps
(screening, the choice of a second mechanism) profile the recalibrations out
linearly around it (:meth:`Problem.profile`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from validation.diagnosis.candidates import Recalibration
from validation.diagnosis.dataset import PRESSURE_TIMING_SAMPLES, SWITCHED_CHANNELS, Observation

DIVERGED_SIGMAS = 30.0  # residual of a sample whose replay diverged, in noise floors
RECAL_LIMIT = 4.0       # recalibration log factors are bounded at this many prior sigmas (and the vehicle's limit)


@dataclass
class Problem:
    """Observations, noise floors, the nominal vehicle and the recalibration sensitivities."""

    train: list[Observation]
    holdout: list[Observation]
    floors: dict[str, float]
    nominal: object
    evaluator: object
    recals: list[Recalibration]
    channels: list[str] = field(default_factory=list)
    sims_nominal_train: list = field(default_factory=list)
    sims_nominal_holdout: list = field(default_factory=list)
    J_R: np.ndarray | None = None          # -d(residual)/d(delta) at delta_ref, train vector
    delta_ref: np.ndarray | None = None    # recalibration log factors of the reference (recalibration-only) fit
    sims_reference_train: list = field(default_factory=list)

    def __post_init__(self):
        present = set().union(*(set(ob.values) for ob in self.train + self.holdout))
        self.channels = [c for c in self.floors if c in present]

    # ------------------------------------------------------------------ vectors

    def vector(self, observations: list[Observation], sims: list[dict]) -> np.ndarray:
        """Normalised residual ``(rec - sim) / floor`` (NaN sims count as :data:`DIVERGED_SIGMAS`)."""
        parts = []
        for ob, sim in zip(observations, sims):
            for c in self.channels:
                if c not in ob.values:
                    continue
                r = (ob.values[c] - sim[c]) / ob.sigma(c, self.floors[c])
                parts.append(np.where(np.isfinite(r), r, DIVERGED_SIGMAS))
        return np.concatenate(parts)

    def sim_vector(self, observations: list[Observation], sims: list[dict], diverged: float = 0.0) -> np.ndarray:
        """Simulated values over the floor (for sensitivities); a diverged (NaN) sample is ``diverged``."""
        parts = []
        for ob, sim in zip(observations, sims):
            for c in self.channels:
                if c in ob.values:
                    parts.append(np.nan_to_num(sim[c] / ob.sigma(c, self.floors[c]), nan=diverged))
        return np.concatenate(parts)

    def switched_rows(self, observations: list[Observation]) -> np.ndarray:
        """Boolean mask over the concatenated vector: the samples of switched channels (ESC pressures)."""
        masks = self.channel_slices(observations)
        n = next(iter(masks.values())).size if masks else 0
        out = np.zeros(n, dtype=bool)
        for c in SWITCHED_CHANNELS:
            if c in masks:
                out |= masks[c]
        return out

    def channel_slices(self, observations: list[Observation]) -> dict[str, np.ndarray]:
        """Channel -> boolean mask over the concatenated vector."""
        masks, n = [], 0
        labels = []
        for ob in observations:
            for c in self.channels:
                if c in ob.values:
                    labels.append((c, ob.t.size))
        total = sum(k for _, k in labels)
        out = {c: np.zeros(total, dtype=bool) for c in self.channels}
        for c, k in labels:
            out[c][n:n + k] = True
            n += k
        return out

    # ------------------------------------------------------------------ nominal and recalibrations

    def prepare(self) -> None:
        """Replay the nominal vehicle on every run (train and holdout), and once more on the ESC
        runs with their recorded pressures read later, for the pressure reconstruction's sigma."""
        obs = self.train + self.holdout
        out = self.evaluator.run([self.nominal], obs)[0]
        nt = len(self.train)
        self.sims_nominal_train, self.sims_nominal_holdout = out[:nt], out[nt:]
        self.delta_ref = np.zeros(len(self.recals))
        self.sims_reference_train = self.sims_nominal_train
        self._pressure_reconstruction(obs, out)

    def _pressure_reconstruction(self, obs: list[Observation], sims: list[dict]) -> None:
        """Set each ESC run's :attr:`Observation.reconstruction`: the nominal motion's change when
        the recorded pressures are read :data:`PRESSURE_TIMING_SAMPLES` of their sample later."""
        braked = [(ob, sim) for ob, sim in zip(obs, sims) if ob.info.esc != "off" and ob.pressure_interval_s]
        if not braked:
            return
        delays = [PRESSURE_TIMING_SAMPLES * ob.pressure_interval_s for ob, _ in braked]
        later = self.evaluator.run([self.nominal], [ob for ob, _ in braked], delays)[0]
        for (ob, sim), moved in zip(braked, later):
            ob.reconstruction = {c: np.nan_to_num(moved[c] - sim[c]) for c in moved
                                 if c in ob.values and c not in SWITCHED_CHANNELS}

    def set_reference(self, fit) -> None:
        """Make the recalibration-only ``fit`` the reference: its factors, sims and sensitivities."""
        n = fit.n
        self.delta_ref = np.array(fit.delta, dtype=float)
        self.sims_reference_train = fit.sims
        self.J_R = -fit.jacobian[:n, fit.k:] if fit.jacobian is not None else np.zeros((n, len(self.recals)))

    def reference_vehicle(self):
        return self.recalibrated(self.nominal, self.delta_ref)

    def profile(self, r: np.ndarray, extra: np.ndarray | None = None, at: np.ndarray | None = None):
        """Profile the recalibrations (and linear ``extra`` columns) out of ``r``, linearly.

        ``r`` (no prior rows) was evaluated with the recalibration log factors ``at``
        (default the reference's); the sensitivities are the reference's ``J_R``.

        Returns
        -------
        residual : ndarray
            ``r - J delta`` with the prior rows appended.
        delta : ndarray
            Recalibration log factors (then the ``extra`` coefficients).
        """
        at = self.delta_ref if at is None else np.asarray(at, dtype=float)
        J = self.J_R if extra is None else np.column_stack([self.J_R, extra])
        nR = self.J_R.shape[1]
        w = np.zeros(J.shape[1])
        w[:nR] = 1.0 / self.recal_sigma
        A = np.vstack([J, np.diag(w)])
        b = np.concatenate([r, -w[:nR] * at[:nR], np.zeros(J.shape[1] - nR)])
        step, *_ = np.linalg.lstsq(A, b, rcond=None)
        delta = step.copy()
        delta[:nR] += at[:nR]
        return b - A @ step, delta

    @property
    def recal_sigma(self) -> np.ndarray:
        """1-sigma priors of the recalibration log factors."""
        return np.array([rc.prior for rc in self.recals], dtype=float)

    @property
    def recal_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the recalibration log factors: :data:`RECAL_LIMIT` prior sigmas,
        and no further than the vehicle admits (a yaw inertia that leaves the chassis a rigid body)."""
        sigma = self.recal_sigma
        cap = np.array([np.log(rc.max_factor) for rc in self.recals], dtype=float)
        return -RECAL_LIMIT * sigma, np.minimum(RECAL_LIMIT * sigma, cap)

    def recal_factors(self, delta: np.ndarray) -> dict[str, float]:
        return {rc.name: float(np.exp(d)) for rc, d in zip(self.recals, delta[:len(self.recals)])}

    def recalibrated(self, vehicle, delta: np.ndarray):
        """``vehicle`` with the recalibration factors of ``delta`` applied."""
        for rc, d in zip(self.recals, delta[:len(self.recals)]):
            vehicle = rc.vehicle(vehicle, float(np.exp(d)))
        return vehicle
