"""The plant's physics: static equilibrium, free coasting, braking, speed hold, sensors, determinism, blow-up."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trackreplay import catalog
from trackreplay.units import STANDARD_GRAVITY

from plant import hooks
from plant.errors import PlantDivergedError
from plant.plant import OUTPUT_NAMES, Plant
from plant.vehicle import DEFAULT_VEHICLE, load_vehicle, override

V80 = 80.0 / 3.6
BRAKES = tuple(catalog.corner("brake_pressure_command", c) for c in catalog.CORNERS)


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle(DEFAULT_VEHICLE)


@pytest.fixture(scope="module")
def plant(vehicle):
    p = Plant(vehicle)
    yield p
    p.close()


def _run(p, seconds, inputs=None, every=None):
    n = int(round(seconds / p.dt))
    rec = []
    for k in range(n):
        if inputs:
            for name, f in inputs.items():
                p.inputs[name] = f(p.time_s)
        p.step()
        if every and (k + 1) % every == 0:
            p.update_outputs()
            rec.append(dict(p.outputs, time=p.time_s))
    p.update_outputs()
    return rec


def test_outputs_are_catalog_channels_and_cover_the_seed_table(plant):
    assert plant.output_names == OUTPUT_NAMES
    for name in plant.output_names:
        catalog.get(name)
    seed_table_4_2 = ["body_vertical_acceleration_1", "body_vertical_acceleration_2", "body_vertical_acceleration_3",
                      "speed", "steering_wheel_angle", "steering_wheel_rate", "master_cylinder_pressure",
                      "lateral_acceleration", "vertical_velocity", "pitch_rate", "roll_rate", "vertical_acceleration",
                      "pitch_acceleration", "roll_acceleration", "yaw_rate", "roll_angle"]
    seed_table_4_2 += [catalog.corner(s, c) for s in ("damper_displacement", "damper_velocity")
                       for c in catalog.CORNERS]
    extra = [catalog.corner(s, c) for s in ("camber_angle", "road_wheel_angle", "wheel_speed", "slip_angle",
                                             "slip_ratio", "tire_force_x", "tire_force_y", "tire_force_z",
                                             "aligning_moment", "brake_pressure", "damper_force")
             for c in catalog.CORNERS] + ["sideslip_angle", "heading", "position_x", "position_y", "pitch_angle"]
    assert set(seed_table_4_2 + extra) <= set(plant.output_names)
    # No drive train: throttle and engine channels are deliberately absent.
    assert not {"throttle", "engine_torque", "engine_speed"} & set(plant.output_names)
    assert plant.input_names == ("steering_wheel_angle",) + BRAKES


def test_static_equilibrium_at_design_height(plant):
    plant.reset(entry_speed_mps=0.0)
    _run(plant, 1.0)
    o = plant.outputs
    total = sum(o[catalog.corner("tire_force_z", c)] for c in catalog.CORNERS)
    assert total == pytest.approx(plant.mass.total_mass * STANDARD_GRAVITY, rel=1e-3)
    for i, c in enumerate(catalog.CORNERS):
        assert o[catalog.corner("tire_force_z", c)] == pytest.approx(plant.static_load[i], rel=2e-3)
        assert abs(o[catalog.corner("suspension_deflection", c)]) < 1e-3  # m: settles at design height
        assert abs(o[catalog.corner("damper_velocity", c)]) < 1e-4
    # Front/rear split of the file's CG (52.2 % front).
    front = o["tire_force_z_fl"] + o["tire_force_z_fr"]
    assert front / total == pytest.approx(0.522, abs=0.002)
    assert abs(o["vertical_acceleration"]) < 1e-3 and abs(o["pitch_rate"]) < 1e-4


def test_free_coasting_holds_speed_and_runs_straight(plant):
    # No drag or rolling resistance in the nominal plant: a straight coast keeps its energy,
    # and the mirrored right-hand tires cancel the left ones' ply steer.
    plant.reset(entry_speed_mps=V80, speed_hold_until_s=0.0)
    _run(plant, 3.0)
    o = plant.outputs
    assert o["speed"] == pytest.approx(V80, abs=0.02)
    assert abs(o["yaw_rate"]) < 1e-4 and abs(o["position_y"]) < 0.01
    assert o["position_x"] == pytest.approx(3.0 * V80, rel=2e-3)
    for c in catalog.CORNERS:
        assert o[catalog.corner("wheel_speed", c)] * 0.39 == pytest.approx(V80, rel=0.01)


def test_braking_deceleration_matches_pressure_to_torque(plant, vehicle):
    p = 4.0e6  # Pa on every wheel: below the lock-up level
    plant.reset(entry_speed_mps=V80, speed_hold_until_s=0.0)
    rec = _run(plant, 1.5, inputs={b: (lambda t: p if t >= 0.5 else 0.0) for b in BRAKES}, every=10)
    t = np.array([r["time"] for r in rec])
    v = np.array([r["speed"] for r in rec])
    window = (t > 0.9) & (t < 1.4)
    decel = -np.polyfit(t[window], v[window], 1)[0]
    torque = 2 * p * (vehicle.brakes.front.torque_per_pa + vehicle.brakes.rear.torque_per_pa)
    radius = plant.rolling_radius[0]
    spin = sum(plant.spin_inertia) / radius ** 2  # wheels decelerate too
    expected = torque / radius / (plant.mass.total_mass + spin)
    assert decel == pytest.approx(expected, rel=0.03)
    assert rec[-1]["brake_pressure_fl"] == p
    nose_down = [r["pitch_angle"] for r in rec if 0.9 < r["time"] < 1.4]
    assert min(nose_down) > rec[0]["pitch_angle"]  # braking pitches the nose down (+ pitch)


def test_braking_anti_dive_takes_its_share_of_the_front_load_transfer(plant):
    # Outboard brakes: the knuckle reacts the brake torque, so the brake force acts along the path of
    # the knuckle-fixed point at the patch, which the front geometry moves forward in bump
    # (brake_dx ~ +0.23 m/m, the vehicle file's anti-dive); the front springs then carry the load
    # transfer less F_x * brake_dx. The rear's path is near vertical (anti-lift ~ 0). The joint
    # leans with the pitch: F_x sin(pitch) and F_z's share of the contact path along it are the
    # rest of the virtual work.
    from plant import kinematics as K
    from plant import suspension as S

    plant.reset(entry_speed_mps=V80, speed_hold_until_s=0.0)
    rec = _run(plant, 3.6, inputs={b: (lambda t: 4e6 if t >= 0.5 else 0.0) for b in BRAKES}, every=10)
    before = [r for r in rec if 0.3 < r["time"] < 0.45]
    braking = [r for r in rec if 2.6 < r["time"] < 3.5]  # about one pitch period, averaged
    row = [0.0] * S.N1

    def mean(rs, key):
        return float(np.mean([r[key] for r in rs]))

    shares = {}
    for i, c in enumerate(catalog.CORNERS):
        q = []
        for rs in (before, braking):
            z = mean(rs, catalog.corner("suspension_deflection", c))
            plant.corners[i].lookup1(z, row)
            q.append(row[S.SPRING_Q])
        brake_dx = plant.corners[i].curves.value(K.Q["brake_dx"], z, 0.0)
        d_fz = mean(braking, catalog.corner("wheel_load_change", c)) - mean(before, catalog.corner("wheel_load_change", c))
        fx = mean(braking, catalog.corner("tire_force_x", c))
        fz = mean(braking, catalog.corner("tire_force_z", c))
        lean = math.sin(mean(braking, "pitch_angle"))
        expected = d_fz + fx * (brake_dx + lean) - fz * lean * row[S.CP_DX]
        assert q[1] - q[0] == pytest.approx(expected, abs=0.05 * abs(d_fz)), c
        shares[c] = (q[1] - q[0]) / d_fz
    assert 0.25 < shares["fl"] < 0.45 and 0.25 < shares["fr"] < 0.45  # the springs take about a third
    assert 0.95 < shares["rl"] < 1.1 and 0.95 < shares["rr"] < 1.1


def test_locked_wheels_are_stable_and_stop_the_car(plant):
    plant.reset(entry_speed_mps=10.0, speed_hold_until_s=0.0)
    _run(plant, 3.0, inputs={b: (lambda t: 12e6) for b in BRAKES})
    o = plant.outputs
    assert abs(o["speed"]) < 0.05
    for c in catalog.CORNERS:
        assert abs(o[catalog.corner("wheel_speed", c)]) < 0.5


def test_coast_mode_holds_the_entry_speed_until_release(plant):
    def steer(t):
        return 60.0 * math.pi / 180.0 * min(t / 0.5, 1.0)

    plant.reset(entry_speed_mps=V80, speed_hold_until_s=2.0)
    rec = _run(plant, 4.0, inputs={"steering_wheel_angle": steer}, every=100)
    v = {round(r["time"], 1): r["speed"] for r in rec}
    assert v[2.0] == pytest.approx(V80, abs=0.05)  # held against the cornering drag
    assert v[4.0] < v[2.0] - 0.1  # released: the turn slows it down


def test_accelerometers_see_pitch_acceleration(plant, vehicle):
    # Two front sensors and one rear sensor in one horizontal plane: their difference is
    # -pitch_acceleration * dx (+ pitch = nose down), the rigid-body relation.
    plant.reset(entry_speed_mps=V80, speed_hold_until_s=0.0)
    rec = _run(plant, 0.8, inputs={b: (lambda t: 6e6 if t > 0.2 else 0.0) for b in BRAKES}, every=1)
    a = vehicle.accelerometers
    dx = a.sensor_1_m[0] - a.sensor_3_m[0]
    err = [abs(0.5 * (r["body_vertical_acceleration_1"] + r["body_vertical_acceleration_2"])
               - r["body_vertical_acceleration_3"] + r["pitch_acceleration"] * dx) for r in rec[250:]]
    peak = max(abs(r["pitch_acceleration"] * dx) for r in rec[250:])
    assert peak > 0.5  # m/s^2: the brake onset excites the pitch mode
    assert max(err) < 0.02 * peak + 1e-3


def test_two_plants_side_by_side_are_identical(vehicle):
    a, b = Plant(vehicle), Plant(vehicle)
    try:
        for p in (a, b):
            p.reset(entry_speed_mps=V80, speed_hold_until_s=0.5)
        for k in range(800):
            for p in (a, b):
                p.inputs["steering_wheel_angle"] = 1.5 * math.sin(2 * math.pi * 0.7 * k * p.dt)
                p.inputs["brake_pressure_command_fl"] = 2e6 if k > 500 else 0.0
                p.step()
        a.update_outputs()
        b.update_outputs()
        assert a.outputs == b.outputs
        assert a.client._client != b.client._client
        # Same plant reset: identical again.
        a.reset(entry_speed_mps=V80, speed_hold_until_s=0.5)
        for k in range(800):
            a.inputs["steering_wheel_angle"] = 1.5 * math.sin(2 * math.pi * 0.7 * k * a.dt)
            a.inputs["brake_pressure_command_fl"] = 2e6 if k > 500 else 0.0
            a.step()
        a.update_outputs()
        assert a.outputs == b.outputs
    finally:
        a.close()
        b.close()


def test_semi_active_dampers_take_the_commanded_force(vehicle):
    p = Plant(vehicle, semi_active_dampers=True)
    try:
        names = tuple(catalog.corner("damper_force_command", c) for c in catalog.CORNERS)
        assert p.input_names[-4:] == names
        p.reset(entry_speed_mps=0.0)
        for name in names:
            p.inputs[name] = 300.0
        _run(p, 0.2)
        for c in catalog.CORNERS:
            assert p.outputs[catalog.corner("damper_force", c)] == 300.0
    finally:
        p.close()


def test_blow_up_stops_with_time_and_state(vehicle):
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class KickParams:
        force_n: float = 1e9

    class Kick(hooks.Mechanism):
        """A runaway force from t = 0.1 s (test only)."""

        name = "test_kick"
        Params = KickParams

        def forces(self, plant):
            if plant.time_s >= 0.1:
                plant.client.applyExternalForce(plant.body, -1, (0.0, self.params.force_n, 0.0),
                                                plant._pos, plant.client.WORLD_FRAME)

    hooks.register(Kick)
    try:
        v = override(vehicle, "test_kick.force_n", "1e9")
        p = Plant(v)
        p.reset(entry_speed_mps=V80)
        with pytest.raises(PlantDivergedError) as exc:
            _run(p, 1.0)
        assert 0.1 < exc.value.time_s < 0.2
        assert exc.value.state.startswith("chassis ")  # the first bad state is named
        assert "t=0.1" in str(exc.value)
        p.close()
    finally:
        hooks.MECHANISMS.pop("test_kick")


def test_hooks_are_called_at_their_points_and_cost_nothing_when_absent(vehicle, plant):
    assert all(len(v) == 0 for v in plant._points.values())
    calls = []

    @__import__("dataclasses").dataclass(frozen=True)
    class NoParams:
        pass

    class Probe(hooks.Mechanism):
        name = "test_probe_points"
        Params = NoParams

        def actuators(self, p):
            calls.append("actuators")
            p.brake_pressure[0] = 1.0e6  # actuator dynamics rewrite the caliper pressure

        def steer(self, p):
            calls.append("steer")

        def slip(self, p):
            calls.append("slip")

        def outputs(self, p, o):
            calls.append("outputs")
            o["yaw_rate"] = 42.0

    hooks.register(Probe)
    try:
        p = Plant(override(vehicle, "test_probe_points", {}))
        p.reset(entry_speed_mps=5.0)
        calls.clear()
        p.step()
        p.update_outputs()
        assert calls == ["actuators", "steer", "slip", "outputs"]
        assert p.outputs["yaw_rate"] == 42.0 and p.outputs["brake_pressure_fl"] == 1.0e6
        p.close()
    finally:
        hooks.MECHANISMS.pop("test_probe_points")
