"""The vehicle file and its loader: units in every key, sources, validation errors naming key and file."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from trackreplay.errors import ConfigError

from plant import hooks
from plant.vehicle import DEFAULT_VEHICLE, from_dict, load_vehicle, override, to_dict

# Unit suffixes of numeric keys; dimensionless keys are listed by name.
UNIT_SUFFIX = re.compile(r"_(kg|kg_m2|m|m_s|n|n_m|n_m_rad|n_m_s_m|n_m_m|rad|rad_s|mps|hz)$")
DIMENSIONLESS = {"unsprung_arm_fraction", "front_mu_scale", "rear_mu_scale", "overall_ratio_model",
                 "overall_ratio_measured", "rack_position_gain", "pistons_per_caliper", "friction_faces",
                 "pad_friction", "friction_coefficient", "spin_axis", "rack_gain"}


def _numeric_keys(node, prefix=""):
    for key, value in node.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            yield from _numeric_keys(value, path)
        elif isinstance(value, (int, float, list)) and not isinstance(value, bool):
            yield path, key


def test_every_number_has_a_unit_and_a_source():
    text = DEFAULT_VEHICLE.read_text()
    data = tomllib.loads(text)
    keys = list(_numeric_keys(data))
    assert len(keys) > 100
    for path, key in keys:
        if key in DIMENSIONLESS:
            continue
        # rack_gain is m/rad; hard points are positions in m (kinematics tables)
        if ".hardpoints." in path:
            continue
        assert UNIT_SUFFIX.search(key), f"{path} has no unit suffix"
    # Every assignment line outside the hard-point block carries a comment or sits under a commented table.
    body = text.split("# ---- BEGIN hard points")[0]
    numeric_lines = [ln for ln in body.splitlines()
                     if re.match(r"^[a-z_0-9]+ = [-\[0-9]", ln) and not ln.startswith(("deflection_m", "force_n",
                                                                                         "bump_", "rebound_"))]
    uncommented = [ln for ln in numeric_lines if "#" not in ln]
    assert not uncommented, f"numbers without a source comment: {uncommented[:3]}"


def test_loads_the_seed_bodies_with_iso_products_of_inertia():
    v = load_vehicle(DEFAULT_VEHICLE)
    b = v.bodies
    total = (b.chassis.mass_kg + b.rack.mass_kg
             + 2 * (b.front_upper_arm.mass_kg + b.front_lower_arm.mass_kg + b.front_knuckle.mass_kg
                    + b.rear_upper_arm.mass_kg + b.rear_lower_arm.mass_kg + b.rear_knuckle.mass_kg))
    assert total == pytest.approx(2714.27, abs=0.01)  # the seed's "about 2714 kg"
    # SAE -> ISO is a 180 deg turn about x: Ixy and Ixz change sign, Iyz keeps it.
    assert b.chassis.ixz_kg_m2 == pytest.approx(-202.55)
    assert b.chassis.ixy_kg_m2 == pytest.approx(-0.15047)
    assert b.chassis.iyz_kg_m2 == pytest.approx(2.2664)
    assert v.geometry.wheelbase_m == 3.023
    assert 0.5 * (v.geometry.front_track_m + v.geometry.rear_track_m) == pytest.approx(1.709, abs=1e-3)
    assert v.steering.overall_ratio_model == 20.11 and v.steering.overall_ratio_measured == 19.71
    assert v.tire_path.exists()


def test_products_of_inertia_flip_under_the_sae_to_iso_rotation():
    # The tensor of a body rotated 180 deg about x: R I R^T with R = diag(1, -1, -1).
    sae = np.array([[963.4, -0.15047, -202.55], [-0.15047, 4719.8, -2.2664], [-202.55, -2.2664, 4956.0]])
    r = np.diag([1.0, -1.0, -1.0])
    iso = r @ sae @ r.T
    assert iso[0, 2] == pytest.approx(202.55)  # tensor element = -Ixz: Ixz_ISO = -202.55
    assert iso[0, 1] == pytest.approx(0.15047)
    assert iso[1, 2] == pytest.approx(-2.2664)


def test_brake_gain_from_piston_area_pad_friction_and_radius():
    v = load_vehicle(DEFAULT_VEHICLE)
    f = v.brakes.front
    expected = 2 * f.pad_friction * 2 * np.pi / 4 * f.piston_diameter_m ** 2 * f.effective_radius_m
    assert f.torque_per_pa == pytest.approx(expected)
    assert 350e-6 < f.torque_per_pa < 500e-6  # N*m/Pa: about 420 N*m/MPa
    assert v.brakes.rear.torque_per_pa < f.torque_per_pa


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "vehicle.toml"
    p.write_text(tomli_w.dumps(data))
    return p


def _raw():
    return tomllib.loads(DEFAULT_VEHICLE.read_text())


def test_missing_key_names_key_and_file(tmp_path):
    data = _raw()
    del data["geometry"]["cg_height_m"]
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as exc:
        load_vehicle(path)
    assert "geometry.cg_height_m" in str(exc.value) and str(path) in str(exc.value)
    assert "missing" in str(exc.value)


def test_out_of_range_key_names_key_and_file(tmp_path):
    data = _raw()
    data["surface"]["friction_coefficient"] = 7.0
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as exc:
        load_vehicle(path)
    assert "surface.friction_coefficient" in str(exc.value) and str(path) in str(exc.value)
    assert "out of range" in str(exc.value)


def test_an_inertia_no_rigid_body_can_have_is_an_error(tmp_path):
    # Izz 1.2x the seed's exceeds Ixx + Iyy (963 + 4720 kg m^2): pybullet would zero the tensor silently.
    data = _raw()
    data["bodies"]["chassis"]["izz_kg_m2"] = 1.2 * data["bodies"]["chassis"]["izz_kg_m2"]
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as exc:
        load_vehicle(path)
    assert "bodies.chassis" in str(exc.value) and str(path) in str(exc.value)
    assert "rigid body" in str(exc.value)
    # the diagnosis's yaw-inertia recalibration stops inside that limit (1.13x here)
    from validation.diagnosis.candidates import recalibrations
    yaw = next(r for r in recalibrations(load_vehicle(DEFAULT_VEHICLE)) if r.name == "yaw_inertia")
    assert 1.12 < yaw.max_factor < 1.14
    assert load_vehicle(DEFAULT_VEHICLE).bodies.chassis.izz_kg_m2 * yaw.max_factor < 963.4 + 4719.8


def test_unknown_and_mistyped_keys_are_errors(tmp_path):
    data = _raw()
    data["brakes"]["front"]["pad_fricton"] = 0.4
    with pytest.raises(ConfigError, match=r"brakes\.front\.pad_fricton.*did you mean pad_friction"):
        load_vehicle(_write(tmp_path, data))
    data = _raw()
    data["front"]["spring"]["force_n"] = "stiff"
    with pytest.raises(ConfigError, match=r"front\.spring\.force_n"):
        load_vehicle(_write(tmp_path, data))


def test_curve_tables_are_checked(tmp_path):
    data = _raw()
    data["rear"]["damper"]["bump_velocity_m_s"] = data["rear"]["damper"]["bump_velocity_m_s"][:-1]
    with pytest.raises(ConfigError, match=r"rear\.damper\.bump_velocity_m_s', 'rear\.damper\.bump_force_n"):
        load_vehicle(_write(tmp_path, data))
    data = _raw()
    data["front"]["spring"]["deflection_m"][3] = 0.5
    with pytest.raises(ConfigError, match=r"front\.spring\.deflection_m"):
        load_vehicle(_write(tmp_path, data))
    # the spring table is the change from the static force: an offset would shift the ride height
    data = _raw()
    data["front"]["spring"]["force_n"] = [f + 100.0 for f in data["front"]["spring"]["force_n"]]
    with pytest.raises(ConfigError, match=r"front\.spring\.force_n'\): .*through \(0 m, 0 N\), it gives 100 N"):
        load_vehicle(_write(tmp_path, data))


def test_override_and_round_trip():
    v = load_vehicle(DEFAULT_VEHICLE)
    v2 = override(v, "surface.friction_coefficient", "0.5")
    assert v2.surface.friction_coefficient == 0.5 and v.surface.friction_coefficient == 0.95
    with pytest.raises(ConfigError, match="friction_coefficent"):
        override(v, "surface.friction_coefficent", "0.5")
    with pytest.raises(ConfigError, match="unknown table"):
        override(v, "bogus_mechanism.stiffness", "1")
    again = from_dict(to_dict(v), base_dir=v.base_dir)
    assert again == v


def test_mechanism_tables_switch_on_registered_mechanisms(tmp_path):
    from dataclasses import dataclass
    from trackreplay.params import param

    @dataclass(frozen=True)
    class ProbeParams:
        gain: float = param("1", min=0.0, max=2.0, default=1.0)

    class Probe(hooks.Mechanism):
        name = "test_probe_vehicle"
        Params = ProbeParams

    hooks.register(Probe)
    try:
        data = _raw()
        data["test_probe_vehicle"] = {"gain": 1.5}
        v = load_vehicle(_write(tmp_path, data))
        assert v.mechanisms["test_probe_vehicle"].gain == 1.5
        assert override(load_vehicle(DEFAULT_VEHICLE), "test_probe_vehicle.gain", "0.5").mechanisms[
            "test_probe_vehicle"].gain == 0.5
        data["test_probe_vehicle"] = {"gain": 5.0}
        with pytest.raises(ConfigError, match=r"test_probe_vehicle\.gain"):
            load_vehicle(_write(tmp_path, data))
    finally:
        hooks.MECHANISMS.pop("test_probe_vehicle")


def test_hard_points_must_match_the_stated_dimensions(tmp_path):
    data = _raw()
    data["geometry"]["front_track_m"] = 1.75
    with pytest.raises(ConfigError, match=r"front\.kinematics\.hardpoints\.wheel_centre.*track"):
        load_vehicle(_write(tmp_path, data))
    data = _raw()
    data["geometry"]["wheelbase_m"] = 3.1
    with pytest.raises(ConfigError, match="wheelbase"):
        load_vehicle(_write(tmp_path, data))


def test_a_rack_stop_beyond_the_kinematic_tables_is_an_error(tmp_path):
    # The plant would read its steering tables off their ends (on this geometry the inner wheel's
    # loop cannot close at 0.09 m of rack travel).
    data = _raw()
    data["steering"]["rack_travel_limit_m"] = 0.09
    with pytest.raises(ConfigError, match=r"steering\.rack_travel_limit_m.*beyond the plant's kinematic tables"):
        load_vehicle(_write(tmp_path, data))


def test_an_off_centre_cg_loads_its_side_and_the_springs_carry_it_at_design_length():
    from plant.plant import Plant

    centred = Plant(load_vehicle(DEFAULT_VEHICLE))
    plant = Plant(override(load_vehicle(DEFAULT_VEHICLE), "geometry.cg_lateral_m", "0.1"))   # 10 cm to the left
    loads, centres = plant.mass.static_wheel_load, plant.wheel_centres
    total = sum(loads.values())
    assert total == pytest.approx(sum(centred.mass.static_wheel_load.values()), rel=1e-12)
    # the roll moment balance: the loads' lateral moment is the weight's, at the CG's offset
    assert sum(loads[c] * centres[c][1] for c in loads) == pytest.approx(total * 0.1, rel=1e-9)
    assert loads["fl"] > loads["fr"] and loads["rl"] > loads["rr"]
    for c in ("fl", "rl"):   # the two axles keep their shares
        assert loads[c] + loads[c[0] + "r"] == pytest.approx(
            centred.mass.static_wheel_load[c] + centred.mass.static_wheel_load[c[0] + "r"], rel=1e-12)
    # Standing 2 s: the springs stay at their design length (measured 0.75 mm at most; 15 mm with a 50/50
    # split, rolling the body 1.2 deg); what lean is left (0.24 deg) is the tires' (more load, more deflection).
    plant.reset(entry_speed_mps=0.0)
    for _ in range(2000):
        plant.step()
    assert max(abs(plant.travel[i]) for i in range(4)) < 2e-3


def test_the_commands_default_vehicle_loads_from_any_directory(tmp_path, monkeypatch):
    from replay.simulate import DEFAULT_VEHICLE as COMMAND_DEFAULT   # relative: it is what the runs' metadata say
    from trackreplay.cli import main

    monkeypatch.chdir(tmp_path)
    assert load_vehicle(COMMAND_DEFAULT) == load_vehicle(DEFAULT_VEHICLE)
    # `trackreplay simulate` from elsewhere failed: "datasets/vehicles/expedition-2003.toml: cannot read"
    out = tmp_path / "swd.mcap"
    assert main(["simulate", "--maneuver", "swd", "--amplitude", "100", "-o", str(out)]) == 0 and out.is_file()
    with pytest.raises(ConfigError, match="no-such.toml"):
        load_vehicle("no-such.toml")
