"""S7.11.3 lateral acceleration at the CG, and the S5.2.3 lateral displacement.

Correction to the CG (for a run whose ``Measurement.accel_frame`` is
``body``: a body-fixed accelerometer at ``sensor_position_m`` r from the CG).
The sensor reads specific force, so along the body y axis (ISO signs: y left,
roll phi + right side down, pitch theta + nose down)

    f_y = a_cg,y(body) + [alpha x r]_y + [omega x (omega x r)]_y + g sin(phi) cos(theta)

with omega = (roll_rate, pitch_rate, yaw_rate) and alpha its derivative:
a left turn rolls the body right (phi > 0) and tilts the sensor's y axis up
the slope of gravity, so the reading grows by g sin(phi). The road-plane
lateral acceleration is then a_y = a_cg,y(body) / cos(phi) (flat road:
vertical CG acceleration and the second-order sin(phi) sin(theta) a_x term
neglected). For small roll this is the familiar a_y,body - g sin(phi).

The terms use what the run has: ``yaw_acceleration`` (else the derivative of
the 6 Hz filtered yaw rate), ``roll_rate``/``roll_acceleration``,
``pitch_rate``, ``roll_angle``, ``pitch_angle``. What a correction needs and
the run lacks is said in the returned notes, never skipped silently.
"""

from __future__ import annotations

import numpy as np

from trackreplay.units import STANDARD_GRAVITY
from validation.fmvss126 import signals as S
from validation.fmvss126.filters import phaseless_butterworth


def _rate_and_derivative(sig: S.RunSignals, rate_name: str, acc_name: str, cutoff_hz: float, order: int):
    """(rate, its derivative) from the run, or (None, None) when the rate is absent."""
    if not sig.has(rate_name):
        return None, None
    rate = sig[rate_name]
    if sig.has(acc_name):
        return rate, sig[acc_name]
    # Differentiate the filtered rate: a raw derivative would amplify the sensor noise.
    smooth = phaseless_butterworth(rate, sig.sample_rate_hz, cutoff_hz, order)
    return rate, np.gradient(smooth, sig.t)


def correction_inputs(sig: S.RunSignals, measurement) -> tuple[str, ...]:
    """The channels :func:`corrected_lateral_acceleration` reads besides the lateral acceleration
    (their samples count as much as the criteria channels': a gap or spike in them moves a_y)."""
    if measurement.accel_frame == "corrected":
        return ()
    used = []
    position = measurement.sensor_position_m
    if position is not None and any(v != 0.0 for v in position) and sig.has(S.YAW_RATE):
        used += [S.YAW_RATE, S.YAW_ACCELERATION, S.ROLL_RATE, S.ROLL_ACCELERATION, S.PITCH_RATE]
    used += [S.ROLL_ANGLE, S.PITCH_ANGLE] if sig.has(S.ROLL_ANGLE) else []
    return tuple(c for c in used if sig.has(c))


def lever_arm_y(r_m, omega, alpha) -> np.ndarray:
    """y component of alpha x r + omega x (omega x r), m/s^2.

    Parameters
    ----------
    r_m : sequence of 3 floats
        Sensor position from the CG, body frame, m.
    omega, alpha : tuple of 3 arrays
        Body angular rate (rad/s) and acceleration (rad/s^2) about x, y, z.
    """
    rx, ry, rz = r_m
    p, q, r = omega
    ax, _ay, az = alpha
    centripetal = q * (p * rx + q * ry + r * rz) - ry * (p * p + q * q + r * r)
    tangential = az * rx - ax * rz
    return tangential + centripetal


def corrected_lateral_acceleration(sig: S.RunSignals, measurement, cutoff_hz: float = 6.0,
                                   order: int = 6) -> tuple[np.ndarray, list[str]]:
    """Lateral acceleration at the CG in the road plane (unfiltered), and notes.

    Parameters
    ----------
    sig : RunSignals
        Must hold ``lateral_acceleration``; the other channels are used when present.
    measurement : replay.runfile.Measurement
        ``accel_frame`` and ``sensor_position_m`` of the run.
    cutoff_hz, order : float, int
        Filter used before differentiating a rate.

    Returns
    -------
    (ndarray, list of str)
        a_y at the CG, m/s^2, + left; notes on what could not be corrected.
    """
    a = sig[S.LATERAL_ACCELERATION].copy()
    notes: list[str] = []
    if measurement.accel_frame == "corrected":
        return a, notes
    zeros = np.zeros_like(a)
    position = measurement.sensor_position_m
    if position is None:
        notes.append("sensor position unknown: lateral acceleration NOT corrected for sensor placement")
    elif any(v != 0.0 for v in position):
        r, yaw_acc = _rate_and_derivative(sig, S.YAW_RATE, S.YAW_ACCELERATION, cutoff_hz, order)
        p, roll_acc = _rate_and_derivative(sig, S.ROLL_RATE, S.ROLL_ACCELERATION, cutoff_hz, order)
        q = sig[S.PITCH_RATE] if sig.has(S.PITCH_RATE) else None
        if r is None:
            notes.append("no yaw_rate channel: sensor-placement correction NOT applied")
        else:
            if p is None and position[2] != 0.0:
                notes.append(f"no roll_rate channel: roll terms of the sensor-placement correction "
                             f"(sensor {position[2]:+.3f} m above the CG) NOT applied")
            omega = (zeros if p is None else p, zeros if q is None else q, r)
            alpha = (zeros if roll_acc is None else roll_acc, zeros, yaw_acc)
            a = a - lever_arm_y(position, omega, alpha)
    if sig.has(S.ROLL_ANGLE):
        phi = sig[S.ROLL_ANGLE]
        theta = sig[S.PITCH_ANGLE] if sig.has(S.PITCH_ANGLE) else zeros
        a = (a - STANDARD_GRAVITY * np.sin(phi) * np.cos(theta)) / np.cos(phi)
    else:
        notes.append("no roll_angle channel: lateral acceleration NOT corrected for the roll gravity component")
    return a, notes


def lateral_displacement(t: np.ndarray, a: np.ndarray, start: float, horizon_s: float) -> float | None:
    """Double integral of ``a`` from ``start`` to ``start + horizon_s``, velocity and position zero at ``start``.

    ``a`` is taken as the linear interpolant of its samples, and that is
    integrated exactly (trapezoid for velocity, the matching cubic term for
    position), with the end points interpolated: the result does not depend
    on where the samples fall.

    Returns
    -------
    float or None
        Displacement, m (in the sign of ``a``); ``None`` when the record
        does not cover the interval.
    """
    end = start + horizon_s
    if start < t[0] or end > t[-1] + 1e-12:
        return None
    inner = (t > start) & (t < end)
    ts = np.concatenate(([start], t[inner], [end]))
    xs = np.concatenate(([np.interp(start, t, a)], a[inner], [np.interp(end, t, a)]))
    h = np.diff(ts)
    v = np.concatenate(([0.0], np.cumsum(0.5 * h * (xs[:-1] + xs[1:]))))
    # Exact for piecewise-linear a: y_{k+1} = y_k + h v_k + h^2 (2 a_k + a_{k+1}) / 6.
    dy = h * v[:-1] + h * h * (2.0 * xs[:-1] + xs[1:]) / 6.0
    return float(np.sum(dy))
