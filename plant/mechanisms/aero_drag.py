"""aero_drag: aerodynamic drag on the body, against its velocity through still air.

Physics
-------
::

    F = -1/2 rho C_d A |v| v            (N, at the sprung body's CG, world axes)

with ``v`` the chassis CG velocity (no wind). Coasting straight on a level
road with rolling wheels of spin inertia ``I_w`` and rolling radius ``r_e``,
``m_eff dv/dt = -k v^2`` with ``k = rho C_d A / 2`` and
``m_eff = m + sum(I_w / r_e^2)``, hence

    v(t) = v0 / (1 + k v0 t / m_eff)

(at 80 km/h and the typical values: 0.16 m/s^2, 0.016 g). Lift and the
pitching moment of a centre of pressure above the CG are left out: about
400 N of drag 0.1-0.3 m above the CG pitches the body by less than 0.01 deg.

Parameters and typical values
-----------------------------
- ``drag_area`` C_d A = 1.35 m^2, range 0.5...3.0 m^2 [unverified]: the
  Expedition's C_d and frontal area were not found (reference sect. 3).
  Width x height = 1.999 x 1.971 = 3.94 m^2 bounds the frontal area; about
  0.8-0.85 of that box [unverified] at the full-size-SUV C_d of 0.40-0.42
  (GM: competitor average 0.416, autoblog 2010) gives 1.3-1.4 m^2; the 2003
  Hummer H2 is 2.46 m^2 (curbsideclassic).
- ``air_density`` 1.225 kg/m^3, range 0.9...1.35: ISO standard atmosphere
  at sea level, 15 deg C.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass


from plant import hooks
from plant.mechanisms.common import effects, mparam


@dataclass(frozen=True)
class AeroDragParams:
    drag_area: float = mparam("m^2", 1.35, min=0.5, max=3.0,
                              doc="C_d A; Expedition not found, SUV class 1.3-1.4 m^2 [unverified, ref. sect. 3]")
    air_density: float = mparam("kg/m^3", 1.225, min=0.9, max=1.35, doc="ISA sea level, 15 deg C")


@hooks.register
class AeroDrag(hooks.Mechanism):
    """Aerodynamic drag -1/2 rho CdA |v| v at the CG."""

    name = "aero_drag"
    kind = "physics"
    stage = 0
    Params = AeroDragParams
    signature = {
        "channels": {**effects("drift", "speed", "position_x"),
                     **effects("offset", "longitudinal_acceleration")},
        "band_hz": (0.0, 0.2),
        "regime": ("coasting", "straight", "all"),
        "scales_with": ("speed_squared",),
        "direction": "even",
        "main_param": "drag_area",
    }

    def attach(self, plant) -> None:
        import pybullet  # here, not at import: listing or loading mechanisms starts no physics engine

        self._world = pybullet.WORLD_FRAME
        self._k = 0.5 * self.params.air_density * self.params.drag_area
        self._force = [0.0, 0.0, 0.0]
        # bound engine calls with this plant's client id (as the plant's loop does)
        cid, body, P = plant.client._client, plant.body, functools.partial
        self._velocity = P(pybullet.getBaseVelocity, body, physicsClientId=cid)
        self._pose = P(pybullet.getBasePositionAndOrientation, body, physicsClientId=cid)
        self._apply = P(pybullet.applyExternalForce, body, -1, physicsClientId=cid)

    def resistance(self, plant, speed_mps: float) -> float:
        return self._k * speed_mps * speed_mps  # _k is set by attach(), which runs before any reset

    def forces(self, plant) -> None:
        v = self._velocity()[0]
        k = self._k * math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        f = self._force
        f[0], f[1], f[2] = -k * v[0], -k * v[1], -k * v[2]
        self._apply(f, self._pose()[0], self._world)
