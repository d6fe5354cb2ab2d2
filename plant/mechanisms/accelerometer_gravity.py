"""accelerometer_gravity: a body-fixed accelerometer senses gravity through roll and pitch.

Measurement model (outputs only)
--------------------------------
The plant's ideal accelerations are kinematic, at the CG, in the road
heading frame (x along the heading in the road plane, z normal to the road).
A strapdown accelerometer measures the specific force along its own axes,
which roll and pitch with the body::

    f_s = R_m^T R_b^T (a - s g)                 (heading frame -> body -> sensor axes)

with ``R_b = Ry(pitch) Rx(roll)`` (the plant's roll + right side down, pitch
+ nose down), ``R_m = Ry(mount_pitch) Rx(mount_roll)`` the sensor's mounting
misalignment on the body, ``g`` the gravity vector in the road frame (tilted
by the :mod:`road` mechanism's crossfall and grade) and ``s`` the
``gravity_scale`` (1 for a body-fixed sensor). The outputs become

- ``longitudinal_acceleration`` = f_s,x: a nose-down pitch reads
  ``-g sin(pitch)`` (more deceleration);
- ``lateral_acceleration`` = f_s,y: a body rolled right side down reads
  ``+g sin(roll)`` (the over-reading in a left turn that FMVSS 126 S7.11
  corrects; reference fmvss126.md);
- ``vertical_acceleration`` = f_s,z - s g: the static 1 g is removed (a
  sensor zeroed at rest on a level road), the tilt's ``g (cos - 1)`` stays.

At rest on a road of crossfall ``phi`` with the body at roll ``r`` to the
road, ``lateral_acceleration = s g sin(phi + r)`` exactly. The CES body
accelerometers are left alone (their gravity term is of second order in the
angles).

Parameters and typical values
-----------------------------
- ``gravity_scale`` 1.0, range 0...1.2: 1 for a strapdown sensor; 0 reads
  the body-axis kinematic acceleration of a gravity-compensated platform.
  The diagnosis fits it as the effect's size.
- ``mount_roll`` 0 rad, ``mount_pitch`` 0 rad, range -0.05...0.05 rad:
  mounting misalignment of the sensor on the body; test-grade mounting is
  usually within 0.5 deg [unverified].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from plant import hooks
from plant.mechanisms.common import body_from_heading, check_output_order, effects, gravity_world, mparam
from trackreplay import catalog

_AX = catalog.get("longitudinal_acceleration").name
_AY = catalog.get("lateral_acceleration").name
_AZ = catalog.get("vertical_acceleration").name
_ROLL = catalog.get("roll_angle").name
_PITCH = catalog.get("pitch_angle").name
_HEADING = catalog.get("heading").name


@dataclass(frozen=True)
class AccelerometerGravityParams:
    gravity_scale: float = mparam("1", 1.0, min=0.0, max=1.2,
                                  doc="share of gravity sensed: 1 strapdown, 0 gravity-compensated")
    mount_roll: float = mparam("rad", 0.0, min=-0.05, max=0.05, doc="sensor mounting roll on the body [unverified]")
    mount_pitch: float = mparam("rad", 0.0, min=-0.05, max=0.05, doc="sensor mounting pitch on the body")


@hooks.register
class AccelerometerGravity(hooks.Mechanism):
    """Body-fixed accelerometer: body-axis specific force, gravity sensed through roll and pitch."""

    name = "accelerometer_gravity"
    kind = "measurement"
    stage = 20
    Params = AccelerometerGravityParams
    outputs_read_motion = True   # its outputs hook reads the motion outputs only
    signature = {
        "channels": {**effects("gain", _AY), **effects("offset", _AX, _AZ)},
        "band_hz": (0.0, 3.0),
        "regime": ("steady_cornering", "transient", "braking"),
        "scales_with": ("roll_angle", "pitch_angle"),
        "direction": "odd",
        "main_param": "gravity_scale",
    }

    def attach(self, plant) -> None:
        check_output_order(plant)

    def reset(self, plant) -> None:
        self._g = gravity_world(plant)  # after every attach: the road mechanism has tilted it by now

    def outputs(self, plant, o) -> None:
        p = self.params
        s = p.gravity_scale
        g0, g1, g2 = self._g
        psi = o[_HEADING]
        c, sn = math.cos(psi), math.sin(psi)
        # specific force a - s g in the heading frame (gravity turned from the road frame)
        h0 = o[_AX] - s * (g0 * c + g1 * sn)
        h1 = o[_AY] - s * (-g0 * sn + g1 * c)
        h2 = o[_AZ] - s * g2
        b = body_from_heading(o[_ROLL], o[_PITCH], h0, h1, h2)
        f = body_from_heading(p.mount_roll, p.mount_pitch, *b) if (p.mount_roll or p.mount_pitch) else b
        o[_AX] = f[0]
        o[_AY] = f[1]
        o[_AZ] = f[2] - s * plant.gravity
