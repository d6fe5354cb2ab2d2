"""The mechanism library as a whole: names, parameters, signatures, switching, cost when off, the CLI."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import tomllib

import numpy as np
import pytest
import tomli_w

import test_mechanisms_support as S
from plant import hooks, load_vehicle, override
from plant.mechanisms import ORDER, library
from plant.mechanisms.common import EFFECTS, REGIMES, check_signature, describe
from trackreplay import catalog, cli
from trackreplay.errors import ConfigError

ISSUE_NAMES = ("body_mount_compliance", "steering_compliance", "tire_relaxation", "brake_hydraulics",
               "damper_friction", "damper_frequency_dependence", "aero_drag", "rolling_resistance", "road",
               "accelerometer_gravity", "sensor_offset", "sensor_lag")
MEASUREMENT = {"accelerometer_gravity", "sensor_offset", "sensor_lag"}


def test_the_library_has_the_issue_names():
    assert ORDER == ISSUE_NAMES
    assert [cls.name for cls in library()] == list(ISSUE_NAMES)
    for cls in library():
        assert cls.kind == ("measurement" if cls.name in MEASUREMENT else "physics")
        assert hooks.registry()[cls.name] is cls


def test_road_gravity_is_the_tilted_plane():
    from plant.mechanisms.road import road_gravity
    g = road_gravity(9.80665, 0.03, 0.0)
    assert g == pytest.approx((0.0, -9.80665 * math.sin(0.03), -9.80665 * math.cos(0.03)), abs=1e-12)
    assert math.sqrt(sum(x * x for x in road_gravity(9.80665, 0.05, 0.08))) == pytest.approx(9.80665, rel=1e-12)


@pytest.mark.parametrize("cls", library(), ids=lambda c: c.name)
def test_parameters_have_unit_typical_value_and_range(cls):
    assert dataclasses.is_dataclass(cls.Params) and cls.Params.__dataclass_params__.frozen
    for f in dataclasses.fields(cls.Params):
        m = f.metadata
        assert f.name == f.name.lower() and " " not in f.name
        assert m["unit"] and m["doc"], f.name
        typ = m["typical"]
        if isinstance(typ, float):
            assert m["min"] <= typ <= m["max"], f.name
            assert m["min"] <= f.default <= m["max"], f.name
    main = cls.signature["main_param"]
    assert isinstance(cls.Params.__dataclass_fields__[main].metadata["typical"], float)
    doc = sys.modules[cls.__module__].__doc__
    assert "Parameters and typical values" in doc and cls.name in doc  # physics, equation, sources


@pytest.mark.parametrize("cls", library(), ids=lambda c: c.name)
def test_signature_is_data_naming_catalog_channels(cls):
    check_signature(cls)
    sig = cls.signature
    assert sig["channels"], "a signature names what it moves"
    assert all(catalog.get(n) for n in sig["channels"])
    assert set(sig["channels"].values()) <= set(EFFECTS) and set(sig["regime"]) <= set(REGIMES)
    json.dumps(describe(cls))  # plain data


def test_cli_json_lists_every_mechanism(capsys):
    assert cli.main(["mechanisms", "--json"]) == 0
    items = json.loads(capsys.readouterr().out)
    assert [e["name"] for e in items] == [c.name for c in library()]
    for e in items:
        assert e["kind"] in ("physics", "measurement")
        assert set(e) >= {"name", "kind", "params", "signature"}
        for p in e["params"].values():
            assert set(p) >= {"unit", "typical", "min", "max"}
        assert set(e["signature"]) >= {"channels", "band_hz", "regime", "direction", "main_param"}
    roll = next(e for e in items if e["name"] == "body_mount_compliance")["params"]["roll_stiffness"]
    assert (roll["unit"], roll["typical"], roll["min"], roll["max"]) == ("N*m/rad", 5e5, 5e4, 1e7)


def test_cli_table_is_the_readme_table(capsys):
    assert cli.main(["mechanisms"]) == 0
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    assert lines[0].startswith("| mechanism") and len(lines) == 2 + len(library())
    for cls in library():
        assert f"`{cls.name}`" in out and f"main `{cls.signature['main_param']}`" in out


@pytest.mark.parametrize("cls", library(), ids=lambda c: c.name)
def test_set_and_a_vehicle_table_switch_it_on(cls, tmp_path):
    """--set NAME.PARAM=VALUE and a [NAME] table give the same parameters; the nominal vehicle has none."""
    nominal = S.nominal_vehicle()
    assert cls.name not in nominal.mechanisms
    main = cls.signature["main_param"]
    value = cls.Params.__dataclass_fields__[main].metadata["max"]
    by_set = override(nominal, f"{cls.name}.{main}", str(value))
    assert getattr(by_set.mechanisms[cls.name], main) == value
    with open(S.VEHICLE, "rb") as fh:
        data = tomllib.load(fh)
    data.setdefault(cls.name, {})[main] = value
    path = tmp_path / "vehicle.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    by_file = load_vehicle(path)
    assert by_file.mechanisms[cls.name] == by_set.mechanisms[cls.name]
    others = {f.name for f in dataclasses.fields(cls.Params)} - {main}
    for name in others:  # the rest at their defaults (typical values)
        assert getattr(by_file.mechanisms[cls.name], name) == cls.Params.__dataclass_fields__[name].default


def test_bad_mechanism_parameters_name_the_key():
    nominal = S.nominal_vehicle()
    with pytest.raises(ConfigError, match=r"body_mount_compliance\.roll_stiffness.*out of range"):
        override(nominal, "body_mount_compliance.roll_stiffness", "1e9")
    with pytest.raises(ConfigError, match=r"did you mean roll_stiffness"):
        override(nominal, "body_mount_compliance.roll_stifness", "1e5")
    with pytest.raises(ConfigError, match="not a plant output"):
        with S.plant_of(override(nominal, "sensor_lag.channels", '["yaw_rate", "throttle"]')):
            pass


def test_off_costs_nothing():
    """The nominal plant has no mechanism, no bound attach point and the nominal link tree."""
    with S.plant_of(S.nominal_vehicle()) as plant:
        assert plant.mechanisms == ()
        assert all(points == () for points in hooks.bound_points(plant.mechanisms).values())
        names = {link.name for link in plant.spec.links}
        assert not names & {"body", "body_mount_gimbal"}
        assert plant.client.getNumJoints(plant.body) == len(plant.spec.links)


@pytest.mark.parametrize("cls", library(), ids=lambda c: c.name)
def test_each_mechanism_uses_only_its_attach_points(cls):
    """Measurement models touch the outputs only; physics never rewrites outputs except to describe itself."""
    overridden = {p for p in hooks.POINTS if getattr(cls, p) is not getattr(hooks.Mechanism, p)}
    if cls.kind == "measurement":
        assert overridden <= {"attach", "reset", "outputs"} and "outputs" in overridden
    else:
        assert overridden & set(hooks.STEP_POINTS) or overridden & {"attach", "build"}
        # body mounts describe the body; relaxation keeps the catalog's kinematic slip
        assert ("outputs" in overridden) == (cls.name in ("body_mount_compliance", "tire_relaxation"))


def test_first_order_step_is_exact_for_a_linear_input():
    """lag_weights: tau x' = u - x with u linear over the step, against the closed-form solution."""
    from plant.mechanisms.common import lag_weights
    e, d = lag_weights(1e-8)  # no travel: no change
    assert 0.5 + (0.2 - 0.5) * e - d * (0.5 + 0.5) == pytest.approx(0.2, abs=1e-7)
    for a in (1e-3, 0.3, 5.0):
        x0, u0, u1, tau = 0.2, -0.5, 1.5, 1.0
        h = a * tau
        slope = (u1 - u0) / h
        # x(t) = u(t) - slope tau + (x0 - u0 + slope tau) exp(-t / tau)
        exact = u1 - slope * tau + (x0 - u0 + slope * tau) * math.exp(-a)
        e, d = lag_weights(a)
        assert u1 + (x0 - u1) * e - d * (u1 - u0) == pytest.approx(exact, rel=1e-9, abs=1e-12)


def test_simulate_set_switches_body_mounts_on(tmp_path):
    """`trackreplay simulate --set body_mount_compliance.roll_stiffness=...` runs the augmented vehicle."""
    from replay.runfile import open_run

    out = tmp_path / "bm.mcap"
    assert cli.main(["simulate", "--maneuver", "swd", "--amplitude", "100", "--output-rate", "100",
                     "--set", "body_mount_compliance.roll_stiffness=2.5e5", "-o", str(out)]) == 0
    with open_run(out) as run:
        config = tomllib.loads(run.config_toml)
        frame = run.to_pandas()
    assert config["vehicle"]["body_mount_compliance"]["roll_stiffness"] == 2.5e5
    peak = float(np.max(np.abs(frame["roll_angle"].to_numpy())))
    assert peak > 1.08 * float(np.max(np.abs(S.swd()["roll_angle"])))  # the body rolls more on its mounts


def test_runs_are_deterministic():
    settings = (("body_mount_compliance.roll_stiffness", 5e5), ("tire_relaxation.lateral_length", 0.95))
    a = S.run(S.vehicle_with(settings), S.SWD, channels=("roll_angle", "yaw_rate"), every=50)
    b = S.run(S.vehicle_with(settings), S.SWD, channels=("roll_angle", "yaw_rate"), every=50)
    assert np.array_equal(a["roll_angle"], b["roll_angle"]) and np.array_equal(a["yaw_rate"], b["yaw_rate"])


def test_output_models_apply_in_sensor_chain_order():
    """Lever arm, then gravity, then lag: listed otherwise, the plant sorts them or refuses, naming the order."""
    chain = (("sensor_offset.offset_x", 0.3), ("accelerometer_gravity.gravity_scale", 1.0), ("sensor_lag.delay", 0.01))
    for settings in (chain, chain[::-1]):
        try:
            with S.plant_of(S.vehicle_with(settings)) as plant:
                stages = [type(m).stage for m in plant.mechanisms]
        except ConfigError as exc:  # a plant that keeps the file's table order (hook request 2 not applied)
            assert settings != chain and "sensor_offset -> accelerometer_gravity -> sensor_lag" in str(exc)
        else:
            assert stages == sorted(stages)


def test_damper_models_compose_in_either_order():
    """Friction adds to the Maxwell damper's force whichever table comes first."""
    a = (("damper_friction.friction_force", 80.0), ("damper_frequency_dependence.series_stiffness", 5e5))
    ra = S.run(S.vehicle_with(a), S.SWD, channels=("damper_force_fl", "pitch_rate"), every=20)
    rb = S.run(S.vehicle_with(a[::-1]), S.SWD, channels=("damper_force_fl", "pitch_rate"), every=20)
    assert np.allclose(ra["damper_force_fl"], rb["damper_force_fl"], rtol=0, atol=1e-9)


def test_listing_the_library_starts_no_physics_engine():
    import subprocess
    code = ("import sys, plant.mechanisms, plant.vehicle as v; v.load_vehicle('%s'); "
            "from trackreplay.commands.mechanisms import entries; entries(); "
            "sys.exit('pybullet' in sys.modules)" % S.VEHICLE)
    assert subprocess.run([sys.executable, "-c", code], capture_output=True).returncode == 0


PURE_OUTPUT_SETTINGS = {
    "none": (),
    "body_mount_compliance": (("body_mount_compliance.roll_stiffness", 2.5e5),),
    "tire_relaxation": (("tire_relaxation.lateral_length", 0.95),),
    "accelerometer_gravity": (("accelerometer_gravity.gravity_scale", 1.0),),
    "sensor_offset": (("sensor_offset.offset_x", -0.8), ("sensor_offset.offset_z", 0.3)),
}


def _watched(vehicle, *, full_every_exchange: bool | None, seconds: float = 3.0, every: int = 5,
             read_only: tuple | None = None, narrowed: bool | None = None):
    """The WATCH channels (``read_only``'s) over the first ``seconds`` of the SWD, outputs read every
    ``every`` steps."""
    with S.plant_of(vehicle) as plant:
        bus = S.Bus(plant, [S.Driver(S.SWD), S.ConstantInputs.no_brakes()])
        assert not bus._basic_every_exchange
        if full_every_exchange is not None:
            bus._full_every_exchange = full_every_exchange  # what the bus would do for a filtering hook
        bus.reset(entry_speed_mps=S.SWD.entry_speed_kmh / 3.6, speed_hold_until_s=S.SWD.speed_hold_until_s)
        names = S.WATCH if read_only is None else read_only
        if read_only is not None:
            bus.read_only(read_only)
            assert (plant._read_corners is not None) == narrowed
        rows = []
        for k in range(1, int(round(seconds / bus.communication_interval_s)) + 1):
            bus.step()
            if k % every == 0:
                out = bus.outputs
                rows.append([out[c] for c in names])
        return bus._full_every_exchange, np.asarray(rows)


@pytest.mark.parametrize("name", sorted(PURE_OUTPUT_SETTINGS))
def test_outputs_of_present_state_hooks_are_computed_only_when_read(name):
    """With no controller reading an output and only hooks on the present state (every one but the
    lag), the outputs are computed only when read, bit for bit those of a refresh at every exchange."""
    if name != "none":
        cls = hooks.registry()[name]
        assert not cls.outputs_keep_history and cls.outputs is not hooks.Mechanism.outputs
    vehicle = S.vehicle_with(PURE_OUTPUT_SETTINGS[name])
    full, lazy = _watched(vehicle, full_every_exchange=None)
    assert full is False  # and the open-loop driver reads nothing: no output is computed until read
    _, every = _watched(vehicle, full_every_exchange=True)
    assert lazy.shape == every.shape and np.array_equal(lazy, every)


def test_a_filtering_hook_sees_every_exchange():
    """The lag's delay line advances at every update: with it the bus refreshes every output each exchange."""
    assert hooks.registry()["sensor_lag"].outputs_keep_history
    full, _ = _watched(S.vehicle_with((("sensor_lag.delay", 0.01),)), full_every_exchange=None, seconds=0.01)
    assert full is True


#: What a diagnosis replay logs: motion, and of the corners the caliper pressures.
LOGGED = tuple(catalog.get(n).name for n in (
    "roll_rate", "yaw_rate", "lateral_acceleration", "roll_angle", "speed", "brake_pressure_fl", "slip_angle_fl",
    "tire_force_z_rr", "body_vertical_acceleration_2"))


@pytest.mark.parametrize("name", sorted(PURE_OUTPUT_SETTINGS))
def test_a_run_logging_a_few_channels_computes_only_those_and_gets_the_same_values(name):
    """``bus.read_only``: the plant computes only the logged outputs (corner ones from the loop's
    buffer), bit for bit those of a full update, with each hook that reads the motion alone."""
    vehicle = S.vehicle_with(PURE_OUTPUT_SETTINGS[name])
    _, narrow = _watched(vehicle, full_every_exchange=None, read_only=LOGGED, narrowed=True)
    derived = (catalog.get("damper_velocity_fl").name,)   # a derived corner output: every output is computed
    _, full = _watched(vehicle, full_every_exchange=None, read_only=LOGGED + derived, narrowed=False)
    assert narrow.shape == (600, len(LOGGED)) and np.array_equal(narrow, full[:, :len(LOGGED)])
    assert np.abs(narrow[:, LOGGED.index(catalog.get("slip_angle_fl").name)]).max() > 0.01   # the SWD's slip


def test_a_hook_that_may_read_any_output_keeps_them_all():
    """The lag filters the channels it lists, whichever they are: nothing is narrowed with it."""
    assert not hooks.registry()["sensor_lag"].outputs_read_motion
    _watched(S.vehicle_with((("sensor_lag.delay", 0.01),)), full_every_exchange=None, seconds=0.01,
             read_only=LOGGED, narrowed=False)
