"""The proving ground: test vehicle, steering robot, data-acquisition chain, concealment, datasets.

Small campaigns are generated here (two to three short runs each); the
shipped dataset is only read.
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from plant.vehicle import DEFAULT_VEHICLE, load_vehicle, override
from replay.maneuvers import Driver, SineWithDwell
from replay.proving_ground import (CAMPAIGNS, PERTURBATION_LIMITS, Perturbations, RunPlan, TestVehicle,
                                   campaign_plan, generate_campaign, load_manifest, parse_effects, read_truth,
                                   stated_sensor_readings, verify_dataset)
from replay.proving_ground.daq import DEVICES, SensorModel, sensor_readings
from replay.proving_ground.robot import RobotParams, SteeringRobot
from replay.replaying import ReplayOptions, replay
from replay.runfile import open_run
from replay.simulate import SimulationSetup, simulate
from trackreplay.cli import main
from trackreplay.errors import ConfigError
from trackreplay.units import DEG

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "datasets" / "expedition-2003-trc"
SHORT = dict(pre_steer_s=1.5, post_steer_s=2.0)
INERTIAL = ("yaw_rate", "roll_rate", "pitch_rate", "lateral_acceleration", "longitudinal_acceleration",
            "vertical_acceleration", "roll_angle", "speed", "sideslip_angle")
EFFECTS = ["steering_compliance.compliance=2e-5", "sensor_offset.offset_x=0.3"]


@pytest.fixture(scope="module")
def nominal_ds(tmp_path_factory):
    """The nominal vehicle through the chain with no noise and no perturbations."""
    plans = [RunPlan("swd", "ccw", 80.0, amplitude_deg=120.0, **SHORT),
             RunPlan("swd", "cw", 80.0, amplitude_deg=220.0, esc="thesis", **SHORT)]
    out = tmp_path_factory.mktemp("nominal")
    return generate_campaign("null", out, runs=plans, perturb="none", noise="none", seed=1, workers=2,
                             progress=None, created_at="2025-01-15T00:00:00Z")


@pytest.fixture(scope="module")
def noisy_ds(tmp_path_factory):
    """A concealed test vehicle: perturbations, default noise, a physics and a measurement effect."""
    plans = [RunPlan("swd", "ccw", 80.0, amplitude_deg=100.0, **SHORT),
             RunPlan("swd", "cw", 60.0, amplitude_deg=100.0, split="holdout", **SHORT)]
    out = tmp_path_factory.mktemp("noisy")
    return generate_campaign("trial", out, runs=plans, effects=EFFECTS, perturb="default", noise="default",
                             seed=7, workers=2, progress=None, created_at="2025-01-15T00:00:00Z")


def _samples(frame, name):
    s = frame[name].dropna()
    return s.index.to_numpy(), s.to_numpy()


def _nrmse(rec_t, rec_x, sim_t, sim_x, t_from=1.0):
    x = np.interp(rec_t, sim_t, sim_x)
    sel = (rec_t > t_from) & (rec_t < sim_t[-1])
    return float(np.sqrt(np.mean((x[sel] - rec_x[sel]) ** 2)) / np.ptp(rec_x[sel]))


def test_null_chain_reproduces_the_nominal_replay_through_the_stated_sensor(nominal_ds):
    """No effects, perturbations or noise: recording = nominal replay seen through the stated sensor (< 1 %).

    The ESC run is replayed from its recorded caliper pressures, and closed loop as well: there the
    model's ESC switches a millisecond apart from the test's on the logged steering, and through the
    brakes' anti-dive every switch is a step in vertical acceleration (about 1.6 % NRMSE, against
    0.55 % open loop), so that channel gets 3 % closed loop.
    """
    for run in nominal_ds.runs:
        with open_run(run.path) as r:
            rec, meas = r.to_pandas(), r.measurement
        for esc in (["off"] if run.esc == "off" else ["recorded", run.esc]):
            res = replay(run.path, ReplayOptions(vehicle_file=str(DEFAULT_VEHICLE), esc=esc))
            sim = res.simulation.frame
            t = sim.index.to_numpy() + res.recording.t0
            stated = stated_sensor_readings(sim, meas)
            for name in INERTIAL:
                bound = 0.03 if esc not in ("off", "recorded") and name == "vertical_acceleration" else 0.01
                err = _nrmse(*_samples(rec, name), t, stated[name].to_numpy())
                assert err < bound, f"{run.run_id} {name} (ESC {esc}): NRMSE {err:.2%} through the stated sensor"
        # ... while the ideal CG values do not match the body-fixed accelerometer (gravity, lever arm)
        raw = _nrmse(*_samples(rec, "lateral_acceleration"), t, sim["lateral_acceleration"].to_numpy())
        assert raw > 0.02


def test_daq_sensor_model_equals_the_mechanisms_in_the_plant():
    """The chain's lever arm, gravity and lag are sensor_offset, accelerometer_gravity and sensor_lag exactly."""
    m = SineWithDwell(150.0, "ccw", 80.0, pre_steer_s=1.5, post_steer_s=0.3)
    setup = SimulationSetup(output_rate_hz=1000.0)
    nominal = load_vehicle(DEFAULT_VEHICLE)
    with_sensor = nominal
    for key, value in [("sensor_offset.offset_x", 0.25), ("sensor_offset.offset_y", 0.1),
                       ("sensor_offset.offset_z", -0.3), ("accelerometer_gravity.mount_roll", 0.01),
                       ("sensor_lag.time_constant", 0.01), ("sensor_lag.delay", 0.005)]:
        with_sensor = override(with_sensor, key, value)
    ideal = simulate(m, setup, vehicle=nominal).frame
    mech = simulate(m, setup, vehicle=with_sensor).frame
    mine = sensor_readings(ideal, SensorModel(position_m=(0.25, 0.1, -0.3), mount_roll=0.01,
                                              lag_time_constant=0.01, lag_delay=0.005))
    for name in ("speed", "lateral_velocity", "sideslip_angle", "longitudinal_acceleration",
                 "lateral_acceleration", "vertical_acceleration", "yaw_rate", "roll_rate"):
        diff = np.max(np.abs(mine[name].to_numpy() - mech[name].to_numpy()))
        moved = np.max(np.abs(ideal[name].to_numpy() - mech[name].to_numpy()))
        assert diff < 1e-9 * max(1.0, np.ptp(mech[name].to_numpy())), name
        assert moved > 1e-3, f"{name}: the sensor model changes it"


def test_recordings_reveal_no_effect_perturbation_or_seed(noisy_ds):
    allowed_run = {"run_id", "source", "vehicle", "maneuver", "amplitude_deg", "direction", "entry_speed_kmh",
                   "gvwr_kg", "created_at", "software_version", "parameters", "test_site", "test_programme",
                   "driver"}
    for run in noisy_ds.runs:
        with open_run(run.path) as r:
            meta, meas = r.metadata, r.measurement
            assert set(r.records["run"]) <= allowed_run
            assert r.attachments == {}
            assert set(r.records) == {"run", "measurement", "channels"}
        assert meta.source == "test-track" and meta.seed is None
        assert meas.accel_frame == "body" and meas.sensor_position_m == (0.25, 0.0, -0.3)
        assert meta.run_id.startswith("trial-")
        data = run.path.read_bytes()
        for word in (b"steering_compliance", b"sensor_offset", b"compliance", b"offset_x", b"perturb", b"truth",
                     b"cg_height", b"LKY", b"friction", b"seed", b"effect"):
            assert word not in data, word
    manifest = noisy_ds.path.read_text()
    for word in ("compliance", "sensor_offset", "seed", "perturb"):
        assert word not in manifest


def test_truth_sidecar_holds_the_effects_perturbations_and_true_sensor(noisy_ds):
    truth = read_truth(noisy_ds.root)
    assert truth["seed"] == 7
    assert truth["effects"]["steering_compliance"]["applied_in"] == "plant"
    assert truth["effects"]["steering_compliance"]["params"]["compliance"] == pytest.approx(2e-5)
    assert truth["effects"]["sensor_offset"]["applied_in"] == "data acquisition"
    drawn = Perturbations.draw("default", 7)
    for name, limit in PERTURBATION_LIMITS.items():
        rel = truth["perturbations"][name]["relative"]
        assert rel == pytest.approx(drawn.get(name)) and abs(rel) <= limit
    # true sensor: stated + 0.3 m (the effect) + the CG shift of the perturbed vehicle (CG height: z only)
    (x, y, z), = truth["sensor"]["true_position_m"]
    assert x == pytest.approx(0.25 + 0.3, abs=2e-3) and y == pytest.approx(0.0, abs=1e-9)
    dz = truth["perturbations"]["cg_height"]["relative"] * 0.731
    assert z == pytest.approx(-0.3 - dz, abs=0.01) and z != pytest.approx(-0.3, abs=1e-4)


def test_perturbations_come_from_the_seed():
    a, b = Perturbations.draw("default", 7), Perturbations.draw("default", 7)
    assert a == b and a != Perturbations.draw("default", 8)
    assert Perturbations.draw("none", 7).factors == {}
    tv = TestVehicle(str(DEFAULT_VEHICLE), parse_effects(EFFECTS), a)
    with tv.build() as v:
        nominal = load_vehicle(DEFAULT_VEHICLE)
        assert v.bodies.chassis.mass_kg == pytest.approx(nominal.bodies.chassis.mass_kg * (1 + a.get("mass")))
        assert v.geometry.cg_height_m == pytest.approx(0.731 * (1 + a.get("cg_height")))
        assert v.surface.friction_coefficient == pytest.approx(0.95 * (1 + a.get("road_friction")))
        assert "steering_compliance" in v.mechanisms and "sensor_offset" not in v.mechanisms
        from plant.tire import TireParams
        lky = TireParams.load(v.tire_path).scaling.LKY
        assert lky == pytest.approx(1.0 + a.get("cornering_stiffness"))
    assert tv.measurement_effects == (("sensor_offset.offset_x", 0.3),)


def test_noise_quantisation_jitter_and_drops_at_the_stated_levels(noisy_ds):
    spec = {c.name: c for d in DEVICES for c in d.channels}
    run = noisy_ds.runs[0]
    with open_run(run.path) as r:
        frame = r.to_pandas()
    for name in ("yaw_rate", "lateral_acceleration", "roll_angle", "brake_pressure_fl"):
        t, x = _samples(frame, name)
        quiet = x[(t > 0.2) & (t < 1.2)]  # straight running before the steer
        ratio = np.std(quiet) / spec[name].noise
        assert 0.6 < ratio < 1.6, f"{name}: noise {np.std(quiet):.3g} vs stated {spec[name].noise:.3g}"
        steps = x / spec[name].resolution
        assert np.max(np.abs(steps - np.round(steps))) < 1e-6, f"{name} is quantised to its LSB"
    t, _ = _samples(frame, "yaw_rate")
    jitter = np.std(np.diff(t) - 1 / 200.0) / math.sqrt(2)
    assert 10e-6 < jitter < 30e-6
    t, _ = _samples(frame, "wheel_speed_fl")
    dropped = int(np.sum(np.round(np.diff(t) * 100.0) - 1))
    assert 0 <= dropped <= 0.01 * t.size
    assert "master_cylinder_pressure" not in frame.columns and "esc_intervention" not in frame.columns


def test_same_seed_same_bytes_serial_or_parallel(noisy_ds, tmp_path):
    plans = [RunPlan("swd", "ccw", 80.0, amplitude_deg=100.0, **SHORT),
             RunPlan("swd", "cw", 60.0, amplitude_deg=100.0, split="holdout", **SHORT)]
    again = generate_campaign("trial", tmp_path, runs=plans, effects=EFFECTS, perturb="default", noise="default",
                              seed=7, workers=1, progress=None, created_at="2025-01-15T00:00:00Z")
    assert [r.sha256 for r in again.runs] == [r.sha256 for r in noisy_ds.runs]


def test_steering_robot_limits_rate_lags_and_steps():
    robot = SteeringRobot(Driver(SineWithDwell(300.0, "ccw", 80.0)), 0.001, RobotParams())
    robot.reset()
    angles, rates, commanded = [], [], []
    m = robot.driver.maneuver
    for k in range(6000):
        t = k * 0.001
        angles.append(robot.step(t, {})["steering_wheel_angle"])
        rates.append(robot.states["steering_wheel_rate"])
        commanded.append(m.steering_wheel_angle(t))
    angles, rates, commanded = map(np.asarray, (angles, rates, commanded))
    assert np.max(np.abs(rates)) <= 1500.0 * DEG + 1e-9
    steps = angles / (0.05 * DEG)
    assert np.max(np.abs(steps - np.round(steps))) < 1e-9
    # the servo lag: the wheel trails the command by about 5 ms on the first quarter cycle
    lags = np.arange(0, 20)
    rms = [np.sqrt(np.mean((angles[2100 + j:2300 + j] - commanded[2100:2300]) ** 2)) for j in lags]
    assert 3 <= lags[int(np.argmin(rms))] <= 7


def test_bad_input_stops_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(["proving-ground", "--campaign", "diagnosis", "-o", str(out), "--effect", "no_such.x=1"]) == 2
    assert main(["proving-ground", "--campaign", "diagnosis", "-o", str(out), "--noise", "xlots"]) == 2
    assert main(["proving-ground", "--campaign", "diagnosis", "-o", str(out),
                 "--effect", "steering_compliance.compliance=1"]) == 2  # out of range
    assert not out.exists()
    with pytest.raises(ConfigError):
        parse_effects(["body_mount_compliance.no_such_param=1"])


def test_campaign_plans():
    assert set(CAMPAIGNS) == {"fmvss126", "validation", "diagnosis"}
    diag = campaign_plan("diagnosis")
    assert len(diag) == 12 and sum(p.split == "holdout" for p in diag) == 4
    assert {p.entry_speed_kmh for p in diag} == {60.0, 80.0, 100.0}
    assert {p.direction for p in diag if p.split == "holdout"} == {"ccw", "cw"}
    assert any(p.esc != "off" for p in diag if p.split == "holdout")
    assert {p.maneuver for p in diag if p.split == "holdout"} == {"swd", "sis"}
    val = campaign_plan("validation")
    assert val[0].maneuver == "sis" and val[0].variant == "seed"
    assert [p.amplitude_deg for p in val if p.entry_speed_kmh == 80.0 and p.maneuver == "swd"] == \
        [80.0, 100.0, 120.0, 140.0, 160.0]
    assert all(p.esc == "off" for p in val) and {p.entry_speed_kmh for p in val} == {60.0, 80.0, 100.0}
    fm = campaign_plan("fmvss126", [50.0, 75.0])
    assert [p.maneuver for p in fm].count("sis") == 6 and len(fm) == 10 and all(p.esc == "thesis" for p in fm)
    for plans in (diag, val, fm):
        labels = [p.label() for p in plans]
        assert len(set(labels)) == len(labels)


def test_shipped_dataset_is_verified_small_and_follows_the_regulation():
    from validation.fmvss126 import amplitude_a, amplitude_series_deg, measure_sis

    result = verify_dataset(SHIPPED)
    assert result.passed and not result.unlisted and len(result.ok) == 46
    total = sum(p.stat().st_size for p in SHIPPED.rglob("*") if p.is_file())
    assert total <= 20e6
    m = load_manifest(SHIPPED)
    assert m.vehicle_file == str((ROOT / "datasets" / "vehicles" / "expedition-2003.toml").resolve())
    sis = [r for r in m.campaign("fmvss126") if r.maneuver == "sis"]
    results = []
    for r in sis:
        with open_run(r.path) as run:
            assert run.metadata.source == "test-track"
            results.append(measure_sis(run.to_pandas(), run.metadata, run.measurement))
    a = amplitude_a(results)
    assert a.complete
    series = [round(x, 6) for x in amplitude_series_deg(a.a_deg)]
    for direction in ("ccw", "cw"):
        driven = [r.amplitude_deg for r in m.campaign("fmvss126") if r.maneuver == "swd" and r.direction == direction]
        assert driven == series
    assert {r.split for r in m.runs} == {"train", "holdout"}


def test_datasets_verify_names_a_changed_run(tmp_path, capsys):
    copy = tmp_path / "ds"
    shutil.copytree(SHIPPED, copy)
    assert main(["datasets", "verify", str(copy)]) == 0
    victim = copy / load_manifest(copy).runs[3].file
    data = bytearray(victim.read_bytes())
    data[len(data) // 2] ^= 0xFF
    victim.write_bytes(bytes(data))
    capsys.readouterr()
    assert main(["datasets", "verify", str(copy)]) == 1
    assert f"CHANGED  {load_manifest(copy).runs[3].file}" in capsys.readouterr().out


def test_datasets_verify_leaves_out_a_campaign_still_being_staged_and_names_a_stray_run(tmp_path):
    copy = tmp_path / "ds"
    shutil.copytree(SHIPPED, copy)
    run = copy / load_manifest(copy).runs[0].file
    for stage in (".partial-k2j4m8q_/diagnosis", ".ds.x7q2p9z0.partial"):   # staging names (trackreplay.errors)
        (copy / stage).mkdir(parents=True)
        shutil.copy(run, copy / stage / "001-swd.mcap")
    for stray in ("stray.mcap", ".partials/old.mcap"):   # a user's hidden folder is not a stage
        (copy / stray).parent.mkdir(exist_ok=True)
        shutil.copy(run, copy / stray)
    result = verify_dataset(copy)
    assert result.passed and result.unlisted == (".partials/old.mcap", "stray.mcap")


def test_truth_states_the_biases_as_applied(nominal_ds, noisy_ds):
    # noise none: no bias was applied, and the truth said the unscaled draws
    quiet = read_truth(nominal_ds.root)["daq"]["campaign_biases"]
    assert quiet and all(v == 0.0 for v in quiet.values())
    assert any(v != 0.0 for v in read_truth(noisy_ds.root)["daq"]["campaign_biases"].values())


def test_a_run_failing_part_way_leaves_no_dataset_and_no_staging(tmp_path):
    # The second run's plan is refused only when it is driven (its straight running is shorter than
    # the FMVSS zeroing range), after the first run was written.
    plans = [RunPlan("swd", "ccw", 80.0, amplitude_deg=100.0, **SHORT),
             RunPlan("swd", "cw", 80.0, amplitude_deg=100.0, pre_steer_s=0.5, post_steer_s=2.0)]
    out = tmp_path / "ds"
    with pytest.raises(ValueError, match="pre_steer_s"):
        generate_campaign("partial", out, runs=plans, perturb="none", noise="none", seed=1, workers=1,
                          progress=None, created_at="2025-01-15T00:00:00Z")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []
    # Into an existing dataset directory: what was there stays as it was.
    out.mkdir()
    (out / "notes.txt").write_text("kept")
    with pytest.raises(ValueError, match="pre_steer_s"):
        generate_campaign("partial", out, runs=plans, perturb="none", noise="none", seed=1, workers=1,
                          progress=None, created_at="2025-01-15T00:00:00Z")
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]
    # A good campaign then lands whole beside it, under the directory's own name.
    ds = generate_campaign("partial", out, runs=plans[:1], perturb="none", noise="none", seed=1, workers=1,
                           progress=None, created_at="2025-01-15T00:00:00Z")
    assert ds.name == "ds" and len(ds.runs) == 1 and ds.runs[0].path.is_file()
    assert sorted(p.name for p in out.iterdir()) == ["manifest.toml", "notes.txt", "partial", "truth.toml"]
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


def test_a_campaign_into_the_working_directory_keeps_its_vehicle_path(tmp_path, monkeypatch):
    # "-o ." stages inside the dataset directory: the manifest's vehicle_file must still be relative to
    # the dataset, not to the stage (it read one level too high).
    for folder in ("vehicles", "tires"):
        shutil.copytree(ROOT / "datasets" / folder, tmp_path / "datasets" / folder)
    vehicle = tmp_path / "datasets" / "vehicles" / "expedition-2003.toml"
    here = tmp_path / "datasets" / "mine"
    here.mkdir()
    os.chmod(here, 0o2750)
    before = here.stat()
    monkeypatch.chdir(here)
    ds = generate_campaign("cwd", ".", runs=[RunPlan("swd", "ccw", 80.0, amplitude_deg=100.0, **SHORT)],
                           vehicle_file=str(vehicle), perturb="none", noise="none", seed=1, workers=1,
                           progress=None, created_at="2025-01-15T00:00:00Z")
    assert ds.name == "mine"
    assert 'vehicle_file = "../vehicles/expedition-2003.toml"' in (here / "manifest.toml").read_text()
    after = here.stat()   # the directory itself is kept, not swapped for a new one
    assert (after.st_ino, after.st_mode) == (before.st_ino, before.st_mode)
    assert sorted(p.name for p in here.iterdir()) == ["cwd", "manifest.toml", "truth.toml"]
