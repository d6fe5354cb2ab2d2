"""tire_relaxation: slip builds up over travelled distance, not instantly.

Physics
-------
The tire's carcass must deflect before the contact patch carries a force, so
the slip that the steady-state Magic Formula sees lags the kinematic slip
of the contact point as a first-order system in travelled distance ``s``::

    sigma_alpha d(alpha')/ds + alpha' = alpha        (lateral)
    sigma_kappa d(kappa')/ds + kappa' = kappa        (longitudinal)

with ds = |vx| dt at the contact point. Each plant step takes the exact
solution for the kinematic slip varying linearly over the step
(:func:`plant.mechanisms.common.lag_weights`), so a sine is lagged exactly.
At speed V and steer frequency w the force lags the kinematic slip by
``atan(w sigma / V)`` with gain ``1 / sqrt(1 + (w sigma / V)^2)``: the lag
grows with frequency and falls with speed, which is what separates it from a
sensor lag (a fixed time). At 80 km/h and 0.7 Hz with sigma = 0.95 m the lag
is 10.7 deg. When the wheel does not roll (V = 0) the slip state holds.

Outputs: the plant's ``slip_angle`` and ``slip_ratio`` channels stay the
catalog's kinematic slips of the contact point; the tire forces follow the
lagged ones.

The longitudinal lag feeds the plant's linearly implicit wheel-spin update,
which assumes the tire's instantaneous slip stiffness (see
/tmp/notes/hook-requests.md: the one-step slope of the lagged force is
``(1 - exp(-|vx| dt/sigma_kappa))`` times smaller).

Parameters and typical values
-----------------------------
- ``lateral_length`` 0.95 m, range 0.1...2.0 m: the shipped tire file's
  PAC2002 sigma_alpha at 6.6 kN (PTY1, PTY2; synthetic data); the
  reference's candidate files give 0.55-0.97 m at 6.6 kN (sect. 3, derived
  from synthetic or unmeasured files).
- ``longitudinal_length`` 0.70 m, range 0.05...2.0 m: the shipped file's
  sigma_kappa at 6.6 kN (PTX1..3), same caveat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from plant import hooks
from plant.mechanisms.common import corner_channels, effects, mparam

_SLIP_ANGLE = corner_channels("slip_angle")
_SLIP_RATIO = corner_channels("slip_ratio")


@dataclass(frozen=True)
class TireRelaxationParams:
    lateral_length: float = mparam("m", 0.95, min=0.1, max=2.0,
                                   doc="sigma_alpha; shipped tire file at 6.6 kN; 0.55-0.97 m in the candidate "
                                       "files [ref. sect. 3]")
    longitudinal_length: float = mparam("m", 0.70, min=0.05, max=2.0,
                                        doc="sigma_kappa; shipped tire file at 6.6 kN (synthetic)")


@hooks.register
class TireRelaxation(hooks.Mechanism):
    """Slip angle and slip ratio as first-order lags in travelled distance."""

    name = "tire_relaxation"
    kind = "physics"
    stage = 0
    Params = TireRelaxationParams
    outputs_read_motion = True   # its outputs hook reads the motion outputs only
    signature = {
        "channels": {**effects("phase", "yaw_rate", "lateral_acceleration", "roll_rate", "sideslip_angle"),
                     **effects("phase", "tire_force_y", "aligning_moment")},
        "band_hz": (0.5, 10.0),
        "regime": ("transient",),
        "scales_with": ("frequency", "inverse_speed"),
        "direction": "odd",
        "main_param": "lateral_length",
    }

    def attach(self, plant) -> None:
        self._alpha = [0.0] * 4   # lagged (deflection) slip angle, rad
        self._kappa = [0.0] * 4   # lagged slip ratio
        self._alpha_kin = [0.0] * 4
        self._kappa_kin = [0.0] * 4
        self._dt = plant.dt
        self._started = False
        self._slope = getattr(plant, "fx_slope", None)  # see /tmp/notes/hook-requests.md item 3

    def reset(self, plant) -> None:
        self._started = False

    def slip(self, plant) -> None:
        a, k = self._alpha, self._kappa
        ak, kk = self._alpha_kin, self._kappa_kin
        sa, sr, vx = plant.slip_angle, plant.slip_ratio, plant.vx_wheel
        if not self._started:  # start in steady state
            for i in range(4):
                a[i] = ak[i] = sa[i]
                k[i] = kk[i] = sr[i]
            self._started = True
        dt = self._dt
        inv_la = 1.0 / self.params.lateral_length
        inv_lk = 1.0 / self.params.longitudinal_length
        slope = self._slope
        exp = math.exp
        for i in range(4):
            s = vx[i] * dt  # travelled distance this step
            s = s if s > 0.0 else -s
            # exact first-order step for a linearly varying input (common.lag_weights, inlined: no tuples)
            x = s * inv_la
            if x < 1e-6:
                e, d = 1.0 - x, 0.5 * x
            else:
                e = exp(-x)
                d = (1.0 - e) / x - e
            u1 = sa[i]
            a[i] = u1 + (a[i] - u1) * e - d * (u1 - ak[i])
            x = s * inv_lk
            if x < 1e-6:
                e, d = 1.0 - x, 0.5 * x
            else:
                e = exp(-x)
                d = (1.0 - e) / x - e
            u1 = sr[i]
            k[i] = u1 + (k[i] - u1) * e - d * (u1 - kk[i])
            ak[i], kk[i] = sa[i], sr[i]
            sa[i] = a[i]
            sr[i] = k[i]
            if slope is not None:
                slope[i] *= 1.0 - e - d  # the lagged force's one-step slope for the implicit spin update

    def outputs(self, plant, o) -> None:
        ak, kk = self._alpha_kin, self._kappa_kin
        for i in range(4):
            o[_SLIP_ANGLE[i]] = ak[i]
            o[_SLIP_RATIO[i]] = kk[i]
