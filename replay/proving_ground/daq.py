"""The data-acquisition chain: what a test engineer's instruments make of the test vehicle's motion.

The test vehicle is simulated with ideal outputs at every 1 ms
communication step (the plant's channels at the sprung body's CG, see
:mod:`plant.plant`). The chain turns them into a recording, in this order:

1. **Sensor physics** (:func:`sensor_readings`), applied here and not in the
   plant so that the vehicle's ESC keeps reading its own (ideal) sensors:

   - *lever arm* (the equations of :mod:`plant.mechanisms.sensor_offset`): the
     inertial sensor sits at ``r`` from the sprung CG, so its velocities and
     accelerations get ``w x r`` and ``alpha x r + w x (w x r)``. The stated
     position is written to the run's ``measurement`` record; the true ``r``
     is the stated one plus the shift of the CG by the perturbations (the
     engineer states it from the nominal CG) plus any ``sensor_offset`` effect.
     Positions and heading stay the CG's, as in the mechanism (an INS reports
     its solution at a configured point);
   - *gravity* (the equations of :mod:`plant.mechanisms.accelerometer_gravity`):
     the accelerometer is body-fixed, so it reads the specific force along its
     axes, ``g sin(roll)`` more in a left turn; the static 1 g is zeroed
     (``accel_frame = 'body'``). The road's tilt (:mod:`plant.mechanisms.road`)
     enters through the gravity vector;
   - *lag*, only with a ``sensor_lag`` effect (the equations of
     :mod:`plant.mechanisms.sensor_lag`: delay, then a first-order lag).

   The decision to apply them here, in vectorized form, rather than switch
   the mechanisms on in the test vehicle's plant: the ESC of the test vehicle
   reads ``lateral_acceleration`` (the thesis ESC's desired yaw rate is
   ``a_y / V``), and a real ESC has its own sensor cluster, not the test
   IMU. The equations are the mechanisms' own, so a diagnosis that fits
   ``sensor_offset`` or ``accelerometer_gravity`` fits the same model
   (``tests/test_proving_ground.py`` checks the equality against the
   mechanisms running in the plant).

2. **Anti-alias filter** per device: a 2nd-order Butterworth low-pass at
   0.4 times the device's sample rate, run causally on the 1 ms signal (its
   group delay, ``sqrt(2) / (2 pi f_c)``, is 2.8 ms at 200 Hz and 5.6 ms at
   100 Hz: :attr:`Device.group_delay_s`).
3. **Sampling** at the device's own clock (rate, and a phase drawn per
   campaign), by linear interpolation of the filtered 1 ms signal.
4. **Bias and noise**: a bias per channel (a campaign part, sigma ``bias``,
   the same every run: mounting, calibration; and a run part, sigma
   ``bias / 2``: zeroing before each run) plus white noise (sigma ``noise``).
5. **Quantisation** to the channel's resolution (its logged LSB).
6. **Timestamp jitter**: every frame of a device is stamped ``t_k + e_k``,
   ``e_k`` normal (sigma ``jitter_s``, clipped at 3 sigma), while its values
   belong to ``t_k``.
7. **Dropped frames**: a CAN frame is lost with probability
   ``drop_probability`` (only the vehicle-CAN device: the logger's own
   channels do not drop).

Instruments and numbers (all SI in the code; sigma values at the logged rate)
------------------------------------------------------------------------------
``inertial``, 200 Hz - a GNSS-aided tactical-grade INS of the OxTS RT3000
class, mounted on the floor near the front seats:
yaw/roll/pitch rate noise 0.05 deg/s, bias 0.01 deg/s, LSB 0.01 deg/s;
accelerations noise 0.02 m/s^2, bias 0.01 m/s^2 (about 1 mg; a 0.05 deg
mounting error alone gives 0.009 m/s^2), LSB 0.01 m/s^2. Sources: the LSBs
are the RT's CAN output scaling (OxTS RT User Manual, CAN tables 606h/608h:
0.01 m/s^2, 0.01 deg/s); a MEMS gyro of 0.007 deg/s/sqrt(Hz) and an
accelerometer of 120 ug/sqrt(Hz) (Xsens MTi-1 datasheet figures quoted in
Trans. Aerospace Res. 2023, doi 10.2478/tar-2023-0022) give 0.07 deg/s and
0.012 m/s^2 over 100 Hz: the test grade is at or below these [assumed].
``navigation``, 100 Hz - the same INS's solution: speed noise 0.014 m/s
(0.05 km/h RMS, the RT3000 class velocity figure [unverified]), LSB
0.01 m/s (CAN scaling); lateral velocity noise 0.02 m/s, LSB 0.01 m/s;
sideslip is ``atan2`` of the two measured velocities, LSB 0.01 deg;
heading noise 0.02 deg, bias 0.1 deg (dual antenna, 0.2 deg/m separation
at 2 m: OxTS RT manual "Heading accuracy"), LSB 0.01 deg; position noise
0.01 m (RTK), LSB 0.1 mm (CAN PosLocal scaling 0.0001 m).
``ride_height``, 100 Hz - body roll and pitch to the road from laser
height sensors (so the angles are to the road, as the plant's): noise
0.02 deg, bias 0.05 deg (zeroing on a pad that is not perfectly flat), LSB
0.01 deg [assumed].
``robot``, 200 Hz - the steering robot's encoder: angle noise 0.005 deg, LSB
0.01 deg; rate noise 0.2 deg/s, LSB 0.1 deg/s; zeroed every run (no bias); no
analogue filter (a digital encoder) [assumed].
``analog``, 200 Hz - the logger's analogue inputs: caliper pressure
transducers (0-20 MPa, 0.1 % FS accuracy class) noise 10 kPa, bias 15 kPa,
LSB 305 Pa (16 bit over 20 MPa); road-wheel angle sensors noise 0.02 deg,
bias 0.05 deg, LSB 0.01 deg [assumed].
``vehicle_can``, 100 Hz - the vehicle's own sensors read off its CAN bus:
ABS wheel speeds noise 0.02 rad/s, LSB 0.01 rad/s; the CES's three body
accelerometers noise 0.05 m/s^2, bias 0.03 m/s^2, LSB 0.01 m/s^2 (12 bit
over +-2 g); its four damper position sensors noise 0.3 mm, bias 1 mm, LSB
0.1 mm; frame jitter 0.2 ms, one frame in 500 lost [assumed].
Timestamp jitter of the logger's own inputs 20 us [assumed].

``noise`` levels: ``default`` (the figures above), ``none`` (no noise, bias,
jitter, drops or quantisation: the filters and sampling remain), ``xK``
(noise, biases and jitter times K; quantisation and drops as default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import signal

from trackreplay import catalog
from trackreplay.units import DEG, STANDARD_GRAVITY

#: Stated inertial-sensor position from the (nominal) sprung-body CG, body axes (x fwd, y left, z up), m:
#: on the floor between the front seats [assumed], "near, not at, the CG".
DEFAULT_SENSOR_POSITION_M = (0.25, 0.0, -0.30)
SIMULATION_RATE_HZ = 1000.0

_N = lambda n: catalog.get(n).name  # noqa: E731 - validated catalog names
VX, VY, VZ, BETA = _N("speed"), _N("lateral_velocity"), _N("vertical_velocity"), _N("sideslip_angle")
AX, AY, AZ = _N("longitudinal_acceleration"), _N("lateral_acceleration"), _N("vertical_acceleration")
P, Q, R = _N("roll_rate"), _N("pitch_rate"), _N("yaw_rate")
DP, DQ, DR = _N("roll_acceleration"), _N("pitch_acceleration"), _N("yaw_acceleration")
ROLL, PITCH, HEADING = _N("roll_angle"), _N("pitch_angle"), _N("heading")


@dataclass(frozen=True)
class ChannelSpec:
    """One logged channel: noise and bias (1 sigma) and resolution (LSB), SI; 0 = none."""

    name: str
    noise: float = 0.0
    bias: float = 0.0
    resolution: float = 0.0


@dataclass(frozen=True)
class Device:
    """One instrument: its clock, anti-alias filter, jitter and frame loss, and its channels."""

    name: str
    rate_hz: float
    channels: tuple[ChannelSpec, ...]
    antialias: bool = True
    jitter_s: float = 20e-6
    drop_probability: float = 0.0

    @property
    def cutoff_hz(self) -> float:
        return 0.4 * self.rate_hz

    @property
    def group_delay_s(self) -> float:
        """Low-frequency group delay of the anti-alias filter, s (0 without one)."""
        return math.sqrt(2.0) / (2.0 * math.pi * self.cutoff_hz) if self.antialias else 0.0

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)


def _ch(name, noise=0.0, bias=0.0, resolution=0.0) -> ChannelSpec:
    return ChannelSpec(catalog.get(name).name, noise, bias, resolution)


def _corners(stem, **kw) -> tuple[ChannelSpec, ...]:
    return tuple(_ch(catalog.corner(stem, c), **kw) for c in catalog.CORNERS)


RATE = dict(noise=0.05 * DEG, bias=0.01 * DEG, resolution=0.01 * DEG)
ACCEL = dict(noise=0.02, bias=0.01, resolution=0.01)

#: The instruments of the default chain (see the module docstring for the numbers and their sources).
DEVICES: tuple[Device, ...] = (
    Device("inertial", 200.0, (_ch("yaw_rate", **RATE), _ch("roll_rate", **RATE), _ch("pitch_rate", **RATE),
                               _ch("longitudinal_acceleration", **ACCEL), _ch("lateral_acceleration", **ACCEL),
                               _ch("vertical_acceleration", **ACCEL))),
    Device("navigation", 100.0, (_ch("speed", noise=0.014, resolution=0.01),
                                 _ch("lateral_velocity", noise=0.02, resolution=0.01),
                                 _ch("sideslip_angle", resolution=0.01 * DEG),
                                 _ch("heading", noise=0.02 * DEG, bias=0.1 * DEG, resolution=0.01 * DEG),
                                 _ch("position_x", noise=0.01, resolution=1e-4),
                                 _ch("position_y", noise=0.01, resolution=1e-4))),
    Device("ride_height", 100.0, (_ch("roll_angle", noise=0.02 * DEG, bias=0.05 * DEG, resolution=0.01 * DEG),
                                  _ch("pitch_angle", noise=0.02 * DEG, bias=0.05 * DEG, resolution=0.01 * DEG))),
    Device("robot", 200.0, (_ch("steering_wheel_angle", noise=0.005 * DEG, resolution=0.01 * DEG),
                            _ch("steering_wheel_rate", noise=0.2 * DEG, resolution=0.1 * DEG)),
           antialias=False, jitter_s=10e-6),
    Device("analog", 200.0, _corners("brake_pressure", noise=10e3, bias=15e3, resolution=20e6 / 65536)
           + (_ch("road_wheel_angle_fl", noise=0.02 * DEG, bias=0.05 * DEG, resolution=0.01 * DEG),
              _ch("road_wheel_angle_fr", noise=0.02 * DEG, bias=0.05 * DEG, resolution=0.01 * DEG))),
    Device("vehicle_can", 100.0, _corners("wheel_speed", noise=0.02, resolution=0.01)
           + tuple(_ch(f"body_vertical_acceleration_{i}", noise=0.05, bias=0.03, resolution=0.01) for i in (1, 2, 3))
           + _corners("damper_displacement", noise=0.3e-3, bias=1e-3, resolution=1e-4),
           jitter_s=0.2e-3, drop_probability=2e-3),
)

#: Channels the test vehicle's simulation must log at 1 kHz for the chain.
IDEAL_CHANNELS: tuple[str, ...] = tuple(dict.fromkeys(
    (VX, VY, VZ, BETA, P, Q, R, DP, DQ, DR, ROLL, PITCH, HEADING, AX, AY, AZ)
    + tuple(n for d in DEVICES for n in d.names)))


# ------------------------------------------------------------------ noise level


def noise_scale(level) -> float:
    """``default`` -> 1, ``none`` -> 0, ``xK`` or a number -> K."""
    if isinstance(level, (int, float)) and not isinstance(level, bool):
        k = float(level)
    elif level == "default":
        k = 1.0
    elif level == "none":
        k = 0.0
    elif isinstance(level, str) and level.startswith("x"):
        try:
            k = float(level[1:])
        except ValueError:
            raise ValueError(f"--noise must be default, none or xK (K a number), got {level!r}") from None
    else:
        raise ValueError(f"--noise must be default, none or xK (K a number), got {level!r}")
    if not (math.isfinite(k) and k >= 0.0):
        raise ValueError(f"noise scale must be a finite number >= 0, got {level!r}")
    return k


# ------------------------------------------------------------------ sensor physics (vectorized mechanisms)


def heading_from_body(roll, pitch, v0, v1, v2):
    """Body axes -> road heading frame (vectorized :func:`plant.mechanisms.common.heading_from_body`)."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    y = cr * v1 - sr * v2
    z = sr * v1 + cr * v2
    return cp * v0 + sp * z, y, -sp * v0 + cp * z


def body_from_heading(roll, pitch, h0, h1, h2):
    """Road heading frame -> body axes (vectorized :func:`plant.mechanisms.common.body_from_heading`)."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    x = cp * h0 - sp * h2
    z = sp * h0 + cp * h2
    return x, cr * h1 + sr * z, -sr * h1 + cr * z


def lever_arm(out: dict, r_m: Sequence[float]) -> None:
    """Velocities and accelerations at body point ``r_m`` (m from the sprung CG), in place (sensor_offset)."""
    r0, r1, r2 = (float(v) for v in r_m)
    if r0 == r1 == r2 == 0.0:
        return
    w0, w1, w2 = out[P], out[Q], out[R]
    e0, e1, e2 = out[DP], out[DQ], out[DR]
    u0 = w1 * r2 - w2 * r1
    u1 = w2 * r0 - w0 * r2
    u2 = w0 * r1 - w1 * r0
    t0 = e1 * r2 - e2 * r1 + w1 * u2 - w2 * u1
    t1 = e2 * r0 - e0 * r2 + w2 * u0 - w0 * u2
    t2 = e0 * r1 - e1 * r0 + w0 * u1 - w1 * u0
    dv = heading_from_body(out[ROLL], out[PITCH], u0, u1, u2)
    da = heading_from_body(out[ROLL], out[PITCH], t0, t1, t2)
    vx, vy = out[VX] + dv[0], out[VY] + dv[1]
    out[VX], out[VY] = vx, vy
    if VZ in out:
        out[VZ] = out[VZ] + dv[2]
    out[BETA] = np.where(vx * vx + vy * vy > 1e-6, np.arctan2(vy, vx), 0.0)
    out[AX] = out[AX] + da[0]
    out[AY] = out[AY] + da[1]
    out[AZ] = out[AZ] + da[2]


def body_fixed_accelerometer(out: dict, gravity_world=(0.0, 0.0, -STANDARD_GRAVITY), gravity_scale: float = 1.0,
                             mount_roll: float = 0.0, mount_pitch: float = 0.0) -> None:
    """Specific force along the sensor's axes, static 1 g zeroed, in place (accelerometer_gravity)."""
    s = float(gravity_scale)
    g0, g1, g2 = (float(v) for v in gravity_world)
    psi = out[HEADING]
    c, sn = np.cos(psi), np.sin(psi)
    h0 = out[AX] - s * (g0 * c + g1 * sn)
    h1 = out[AY] - s * (-g0 * sn + g1 * c)
    h2 = out[AZ] - s * g2
    b = body_from_heading(out[ROLL], out[PITCH], h0, h1, h2)
    f = body_from_heading(mount_roll, mount_pitch, *b) if (mount_roll or mount_pitch) else b
    out[AX], out[AY], out[AZ] = f[0], f[1], f[2] - s * STANDARD_GRAVITY


def lag(t: np.ndarray, u: np.ndarray, time_constant: float, delay: float) -> np.ndarray:
    """Delay, then first-order lag, exactly as :mod:`plant.mechanisms.sensor_lag` steps it at the samples ``t``."""
    ud = np.interp(t - delay, t, u) if delay > 0.0 else np.asarray(u, dtype=float)
    if time_constant <= 0.0:
        return ud
    h = np.diff(t)
    a = 1.0 - np.exp(-h / time_constant)
    y = np.empty_like(ud)
    y[0] = u[0]
    if np.allclose(a, a[0]):
        # y_k = y_{k-1} + a (ud_{k-1} - y_{k-1}): one first-order recursion
        y[1:] = signal.lfilter([a[0]], [1.0, -(1.0 - a[0])], ud[:-1], zi=[(1.0 - a[0]) * u[0]])[0]
        return y
    for k in range(1, y.size):  # pragma: no cover - uneven sampling
        y[k] = y[k - 1] + a[k - 1] * (ud[k - 1] - y[k - 1])
    return y


@dataclass(frozen=True)
class SensorModel:
    """What the inertial sensor is, truly: its position and mounting, gravity, lag (mechanism parameters).

    Attributes
    ----------
    position_m : tuple of 3 floats
        From the sprung CG, body axes, m.
    gravity_world : tuple of 3 floats
        Gravity in the plant's road frame, m/s^2.
    accel_frame : {'body', 'corrected'}
        ``corrected``: no gravity sensing (an ideal CG value in the road plane).
    gravity_scale, mount_roll, mount_pitch : float
        ``accelerometer_gravity`` parameters.
    lag_time_constant, lag_delay : float
        ``sensor_lag`` parameters (0: none), s.
    lag_channels : tuple of str
    """

    position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity_world: tuple[float, float, float] = (0.0, 0.0, -STANDARD_GRAVITY)
    accel_frame: str = "body"
    gravity_scale: float = 1.0
    mount_roll: float = 0.0
    mount_pitch: float = 0.0
    lag_time_constant: float = 0.0
    lag_delay: float = 0.0
    lag_channels: tuple[str, ...] = (R, P, Q, AX, AY, AZ)


def sensor_readings(frame: pd.DataFrame, model: SensorModel) -> pd.DataFrame:
    """What the inertial sensor reads, given the ideal CG values of ``frame`` (a copy; no noise, no sampling).

    ``frame`` needs the rates, angular accelerations, angles, heading,
    velocities and accelerations (a plant run at any rate). Channels it
    lacks are left alone.
    """
    out = {n: frame[n].to_numpy(dtype=float) for n in frame.columns}
    t = frame.index.to_numpy(dtype=float)
    needed = (P, Q, R, DP, DQ, DR, ROLL, PITCH, VX, VY, AX, AY, AZ)
    if all(n in out for n in needed):
        lever_arm(out, model.position_m)
    if model.accel_frame == "body" and all(n in out for n in (AX, AY, AZ, ROLL, PITCH, HEADING)):
        body_fixed_accelerometer(out, model.gravity_world, model.gravity_scale, model.mount_roll, model.mount_pitch)
    if model.lag_time_constant > 0.0 or model.lag_delay > 0.0:
        for name in model.lag_channels:
            if name in out:
                out[name] = lag(t, out[name], model.lag_time_constant, model.lag_delay)
    result = pd.DataFrame(out, index=frame.index)
    return result[list(frame.columns)]


def stated_sensor_readings(frame: pd.DataFrame, measurement) -> pd.DataFrame:
    """A simulation seen through the sensor a recording's ``measurement`` record states.

    For comparing a nominal simulation (ideal CG values) with a proving-ground
    recording like with like: lever arm to ``measurement.sensor_position_m``
    and, for ``accel_frame == 'body'``, gravity through roll and pitch on a
    level road. Nothing unstated (lag, mounting error) is added.

    Parameters
    ----------
    frame : DataFrame
        A simulated run (needs the angular accelerations for the lever arm).
    measurement : replay.runfile.Measurement
    """
    position = measurement.sensor_position_m or (0.0, 0.0, 0.0)
    return sensor_readings(frame, SensorModel(position_m=tuple(position), accel_frame=measurement.accel_frame))


# ------------------------------------------------------------------ the chain


@dataclass(frozen=True)
class DaqChain:
    """The instruments and the noise level of a campaign.

    Attributes
    ----------
    devices : tuple of Device
    noise : float
        Scale of noise, biases and jitter (0: none, also no quantisation and no drops).
    """

    devices: tuple[Device, ...] = DEVICES
    noise: float = 1.0

    def stated_antialias(self) -> tuple[tuple[str, int, float], ...]:
        """The logger's anti-alias filters as its configuration sheet states them: (channel, order, cutoff Hz).

        A test engineer knows them, so the recording's ``measurement`` record
        states them, and an analysis can read a simulation through the same
        filter (at the maneuver frequencies it is a delay of
        :attr:`Device.group_delay_s`; on an ESC pressure step it is not).
        """
        return tuple((c.name, 2, d.cutoff_hz) for d in self.devices if d.antialias for c in d.channels)

    def campaign_state(self, rng: np.random.Generator) -> dict:
        """Per-campaign draws: the devices' clock phases and the channels' campaign biases (fixed order)."""
        phases = {d.name: (0.0 if d.name == "robot" else float(rng.uniform(0.0, 1.0 / d.rate_hz)))
                  for d in self.devices}
        biases = {c.name: float(rng.normal(0.0, 1.0)) * c.bias for d in self.devices for c in d.channels}
        return {"phases": phases, "biases": biases}

    def record(self, ideal: pd.DataFrame, model: SensorModel, campaign: Mapping, rng: np.random.Generator
               ) -> pd.DataFrame:
        """The recording of one run: every device's channels on its own (jittered) timestamps, NaN elsewhere.

        Parameters
        ----------
        ideal : DataFrame
            The test vehicle's 1 ms outputs (index s, :data:`IDEAL_CHANNELS`).
        model : SensorModel
            The true inertial sensor.
        campaign : mapping
            :meth:`campaign_state`.
        rng : numpy Generator
            This run's stream.
        """
        sensed = sensor_readings(ideal, model)
        t = sensed.index.to_numpy(dtype=float)
        end = float(t[-1])
        k = self.noise
        columns: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for dev in self.devices:
            times = np.arange(campaign["phases"][dev.name], end + 1e-12, 1.0 / dev.rate_hz)
            jitter = np.clip(rng.normal(0.0, 1.0, times.size), -3.0, 3.0) * dev.jitter_s * k
            keep = np.ones(times.size, dtype=bool)
            if k > 0.0 and dev.drop_probability > 0.0:
                keep = rng.uniform(0.0, 1.0, times.size) >= dev.drop_probability
            stamps = times + jitter
            keep &= (stamps >= 0.0) & (stamps <= end)
            values = {}
            for ch in dev.channels:
                x = sensed[ch.name].to_numpy(dtype=float)
                if dev.antialias:
                    x = antialias(x, dev.cutoff_hz, SIMULATION_RATE_HZ)
                x = np.interp(times, t, x)
                bias = (campaign["biases"][ch.name] + 0.5 * ch.bias * float(rng.normal())) * k
                values[ch.name] = x + bias + rng.normal(0.0, 1.0, times.size) * ch.noise * k
            if BETA in values and VX in values and VY in values:
                # the INS's slip angle is that of its own (measured) velocities
                values[BETA] = np.arctan2(values[VY], values[VX])
            ns = np.round(stamps[keep] * 1e9).astype(np.int64)
            for ch in dev.channels:
                x = values[ch.name]
                if k > 0.0 and ch.resolution > 0.0:
                    x = np.round(x / ch.resolution) * ch.resolution
                columns[ch.name] = (ns, x[keep])
        return assemble(columns)


def antialias(x: np.ndarray, cutoff_hz: float, rate_hz: float, order: int = 2) -> np.ndarray:
    """Causal Butterworth low-pass (2nd order by default), started at rest at the first value."""
    sos = signal.butter(order, cutoff_hz, btype="low", fs=rate_hz, output="sos")
    zi = signal.sosfilt_zi(sos) * x[0]
    return signal.sosfilt(sos, x, zi=zi)[0]


def assemble(columns: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> pd.DataFrame:
    """Per-channel (int ns, values) -> one frame on the union of the timestamps (NaN: not sampled)."""
    all_ns = np.unique(np.concatenate([ns for ns, _ in columns.values()]))
    data = {}
    for name, (ns, x) in columns.items():
        col = np.full(all_ns.shape, np.nan)
        col[np.searchsorted(all_ns, ns)] = x
        data[name] = col
    order = [c.name for c in catalog.CHANNELS.values() if c.name in data]
    return pd.DataFrame({n: data[n] for n in order}, index=pd.Index(all_ns / 1e9, name=catalog.TIME))


def stated_accel_frame(effects: Mapping[str, Mapping[str, object]]) -> str:
    """The ``accel_frame`` the recording states: ``body``, or ``corrected`` when an
    ``accelerometer_gravity.gravity_scale`` effect is given.

    That effect is the classic set-up error: the logger is configured (and the
    record says) that the accelerations are gravity-corrected, level-frame
    values, while the sensor's readings carry the share ``gravity_scale`` of
    gravity through roll and pitch. Its mounting tilt (``mount_roll``,
    ``mount_pitch``) is unstated on a body-frame recording.
    """
    return "corrected" if "gravity_scale" in effects.get("accelerometer_gravity", {}) else "body"


def true_sensor_model(stated_position_m, nominal_cg, true_cg, effects: Mapping[str, Mapping[str, object]],
                      gravity_world) -> SensorModel:
    """The true sensor of a test vehicle: stated position moved by the CG shift and the measurement effects.

    Parameters
    ----------
    stated_position_m : 3 floats
        What the measurement record says (from the nominal sprung CG).
    nominal_cg, true_cg : 3 floats
        Sprung CG of the nominal and of the test vehicle, reference frame, m.
    effects : mapping
        ``{mechanism: {param: value}}`` of the measurement effects.
    gravity_world : 3 floats
    """
    offset = effects.get("sensor_offset", {})
    position = tuple(float(stated_position_m[i]) + float(nominal_cg[i]) - float(true_cg[i])
                     + float(offset.get(f"offset_{'xyz'[i]}", 0.0)) for i in range(3))
    grav = effects.get("accelerometer_gravity", {})
    lag_p = effects.get("sensor_lag")
    kwargs = {}
    if lag_p is not None:
        from plant import hooks
        from trackreplay import params as Pm

        prm = Pm.build(hooks.registry()["sensor_lag"].Params, dict(lag_p), file="--effect", prefix="sensor_lag")
        kwargs = {"lag_time_constant": float(prm.time_constant), "lag_delay": float(prm.delay),
                  "lag_channels": tuple(prm.channels)}
    return SensorModel(position_m=position, gravity_world=tuple(float(v) for v in gravity_world),
                       accel_frame="body", gravity_scale=float(grav.get("gravity_scale", 1.0)),
                       mount_roll=float(grav.get("mount_roll", 0.0)), mount_pitch=float(grav.get("mount_pitch", 0.0)),
                       **kwargs)


def device_table(chain: DaqChain = DaqChain()) -> list[dict]:
    """The instruments as rows (for the README and ``truth.toml``'s description of the chain)."""
    rows = []
    for d in chain.devices:
        for c in d.channels:
            rows.append({"device": d.name, "channel": c.name, "rate_hz": d.rate_hz, "noise": c.noise,
                         "bias": c.bias, "resolution": c.resolution, "cutoff_hz": d.cutoff_hz if d.antialias else 0.0,
                         "jitter_s": d.jitter_s, "drop_probability": d.drop_probability})
    return rows

