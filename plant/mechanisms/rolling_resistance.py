"""rolling_resistance: a moment on each wheel against its rolling, proportional to its load.

Physics
-------
The tire's hysteresis shifts the normal load ahead of the contact centre, a
moment about the spin axis against the rolling::

    M_y = -c_rr F_z r_e tanh(omega r_e / v_s)      (N*m on the wheel, spin axis)

(``v_s`` = 0.1 m/s smooths the sign at standstill). The moment acts on the
*wheel*: the wheel then slows until the tire's longitudinal slip force
balances it, ``F_x = -c_rr F_z`` in steady rolling, and that force
decelerates the vehicle. Subtracting ``c_rr F_z`` from the tire force
instead (the ``tire_forces`` hook) would be wrong in this plant: the free
wheel would spin up until the slip force cancelled it.

The moment enters the plant's wheel-spin update through ``plant.wheel_torque``
when the plant has that buffer (/tmp/notes/hook-requests.md item 6), and is
otherwise applied to the wheel link as an external torque in ``forces``. The
vehicle decelerates the same either way; only with the buffer does the
logged ``tire_force_x`` equal the applied force in steady rolling (with the
external torque the plant's implicit spin update logs the tire force before
its one-step correction, about 35 N more braking per wheel).

Coasting straight on a level road: ``m_eff dv/dt = -c_rr m g``, with
``m_eff = m + sum(I_w / r_e^2)``: a constant deceleration
``c_rr g m / m_eff`` (0.097 m/s^2 at the typical value).

Parameters and typical values
-----------------------------
- ``coefficient`` c_rr = 0.010, range 0.004...0.03: the shipped tire file's
  QSY1 = 0.01 (PAC2002 rolling-resistance moment coefficient, synthetic
  data); light-truck tires on dry asphalt about 0.008-0.015 [unverified].
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass


from plant import hooks
from plant.mechanisms.common import effects, mparam

SIGN_SPEED = 0.1  # m/s, tanh smoothing of the moment's sign near standstill


@dataclass(frozen=True)
class RollingResistanceParams:
    coefficient: float = mparam("1", 0.010, min=0.004, max=0.03,
                                doc="c_rr against normal load; the tire file's QSY1 (synthetic) "
                                    "[unverified 0.008-0.015]")


@hooks.register
class RollingResistance(hooks.Mechanism):
    """Rolling-resistance moment c_rr Fz r_e on each wheel, against rolling."""

    name = "rolling_resistance"
    kind = "physics"
    stage = 0
    Params = RollingResistanceParams
    signature = {
        "channels": {**effects("drift", "speed", "position_x"),
                     **effects("offset", "longitudinal_acceleration"),
                     **effects("offset", "tire_force_x")},
        "band_hz": (0.0, 0.2),
        "regime": ("coasting", "straight", "all"),
        "scales_with": ("wheel_load",),
        "direction": "even",
        "main_param": "coefficient",
    }

    def attach(self, plant) -> None:
        import pybullet  # here, not at import: listing or loading mechanisms starts no physics engine

        self._world = pybullet.WORLD_FRAME
        self._links = list(plant.j_spin)  # wheel link index = its spin joint index
        self._torque = [0.0, 0.0, 0.0]
        self._spin_torque = getattr(plant, "wheel_torque", None)
        # bound engine call with this plant's client id (as the plant's loop does)
        self._apply = functools.partial(pybullet.applyExternalTorque, plant.body, physicsClientId=plant.client._client)

    def resistance(self, plant, speed_mps: float) -> float:
        return self.params.coefficient * sum(plant.static_load)

    def actuators(self, plant) -> None:
        wt = self._spin_torque
        if wt is None:
            return
        cr = self.params.coefficient
        fz, re, om = plant.fz, plant.rolling_radius, plant.wheel_speed
        tanh = math.tanh
        for i in range(4):
            wt[i] = -cr * fz[i] * re[i] * tanh(om[i] * re[i] / SIGN_SPEED)

    def forces(self, plant) -> None:
        if self._spin_torque is not None:
            return
        cr = self.params.coefficient
        R = plant.R
        ay0, ay1, ay2 = R[1], R[4], R[7]  # wheel spin axis = chassis y (knuckles only translate)
        fz, re, om = plant.fz, plant.rolling_radius, plant.wheel_speed
        t = self._torque
        tanh = math.tanh
        for i in range(4):
            my = -cr * fz[i] * re[i] * tanh(om[i] * re[i] / SIGN_SPEED)
            t[0], t[1], t[2] = my * ay0, my * ay1, my * ay2
            self._apply(self._links[i], t, self._world)
