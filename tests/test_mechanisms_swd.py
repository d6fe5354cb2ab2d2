"""Each mechanism on a whole Sine with Dwell run of the real plant (issue 7).

For every mechanism at its typical parameters: the channels its signature
names move, in the way it says (gain, lag, offset, drift), and the others
stay nearly alone; measurement models leave every channel they do not
rewrite bit-identical. Then a sweep of its main parameter over a few
points: the run's response changes monotonically and smoothly (no jump
between neighbouring slopes), which is what a least-squares fit needs.

The runs (SwD 100 deg, 80 km/h, ccw, no ESC; the brake cases add a 6 MPa
front-left pulse at 3.3-3.8 s, where the seed's ESC fired) are shared
through ``test_mechanisms_support``'s cache.
"""

from __future__ import annotations

import numpy as np
import pytest

import test_mechanisms_support as S
from plant import hooks
from plant.mechanisms import library
from plant.mechanisms.sensor_lag import INERTIAL

T0 = S.SWD.steer_start_s


def typical(name: str) -> tuple:
    cls = hooks.registry()[name]
    main = cls.signature["main_param"]
    return ((f"{name}.{main}", cls.Params.__dataclass_fields__[main].metadata["typical"]),)


def runs(name: str, settings: tuple | None = None):
    brake = name == "brake_hydraulics"
    return S.swd(brake_pulse=brake), S.swd(typical(name) if settings is None else settings, brake_pulse=brake)


def assert_smooth(values, metrics, max_slope_ratio=3.0):
    """Strictly monotone, and neighbouring secant slopes within ``max_slope_ratio`` of each other."""
    values, metrics = np.asarray(values, float), np.asarray(metrics, float)
    slopes = np.diff(metrics) / np.diff(values)
    assert np.all(slopes > 0) or np.all(slopes < 0), f"not monotone: {metrics}"
    ratios = slopes[1:] / slopes[:-1]
    assert np.all((ratios < max_slope_ratio) & (ratios > 1.0 / max_slope_ratio)), f"kinked: slopes {slopes}"


def sweep(name: str, param: str, values, metric, extra=()):
    brake = name == "brake_hydraulics"
    nom = S.swd(brake_pulse=brake)
    return [metric(nom, S.swd(((f"{name}.{param}", v),) + tuple(extra), brake_pulse=brake)) for v in values]


# --------------------------------------------------------------------------- signatures on the SwD


def test_every_mechanism_here_has_a_run_test():
    tested = {n.removeprefix("test_swd_") for n in globals() if n.startswith("test_swd_")}
    assert {cls.name for cls in library()} <= tested


def test_swd_body_mount_compliance():
    nom, res = runs("body_mount_compliance")
    assert S.peak_ratio(nom, res, "roll_angle") > 1.08          # the seed's missing roll magnitude
    assert S.rel_change(nom, res, "roll_rate") > 0.08
    assert S.rel_change(nom, res, "pitch_rate") > 0.08           # and the higher-frequency pitch
    assert S.rel_change(nom, res, "body_vertical_acceleration_1") > 0.1
    for quiet in ("yaw_rate", "lateral_acceleration", "sideslip_angle"):
        assert S.rel_change(nom, res, quiet) < 0.025, quiet
    assert S.rel_change(nom, res, "speed") < 1e-3
    assert S.rel_change(nom, res, "road_wheel_angle_fl") < 0.005


def test_swd_steering_compliance():
    nom, res = runs("steering_compliance")
    assert S.peak_ratio(nom, res, "road_wheel_angle_fl") < 0.97  # less road-wheel angle for the same hand wheel
    assert S.peak_ratio(nom, res, "yaw_rate") < 0.97
    assert S.peak_ratio(nom, res, "lateral_acceleration") < 0.99
    assert S.peak_ratio(nom, res, "sideslip_angle") < 0.95
    assert S.rel_change(nom, res, "speed") < 0.005
    assert S.rel_change(nom, res, "wheel_speed_fl") < 0.005
    pre = nom["time"] < T0  # straight running: only the tires' tiny residual moments
    assert np.max(np.abs(nom["road_wheel_angle_fl"][pre] - res["road_wheel_angle_fl"][pre])) < 1e-6


def test_swd_tire_relaxation():
    nom, res = runs("tire_relaxation")
    assert S.lag_s(nom, res, "tire_force_y_fl") > 0.04
    assert S.lag_s(nom, res, "yaw_rate") > 0.02
    assert S.lag_s(nom, res, "lateral_acceleration") > 0.02
    assert abs(S.lag_s(nom, res, "road_wheel_angle_fl")) < 0.003
    assert S.rel_change(nom, res, "road_wheel_angle_fl") < 0.03
    assert S.rel_change(nom, res, "speed") < 0.02


def test_swd_brake_hydraulics():
    nom, res = runs("brake_hydraulics")
    pulse = S.window(nom, 3.0, 4.6)
    before = nom["time"] < 3.3
    assert S.lag_s(nom, res, "brake_pressure_fl", mask=pulse) > 0.1  # dead time + build-up
    assert S.lag_s(nom, res, "longitudinal_acceleration", mask=pulse) > 0.08
    assert S.lag_s(nom, res, "tire_force_x_fl", mask=pulse) > 0.08
    for name in S.WATCH:  # nothing moves before the first command
        assert np.array_equal(nom[name][before], res[name][before]), name
    assert np.max(res["brake_pressure_fl"]) == pytest.approx(6e6, rel=0.01)  # the full pressure arrives
    assert S.rel_change(nom, res, "road_wheel_angle_fl") < 0.03


def test_swd_damper_friction():
    nom, res = runs("damper_friction")
    assert S.rel_change(nom, res, "damper_force_fl") > 0.1
    assert S.rel_change(nom, res, "pitch_angle") > 0.05           # slow, small body motions stick
    assert S.rel_change(nom, res, "vertical_acceleration") > 0.05
    for quiet in ("yaw_rate", "lateral_acceleration", "sideslip_angle"):
        assert S.rel_change(nom, res, quiet) < 0.03, quiet
    assert S.rel_change(nom, res, "road_wheel_angle_fl") < 0.005
    assert S.rel_change(nom, res, "speed") < 1e-3


def test_swd_damper_frequency_dependence():
    nom, res = runs("damper_frequency_dependence")
    assert S.rel_change(nom, res, "vertical_acceleration") > 0.05
    assert S.rel_change(nom, res, "damper_force_fl") > 0.05
    assert S.lag_s(nom, res, "damper_force_fl") > 0.003           # the force lags (Maxwell)
    for quiet in ("yaw_rate", "lateral_acceleration", "roll_angle"):
        assert S.rel_change(nom, res, quiet) < 0.015, quiet
    assert S.rel_change(nom, res, "speed") < 1e-3


def test_swd_aero_drag():
    nom, res = runs("aero_drag")
    assert nom["speed"][-1] - res["speed"][-1] > 0.2            # 80 km/h coasting: about 0.16 m/s^2 more
    coast = nom["time"] > T0  # before the steer the speed hold makes up for the drag
    assert np.mean(res["longitudinal_acceleration"][coast] - nom["longitudinal_acceleration"][coast]) < -0.1
    for quiet in ("yaw_rate", "roll_angle", "lateral_acceleration"):
        assert S.rel_change(nom, res, quiet) < 0.03, quiet
    assert S.rel_change(nom, res, "road_wheel_angle_fl") < 0.003


def test_swd_rolling_resistance():
    nom, res = runs("rolling_resistance")
    assert nom["speed"][-1] - res["speed"][-1] > 0.2
    after = nom["time"] > T0 + 3.0  # straight coasting after the maneuver: -c_rr g m / m_eff, m / m_eff = 0.984
    assert np.mean(res["longitudinal_acceleration"][after]) == pytest.approx(-0.010 * 9.80665 * 0.984, rel=0.02)
    assert np.mean(res["tire_force_x_fl"][after]) < -0.9 * 0.010 * np.mean(res["tire_force_z_fl"][after])
    for quiet in ("yaw_rate", "roll_angle", "lateral_acceleration"):
        assert S.rel_change(nom, res, quiet) < 0.04, quiet
    assert S.rel_change(nom, res, "road_wheel_angle_fl") < 0.003


def test_swd_road():
    nom, res = runs("road", (("road.crossfall_angle", 0.01),))
    pre = (nom["time"] > 0.5) & (nom["time"] < T0)
    # before the steer the slope pushes the car toward its low right side; the tires hold it
    assert np.mean(res["tire_force_y_fl"][pre]) > 40.0
    assert np.mean(res["lateral_velocity"][pre]) < -0.005
    assert abs(res["position_y"][-1] - nom["position_y"][-1]) > 0.3
    assert S.rel_change(nom, res, "speed") < 0.005
    assert S.rel_change(nom, res, "road_wheel_angle_fl") < 0.005


MEASURED = {
    "accelerometer_gravity": {"longitudinal_acceleration", "lateral_acceleration", "vertical_acceleration"},
    "sensor_offset": {"speed", "lateral_velocity", "vertical_velocity", "sideslip_angle",
                      "longitudinal_acceleration", "lateral_acceleration", "vertical_acceleration"},
    "sensor_lag": set(INERTIAL),
}


@pytest.mark.parametrize("name", sorted(MEASURED))
def test_measurement_models_leave_the_physics_alone(name):
    rewritten = MEASURED[name]
    nom, res = runs(name)
    for channel in S.WATCH:
        if channel not in rewritten:
            assert np.array_equal(nom[channel], res[channel]), channel
    # sorted, and only the watched ones: a set's order changes with the hash seed, and a channel
    # the run does not log (vertical_velocity) raised KeyError when it came first
    logged = sorted(c for c in rewritten if c in nom)
    assert logged and any(S.rel_change(nom, res, c) > 0.03 for c in logged)


def test_swd_accelerometer_gravity():
    nom, res = runs("accelerometer_gravity")
    assert S.peak_ratio(nom, res, "lateral_acceleration") > 1.05   # roll adds g sin(roll) in the turn
    assert S.rel_change(nom, res, "longitudinal_acceleration") > 0.05
    assert S.rel_change(nom, res, "vertical_acceleration") > 0.5


def test_swd_sensor_offset():
    nom, res = runs("sensor_offset", (("sensor_offset.offset_x", 0.3),))
    assert S.rel_change(nom, res, "lateral_acceleration") > 0.03
    assert S.rel_change(nom, res, "sideslip_angle") > 0.05
    assert S.rel_change(nom, res, "longitudinal_acceleration") > 0.05


def test_swd_sensor_lag():
    nom, res = runs("sensor_lag")
    for name in ("yaw_rate", "roll_rate", "lateral_acceleration"):
        assert 0.015 < S.lag_s(nom, res, name) < 0.025, name   # T_d + tau = 20 ms at 0.7 Hz


# --------------------------------------------------------------------------- smooth in the parameters


def test_sweep_body_mount_roll_stiffness():
    values = [2.5e5, 5e5, 8e5]
    peak = sweep("body_mount_compliance", "roll_stiffness", values, lambda n, r: np.max(np.abs(r["roll_angle"])))
    assert_smooth(1.0 / np.asarray(values), peak)   # extra roll ~ 1/k


def test_sweep_steering_compliance():
    values = [0.0, 0.9e-5, 1.75e-5]
    peak = sweep("steering_compliance", "compliance", values, lambda n, r: np.max(np.abs(r["yaw_rate"])))
    assert_smooth(values, peak, max_slope_ratio=1.5)
    assert peak[0] == np.max(np.abs(S.swd()["yaw_rate"]))  # zero compliance is the nominal model, exactly


def test_sweep_tire_relaxation():
    values = [0.5, 0.95, 1.3]
    lag = sweep("tire_relaxation", "lateral_length", values, lambda n, r: S.lag_s(n, r, "yaw_rate"))
    assert_smooth(values, lag)


def test_sweep_brake_dead_time():
    values = [0.05, 0.1, 0.2]
    lag = sweep("brake_hydraulics", "dead_time", values,
                lambda n, r: S.lag_s(n, r, "brake_pressure_fl", mask=S.window(n, 3.0, 4.6)))
    assert np.allclose(np.diff(lag) / np.diff(values), 1.0, atol=0.02)  # the lag grows one for one


def test_sweep_damper_friction():
    values = [40.0, 80.0, 120.0]
    change = sweep("damper_friction", "friction_force", values, lambda n, r: S.rel_change(n, r, "damper_force_fl"))
    assert_smooth(values, change, max_slope_ratio=1.5)


def test_sweep_damper_series_stiffness():
    values = [2e5, 5e5, 2e6]
    change = sweep("damper_frequency_dependence", "series_stiffness", values,
                   lambda n, r: S.rel_change(n, r, "vertical_acceleration"))
    assert_smooth(1.0 / np.asarray(values), change)   # the lag ~ tau = c / k_s


def test_sweep_aero_drag_area():
    values = [0.9, 1.35, 1.8]
    end = sweep("aero_drag", "drag_area", values, lambda n, r: r["speed"][-1])
    assert_smooth(values, end, max_slope_ratio=1.2)


def test_sweep_rolling_resistance():
    values = [0.006, 0.01, 0.016]
    end = sweep("rolling_resistance", "coefficient", values, lambda n, r: r["speed"][-1])
    assert_smooth(values, end, max_slope_ratio=1.2)


def test_sweep_road_crossfall():
    values = [-0.01, 0.01, 0.02]
    pre = lambda r: (r["time"] > 1.0) & (r["time"] < T0)  # noqa: E731
    fy = sweep("road", "crossfall_angle", values, lambda n, r: np.mean(r["tire_force_y_fl"][pre(r)]))
    assert_smooth(values, fy, max_slope_ratio=1.3)


def test_sweep_accelerometer_gravity_scale():
    values = [0.0, 0.5, 1.0]
    i = int(np.argmax(S.swd()["lateral_acceleration"]))
    reading = sweep("accelerometer_gravity", "gravity_scale", values, lambda n, r: float(r["lateral_acceleration"][i]))
    slopes = np.diff(reading) / np.diff(values)
    assert np.allclose(slopes, slopes[0], rtol=1e-6)  # exactly linear in the scale
    assert slopes[0] == pytest.approx(9.80665 * np.sin(S.swd()["roll_angle"][i]), rel=0.02)


def test_sweep_sensor_offset():
    values = [-0.5, 0.3, 0.6]

    def lever(n, r):  # lateral velocity change per yaw rate: exactly the x offset
        m = S.window(n)
        d, yaw = r["lateral_velocity"][m] - n["lateral_velocity"][m], n["yaw_rate"][m]
        return float(np.dot(d, yaw) / np.dot(yaw, yaw))

    fitted = sweep("sensor_offset", "offset_x", values, lever)
    assert np.allclose(fitted, values, atol=0.01)


def test_sweep_sensor_lag():
    values = [0.0, 0.01, 0.03]
    lag = sweep("sensor_lag", "time_constant", values, lambda n, r: S.lag_s(n, r, "yaw_rate"))
    assert_smooth(values, lag, max_slope_ratio=1.3)
    assert lag[0] == pytest.approx(0.01, abs=0.001)  # the 10 ms delay alone
