"""The diagnosis reads a simulation through the hypothesis's sensor: a road's crossfall tilts
the gravity a body-fixed accelerometer reads, as it does on the proving ground."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from plant.vehicle import DEFAULT_VEHICLE, load_vehicle, override
from replay.runfile.records import Measurement
from trackreplay import catalog
from trackreplay.units import STANDARD_GRAVITY
from validation.diagnosis.sensor import road_gravity_of, seen

AY = catalog.get("lateral_acceleration").name


def _standing_still(n: int = 5) -> pd.DataFrame:
    """A car at rest on its road: every motion channel zero (roll to the road, heading 0)."""
    names = ("roll_rate", "pitch_rate", "yaw_rate", "roll_acceleration", "pitch_acceleration", "yaw_acceleration",
             "roll_angle", "pitch_angle", "heading", "speed", "lateral_velocity", "vertical_velocity",
             "longitudinal_acceleration", "lateral_acceleration", "vertical_acceleration", "sideslip_angle")
    return pd.DataFrame({catalog.get(c).name: np.zeros(n) for c in names}, index=np.arange(n) * 0.01)


def test_a_crossfall_reads_as_g_sin_phi_on_a_body_fixed_accelerometer():
    phi = 0.02  # rad, right side lower
    level = load_vehicle(DEFAULT_VEHICLE)
    tilted = override(level, "road.crossfall_angle", phi)
    assert road_gravity_of(level) is None
    body = Measurement(sensor_position_m=(0.0, 0.0, 0.0), accel_frame="body")
    ay_tilted = seen(_standing_still(), body, {}, road_gravity_of(tilted))[AY].to_numpy()
    ay_level = seen(_standing_still(), body, {}, road_gravity_of(level))[AY].to_numpy()
    # the tires hold the car against the slope: the specific force points left (+y), g sin(phi)
    assert np.allclose(ay_tilted, STANDARD_GRAVITY * math.sin(phi), rtol=1e-6)
    assert np.allclose(ay_level, 0.0, atol=1e-12)
    # a gravity-corrected channel does not see it
    corrected = Measurement(sensor_position_m=(0.0, 0.0, 0.0), accel_frame="corrected")
    assert np.allclose(seen(_standing_still(), corrected, {}, road_gravity_of(tilted))[AY].to_numpy(), 0.0)
