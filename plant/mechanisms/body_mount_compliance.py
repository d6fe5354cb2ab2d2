"""body_mount_compliance: the body rolls and pitches on rubber mounts above the frame.

Physics
-------
The 2003 Expedition is body-on-frame: the suspension carries the frame, and
the body (cab and cargo box, about ``body_mass_fraction`` of the sprung
mass) sits on rubber mounts. The mechanism splits the chassis link of the
model in two, both with their CG at the chassis CG at design position:

- the *frame* (the floating base, which keeps the suspension, the steering
  and every tire force), with ``1 - f`` of the chassis mass and inertia;
- the *body*, ``f`` of the chassis mass and inertia, on two revolute joints
  (roll about x, then pitch about y) through a point ``axis_below_cg``
  below its CG: the mounts' elastic centre.

The mounts are linear torsional spring-dampers on those joints::

    T_roll  = -k_roll  phi   - c_roll  dphi/dt
    T_pitch = -k_pitch theta - c_pitch dtheta/dt

(phi, theta: body angles relative to the frame, ISO: roll + right side down,
pitch + nose down). PyBullet integrates the joints exactly as the rest of
the multibody, so the body's lateral inertia force ``f m a_y`` at height
``h = axis_below_cg`` rolls it by, quasi-statically,
``phi = f m a_y h / (k_roll - f m g h)`` more than the frame. On a frame
held fixed, the roll mode of the body is

    omega_roll = sqrt((k_roll - f m g h) / (f I_xx + f m h^2))

(gravity acts as a negative stiffness through the raised CG), and the same
with pitch, I_yy and k_pitch.

Outputs
-------
Motion outputs describe the *body*, where the seed's chassis markers and the
inertial sensors are: roll and pitch angle, body-axis rates and angular
accelerations, and the three CES body accelerometers. Translational outputs
(speeds, sideslip, accelerations) are those of the sprung mass's CG, the
mass-weighted mean of frame and body CG (the nominal model's chassis CG).
The suspension kinematics (camber, contact velocities) use the frame, as on
the car.

Parameters and typical values
-----------------------------
- ``roll_stiffness`` 5.0e5 N*m/rad, range 5e4...1e7: no public body-mount
  value (reference sect. 3: "not found"; 1-3 kN/mm per mount [unverified]).
  The issue asks for "a few times the suspension roll stiffness": this
  model's suspension gives about 1.1e5 (front, 9500 N*m at 5 deg) + 0.66e5
  (rear, 5800 N*m at 5 deg) = 1.75e5 N*m/rad (thesis K&C ranges,
  thesis-facts.md), so 3x = 5e5. Body roll mode about 4 Hz on a fixed frame.
- ``pitch_stiffness`` 1.5e6 N*m/rad, range 1e5...3e7: chosen for a pitch
  mode of "a few Hz" (issue): 3.6 Hz on a fixed frame with f = 0.6.
- ``roll_damping`` 6.0e3, ``pitch_damping`` 2.0e4 N*m*s/rad: about 15 %
  of critical at the typical stiffnesses (2 zeta sqrt(k I)); rubber mounts'
  loss factors of 0.1-0.3 [unverified].
- ``body_mass_fraction`` 0.6 [assumed]: engine, transmission, transfer case,
  fuel and the frame itself (roughly 800-1000 kg) ride on the frame.
- ``axis_below_cg`` 0.3 m [assumed]: mounts on the frame rails about 0.3 m
  below the body's CG.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass


from plant import hooks
from plant.mechanisms.common import effects, mparam
from plant.model import LinkSpec
from plant.rigid_body import point_acceleration_along
from trackreplay import catalog

_N = lambda n: catalog.get(n).name  # noqa: E731 - validated catalog names
_ROLL, _PITCH, _HEADING = _N("roll_angle"), _N("pitch_angle"), _N("heading")
_P, _Q, _R = _N("roll_rate"), _N("pitch_rate"), _N("yaw_rate")
_DP, _DQ, _DR = _N("roll_acceleration"), _N("pitch_acceleration"), _N("yaw_acceleration")
_VX, _VY, _VZ, _BETA = _N("speed"), _N("lateral_velocity"), _N("vertical_velocity"), _N("sideslip_angle")
_AX, _AY, _AZ = _N("longitudinal_acceleration"), _N("lateral_acceleration"), _N("vertical_acceleration")
_ACCEL_NAMES = tuple(_N(f"body_vertical_acceleration_{k}") for k in (1, 2, 3))

ROLL_JOINT = "body_mount_roll"
PITCH_JOINT = "body_mount_pitch"
GIMBAL_LINK = "body_mount_gimbal"
BODY_LINK = "body"
_GIMBAL_MASS = 1e-3  # kg: PyBullet needs a little mass on the link between the two joints


@dataclass(frozen=True)
class BodyMountParams:
    roll_stiffness: float = mparam("N*m/rad", 5.0e5, min=5e4, max=1e7,
                                   doc="mount roll stiffness body-to-frame; 3x the suspension's 1.75e5 "
                                       "[issue; not found]")
    pitch_stiffness: float = mparam("N*m/rad", 1.5e6, min=1e5, max=3e7,
                                    doc="mount pitch stiffness; gives a 3.6 Hz body pitch mode [issue: a few Hz]")
    roll_damping: float = mparam("N*m*s/rad", 6.0e3, min=0.0, max=2e5,
                                 doc="mount roll damping, about 15 % critical [unverified]")
    pitch_damping: float = mparam("N*m*s/rad", 2.0e4, min=0.0, max=5e5,
                                  doc="mount pitch damping, about 15 % critical [unverified]")
    body_mass_fraction: float = mparam("1", 0.6, min=0.05, max=0.9,
                                       doc="share of the chassis mass and inertia above the mounts [assumed]")
    axis_below_cg: float = mparam("m", 0.3, min=0.0, max=1.0,
                                  doc="height of the body CG above the mounts' roll/pitch axes [assumed]")


@hooks.register
class BodyMountCompliance(hooks.Mechanism):
    """Body roll and pitch on rubber mounts above the frame (body-on-frame)."""

    name = "body_mount_compliance"
    kind = "physics"
    stage = 0
    Params = BodyMountParams
    outputs_read_motion = True   # its outputs hook reads the motion outputs only
    signature = {
        "channels": {**effects("gain", _ROLL, _P, _DP, _PITCH, _Q, _DQ), **effects("frequency", *_ACCEL_NAMES)},
        "band_hz": (0.3, 8.0),
        "regime": ("transient", "steady_cornering", "braking"),
        "scales_with": ("lateral_acceleration", "longitudinal_acceleration"),
        "direction": "odd",
        "main_param": "roll_stiffness",
    }

    # ------------------------------------------------------------------ build

    def build(self, spec) -> None:
        p = self.params
        f = p.body_mass_fraction
        base = spec.base
        m, inertia, cg = float(base.mass), tuple(float(v) for v in base.inertia), tuple(float(v) for v in base.com)
        self.body_mass = f * m
        self.frame_mass = (1.0 - f) * m - _GIMBAL_MASS
        base.mass = self.frame_mass
        base.inertia = tuple((1.0 - f) * v for v in inertia)
        h = p.axis_below_cg
        spec.add_link(LinkSpec(GIMBAL_LINK, base.name, ROLL_JOINT, "revolute", (cg[0], cg[1], cg[2] - h),
                               (1.0, 0.0, 0.0), mass=_GIMBAL_MASS, inertia=(1e-6, 1e-6, 1e-6, 0.0, 0.0, 0.0)))
        spec.add_link(LinkSpec(BODY_LINK, GIMBAL_LINK, PITCH_JOINT, "revolute", (0.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                               mass=self.body_mass, inertia=tuple(f * v for v in inertia), com=(0.0, 0.0, h)))

    def attach(self, plant) -> None:
        import pybullet  # here, not at import: listing or loading mechanisms starts no physics engine

        c = plant.client
        self._client = c
        self._body = body = plant.body
        self._joints = [plant.joint_index[ROLL_JOINT], plant.joint_index[PITCH_JOINT]]
        self._link = plant.joint_index[PITCH_JOINT]  # child link index = joint index
        self._torques = [0.0, 0.0]
        # Bound engine calls with this plant's client id, as the plant's own loop does: the
        # BulletClient wrapper's per-call lookup costs about as much as the call.
        cid = c._client
        P = functools.partial
        self._joint_states = P(pybullet.getJointStates, body, self._joints, physicsClientId=cid)
        self._set_torques = P(pybullet.setJointMotorControlArray, body, self._joints, pybullet.TORQUE_CONTROL,
                              physicsClientId=cid)
        self._link_state = P(pybullet.getLinkState, body, self._link, 1, 1, physicsClientId=cid)
        self._base_velocity = P(pybullet.getBaseVelocity, body, physicsClientId=cid)
        self._matrix = P(pybullet.getMatrixFromQuaternion, physicsClientId=cid)
        self._share = self.body_mass / (self.body_mass + self.frame_mass)
        cg = plant.mass.chassis_cg
        acc = plant.vehicle.accelerometers
        self._sensor_r = [(s[0] - cg[0], s[1] - cg[1], s[2] - cg[2])
                          for s in (acc.sensor_1_m, acc.sensor_2_m, acc.sensor_3_m)]
        self._dt = plant.dt
        self._prev_vb, self._prev_w, self._prev_vs = [0.0] * 3, [0.0] * 3, [0.0] * 3
        self._have_prev = False

    def reset(self, plant) -> None:
        for j in self._joints:
            self._client.resetJointState(self._body, j, 0.0, 0.0)
        self._have_prev = False

    # ------------------------------------------------------------------ every step

    def forces(self, plant) -> None:
        p = self.params
        (qr, wr, _, _), (qp, wp, _, _) = self._joint_states()
        t = self._torques
        t[0] = -p.roll_stiffness * qr - p.roll_damping * wr
        t[1] = -p.pitch_stiffness * qp - p.pitch_damping * wp
        self._set_torques(forces=t)
        # this step's start state, for the output accelerations (backward differences over one step)
        ls = self._link_state()
        vf = self._base_velocity()[0]
        vb, w, s = ls[6], ls[7], self._share
        pb, pw, ps = self._prev_vb, self._prev_w, self._prev_vs
        for k in range(3):
            pb[k] = vb[k]
            pw[k] = w[k]
            ps[k] = vf[k] + s * (vb[k] - vf[k])
        self._have_prev = True

    # ------------------------------------------------------------------ outputs

    def outputs(self, plant, o) -> None:
        ls = self._link_state()
        vf = self._base_velocity()[0]
        vb, w, s = ls[6], ls[7], self._share
        vs0, vs1, vs2 = vf[0] + s * (vb[0] - vf[0]), vf[1] + s * (vb[1] - vf[1]), vf[2] + s * (vb[2] - vf[2])
        R = self._matrix(ls[5])  # body link frame: the vehicle axes of the body
        o[_ROLL] = math.atan2(R[7], R[8])
        o[_PITCH] = math.asin(max(-1.0, min(1.0, -R[6])))
        o[_P] = w[0] * R[0] + w[1] * R[3] + w[2] * R[6]
        o[_Q] = w[0] * R[1] + w[1] * R[4] + w[2] * R[7]
        o[_R] = w[0] * R[2] + w[1] * R[5] + w[2] * R[8]
        psi = o[_HEADING]
        ch, sh = math.cos(psi), math.sin(psi)
        vx = vs0 * ch + vs1 * sh
        vy = -vs0 * sh + vs1 * ch
        o[_VX] = vx
        o[_VY] = vy
        o[_VZ] = vs2
        o[_BETA] = math.atan2(vy, vx) if vx * vx + vy * vy > 1e-6 else 0.0
        if not self._have_prev:
            return  # the plant's first output after reset: accelerations stay 0
        dt = self._dt
        vbp, wp, vsp = self._prev_vb, self._prev_w, self._prev_vs
        a0, a1, a2 = (vs0 - vsp[0]) / dt, (vs1 - vsp[1]) / dt, (vs2 - vsp[2]) / dt
        o[_AX] = a0 * ch + a1 * sh
        o[_AY] = -a0 * sh + a1 * ch
        o[_AZ] = a2
        aw0, aw1, aw2 = (w[0] - wp[0]) / dt, (w[1] - wp[1]) / dt, (w[2] - wp[2]) / dt
        o[_DP] = aw0 * R[0] + aw1 * R[3] + aw2 * R[6]
        o[_DQ] = aw0 * R[1] + aw1 * R[4] + aw2 * R[7]
        o[_DR] = aw0 * R[2] + aw1 * R[5] + aw2 * R[8]
        # CES accelerometers on the body: a_cg + alpha x r + w x (w x r), along body z.
        b0, b1, b2 = (vb[0] - vbp[0]) / dt, (vb[1] - vbp[1]) / dt, (vb[2] - vbp[2]) / dt
        ez0, ez1, ez2 = R[2], R[5], R[8]
        for k, name in enumerate(_ACCEL_NAMES):
            o[name] = point_acceleration_along(R, self._sensor_r[k], w, aw0, aw1, aw2, b0, b1, b2, ez0, ez1, ez2)
