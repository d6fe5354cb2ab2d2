"""The co-simulation bus: wiring errors at wiring time, zero-order hold, determinism, controller states."""

from __future__ import annotations

import math

import pytest

from trackreplay import catalog

from plant.bus import Bus, ConstantInputs
from plant.errors import WiringError
from plant.plant import Plant
from plant.vehicle import DEFAULT_VEHICLE, load_vehicle

BRAKES = tuple(catalog.corner("brake_pressure_command", c) for c in catalog.CORNERS)


class Steer:
    """Writes a sine on the hand wheel and records what it saw, when (a test controller)."""

    name = "steer"
    input_names = ("yaw_rate", "speed")
    output_names = ("steering_wheel_angle",)

    def __init__(self):
        self.seen = []
        self.states = {"calls": 0.0}
        self._out = {"steering_wheel_angle": 0.0}

    def reset(self):
        self.seen = []
        self.states["calls"] = 0.0

    def step(self, t, signals):
        self.seen.append((t, signals["yaw_rate"], signals["speed"]))
        self.states["calls"] += 1.0
        self._out["steering_wheel_angle"] = 1.2 * math.sin(2.0 * math.pi * 0.7 * t)
        return self._out


@pytest.fixture(scope="module")
def plant():
    p = Plant(load_vehicle(DEFAULT_VEHICLE))
    yield p
    p.close()


class Named:
    def __init__(self, name, reads=(), writes=()):
        self.name, self.input_names, self.output_names = name, tuple(reads), tuple(writes)

    def reset(self):
        pass

    def step(self, t, signals):
        return {n: 0.0 for n in self.output_names}


def test_unconnected_input_is_a_wiring_error(plant):
    with pytest.raises(WiringError, match="brake_pressure_command_fl' has no writer"):
        Bus(plant, [Steer()])


def test_doubly_written_input_is_a_wiring_error(plant):
    with pytest.raises(WiringError, match="written by both"):
        Bus(plant, [Steer(), ConstantInputs.no_brakes(), Named("esc", writes=["brake_pressure_command_rr"])])


def test_misspelt_names_are_wiring_errors_with_suggestions(plant):
    with pytest.raises(WiringError, match=r"reads 'yaw_rte' is not a catalog channel; closest plant outputs: yaw_rate"):
        Bus(plant, [Steer(), ConstantInputs.no_brakes(), Named("x", reads=["yaw_rte"])])
    with pytest.raises(WiringError, match=r"writes 'brake_presure_command_fl'.*brake_pressure_command_fl"):
        Bus(plant, [Steer(), ConstantInputs.no_brakes(), Named("x", writes=["brake_presure_command_fl"])])
    # A real channel that is not a plant input (an output, or a semi-active input of a passive plant).
    with pytest.raises(WiringError, match="'yaw_rate' is a catalog channel but not a plant input"):
        Bus(plant, [Steer(), ConstantInputs.no_brakes(), Named("x", writes=["yaw_rate"])])
    with pytest.raises(WiringError, match="damper_force_command_fl"):
        Bus(plant, [Steer(), ConstantInputs.no_brakes(), Named("ces", writes=["damper_force_command_fl"])])
    with pytest.raises(WiringError, match="not a plant output"):
        Bus(plant, [Steer(), ConstantInputs.no_brakes(), Named("x", reads=["engine_torque"])])


def test_interval_must_be_whole_plant_steps_and_names_unique(plant):
    with pytest.raises(WiringError, match="whole number of plant steps"):
        Bus(plant, [Steer(), ConstantInputs.no_brakes()], communication_interval_s=0.0025)
    with pytest.raises(WiringError, match="both named"):
        Bus(plant, [Steer(), ConstantInputs.no_brakes(), ConstantInputs({}, name="no-esc")])


def test_zero_order_hold_over_each_interval(plant):
    steer = Steer()
    bus = Bus(plant, [steer, ConstantInputs.no_brakes()], communication_interval_s=0.005)
    assert bus.steps_per_interval == 5
    bus.reset(entry_speed_mps=20.0, speed_hold_until_s=0.0)
    held = []
    original = plant.step

    rates = []

    def spy():
        held.append(plant.inputs["steering_wheel_angle"])
        original()
        rates.append(plant.steering_wheel_rate)

    plant.step = spy
    try:
        for _ in range(40):
            bus.step()
    finally:
        del plant.step
    # The controller ran at t = 0, 5 ms, 10 ms ... and saw the outputs of that instant.
    times = [t for t, _, _ in steer.seen]
    assert times == pytest.approx([0.005 * k for k in range(41)])
    # Each of its values was held over the five plant steps that followed.
    for k in range(40):
        expected = 1.2 * math.sin(2.0 * math.pi * 0.7 * 0.005 * k)
        assert held[5 * k:5 * k + 5] == [pytest.approx(expected)] * 5
        # the rate the controllers read is the held angle's over its interval (it was 0 at every exchange)
        before = 1.2 * math.sin(2.0 * math.pi * 0.7 * 0.005 * (k - 1)) if k else held[0]
        assert rates[5 * k:5 * k + 5] == [pytest.approx((expected - before) / 0.005)] * 5
    assert bus.time_s == pytest.approx(0.2) and plant.time_s == pytest.approx(0.2)
    assert steer.seen[-1][1] == bus.outputs["yaw_rate"]  # what it saw is what the bus shows
    assert bus.controller_states["steer"]["calls"] == 41.0
    assert bus.controller_states["no-esc"] == {}


def test_runs_are_deterministic(plant):
    def run():
        bus = Bus(plant, [Steer(), ConstantInputs.no_brakes()])
        bus.reset(entry_speed_mps=22.2, speed_hold_until_s=0.3)
        trace = []
        bus.run(1.0, every=50, callback=lambda t, o: trace.append((t, o["yaw_rate"], o["tire_force_y_fl"])))
        return trace

    a, b = run(), run()
    assert a == b and len(a) == 20
    assert max(abs(r) for _, r, _ in a) > 0.05  # it did turn


def test_outputs_are_read_only_and_complete_when_read(plant):
    bus = Bus(plant, [Steer(), ConstantInputs.no_brakes()])
    bus.reset(entry_speed_mps=22.2)
    for _ in range(300):
        bus.step()
    out = bus.outputs
    with pytest.raises(TypeError):
        out["yaw_rate"] = 0.0
    # Per-corner outputs skipped on exchanges are brought up to date when read.
    assert out["road_wheel_angle_fl"] == plant.steer[0]
    assert set(out) == set(plant.output_names)
