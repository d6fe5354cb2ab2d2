"""The PyBullet plant of the vehicle: one multibody, tire forces, the step loop.

Use it through the co-simulation bus (:mod:`plant.bus`); the bus is the only
way in and out during a run::

    from plant import Plant, Bus, ConstantInputs, load_vehicle, DEFAULT_VEHICLE
    plant = Plant(load_vehicle(DEFAULT_VEHICLE))     # semi_active_dampers=, step_s=
    bus = Bus(plant, [Driver(maneuver), ConstantInputs.no_brakes()])
    bus.reset(entry_speed_mps=22.22, speed_hold_until_s=maneuver.speed_hold_until_s)
    while bus.time_s < maneuver.duration_s:
        bus.step()
        log(bus.time_s, bus.outputs)
    plant.close()

Inputs (:attr:`Plant.input_names`): ``steering_wheel_angle`` (rad),
``brake_pressure_command_{fl,fr,rl,rr}`` (Pa) and, with
``semi_active_dampers=True``, ``damper_force_command_{fl,fr,rl,rr}`` (N).

Model (see :mod:`plant.model` for the body structure and why)
--------------------------------------------------------------
- Chassis floating base; per corner a knuckle on a prismatic travel joint
  (body z) and a wheel on a revolute spin joint; a rack on a prismatic joint
  driven by a position servo from the hand-wheel angle (pinion gain from the
  hard-point geometry: the overall ratio is the geometry's, 20.09 for the
  shipped file, whose ``steering.overall_ratio_model`` states the seed's
  20.11; ``use_ratio = "measured"`` scales it by measured over model).
- Kinematic curves from the hard points (:mod:`plant.suspension`): road-wheel
  steer (rack and bump steer) and camber feed the tire model; the contact
  point's path gives the jacking/anti-pitch generalised force
  ``F . d(r_contact)/dz`` on the travel DOF (this is what puts the roll
  centre at its kinematic height); the slip velocity is taken at the same
  point with the same path, so the tire's power balance is exact. The
  knuckle reacts the brake torque, and its pitch per travel makes that
  reaction a travel force too (an outboard brake's anti-dive: the brake
  force acts along the knuckle-fixed point's path at the patch); the wheel's
  spin is absolute, so drive and rolling-resistance torques do not.
- Springs, dampers (strut force times strut motion ratio) and anti-roll bars
  (twist from the two drop links) act as joint forces between knuckle and
  chassis, from the joint positions and velocities.
- Tires: :class:`plant.tire.MagicFormulaTire` per wheel (mirrored on the
  right). No PyBullet contact (no body has a collision shape): the normal
  load comes from the tire's vertical stiffness and damping and the wheel
  centre's height above the flat road along the wheel plane; slip angle and
  ratio from the contact point's velocity in the wheel's heading frame
  (``|vx|`` floored at ``tire.slip_low_speed_mps``). A tire force acts at the
  contact point on the knuckle; it is applied as the same force on the
  chassis at that point plus its component along the travel joint (exactly
  equivalent for a prismatic child, and one engine call instead of eight).
- Wheel spin: brake torque ``T = -T_max(p) tanh(w / w0)`` and the coast-mode
  drive torque, integrated *linearly implicitly* together with the tire's
  longitudinal force (slope bound ``s = dFx/dkappa <= K_x(Fz)``): the spin
  DOF of a 1.9 kg m^2 wheel against a 120 kN slip stiffness has a time
  constant below 1 ms at low speed, which an explicit force at 1 ms cannot
  follow. The implicit update is exact in steady state and stable at any speed.
- Coast mode: all four wheels get a PI drive torque that holds the entry speed
  until ``speed_hold_until_s``, then zero. It starts trimmed: its integral
  balances the mechanisms' steady resistance (drag, rolling resistance) at
  the entry speed, as after a long run-in.
- Blow-up (non-finite or runaway speeds and rates) raises
  :class:`plant.errors.PlantDivergedError` naming the time and the first bad state.

Outputs are catalog channels in :attr:`Plant.outputs` (a dict updated in
place by :meth:`Plant.update_outputs`), names in :attr:`Plant.output_names`.
Motion outputs are ideal values at the chassis (sprung body) CG: speeds and
accelerations in the road plane along the heading (x), across it (y) and
vertical (z), with no gravity component; angular rates and accelerations in
body axes (ideal gyros). Throttle and engine channels are not produced: the
plant has no drive train (the seed's coast mode).

The step loop's arithmetic is compiled (:mod:`plant.loop`, numba; the same
bits as the plain-Python loop it replaced): Python keeps the engine calls,
the hook points and the bookkeeping. The per-corner buffers (``plant.fy``
...) are rows of one preallocated float64 array that the kernels write in
place; PyBullet's own calls return tuples, which is the engine's interface.
The loop calls the engine functions directly with this plant's client id
(BulletClient's attribute proxy costs more than most calls).

Speed (``trackreplay bench plant``): about 30x real time for the full plant
and bus at 1 ms on the shared 2-core machine (12.9x with the plain-Python
loop), against about 150x for a bare ``stepSimulation`` loop of the same
multibody. Per 1 ms step: engine step about 8 us, state reads about 5.5 us,
force and torque writes about 2 us, the compiled kernels about 5 us (the
four Magic Formula evaluations included), the plant's own Python about 6 us,
the bus and the outputs about 4 us.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import os
import sys
import math
import weakref

import numpy as np
import pybullet
from pybullet_utils import bullet_client

from trackreplay import catalog
from trackreplay.catalog import CORNERS
from trackreplay.units import STANDARD_GRAVITY

from plant import hooks, loop, model, suspension
from plant.errors import PlantDivergedError
from plant.rigid_body import point_acceleration_along
from plant.suspension import DAMPER_RATIO
from plant.tire import MagicFormulaTire, TireParams

_N = catalog.get  # validates every name at import


@contextlib.contextmanager
def _quiet_stdout():
    """Silence the C library's stdout (fd 1) for a moment; Python's own prints are flushed first."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(devnull)
        os.close(saved)


def _names(stem: str) -> tuple[str, ...]:
    return tuple(_N(f"{stem}_{c}").name for c in CORNERS)


STEERING_WHEEL_ANGLE = _N("steering_wheel_angle").name
BRAKE_COMMAND = _names("brake_pressure_command")
DAMPER_COMMAND = _names("damper_force_command")

MOTION_OUTPUTS = tuple(_N(n).name for n in (
    "speed", "lateral_velocity", "vertical_velocity", "sideslip_angle", "yaw_rate", "roll_rate", "pitch_rate",
    "roll_angle", "pitch_angle", "heading", "position_x", "position_y", "longitudinal_acceleration",
    "lateral_acceleration", "vertical_acceleration", "roll_acceleration", "pitch_acceleration",
    "yaw_acceleration", "steering_wheel_angle", "steering_wheel_rate", "master_cylinder_pressure",
    "body_vertical_acceleration_1", "body_vertical_acceleration_2", "body_vertical_acceleration_3"))
CORNER_STEMS = ("road_wheel_angle", "brake_pressure", "damper_displacement", "damper_velocity", "damper_force",
                "suspension_deflection", "wheel_speed", "camber_angle", "slip_angle", "slip_ratio",
                "tire_force_x", "tire_force_y", "tire_force_z", "aligning_moment", "wheel_load_change")
CORNER_OUTPUTS = tuple(_names(stem) for stem in CORNER_STEMS)
CORNER_OUTPUT_NAMES = tuple(n for group in CORNER_OUTPUTS for n in group)
#: Corner outputs that are a row of the step loop's buffer as it stands (the others are derived).
BUFFER_CORNER_STEMS = {"road_wheel_angle": loop.STEER, "brake_pressure": loop.BRAKE_PRESSURE,
                       "damper_force": loop.DAMPER_FORCE, "suspension_deflection": loop.TRAVEL,
                       "wheel_speed": loop.WHEEL_SPEED, "camber_angle": loop.CAMBER, "slip_angle": loop.SLIP_ANGLE,
                       "slip_ratio": loop.SLIP_RATIO, "tire_force_x": loop.FX, "tire_force_y": loop.FY,
                       "tire_force_z": loop.FZ, "aligning_moment": loop.MZ}
#: Outputs refreshed on every exchange when controllers read only these (see Plant.update_outputs).
BASIC_OUTPUT_NAMES = MOTION_OUTPUTS[:21]
OUTPUT_NAMES = MOTION_OUTPUTS + CORNER_OUTPUT_NAMES


class Plant:
    """The vehicle as a PyBullet multibody with tire, suspension and brake forces.

    Parameters
    ----------
    vehicle : plant.vehicle.Vehicle
    semi_active_dampers : bool
        When True the damper forces are plant inputs ``damper_force_command_xx``
        (N along the strut, + resisting compression) instead of the passive curves.
    step_s : float
        Plant integration step, s (1 ms or finer).
    friction_scale : float, optional
        Multiplies the road friction (0 for the K&C rigs' free-floating pads).
    fixed_chassis : bool
        The chassis is fixed in space (a K&C rig holds it; its pose is set
        with :meth:`hold_chassis`).

    Attributes
    ----------
    input_names, output_names : tuple of str
    inputs : dict
        Current input values (written by the bus only).
    outputs : dict
        Current output values (updated by :meth:`update_outputs`).
    time_s : float
    client : pybullet_utils.bullet_client.BulletClient
        This plant's own physics server (DIRECT).
    """

    def __init__(self, vehicle, *, semi_active_dampers: bool = False, step_s: float = 0.001,
                 friction_scale: float = 1.0, fixed_chassis: bool = False):
        if not (0.0 < step_s <= 0.001 + 1e-12):
            raise ValueError(f"plant step must be in (0, 1 ms], got {step_s} s")
        self.vehicle = vehicle
        self.dt = float(step_s)
        self.semi_active_dampers = bool(semi_active_dampers)
        self.fixed_chassis = bool(fixed_chassis)
        self.gravity = STANDARD_GRAVITY
        self.input_names = (STEERING_WHEEL_ANGLE,) + BRAKE_COMMAND + (DAMPER_COMMAND if semi_active_dampers else ())
        self.output_names = OUTPUT_NAMES
        self.inputs = {n: 0.0 for n in self.input_names}
        self.outputs = {n: 0.0 for n in self.output_names}

        registry = hooks.registry()
        # Physics first, then the sensor chain in its real order (each class declares its stage).
        self.mechanisms = tuple(sorted((registry[name](prm) for name, prm in vehicle.mechanisms.items()),
                                       key=lambda m: getattr(type(m), "stage", 0)))
        self._build_tires(friction_scale)
        self._build_corners()
        self._build_body()
        self._allocate()
        self._points = hooks.bound_points(self.mechanisms)
        self._read_corners = None    # all outputs are computed (limit_outputs narrows them)
        self._read_sensors = True
        for point in hooks.STEP_POINTS + ("outputs", "reset"):
            setattr(self, f"_h_{point}", self._points[point])  # tuples: empty when unused
        self._h_steer = self._points["steer"]
        # No hook between reading the state and the tire forces: one compiled call.
        self._fused_sense = not (self._h_steer or self._h_slip or self._h_tire_forces)
        for attach in self._points["attach"]:
            attach(self)
        self.hold_inputs_for(1)
        self.reset()

    # ------------------------------------------------------------------ build

    def _build_tires(self, friction_scale: float) -> None:
        v = self.vehicle
        self.tire_params = TireParams.load(v.tire_path)
        if v.tire.cornering_stiffness_scale != 1.0:
            s = self.tire_params.scaling
            self.tire_params = dataclasses.replace(
                self.tire_params, scaling=dataclasses.replace(s, LKY=s.LKY * v.tire.cornering_stiffness_scale))
        mu = v.surface.friction_coefficient * friction_scale
        self.tires = []
        for c in CORNERS:
            scale = v.tire.front_mu_scale if c[0] == "f" else v.tire.rear_mu_scale
            self.tires.append(MagicFormulaTire(self.tire_params, mu * scale, side="left" if c[1] == "l" else "right"))
        self._mu_on = [1.0 if tire.mu_scale > 0.0 else 0.0 for tire in self.tires]
        # The four tires' constant vectors, refreshed at every reset (a mechanism may
        # change a tire's mu_scale when it attaches).
        self._tire_c = np.zeros((4, len(self.tires[0].constants)))
        # Effective rolling radius R_e(Fz) of the PAC2002 file, inlined in the loop:
        # R_e = R0 - rho0 (DREFF atan(BREFF Fz/FNOMIN) + FREFF Fz/FNOMIN), rho0 = FNOMIN/Cz.
        vp = self.tire_params.vertical
        rho0 = vp.FNOMIN / vp.VERTICAL_STIFFNESS
        self._re = (self.tire_params.dimension.UNLOADED_RADIUS, rho0 * vp.DREFF, vp.BREFF / vp.FNOMIN,
                    rho0 * vp.FREFF / vp.FNOMIN)
        t = self.tires[0]
        self.r0 = t.unloaded_radius_m
        self.kz = t.vertical_stiffness_n_m
        self.cz = t.vertical_damping_n_s_m
        # Upper bound of dFx/dkappa per newton of load, for the implicit spin update.
        fzmax = self.tire_params.vertical.FZMAX
        self.kx_per_n = max(t.longitudinal_slip_stiffness(f) / f for f in
                            [fzmax * k / 40.0 for k in range(1, 41)])

    def _build_corners(self) -> None:
        v = self.vehicle
        # Static loads need the wheel centres, the tables need the static loads:
        # the design wheel centres come straight from the hard points.
        centres = {}
        for c in CORNERS:
            wc = getattr(v, "front" if c[0] == "f" else "rear").kinematics.hardpoints.wheel_centre
            centres[c] = (float(wc[0]), float(wc[1]) if c[1] == "l" else -float(wc[1]), float(wc[2]))
        self.wheel_centres = centres
        self.mass = model.mass_properties(v, centres, self.gravity)
        self.corners = []
        for c in CORNERS:
            axle = getattr(v, "front" if c[0] == "f" else "rear")
            self.corners.append(suspension.CornerTables(
                axle.kinematics, "left" if c[1] == "l" else "right", suspension.spring_curve(axle.spring),
                self.mass.static_spring_force[c], suspension.damper_curve(axle.damper)))
        front = v.front.kinematics
        ratio_scale = 1.0 if v.steering.use_ratio == "model" else (
            v.steering.overall_ratio_model / v.steering.overall_ratio_measured)
        # Rack travel (m, + left) per hand-wheel angle (rad, + left); the pinion's
        # hand comes from the geometry (kinematics.CornerSolver.rack_travel).
        from plant.kinematics import CornerSolver
        self.rack_per_hand_wheel = CornerSolver(front, "left").rack_travel(1.0) * ratio_scale
        self.rack_limit = v.steering.rack_travel_limit_m
        arb = (v.front.anti_roll_bar, v.rear.anti_roll_bar)
        # Bar force at the drop link per metre of left-right link displacement difference.
        self.arb_rate = [a.torsional_rate_n_m_rad / a.lever_arm_m ** 2 for a in arb]
        self.brake_gain = [(v.brakes.front if c[0] == "f" else v.brakes.rear).torque_per_pa for c in CORNERS]
        self.static_load = [self.mass.static_wheel_load[c] for c in CORNERS]
        self.spin_inertia = [self.mass.wheel_spin_inertia[c] for c in CORNERS]
        self._spin_inertia_dt = [i / self.dt for i in self.spin_inertia]
        self._damper_fn = [corner.damper for corner in self.corners]
        self._brake_w0 = v.brakes.zero_speed_rad_s
        self._vlow = v.tire.slip_low_speed_mps
        sh = v.speed_hold
        self._hold_kp, self._hold_ki, self._hold_max = (sh.proportional_n_m_s_m, sh.integral_n_m_m,
                                                        sh.max_torque_n_m)
        lim = v.limits
        self._limits = (lim.max_speed_mps, lim.max_angular_rate_rad_s, lim.max_wheel_speed_rad_s)
        self._rack_gain = v.steering.rack_position_gain
        self._rack_force = v.steering.rack_max_force_n

    def _build_body(self) -> None:
        with _quiet_stdout():  # the engine prints "argv[0]=" on connect, into users' pipes
            c = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        self.client = c
        # Disconnect when the plant is collected or at interpreter exit, before module
        # teardown (BulletClient's own __del__ fails then).
        self._finalizer = weakref.finalize(self, _disconnect, c)
        c.setGravity(0.0, 0.0, -self.gravity)
        c.setTimeStep(self.dt)
        c.setPhysicsEngineParameter(numSolverIterations=10, deterministicOverlappingPairs=1)
        spec = model.build_spec(self.vehicle, self.mass, self.wheel_centres)
        for build in hooks.bound_points(self.mechanisms)["build"]:
            build(spec)
        self.spec = spec
        self.body = body = model.load_urdf(c, spec, fixed_base=self.fixed_chassis)
        joints = {}
        for j in range(c.getNumJoints(self.body)):
            info = c.getJointInfo(self.body, j)
            joints[info[1].decode()] = j
        self.joint_index = joints
        try:
            self.j_susp = [joints[f"suspension_{k}"] for k in CORNERS]
            self.j_spin = [joints[f"spin_{k}"] for k in CORNERS]
            self.j_rack = joints["rack"]
        except KeyError as exc:  # pragma: no cover - the spec always has them
            raise RuntimeError(f"model has no joint {exc}") from None
        # Link index of a joint's child link is the joint index in PyBullet.
        self.l_knuckle = list(self.j_susp)
        self.j_read = self.j_susp + self.j_spin + [self.j_rack]
        self.j_torque = self.j_susp + self.j_spin
        n = c.getNumJoints(self.body)
        c.setJointMotorControlArray(self.body, list(range(n)), pybullet.VELOCITY_CONTROL, forces=[0.0] * n)
        for j in range(-1, n):
            c.changeDynamics(self.body, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0)
        info = c.getDynamicsInfo(self.body, -1)
        self._inertial_pos, self._inertial_orn = info[3], info[4]
        ri = c.getMatrixFromQuaternion(self._inertial_orn)  # inertial axes in the chassis link frame
        # R_link = R_inertial * Ri^T; keep Ri^T row-major.
        self._rit = (ri[0], ri[3], ri[6], ri[1], ri[4], ri[7], ri[2], ri[5], ri[8])
        self._cg_link = tuple(self.mass.chassis_cg)
        # The step loop calls the engine directly with this plant's client id:
        # BulletClient's per-call attribute lookup costs more than the call itself.
        cid = c._client
        P = functools.partial
        self._api_step = P(pybullet.stepSimulation, physicsClientId=cid)
        self._api_base_pose = P(pybullet.getBasePositionAndOrientation, body, physicsClientId=cid)
        self._api_base_vel = P(pybullet.getBaseVelocity, body, physicsClientId=cid)
        self._api_joints = P(pybullet.getJointStates, body, self.j_read, physicsClientId=cid)
        self._api_matrix = P(pybullet.getMatrixFromQuaternion, physicsClientId=cid)
        self._api_force = P(pybullet.applyExternalForce, body, physicsClientId=cid)
        self._api_torque = P(pybullet.applyExternalTorque, body, physicsClientId=cid)
        self._api_joint_torques = P(pybullet.setJointMotorControlArray, body, self.j_torque, pybullet.TORQUE_CONTROL,
                                    physicsClientId=cid)
        self._api_motor = P(pybullet.setJointMotorControl2, body, physicsClientId=cid)

    def _allocate(self) -> None:
        # Per-corner state and force buffers (indices follow CORNERS): rows of one float64
        # array that the compiled loop (plant.loop) reads and writes in place; mechanisms
        # read and write the same memory through the row views (plant.fy[i] ...).
        self._buf = np.zeros((len(loop.ROWS), 4))
        for row, name in enumerate(loop.ROWS):
            setattr(self, name, self._buf[row])
        self._heading_x, self._heading_y = self.heading_x, self.heading_y
        self._cp = np.zeros((4, 3))
        self._b1 = np.zeros((4, suspension.NBUF))
        # Design wheel centres relative to the chassis CG, chassis axes.
        cg = self.mass.chassis_cg
        self._wc_offset = [tuple(self.wheel_centres[c][k] - cg[k] for k in range(3)) for c in CORNERS]
        self._torques = np.zeros(8)
        self.R = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])  # chassis axes, row-major world<-body
        self.rack_travel = 0.0
        self.rack_travel_target = 0.0
        self._rack_sent = math.nan
        accel = self.vehicle.accelerometers
        ref = (accel.sensor_1_m, accel.sensor_2_m, accel.sensor_3_m)
        self._sensor_r = [(p[0] - cg[0], p[1] - cg[1], p[2] - cg[2]) for p in ref]

    def _pack_constants(self) -> None:
        """The compiled loop's constant arrays: per-corner tables, curves and parameters.

        Packed at every :meth:`reset` from the plant's attributes (a K&C rig stiffens
        ``kz``/``cz``, a mechanism may rescale a tire's friction before the run).
        """
        tabs = self.corners
        cpar = np.zeros((4, len(loop.PARAMS)))
        tab1 = np.zeros((4, max(len(t.tab1) for t in tabs)))
        tab2 = np.zeros((4, max(len(t.tab2) for t in tabs)))
        for i, t in enumerate(tabs):
            row = dict(brake_gain=self.brake_gain[i], mu_on=self._mu_on[i], spin_inertia_dt=self._spin_inertia_dt[i],
                       ysign=t.ysign, wc_x=self._wc_offset[i][0], wc_y=self._wc_offset[i][1],
                       wc_z=self._wc_offset[i][2], t0=t.t0, t_inv=t.t_inv, nt=t.nt, k_inv=t.k_inv, nk=t.nk,
                       r0=t.r0, r_inv=t.r_inv, nr=t.nr, arb_rate=self.arb_rate[i // 2])
            cpar[i] = [float(row[k]) for k in loop.PARAMS]
            tab1[i, :len(t.tab1)] = t.tab1
            tab2[i, :len(t.tab2)] = t.tab2
        self._cpar, self._tab1, self._tab2 = cpar, tab1, tab2
        re0, rea, reb, rec = self._re
        g = dict(r0=self.r0, kz=self.kz, cz=self.cz, re0=re0, rea=rea, reb=reb, rec=rec, vlow=self._vlow,
                 w0=self._brake_w0, kx_per_n=self.kx_per_n)
        self._glob = np.array([float(g[k]) for k in loop.GLOBALS])
        # Damper curves [corner, branch (0 bump, 1 rebound), breakpoint].
        branches = [(d.bump, d.rebound) for d in self._damper_fn]
        n = max(c.n for b in branches for c in b)
        self._dmp_x, self._dmp_y, self._dmp_s = np.zeros((4, 2, n)), np.zeros((4, 2, n)), np.zeros((4, 2, n))
        self._dmp_n = np.zeros((4, 2), dtype=np.int64)
        for i, b in enumerate(branches):
            for k, c in enumerate(b):
                self._dmp_x[i, k, :c.n] = c.x
                self._dmp_y[i, k, :c.n] = c.y
                self._dmp_s[i, k, :c.n - 1] = c.slope
                self._dmp_n[i, k] = c.n
        self._limits = tuple(float(x) for x in self._limits)

    # ------------------------------------------------------------------ reset

    def reset(self, entry_speed_mps: float = 0.0, speed_hold_until_s: float = math.inf,
              steering_wheel_angle: float = 0.0) -> None:
        """Put the vehicle at static equilibrium at design height, straight ahead.

        Parameters
        ----------
        entry_speed_mps : float
            Initial forward speed (all bodies), m/s; wheels roll freely at it.
        speed_hold_until_s : float
            Coast mode: the drive torques hold the entry speed until this time, s.
        steering_wheel_angle : float
            Initial hand-wheel angle, rad.
        """
        c, body = self.client, self.body
        self.time_s = 0.0
        self._steps = 0
        self.entry_speed = float(entry_speed_mps)
        self.speed_hold_until_s = float(speed_hold_until_s)
        self._hold_integral = self._trim_integral() if self.speed_hold_until_s > 0.0 else 0.0
        # Tire deflections at the static loads give the wheel-centre heights, hence the body pose.
        h = [self.r0 - self.static_load[i] / self.kz for i in range(4)]
        zf = 0.5 * (h[0] + h[1])
        zr = 0.5 * (h[2] + h[3])
        xf = 0.5 * (self.wheel_centres["fl"][0] + self.wheel_centres["fr"][0])
        xr = 0.5 * (self.wheel_centres["rl"][0] + self.wheel_centres["rr"][0])
        wcz = self.wheel_centres["fl"][2]
        theta = math.asin((zr - zf) / (xf - xr))
        z0 = zf - wcz * math.cos(theta) + xf * math.sin(theta)
        pos, orn = c.multiplyTransforms((0.0, 0.0, z0), model.quat_pitch(theta), self._inertial_pos,
                                        self._inertial_orn)
        c.resetBasePositionAndOrientation(body, pos, orn)
        c.resetBaseVelocity(body, (self.entry_speed, 0.0, 0.0), (0.0, 0.0, 0.0))
        rack = self._rack_target(steering_wheel_angle)
        for i, k in enumerate(CORNERS):
            re = self.tires[i].effective_rolling_radius(self.static_load[i])
            c.resetJointState(body, self.j_susp[i], 0.0, 0.0)
            c.resetJointState(body, self.j_spin[i], 0.0, self.entry_speed / re)
        c.resetJointState(body, self.j_rack, rack, 0.0)
        self.rack_travel_target = rack
        self._rack_sent = math.nan
        for n in self.input_names:
            self.inputs[n] = 0.0
        self.inputs[STEERING_WHEEL_ANGLE] = steering_wheel_angle
        self._swa_prev = steering_wheel_angle
        self.steering_wheel_rate = 0.0
        self._hold_phase = 0
        for buf in (self.steer_compliance, self.brake_pressure, self.brake_pressure_command, self.drive_torque,
                    self.damper_force, self.fx, self.fy, self.mz, self.fx_applied, self.wheel_torque,
                    self.fx_slope):
            buf[:] = 0.0
        self._pack_constants()
        for i, tire in enumerate(self.tires):
            self._tire_c[i] = tire.constants
        self._x0 = pos[0]
        self._y0 = pos[1]
        self._v = (self.entry_speed, 0.0, 0.0)
        self._w = (0.0, 0.0, 0.0)
        self._first = True
        for r in self._points["reset"]:
            r(self)
        self._sense()
        self.update_outputs()
        self._first = False

    def _trim_integral(self) -> float:
        """The hold's integral state at which its torque balances the mechanisms' steady resistance at the
        entry speed (without, a run would begin with the integrator winding up: a sag of a few cm/s under
        400 N of drag, and the recording's quiet-window speed would then not be the entry speed)."""
        force = sum(m.resistance(self, self.entry_speed) for m in self.mechanisms)
        if force == 0.0 or self._hold_ki <= 0.0:
            return 0.0
        per_wheel = force / sum(1.0 / t.effective_rolling_radius(w) for t, w in zip(self.tires, self.static_load))
        return min(per_wheel, self._hold_max) / self._hold_ki

    def _rack_target(self, swa: float) -> float:
        r = self.rack_per_hand_wheel * swa
        lim = self.rack_limit
        return lim if r > lim else (-lim if r < -lim else r)

    # ------------------------------------------------------------------ the step loop

    def hold_inputs_for(self, steps: int) -> None:
        """The inputs are written every ``steps`` plant steps and held between (the bus's interval): the
        steering-wheel rate is then the held angle's change over that interval, not 0 within it."""
        self._hold_steps = int(steps)
        self._hold_dt = self.dt * self._hold_steps
        self._hold_phase = 0

    def step(self) -> None:
        """Advance one plant step with the current :attr:`inputs`."""
        dt = self.dt
        inputs = self.inputs
        buf, b1 = self._buf, self._b1
        # --- actuators: commanded inputs -> actuator states; dampers (passive curve or
        # semi-active command): one compiled call (the damper does not depend on the actuators)
        swa = inputs[STEERING_WHEEL_ANGLE]
        if self._hold_phase == 0:   # a new held input: its rate over the interval it is held for
            self.steering_wheel_rate = (swa - self._swa_prev) / self._hold_dt
            self._swa_prev = swa
        self._hold_phase = (self._hold_phase + 1) % self._hold_steps
        r = self.rack_per_hand_wheel * swa
        lim = self.rack_limit
        self.rack_travel_target = lim if r > lim else (-lim if r < -lim else r)
        bc = BRAKE_COMMAND
        if self.semi_active_dampers:
            dc = DAMPER_COMMAND
            d0, d1, d2, d3 = inputs[dc[0]], inputs[dc[1]], inputs[dc[2]], inputs[dc[3]]
        else:
            d0 = d1 = d2 = d3 = 0.0
        loop.actuate(buf, b1, inputs[bc[0]], inputs[bc[1]], inputs[bc[2]], inputs[bc[3]], self.semi_active_dampers,
                     d0, d1, d2, d3, self._dmp_x, self._dmp_y, self._dmp_s, self._dmp_n)
        for h in self._h_actuators:
            h(self)
        if self.rack_travel_target != self._rack_sent:
            self._api_motor(self.j_rack, pybullet.POSITION_CONTROL, targetPosition=self.rack_travel_target,
                            positionGain=self._rack_gain, force=self._rack_force)
            self._rack_sent = self.rack_travel_target

        # --- coast mode: PI drive torque on forward speed, equal on all wheels
        if self.time_s < self.speed_hold_until_s:
            err = self.entry_speed - self._vx
            self._hold_integral += err * dt
            td = self._hold_kp * err + self._hold_ki * self._hold_integral
            lim = self._hold_max
            td = lim if td > lim else (-lim if td < -lim else td)
        else:
            td = 0.0
        for h in self._h_damper:
            h(self)

        # --- per corner: wheel spin (linearly implicit), travel-joint force, tire wrench on the chassis
        wrench = loop.corner_forces(buf, b1, self._cp, self.R, self._pos, td, self._torques, self._cpar, self._glob)
        for h in self._h_forces:
            h(self)
        # A force on a knuckle equals the same force on the chassis at the same point
        # plus its component along the travel joint (added above): one wrench call
        # instead of eight.
        self._api_force(-1, wrench[0:3], self._pos, pybullet.WORLD_FRAME)
        self._api_torque(-1, wrench[3:6], pybullet.WORLD_FRAME)
        self._api_joint_torques(forces=self._torques.tolist())  # a list converts twice as fast
        self._api_step()
        self._steps += 1
        self.time_s = self._steps * dt
        self._sense()

    # ------------------------------------------------------------------ sensing (state -> kinematics, tires)

    def _sense(self) -> None:
        """Read the state at :attr:`time_s`; evaluate kinematics, normal loads, slips and tire forces."""
        pos, orn = self._api_base_pose()
        v, w = self._api_base_vel()
        js = self._api_joints()
        m = self._api_matrix(orn)
        j0, j1, j2, j3, j4, j5, j6, j7, j8 = js
        js_pos = (j0[0], j1[0], j2[0], j3[0], j4[0], j5[0], j6[0], j7[0], j8[0])
        js_vel = (j0[1], j1[1], j2[1], j3[1], j4[1], j5[1], j6[1], j7[1], j8[1])
        self._v_prev, self._w_prev = self._v, self._w
        self._pos, self._v, self._w = pos, v, w
        self.rack_travel = js_pos[8]
        buf = self._buf
        if self._fused_sense:
            ok, ch, sh, roll = loop.sense(m, self._rit, self.R, pos, v, w, js_pos, js_vel, self._limits, buf,
                                          self._b1, self._cp, self._cpar, self._glob, self._tab1, self._tab2,
                                          self._tire_c)
        else:
            ok, ch, sh, roll = loop.body(m, self._rit, self.R, v, w, js_pos, js_vel, self._limits)
        if not ok:
            self._check(v, w, js)
        # Road-plane heading frame.
        self._ch, self._sh = ch, sh
        self._vx = v[0] * ch + v[1] * sh
        self._roll = roll
        if self._fused_sense:
            return
        for h in self._h_steer:
            h(self)
        loop.corners(pos, v, w, js_pos, js_vel, self.R, ch, sh, roll, buf, self._b1, self._cp, self._cpar,
                     self._glob, self._tab1, self._tab2)
        for h in self._h_slip:
            h(self)
        loop.tires(buf, self._tire_c)
        for h in self._h_tire_forces:
            h(self)

    def _check(self, v, w, js) -> None:
        """Raise PlantDivergedError on a non-finite or runaway state (NaN fails every comparison)."""
        vm, wm, sm = self._limits
        if (-vm < v[0] < vm and -vm < v[1] < vm and -vm < v[2] < vm
                and -wm < w[0] < wm and -wm < w[1] < wm and -wm < w[2] < wm
                and -sm < js[4][1] < sm and -sm < js[5][1] < sm and -sm < js[6][1] < sm and -sm < js[7][1] < sm
                and -1.0 < js[0][0] < 1.0 and -1.0 < js[1][0] < 1.0 and -1.0 < js[2][0] < 1.0
                and -1.0 < js[3][0] < 1.0):
            return
        states = [("chassis velocity x", v[0], vm), ("chassis velocity y", v[1], vm),
                  ("chassis velocity z", v[2], vm), ("chassis angular velocity x", w[0], wm),
                  ("chassis angular velocity y", w[1], wm), ("chassis angular velocity z", w[2], wm)]
        states += [(f"wheel speed {c}", js[4 + i][1], sm) for i, c in enumerate(CORNERS)]
        states += [(f"suspension travel {c}", js[i][0], 1.0) for i, c in enumerate(CORNERS)]
        for name, val, top in states:
            if not -top < val < top:
                raise PlantDivergedError(self.time_s, name, val)

    # ------------------------------------------------------------------ outputs

    def update_outputs(self, full: bool = True) -> None:
        """Write the outputs at :attr:`time_s` into :attr:`outputs`.

        Parameters
        ----------
        full : bool
            All outputs. ``False`` updates only :data:`BASIC_OUTPUT_NAMES` (vehicle
            motion and steering); the bus does that on exchanges where the
            controllers read nothing else (and updates nothing when they read
            no output at all), and completes the update whenever
            ``bus.outputs`` is read.
        """
        o = self.outputs
        R = self.R.tolist()  # plain floats in the outputs
        v, w = self._v, self._w
        ch, sh = self._ch, self._sh
        dt = self.dt
        vx = v[0] * ch + v[1] * sh
        vy = -v[0] * sh + v[1] * ch
        wb0 = w[0] * R[0] + w[1] * R[3] + w[2] * R[6]
        wb1 = w[0] * R[1] + w[1] * R[4] + w[2] * R[7]
        wb2 = w[0] * R[2] + w[1] * R[5] + w[2] * R[8]
        if self._first:
            ax = ay = az = a0 = a1 = 0.0
            al0 = al1 = al2 = 0.0
            aw0 = aw1 = aw2 = 0.0
        else:
            vp, wp = self._v_prev, self._w_prev
            a0, a1, az = (v[0] - vp[0]) / dt, (v[1] - vp[1]) / dt, (v[2] - vp[2]) / dt
            ax = a0 * ch + a1 * sh
            ay = -a0 * sh + a1 * ch
            aw0, aw1, aw2 = (w[0] - wp[0]) / dt, (w[1] - wp[1]) / dt, (w[2] - wp[2]) / dt
            # Body-axis angular acceleration: d(R^T w)/dt = R^T dw/dt (the w x w term vanishes).
            al0 = aw0 * R[0] + aw1 * R[3] + aw2 * R[6]
            al1 = aw0 * R[1] + aw1 * R[4] + aw2 * R[7]
            al2 = aw0 * R[2] + aw1 * R[5] + aw2 * R[8]
        o["speed"] = vx
        o["lateral_velocity"] = vy
        o["vertical_velocity"] = v[2]
        o["sideslip_angle"] = math.atan2(vy, vx) if vx * vx + vy * vy > 1e-6 else 0.0
        o["roll_rate"] = wb0
        o["pitch_rate"] = wb1
        o["yaw_rate"] = wb2
        o["roll_angle"] = self._roll
        o["pitch_angle"] = math.asin(max(-1.0, min(1.0, -R[6])))
        o["heading"] = math.atan2(R[3], R[0])
        o["position_x"] = self._pos[0] - self._x0
        o["position_y"] = self._pos[1] - self._y0
        o["longitudinal_acceleration"] = ax
        o["lateral_acceleration"] = ay
        o["vertical_acceleration"] = az
        o["roll_acceleration"] = al0
        o["pitch_acceleration"] = al1
        o["yaw_acceleration"] = al2
        o["steering_wheel_angle"] = self._swa_prev
        o["steering_wheel_rate"] = self.steering_wheel_rate
        o["master_cylinder_pressure"] = 0.0
        if full:
            if self._read_sensors:
                self._update_sensor_outputs(o, R, a0, a1, az, aw0, aw1, aw2)
            if self._read_corners is None:
                self._update_corner_outputs(o)
            else:
                b = self._buf.tolist()
                for name, row, i in self._read_corners:
                    o[name] = b[row][i]
        for h in self._h_outputs:
            h(self, o)

    def limit_outputs(self, names=None) -> None:
        """Compute only the outputs in ``names`` (and the motion) from here on; ``None``: all.

        For a run that logs a few channels and whose controllers read only those: the
        others keep stale values. It narrows nothing when an output hook may read more
        than the motion (:attr:`plant.hooks.Mechanism.outputs_read_motion`) or when a
        derived corner output (damper displacement or velocity, wheel-load change) is asked
        for; the values computed are the same either way.
        """
        self._read_corners, self._read_sensors = None, True
        if names is None or not all(h.__self__.outputs_read_motion for h in self._h_outputs):
            return
        names = set(names)
        reads = []
        for stem, group in zip(CORNER_STEMS, CORNER_OUTPUTS):
            for i, name in enumerate(group):
                if name in names:
                    if stem not in BUFFER_CORNER_STEMS:
                        return
                    reads.append((name, BUFFER_CORNER_STEMS[stem], i))
        self._read_corners = tuple(reads)
        self._read_sensors = any(n in names for n in MOTION_OUTPUTS[21:24])

    def _update_sensor_outputs(self, o, R, a0, a1, az, aw0, aw1, aw2) -> None:
        # Vertical (body z) accelerometers: a_cg + alpha x r + w x (w x r), body point r.
        w = self._w
        ez0, ez1, ez2 = R[2], R[5], R[8]
        names = MOTION_OUTPUTS[21:24]
        for k in range(3):
            if self._first:
                o[names[k]] = 0.0
            else:
                o[names[k]] = point_acceleration_along(R, self._sensor_r[k], w, aw0, aw1, aw2, a0, a1, az,
                                                       ez0, ez1, ez2)

    def _update_corner_outputs(self, o: dict) -> None:
        (n_rwa, n_bp, n_dd, n_dv, n_df, n_sd, n_ws, n_cb, n_sa, n_sr, n_fx, n_fy, n_fz, n_mz,
         n_dl) = CORNER_OUTPUTS
        L = loop
        b = self._buf.tolist()  # plain floats in the outputs
        steer, bp, travel, travel_rate, dforce = b[L.STEER], b[L.BRAKE_PRESSURE], b[L.TRAVEL], b[L.TRAVEL_RATE], \
            b[L.DAMPER_FORCE]
        ws, camber, sa, sr = b[L.WHEEL_SPEED], b[L.CAMBER], b[L.SLIP_ANGLE], b[L.SLIP_RATIO]
        fx, fy, fz, mz = b[L.FX], b[L.FY], b[L.FZ], b[L.MZ]
        ratio = self._b1[:, DAMPER_RATIO].tolist()
        for i in range(4):
            o[n_rwa[i]] = steer[i]
            o[n_bp[i]] = bp[i]
            dd = self.corners[i].damper_displacement(travel[i])
            self.damper_displacement[i] = dd
            o[n_dd[i]] = dd
            o[n_dv[i]] = ratio[i] * travel_rate[i]
            o[n_df[i]] = dforce[i]
            o[n_sd[i]] = travel[i]
            o[n_ws[i]] = ws[i]
            o[n_cb[i]] = camber[i]
            o[n_sa[i]] = sa[i]
            o[n_sr[i]] = sr[i]
            o[n_fx[i]] = fx[i]
            o[n_fy[i]] = fy[i]
            o[n_fz[i]] = fz[i]
            o[n_mz[i]] = mz[i]
            o[n_dl[i]] = fz[i] - self.static_load[i]

    # ------------------------------------------------------------------ lifetime

    def close(self) -> None:
        """Disconnect this plant's physics server (also done when the plant is collected)."""
        finalizer = getattr(self, "_finalizer", None)
        if finalizer is not None:
            finalizer()
        self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _disconnect(client) -> None:
    try:
        client.disconnect()  # sets the client's id to -1: its __del__ then does nothing
    except pybullet.error:  # pragma: no cover - already gone
        pass
