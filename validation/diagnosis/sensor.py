"""A simulation seen through the recording's instruments: the stated sensor, plus measurement candidates.

The plant's outputs are ideal values at the sprung body's CG. A recording's
``measurement`` record states where its inertial sensor sits, whether its
accelerations are body-fixed readings (gravity through roll and pitch) and
each channel's latency (its logger's anti-alias filter). The diagnosis
compares like with like, so every simulation is seen through that stated
sensor with the equations of :mod:`plant.mechanisms.sensor_offset` and
:mod:`plant.mechanisms.accelerometer_gravity` (vectorised in
:func:`replay.proving_ground.daq.sensor_readings`).

A measurement candidate (``sensor_offset``, ``accelerometer_gravity``,
``sensor_lag``: mechanisms of kind ``measurement``) is a deviation of the real
instrument from the stated one. It is applied here, after the simulation, and
not in the plant: there the model's ESC would read it, while a vehicle's ESC
has its own sensor cluster. Its parameters mean:

- ``sensor_offset.offset_x|y|z``: the sensor sits this far (m) from its
  stated position;
- ``accelerometer_gravity.gravity_scale``: the share of gravity the readings
  carry beyond what the record states (a record that says ``corrected`` over
  readings of a body-fixed accelerometer: 1); ``mount_roll|mount_pitch``: an
  unstated mounting tilt, rad;
- ``sensor_lag.time_constant|delay|channels``: an unstated first-order lag
  and delay of the inertial channels, s.
"""

from __future__ import annotations

import dataclasses
import math
from types import MappingProxyType

import numpy as np
import pandas as pd

from replay.proving_ground.daq import SensorModel, antialias, sensor_readings

FILTER_RATE_FACTOR = 8.0   # run a stated filter when the simulation samples this many times its cutoff


def measurement_mechanisms(vehicle) -> tuple[object, dict]:
    """``vehicle`` without its measurement mechanisms, and those (name -> params)."""
    from plant import hooks

    registry = hooks.registry()
    measured = {n: p for n, p in vehicle.mechanisms.items() if getattr(registry.get(n), "kind", "") == "measurement"}
    return without_mechanisms(vehicle, measured), measured


def without_mechanisms(vehicle, names) -> object:
    """``vehicle`` with the mechanisms ``names`` switched off (itself when it has none of them)."""
    if not any(n in vehicle.mechanisms for n in names):
        return vehicle
    kept = {n: p for n, p in vehicle.mechanisms.items() if n not in names}
    return dataclasses.replace(vehicle, mechanisms=MappingProxyType(kept))


def sensor_model(measurement, measured: dict, gravity_world=None) -> SensorModel:
    """The sensor a diagnosis hypothesis says recorded the run: the stated one, deviated by ``measured``.

    ``gravity_world`` (m/s^2, the plant's road frame) is the hypothesis's: a crossfall or grade
    (:mod:`plant.mechanisms.road`) tilts what a body-fixed accelerometer reads; default level.
    """
    position = list(measurement.sensor_position_m or (0.0, 0.0, 0.0))
    off = measured.get("sensor_offset")
    if off is not None:
        position = [position[0] + off.offset_x, position[1] + off.offset_y, position[2] + off.offset_z]
    scale = 1.0 if measurement.accel_frame == "body" else 0.0
    grav = measured.get("accelerometer_gravity")
    roll = pitch = 0.0
    if grav is not None:
        scale += grav.gravity_scale
        roll, pitch = grav.mount_roll, grav.mount_pitch
    frame = "body" if (scale != 0.0 or roll or pitch) else "corrected"
    lag = measured.get("sensor_lag")
    kw = {}
    if lag is not None:
        kw = dict(lag_time_constant=float(lag.time_constant), lag_delay=float(lag.delay),
                  lag_channels=tuple(lag.channels))
    if gravity_world is not None:
        kw["gravity_world"] = tuple(float(v) for v in gravity_world)
    return SensorModel(position_m=tuple(float(v) for v in position), accel_frame=frame, gravity_scale=scale,
                       mount_roll=float(roll), mount_pitch=float(pitch), **kw)


def road_gravity_of(vehicle) -> tuple[float, float, float] | None:
    """Gravity in the road frame of ``vehicle``'s ``road`` mechanism (None: a level road)."""
    road = (getattr(vehicle, "mechanisms", {}) or {}).get("road")
    if road is None:
        return None
    from plant.mechanisms.road import road_gravity
    from trackreplay.units import STANDARD_GRAVITY

    return road_gravity(STANDARD_GRAVITY, road.crossfall_angle, road.grade_angle)


def seen(frame: pd.DataFrame, measurement, measured: dict, gravity_world=None) -> pd.DataFrame:
    """``frame`` (simulated, ideal CG values) as the hypothesised sensor reads it (lever arm, gravity, lag).

    The stated anti-alias filters are applied per channel by :func:`as_filtered`.
    """
    model = sensor_model(measurement, measured, gravity_world)
    lag = (model.lag_time_constant, model.lag_delay)
    out = sensor_readings(frame, dataclasses.replace(model, lag_time_constant=0.0, lag_delay=0.0))
    if lag != (0.0, 0.0):
        t = frame.index.to_numpy(dtype=float)
        for name in model.lag_channels:
            if name in out.columns:
                out[name] = first_order_lag(t, out[name].to_numpy(dtype=float), *lag)
    return out


def as_filtered(t: np.ndarray, x: np.ndarray, measurement, channel: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t, x)`` through ``channel``'s stated anti-alias filter (causal), as ``(times, values)``.

    At a simulation rate of at least :data:`FILTER_RATE_FACTOR` times the cutoff
    the filter itself is run; below it (a 200 Hz log of an 80 Hz filter) its
    discrete design would not be the logger's, so its low-frequency group delay
    is applied as a time shift (exact at the maneuver's frequencies).
    """
    spec = measurement.filter_of(channel)
    if spec is None or t.size < 3:
        return t, x
    order, cutoff = spec
    rate = 1.0 / float(t[1] - t[0])
    if rate >= FILTER_RATE_FACTOR * cutoff:
        return t, antialias(x, cutoff, rate, order)
    return t + butterworth_delay_s(order, cutoff), x


def butterworth_delay_s(order: int, cutoff_hz: float) -> float:
    """Group delay at low frequency of a Butterworth low-pass, s: ``1 / (omega_c sin(pi / 2n))``."""
    return 1.0 / (2.0 * math.pi * cutoff_hz * math.sin(math.pi / (2 * order)))


def first_order_lag(t: np.ndarray, u: np.ndarray, time_constant: float, delay: float) -> np.ndarray:
    """Delay, then the first-order lag ``tau y' = u - y``, exact for ``u`` linear between samples.

    The exact (first-order-hold) recursion keeps a 5 ms output step from adding
    half a step of apparent delay to a 30 ms lag, as a one-step update would.
    """
    ud = np.interp(t - delay, t, u) if delay > 0.0 else np.asarray(u, dtype=float)
    if time_constant <= 0.0:
        return ud
    y = np.empty_like(ud)
    y[0] = ud[0]
    h = np.diff(t)
    phi = np.exp(-h / time_constant)
    ramp = 1.0 - time_constant / h * (1.0 - phi)
    for k in range(1, y.size):
        y[k] = phi[k - 1] * y[k - 1] + (1.0 - phi[k - 1]) * ud[k - 1] + ramp[k - 1] * (ud[k] - ud[k - 1])
    return y

