"""sensor_offset: the inertial sensor sits at a point away from the CG.

Measurement model (outputs only)
--------------------------------
A rigid body's angular rates are the same everywhere, but a point ``r``
from the CG (body axes) moves and accelerates differently::

    v_P = v + w x r
    a_P = a + alpha x r + w x (w x r)       (tangential and centripetal terms)

with ``w`` the body-axis rates (roll, pitch, yaw rate outputs) and ``alpha``
the body-axis angular accelerations. The mechanism turns the two extra terms
from body axes into the road heading frame (``Ry(pitch) Rx(roll)``) and adds
them to the plant's CG outputs: ``speed``, ``lateral_velocity``,
``vertical_velocity`` (and ``sideslip_angle`` from them),
``longitudinal_acceleration``, ``lateral_acceleration`` and
``vertical_acceleration``. A sensor ``x`` ahead of the CG reads, in the
plane, ``a_y + x dr/dt`` and ``a_x - x r^2`` (r: yaw rate); ``z`` above it
reads ``a_y - z d(roll rate)/dt``. Positions and the CES's own body
accelerometers are left alone.

Parameters and typical values
-----------------------------
``offset_x``, ``offset_y``, ``offset_z`` (m, body axes from the sprung
body's CG; ranges -3...1, -1...1, -1...1.5 m). Defaults 0 (the ideal CG
sensor); typical (listed, used by the proving ground) 0.3, 0.0, -0.2 m:
a test IMU on the floor near the front seats, "near, not at, the CG"
(issue 8) [assumed].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from plant import hooks
from plant.mechanisms.common import check_output_order, effects, heading_from_body, mparam
from trackreplay import catalog

_N = lambda n: catalog.get(n).name  # noqa: E731 - validated catalog names
_VX, _VY, _VZ, _BETA = _N("speed"), _N("lateral_velocity"), _N("vertical_velocity"), _N("sideslip_angle")
_AX, _AY, _AZ = _N("longitudinal_acceleration"), _N("lateral_acceleration"), _N("vertical_acceleration")
_P, _Q, _R = _N("roll_rate"), _N("pitch_rate"), _N("yaw_rate")
_DP, _DQ, _DR = _N("roll_acceleration"), _N("pitch_acceleration"), _N("yaw_acceleration")
_ROLL, _PITCH = _N("roll_angle"), _N("pitch_angle")


@dataclass(frozen=True)
class SensorOffsetParams:
    offset_x: float = mparam("m", 0.3, min=-3.0, max=1.0, default=0.0,
                             doc="sensor ahead of the CG, body x [assumed typical]")
    offset_y: float = mparam("m", 0.0, min=-1.0, max=1.0, default=0.0, doc="sensor left of the CG, body y")
    offset_z: float = mparam("m", -0.2, min=-1.0, max=1.5, default=0.0,
                             doc="sensor above the CG, body z [assumed typical: on the floor]")


@hooks.register
class SensorOffset(hooks.Mechanism):
    """Inertial sensor at a point away from the CG: tangential and centripetal terms."""

    name = "sensor_offset"
    kind = "measurement"
    stage = 10
    Params = SensorOffsetParams
    outputs_read_motion = True   # its outputs hook reads the motion outputs only
    signature = {
        "channels": {**effects("gain", _AY), **effects("offset", _AX),
                     **effects("gain", _VY, _BETA), **effects("level", _AZ)},
        "band_hz": (0.3, 5.0),
        "regime": ("transient",),
        "scales_with": ("yaw_acceleration", "yaw_rate"),
        "direction": "odd",
        "main_param": "offset_x",
    }

    def attach(self, plant) -> None:
        check_output_order(plant)

    def outputs(self, plant, o) -> None:
        p = self.params
        r0, r1, r2 = p.offset_x, p.offset_y, p.offset_z
        w0, w1, w2 = o[_P], o[_Q], o[_R]
        e0, e1, e2 = o[_DP], o[_DQ], o[_DR]
        roll, pitch = o[_ROLL], o[_PITCH]
        # w x r
        u0 = w1 * r2 - w2 * r1
        u1 = w2 * r0 - w0 * r2
        u2 = w0 * r1 - w1 * r0
        # alpha x r + w x (w x r)
        t0 = e1 * r2 - e2 * r1 + w1 * u2 - w2 * u1
        t1 = e2 * r0 - e0 * r2 + w2 * u0 - w0 * u2
        t2 = e0 * r1 - e1 * r0 + w0 * u1 - w1 * u0
        dv = heading_from_body(roll, pitch, u0, u1, u2)
        da = heading_from_body(roll, pitch, t0, t1, t2)
        vx = o[_VX] + dv[0]
        vy = o[_VY] + dv[1]
        o[_VX] = vx
        o[_VY] = vy
        o[_VZ] += dv[2]
        o[_BETA] = math.atan2(vy, vx) if vx * vx + vy * vy > 1e-6 else 0.0
        o[_AX] += da[0]
        o[_AY] += da[1]
        o[_AZ] += da[2]
