"""Each mechanism against its own closed form or limiting case (issue 7).

Physics mechanisms run on the real plant (through its bus, or stepped
directly on a rig: a clamped frame, a tilted road at standstill);
measurement mechanisms are checked on whole runs against the same formula
evaluated independently in NumPy, since they leave the physics untouched.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import test_mechanisms_support as S
from plant import Bus, ConstantInputs
from plant.mechanisms.common import body_from_heading
from plant.mechanisms.damper_frequency_dependence import curve_slope
from plant.suspension import damper_curve
from replay.maneuvers import Driver, RecordedSteering
from trackreplay.units import DEG

CORNERS = ("fl", "fr", "rl", "rr")


def straight(entry_kmh: float, duration_s: float) -> RecordedSteering:
    """Hands off, coasting from t = 0."""
    return RecordedSteering(time_s=(0.0, duration_s), angle_rad=(0.0, 0.0), entry_speed_kmh=entry_kmh,
                            speed_hold_until_s=0.0)


def constant_steer(angle_deg: float, duration_s: float = 6.0, entry_kmh: float = 80.0) -> RecordedSteering:
    """Ramp to ``angle_deg`` over 1 s from t = 0.5 s, hold; speed held throughout (steady circle)."""
    a = angle_deg * DEG
    return RecordedSteering(time_s=(0.0, 0.5, 1.5, duration_s), angle_rad=(0.0, 0.0, a, a),
                            entry_speed_kmh=entry_kmh, speed_hold_until_s=math.inf)


def sine_steer(amplitude_deg: float, frequency_hz: float, duration_s: float, entry_kmh: float) -> RecordedSteering:
    t = np.arange(0.0, duration_s + 1e-9, 0.001)
    a = amplitude_deg * DEG * np.sin(2 * math.pi * frequency_hz * t) * np.clip(t / 0.5, 0.0, 1.0)
    return RecordedSteering(time_s=tuple(t), angle_rad=tuple(a), entry_speed_kmh=entry_kmh,
                            speed_hold_until_s=math.inf)


def sine_fit(t, y, frequency_hz):
    """(amplitude, phase rad) of ``y ~ A sin(w t + phase) + c``."""
    w = 2 * math.pi * frequency_hz
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return math.hypot(a, b), math.atan2(b, a)


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def m_eff(plant) -> float:
    """Vehicle mass plus the wheels' spin inertia referred to the road, kg."""
    return plant.mass.total_mass + sum(plant.spin_inertia[i] / plant.rolling_radius[i] ** 2 for i in range(4))


# --------------------------------------------------------------------------- body_mount_compliance


@pytest.mark.parametrize("axis", ["roll", "pitch"])
def test_body_mode_on_a_clamped_frame_is_sqrt_k_over_i(axis):
    """Frame held (a rig), body released at 0.01 rad: f = sqrt((k - m g h) / (I + m h^2)) / 2 pi."""
    k = 5e5 if axis == "roll" else 1.5e6
    v = S.vehicle_with(((f"body_mount_compliance.{axis}_stiffness", k), ("body_mount_compliance.roll_damping", 0.0),
                        ("body_mount_compliance.pitch_damping", 0.0)))
    prm = v.mechanisms["body_mount_compliance"]
    with S.plant_of(v) as plant:
        plant.reset(entry_speed_mps=0.0)
        c = plant.client
        pos, orn = c.getBasePositionAndOrientation(plant.body)
        clamp = c.createConstraint(plant.body, -1, -1, -1, c.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos,
                                   childFrameOrientation=orn)
        c.changeConstraint(clamp, maxForce=1e10)
        joint = plant.joint_index["body_mount_" + axis]
        c.resetJointState(plant.body, joint, 0.01, 0.0)
        q = []
        for _ in range(2500):
            plant.step()
            q.append(c.getJointState(plant.body, joint)[0])
        body = plant.spec.link("body")
    q = np.asarray(q)
    t = (np.arange(len(q)) + 1) * 0.001
    down = t[1:][(q[:-1] > 0) & (q[1:] <= 0)]
    f_meas = 1.0 / np.mean(np.diff(down))
    h = prm.axis_below_cg
    inertia = (body.inertia[0] if axis == "roll" else body.inertia[1]) + body.mass * h * h
    f_pred = math.sqrt((k - body.mass * 9.80665 * h) / inertia) / (2 * math.pi)
    assert f_meas == pytest.approx(f_pred, rel=0.005)
    assert 3.0 < f_pred < 5.0  # "a few Hz" at the typical values
    assert np.max(np.abs(q[-500:])) == pytest.approx(0.01, rel=0.02)  # undamped: no decay


def test_body_roll_in_a_steady_turn_balances_the_mount_moment():
    """k phi_rel = m_b h (a_y cos phi + g sin phi), phi the body's roll: the mounts carry the body's roll moment."""
    v = S.vehicle_with((("body_mount_compliance.roll_stiffness", 3e5),))
    prm = v.mechanisms["body_mount_compliance"]
    with S.plant_of(v) as plant:
        bus = Bus(plant, [Driver(constant_steer(60.0)), ConstantInputs.no_brakes()])
        bus.reset(entry_speed_mps=80 / 3.6, speed_hold_until_s=math.inf)
        bus.run(6.0)
        phi_rel = plant.client.getJointState(plant.body, plant.joint_index["body_mount_roll"])[0]
        o = bus.outputs
        ay, phi = o["lateral_acceleration"], o["roll_angle"]
        m_b = plant.spec.link("body").mass
    moment = m_b * prm.axis_below_cg * (ay * math.cos(phi) + 9.80665 * math.sin(phi))
    assert ay > 4.0 and phi_rel > 0.005
    assert prm.roll_stiffness * phi_rel == pytest.approx(moment, rel=0.02)


# --------------------------------------------------------------------------- steering_compliance


def _steady_circle(settings):
    v = S.vehicle_with(settings)
    with S.plant_of(v) as plant:
        bus = Bus(plant, [Driver(constant_steer(80.0)), ConstantInputs.no_brakes()])
        bus.reset(entry_speed_mps=80 / 3.6, speed_hold_until_s=math.inf)
        bus.run(6.0)
        o = dict(bus.outputs)
        kin = []
        for i in (0, 1):  # the kinematic steer (rack + bump steer) at this travel and rack position
            out = [0.0, 0.0]
            plant.corners[i].steer_camber(plant.travel[i], plant.rack_travel, out)
            kin.append(out[0])
    return o, kin


def test_steering_ratio_rises_under_lateral_load():
    """delta = delta_kin + C (M_fl + M_fr)/2, M = Mz - t_m Fy: the effective ratio rises by delta_kin / delta."""
    c, trail = 1.75e-5, 0.02
    o, kin = _steady_circle((("steering_compliance.compliance", c), ("steering_compliance.mechanical_trail", trail)))
    o0, _ = _steady_circle(())
    m_mean = 0.5 * sum(o[f"aligning_moment_{k}"] - trail * o[f"tire_force_y_{k}"] for k in ("fl", "fr"))
    lost = c * m_mean
    assert m_mean < -150.0  # both moments turn the wheels back out of the left turn (about -220 N*m at 0.6 g)
    for i, k in enumerate(("fl", "fr")):
        assert o[f"road_wheel_angle_{k}"] - kin[i] == pytest.approx(lost, rel=1e-6, abs=1e-9)
    swa = o["steering_wheel_angle"]
    ratio = swa / (0.5 * (o["road_wheel_angle_fl"] + o["road_wheel_angle_fr"]))
    ratio_kin = swa / (0.5 * (kin[0] + kin[1]))
    assert ratio == pytest.approx(swa / (0.5 * (kin[0] + kin[1]) + lost), rel=1e-6)
    assert ratio / ratio_kin == pytest.approx(1.0 / (1.0 + lost / (0.5 * (kin[0] + kin[1]))), rel=1e-6)
    ratio_nominal = swa / (0.5 * (o0["road_wheel_angle_fl"] + o0["road_wheel_angle_fr"]))
    assert ratio > 1.04 * ratio_nominal  # about 1 deg/kN*m: ratio 20 becomes about 21 at 0.6 g


# --------------------------------------------------------------------------- tire_relaxation


def _relaxed_force_phase(sigma, speed, freq, amp=0.01, fz=6600.0):
    """Drive the mechanism in a real plant with a sinusoidal kinematic slip at ``speed``; return (gain, lag)."""
    from plant.mechanisms.tire_relaxation import TireRelaxation

    v = S.vehicle_with((("tire_relaxation.lateral_length", sigma),))
    with S.plant_of(v) as plant:
        mech = next(m for m in plant.mechanisms if isinstance(m, TireRelaxation))
        mech.reset(plant)
        tire = plant.tires[0]
        t = np.arange(0.0, 3.0 + 4.0 / freq, plant.dt)
        alpha = amp * np.sin(2 * math.pi * freq * t)
        fy = np.empty_like(t)
        for k, a in enumerate(alpha):
            for i in range(4):
                plant.vx_wheel[i] = speed
                plant.slip_angle[i] = a      # the kinematic slip, as the plant writes it before the hook
                plant.slip_ratio[i] = 0.0
            mech.slip(plant)
            fy[k] = tire.forces(fz, plant.slip_ratio[0], plant.slip_angle[0], 0.0)[1]
        f_static = np.array([tire.forces(fz, 0.0, a, 0.0)[1] for a in alpha])
    m = t > t[-1] - 2.0 / freq
    g0, ph0 = sine_fit(t[m], f_static[m], freq)
    g1, ph1 = sine_fit(t[m], fy[m], freq)
    return g1 / g0, wrap(ph0 - ph1)


@pytest.mark.parametrize("speed,freq", [(80 / 3.6, 2.0), (40 / 3.6, 1.0), (80 / 3.6, 0.7)])
def test_lateral_force_lags_slip_by_atan_omega_sigma_over_v(speed, freq):
    """Fy behind the kinematic slip by atan(w sigma / V), gain 1/sqrt(1 + (w sigma / V)^2): a lag in distance."""
    sigma = 0.95
    gain, lag = _relaxed_force_phase(sigma, speed, freq)
    x = 2 * math.pi * freq * sigma / speed
    assert lag == pytest.approx(math.atan(x), abs=0.002)
    assert gain == pytest.approx(1.0 / math.sqrt(1.0 + x * x), rel=0.002)


def test_relaxation_lag_moves_the_whole_vehicle_response_later():
    """On the real plant's SwD the front lateral force and the yaw rate come later, the steer does not."""
    nom = S.swd()
    res = S.swd((("tire_relaxation.lateral_length", 0.95),))
    assert S.lag_s(nom, res, "tire_force_y_fl") > 0.03
    assert S.lag_s(nom, res, "yaw_rate") > 0.02
    assert abs(S.lag_s(nom, res, "road_wheel_angle_fl")) < 0.003


# --------------------------------------------------------------------------- brake_hydraulics


def test_brake_pressure_step_response():
    """Step of 8 MPa at 0.2 s, release at 1.2 s: dead time, build ramp, first-order tail, dump ramp."""
    td, tau, rb, rd, p = 0.1, 0.05, 2.6e7, 6.0e7, 8e6
    v = S.vehicle_with((("brake_hydraulics.dead_time", td), ("brake_hydraulics.time_constant", tau),
                        ("brake_hydraulics.build_rate", rb), ("brake_hydraulics.dump_rate", rd)))
    res = S.run(v, straight(0.0, 2.0), brakes=S.BrakePulse("fl", p, 0.2, 1.2), every=1,
                channels=("brake_pressure_fl", "brake_pressure_fr"))
    t, pb = res["time"], res["brake_pressure_fl"]

    def closed_form(t):
        t_on, t_off = 0.2 + td, 1.2 + td
        t1 = t_on + (p - rb * tau) / rb              # end of the rate-limited build
        if t <= t_on:
            return 0.0
        if t <= min(t1, t_off):
            return rb * (t - t_on)
        p_off = p - rb * tau * math.exp(-(t_off - t1) / tau)
        if t <= t_off:
            return p - rb * tau * math.exp(-(t - t1) / tau)
        t2 = t_off + (p_off - rd * tau) / rd          # end of the rate-limited dump
        if t <= t2:
            return p_off - rd * (t - t_off)
        return rd * tau * math.exp(-(t - t2) / tau)

    expected = np.array([closed_form(x) for x in t])
    assert np.max(np.abs(pb - expected)) < 0.003 * p
    assert np.all(pb[t <= 0.2 + td + 1e-9] == 0.0)          # nothing before the dead time
    assert np.max(np.diff(pb)) <= rb * 0.001 * (1 + 1e-9)    # the build rate limit holds
    assert np.min(np.diff(pb)) >= -rd * 0.001 * (1 + 1e-9)   # the dump rate limit holds
    assert np.all(res["brake_pressure_fr"] == 0.0)


# --------------------------------------------------------------------------- damper_friction


def test_damper_friction_force_velocity_curve():
    """F - F_damper(v) = F_c tanh(v / v_s): the curve itself, then in the loop on a whole SwD at 1 kHz."""
    from plant.mechanisms.damper_friction import DamperFriction

    fc, vs = 80.0, 0.01
    settings = (("damper_friction.friction_force", fc), ("damper_friction.smoothing_velocity", vs))
    with S.plant_of(S.vehicle_with(settings)) as plant:
        mech = next(m for m in plant.mechanisms if isinstance(m, DamperFriction))
        velocities = np.linspace(-0.2, 0.2, 81)
        extra = []
        for vel in velocities:
            for i in range(4):
                plant.damper_velocity[i] = vel
                plant.damper_force[i] = plant.corners[i].damper(vel)
            mech.damper(plant)
            extra.append(plant.damper_force[2] - plant.corners[2].damper(vel))
    extra = np.asarray(extra)
    assert np.max(np.abs(extra - fc * np.tanh(velocities / vs))) < 1e-12
    assert extra[-1] == pytest.approx(fc, rel=1e-6) and extra[0] == pytest.approx(-fc, rel=1e-6)
    assert np.all(np.diff(extra) >= 0)  # monotone: it only ever resists the motion

    # In the loop: the force logged at t_k was computed from the velocity logged at t_(k-1).
    res = S.run(S.vehicle_with(settings), S.SWD, channels=("damper_force_fl", "damper_velocity_fl"), every=1)
    curve = damper_curve(S.nominal_vehicle().front.damper)
    v_prev = res["damper_velocity_fl"][:-1]
    added = res["damper_force_fl"][1:] - np.array([curve(x) for x in v_prev])
    assert np.max(np.abs(added - fc * np.tanh(v_prev / vs))) < 1e-6
    assert np.mean(np.abs(v_prev) > 2.65 * vs) > 0.2  # much of the run slides at the full friction force


# --------------------------------------------------------------------------- damper_frequency_dependence


@pytest.mark.parametrize("freq", [1.0, 3.0, 9.0])
def test_maxwell_damper_gain_and_phase(freq):
    """On a linear curve segment: F/v = c / (1 + j w tau), tau = c / k_s (gain and phase vs frequency)."""
    from plant.mechanisms.damper_frequency_dependence import DamperFrequencyDependence, DamperFrequencyParams

    v = S.vehicle_with((("damper_frequency_dependence.series_stiffness", 5e4),))
    with S.plant_of(v) as plant:
        mech = next(m for m in plant.mechanisms if isinstance(m, DamperFrequencyDependence))
        assert isinstance(mech.params, DamperFrequencyParams)
        curve = plant.corners[0].damper
        v0, amp = 0.3, 0.05                      # inside the bump segment 0.2...0.4 m/s
        c = curve_slope(curve, v0)
        tau = c / mech.params.series_stiffness
        w = 2 * math.pi * freq
        t = np.arange(0.0, 4.0 / freq + 2.0, plant.dt)
        force = np.empty_like(t)
        mech.reset(plant)
        for k, tk in enumerate(t):
            vel = v0 + amp * math.sin(w * tk)
            for i in range(4):
                plant.damper_velocity[i] = vel
                plant.damper_force[i] = curve(vel)  # what the plant computes before the hook
            mech.damper(plant)
            force[k] = plant.damper_force[0]
    m = t > t[-1] - 2.0 / freq
    gain, phase = sine_fit(t[m], force[m], freq)
    assert 0.1 < w * tau < 2.0
    assert gain / amp == pytest.approx(c / math.sqrt(1 + (w * tau) ** 2), rel=0.01)
    assert phase == pytest.approx(-math.atan(w * tau), abs=0.01)


def test_stiff_series_spring_is_the_nominal_damper():
    res = S.swd((("damper_frequency_dependence.series_stiffness", 1e8),))
    nom = S.swd()
    assert S.rel_change(nom, res, "damper_force_fl") < 0.01
    assert S.rel_change(nom, res, "pitch_rate") < 0.002


# --------------------------------------------------------------------------- aero_drag, rolling_resistance, road


def _coast(settings, entry_kmh=108.0, duration=4.0):
    v = S.vehicle_with(settings)
    with S.plant_of(v) as plant:
        plant.reset(entry_speed_mps=entry_kmh / 3.6)
        meff, mass = m_eff(plant), plant.mass.total_mass
    res = S.run(v, straight(entry_kmh, duration), channels=("speed",), every=10)
    return res, meff, mass


def test_aero_drag_coast_down():
    """v(t) = v0 / (1 + k v0 t / m_eff), k = rho CdA / 2."""
    cda, rho = 1.35, 1.225
    res, meff, _ = _coast((("aero_drag.drag_area", cda), ("aero_drag.air_density", rho)))
    nom, _, _ = _coast(())
    t, v = res["time"], res["speed"]
    v0 = v[0]
    expected = v0 / (1 + 0.5 * rho * cda * v0 * t / meff)
    assert np.max(np.abs(v - expected)) < 0.002 * v0
    assert v[-1] < v0 - 0.5                               # 30 m/s loses about 0.7 m/s in 4 s
    assert np.max(np.abs(nom["speed"] - v0)) < 0.001 * v0  # the nominal plant coasts without loss


def test_rolling_resistance_coast_down():
    """Constant deceleration c_rr g m / m_eff once the tires have taken up the braking slip."""
    c = 0.012
    res, meff, mass = _coast((("rolling_resistance.coefficient", c),))
    m = res["time"] > 0.5
    slope = np.polyfit(res["time"][m], res["speed"][m], 1)[0]
    assert -slope == pytest.approx(c * 9.80665 * mass / meff, rel=0.01)


def test_speed_hold_starts_trimmed_against_drag_and_rolling_resistance():
    """A held run begins in trim: the hold's integral balances the steady resistance at the entry speed,
    so the speed does not sag while the integrator winds up (an untrimmed start sagged 0.03 m/s)."""
    settings = (("aero_drag.drag_area", 1.35), ("rolling_resistance.coefficient", 0.012))
    v = S.vehicle_with(settings)
    res = S.run(v, straight(80.0, 1.5), channels=("speed",), every=10, hold_s=math.inf)
    v0 = 80.0 / 3.6
    with S.plant_of(v) as plant:
        plant.reset(entry_speed_mps=v0, speed_hold_until_s=math.inf)
        plant.step()
        r_e = [t.effective_rolling_radius(w) for t, w in zip(plant.tires, plant.static_load)]
        force = 0.5 * 1.225 * 1.35 * v0 ** 2 + 0.012 * sum(plant.static_load)
        first_torque = float(plant.drive_torque[0])
    assert np.max(np.abs(res["speed"] - v0)) < 0.002
    assert first_torque == pytest.approx(force / sum(1.0 / r for r in r_e), rel=1e-3)  # one step's PI error


def _standstill_on_road(settings, duration=5.0):
    chans = tuple(f"tire_force_{a}_{k}" for a in "yz" for k in CORNERS) + (
        "roll_angle", "lateral_acceleration", "vertical_acceleration", "pitch_angle")
    res = S.run(S.vehicle_with(settings), straight(0.0, duration), channels=chans, every=50)
    with S.plant_of(S.nominal_vehicle()) as plant:
        weight = plant.mass.total_mass * plant.gravity
    return res, weight


def test_crossfall_static_lateral_force_balance():
    """At rest on a crossfall phi: sum Fy = m g sin(phi) (up the slope), sum Fz = m g cos(phi)."""
    phi = 0.05
    res, weight = _standstill_on_road((("road.crossfall_angle", phi),))
    fy = sum(res[f"tire_force_y_{k}"][-1] for k in CORNERS)
    fz = sum(res[f"tire_force_z_{k}"][-1] for k in CORNERS)
    assert fy == pytest.approx(weight * math.sin(phi), rel=0.005)
    assert fz == pytest.approx(weight * math.cos(phi), rel=0.001)
    assert res["roll_angle"][-1] > 0.003   # the body leans toward the low (right) side


def test_grade_coast_decelerates_by_g_sin_theta():
    theta = 0.03
    res, meff, mass = _coast((("road.grade_angle", theta), ("road.crossfall_angle", 0.0)), entry_kmh=72.0)
    m = res["time"] > 0.5
    slope = np.polyfit(res["time"][m], res["speed"][m], 1)[0]
    assert -slope == pytest.approx(9.80665 * math.sin(theta) * mass / meff, rel=0.01)


def test_road_friction_scale_scales_every_tire():
    v = S.vehicle_with((("road.friction_scale", 0.6), ("road.crossfall_angle", 0.0)))
    with S.plant_of(v) as plant, S.plant_of(S.nominal_vehicle()) as nominal:
        for tire, tire0 in zip(plant.tires, nominal.tires):
            assert tire.mu_scale == pytest.approx(0.6 * tire0.mu_scale, rel=1e-12)
            assert tire.peak_friction(6600.0)[1] == pytest.approx(0.6 * tire0.peak_friction(6600.0)[1], rel=1e-12)
            assert tire.cornering_stiffness(6600.0) == tire0.cornering_stiffness(6600.0)


# --------------------------------------------------------------------------- accelerometer_gravity


def test_accelerometer_reads_gravity_at_a_static_roll_on_the_tilt():
    """At rest on a road of crossfall phi, body rolled r to the road: a_y reads g sin(phi + r), a_z g (cos - 1)."""
    phi = 0.05
    res, _ = _standstill_on_road((("road.crossfall_angle", phi), ("accelerometer_gravity.gravity_scale", 1.0)))
    tilt = phi + res["roll_angle"][-1]
    pitch = res["pitch_angle"][-1]
    g = 9.80665
    assert res["lateral_acceleration"][-1] == pytest.approx(g * math.sin(tilt) * math.cos(pitch), abs=3e-3)
    assert res["vertical_acceleration"][-1] == pytest.approx(g * (math.cos(tilt) * math.cos(pitch) - 1), abs=3e-3)


def test_accelerometer_gravity_is_the_body_axis_specific_force_on_a_whole_run():
    """f = Rx(roll)^T Ry(pitch)^T (a - g), sample by sample, from the ideal run's outputs."""
    nom = S.swd()
    res = S.swd((("accelerometer_gravity.gravity_scale", 1.0),))
    g = 9.80665
    for k in range(0, len(nom["time"]), 7):
        f = body_from_heading(nom["roll_angle"][k], nom["pitch_angle"][k], nom["longitudinal_acceleration"][k],
                              nom["lateral_acceleration"][k], nom["vertical_acceleration"][k] + g)
        assert res["longitudinal_acceleration"][k] == pytest.approx(f[0], abs=1e-9)
        assert res["lateral_acceleration"][k] == pytest.approx(f[1], abs=1e-9)
        assert res["vertical_acceleration"][k] == pytest.approx(f[2] - g, abs=1e-9)
    # in the left turn the body rolls right side down and the sensor over-reads by about g sin(roll)
    i = int(np.argmax(nom["lateral_acceleration"]))
    over = res["lateral_acceleration"][i] - nom["lateral_acceleration"][i]
    assert over == pytest.approx(g * math.sin(nom["roll_angle"][i]), rel=0.1)


# --------------------------------------------------------------------------- sensor_offset


def test_sensor_offset_adds_the_rigid_body_terms():
    """a_P = a + alpha x r + w x (w x r), v_P = v + w x r (body axes, turned into the heading frame)."""
    r = np.array([0.3, 0.1, -0.2])
    nom = S.swd()
    res = S.swd((("sensor_offset.offset_x", r[0]), ("sensor_offset.offset_y", r[1]),
                 ("sensor_offset.offset_z", r[2])))
    w = np.column_stack([nom["roll_rate"], nom["pitch_rate"], nom["yaw_rate"]])
    alpha = np.column_stack([nom["roll_acceleration"], nom["pitch_acceleration"], nom["yaw_acceleration"]])
    wr = np.cross(w, r)
    da = np.cross(alpha, r) + np.cross(w, wr)
    roll, pitch = nom["roll_angle"], nom["pitch_angle"]

    def to_heading(x):  # Ry(pitch) Rx(roll) x, row by row
        cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
        y = cr * x[:, 1] - sr * x[:, 2]
        z = sr * x[:, 1] + cr * x[:, 2]
        return np.column_stack([cp * x[:, 0] + sp * z, y, -sp * x[:, 0] + cp * z])

    dv, dah = to_heading(wr), to_heading(da)
    for name, j, d in (("speed", 0, dv), ("lateral_velocity", 1, dv), ("vertical_velocity", 2, dv),
                       ("longitudinal_acceleration", 0, dah), ("lateral_acceleration", 1, dah),
                       ("vertical_acceleration", 2, dah)):
        if name in nom:
            assert np.max(np.abs(res[name] - nom[name] - d[:, j])) < 1e-9, name
    # in the plane: a sensor x ahead reads the yaw acceleration x dr/dt on top of a_y
    assert np.max(np.abs(res["lateral_acceleration"] - nom["lateral_acceleration"])) > 0.3
    assert np.allclose(res["sideslip_angle"], np.arctan2(res["lateral_velocity"], res["speed"]), atol=1e-12)


# --------------------------------------------------------------------------- sensor_lag


def test_sensor_lag_step_response_is_delay_then_first_order():
    """Unit step at 0.1 s: 0 until 0.1 + T_d, then 1 - exp(-(t - 0.1 - T_d) / tau) at every update."""
    from plant.mechanisms.sensor_lag import SensorLag

    td, tau = 0.02, 0.015
    v = S.vehicle_with((("sensor_lag.delay", td), ("sensor_lag.time_constant", tau)))
    with S.plant_of(v) as plant:
        plant.reset(entry_speed_mps=0.0)  # first update: the lag starts at rest at the t = 0 values (0)
        mech = next(m for m in plant.mechanisms if isinstance(m, SensorLag))
        out = {n: 0.0 for n in mech.params.channels}
        ys, ts = [], []
        for _ in range(200):
            plant.step()
            for n in out:
                out[n] = 1.0 if plant.time_s >= 0.1 - 1e-12 else 0.0
            mech.outputs(plant, out)
            ys.append(out["yaw_rate"])
            ts.append(plant.time_s)
    t, y = np.asarray(ts), np.asarray(ys)
    expected = np.where(t >= 0.1 + td - 1e-9, 1.0 - np.exp(-(t - 0.1 - td) / tau), 0.0)
    assert np.max(np.abs(y - expected)) < 1e-9


def test_sensor_lag_delays_a_whole_run_by_td_plus_tau():
    """On a SwD (0.7 Hz, below the sensor's bandwidth) the channels shift by about T_d + tau, unattenuated."""
    nom = S.swd()
    res = S.swd((("sensor_lag.delay", 0.01), ("sensor_lag.time_constant", 0.01)))
    for name in ("yaw_rate", "lateral_acceleration", "roll_rate"):
        assert S.lag_s(nom, res, name) == pytest.approx(0.02, abs=0.0015)
        assert S.peak_ratio(nom, res, name) == pytest.approx(1.0, abs=0.01)
    assert np.array_equal(nom["roll_angle"], res["roll_angle"])  # not a listed channel
