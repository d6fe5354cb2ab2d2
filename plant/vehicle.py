"""The vehicle definition: TOML in, frozen and validated dataclasses out.

:func:`load_vehicle` reads a vehicle file such as
``datasets/vehicles/expedition-2003.toml``. Every number has its unit in its
key (``mass_kg``, ``rate_n_m``) and a plausible range here; a missing,
unknown, mistyped or out-of-range key is a :class:`~trackreplay.errors.ConfigError`
naming the key and the file.

Frames: the vehicle reference frame is ISO 8855 (x forward, y left, z up)
with its origin on the ground below the front axle at mid-track, at the
design (static, loaded) position. Products of inertia are the integrals
``Ixy = ∫ x y dm`` in that frame (the inertia tensor carries ``-Ixy`` off the
diagonal).

Optional mechanisms (issue 7): a top-level table whose name is a registered
mechanism (:mod:`plant.hooks`) switches it on; its parameters are validated
with the mechanism's own dataclass. :func:`override` applies ``NAME.PARAM``
or ``section.key`` settings with the same checks.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, Mapping

import numpy as np

from trackreplay import params as P
from trackreplay.errors import ConfigError
from trackreplay.params import param

from plant import hooks
from plant.kinematics import RACK_TABLE_LIMIT_M, AxleKinematics

Vec3 = tuple[float, float, float]

#: The folder that holds the toolkit's packages and its bundled ``datasets/``.
BUNDLED_ROOT = Path(__file__).resolve().parents[1]
#: The nominal vehicle of the toolkit (the seed thesis's 2003 Ford Expedition).
DEFAULT_VEHICLE = BUNDLED_ROOT / "datasets" / "vehicles" / "expedition-2003.toml"


@dataclass(frozen=True)
class BodyInertia:
    """Mass and inertia of one rigid body, about its CG, ISO axes."""

    mass_kg: float = param("kg", min=0.0, max=5000.0)
    ixx_kg_m2: float = param("kg*m^2", min=0.0, max=20000.0)
    iyy_kg_m2: float = param("kg*m^2", min=0.0, max=20000.0)
    izz_kg_m2: float = param("kg*m^2", min=0.0, max=20000.0)
    ixy_kg_m2: float = param("kg*m^2", min=-5000.0, max=5000.0, default=0.0)
    ixz_kg_m2: float = param("kg*m^2", min=-5000.0, max=5000.0, default=0.0)
    iyz_kg_m2: float = param("kg*m^2", min=-5000.0, max=5000.0, default=0.0)


@dataclass(frozen=True)
class Bodies:
    """The seed's 14 bodies (Table 2.4); arms and knuckles are per corner."""

    chassis: BodyInertia
    rack: BodyInertia
    front_upper_arm: BodyInertia
    front_lower_arm: BodyInertia
    front_knuckle: BodyInertia
    rear_upper_arm: BodyInertia
    rear_lower_arm: BodyInertia
    rear_knuckle: BodyInertia
    unsprung_arm_fraction: float = param("1", min=0.0, max=1.0,
                                         doc="share of each control arm's mass lumped on the knuckle")


@dataclass(frozen=True)
class WheelEnd:
    """The spinning part of one wheel end (inside the knuckle mass)."""

    spin_mass_kg: float = param("kg", min=1.0, max=150.0)
    spin_inertia_kg_m2: float = param("kg*m^2", min=0.1, max=20.0)


@dataclass(frozen=True)
class Geometry:
    """Wheelbase, tracks and whole-vehicle CG."""

    wheelbase_m: float = param("m", min=1.5, max=5.0)
    front_track_m: float = param("m", min=1.0, max=2.5)
    rear_track_m: float = param("m", min=1.0, max=2.5)
    cg_height_m: float = param("m", min=0.2, max=1.5)
    cg_behind_front_axle_m: float = param("m", min=0.3, max=4.0)
    design_wheel_centre_height_m: float = param("m", min=0.2, max=0.6,
                                                doc="ride height: wheel-centre height at design (static) load")
    cg_lateral_m: float = param("m", min=-0.2, max=0.2, default=0.0)


@dataclass(frozen=True)
class TireSetup:
    """The tire property file and its per-axle scaling."""

    file: str
    front_mu_scale: float = param("1", min=0.1, max=2.0, default=1.0)
    rear_mu_scale: float = param("1", min=0.1, max=2.0, default=1.0)
    slip_low_speed_mps: float = param("m/s", min=0.1, max=10.0, default=1.0,
                                      doc="floor of |vx| in the slip-ratio and slip-angle denominators")
    cornering_stiffness_scale: float = param("1", min=0.3, max=3.0, default=1.0,
                                             doc="scale on the tire file's cornering stiffness (its LKY): "
                                                 "a tire-to-tire or wear difference, the diagnosis's recalibration")


@dataclass(frozen=True)
class SpringCurve:
    """Strut spring: force change from the design (static) force against
    strut compression from the design length (+ compression, + pushing apart)."""

    deflection_m: tuple[float, ...] = param("m")
    force_n: tuple[float, ...] = param("N")


@dataclass(frozen=True)
class DamperCurve:
    """Strut damper, separate bump and rebound branches as magnitudes."""

    bump_velocity_m_s: tuple[float, ...] = param("m/s")
    bump_force_n: tuple[float, ...] = param("N")
    rebound_velocity_m_s: tuple[float, ...] = param("m/s")
    rebound_force_n: tuple[float, ...] = param("N")


@dataclass(frozen=True)
class AntiRollBar:
    """Torsion bar between the left and right lower arms."""

    torsional_rate_n_m_rad: float = param("N*m/rad", min=0.0, max=1e6)
    lever_arm_m: float = param("m", min=0.05, max=1.0,
                               doc="bar arm: drop-link travel per radian of bar twist (each side)")


@dataclass(frozen=True)
class Axle:
    """One axle's suspension force elements and travel."""

    spring: SpringCurve
    damper: DamperCurve
    anti_roll_bar: AntiRollBar
    kinematics: AxleKinematics
    jounce_limit_m: float = param("m", min=0.02, max=0.4)
    rebound_limit_m: float = param("m", min=0.02, max=0.4)


@dataclass(frozen=True)
class Steering:
    """Rack-and-pinion steering. The plant's overall ratio is the front geometry's (its rack gain);
    ``overall_ratio_model`` states the model's for the checks, and ``use_ratio = "measured"`` makes it the
    geometry's x ``overall_ratio_measured / overall_ratio_model``."""

    overall_ratio_model: float = param("1", min=5.0, max=40.0)
    overall_ratio_measured: float = param("1", min=5.0, max=40.0)
    rack_travel_limit_m: float = param("m", min=0.02, max=0.2)
    use_ratio: Literal["model", "measured"] = "model"
    rack_position_gain: float = param("1", min=0.01, max=1.0, default=0.5,
                                      doc="PyBullet position-motor gain of the rack servo")
    rack_max_force_n: float = param("N", min=100.0, max=1e6, default=50000.0)


@dataclass(frozen=True)
class AxleBrake:
    """One axle's disc brakes: pressure -> torque = n * A * p * mu * r_eff."""

    rotor_diameter_m: float = param("m", min=0.2, max=0.5)
    piston_diameter_m: float = param("m", min=0.02, max=0.1)
    pistons_per_caliper: int = param("1", min=1, max=8)
    pad_friction: float = param("1", min=0.2, max=0.6)
    effective_radius_m: float = param("m", min=0.05, max=0.25)
    friction_faces: int = param("1", min=1, max=2, default=2)

    @property
    def torque_per_pa(self) -> float:
        """Brake torque per caliper pressure, N*m/Pa."""
        import math
        area = self.pistons_per_caliper * math.pi * 0.25 * self.piston_diameter_m ** 2
        return self.friction_faces * self.pad_friction * area * self.effective_radius_m


@dataclass(frozen=True)
class Brakes:
    front: AxleBrake
    rear: AxleBrake
    zero_speed_rad_s: float = param("rad/s", min=0.01, max=10.0, default=0.5,
                                    doc="wheel speed below which the brake torque sign is smoothed")


@dataclass(frozen=True)
class Surface:
    """The nominal flat road (the optional ``road`` mechanism tilts and scales it)."""

    friction_coefficient: float = param("1", min=0.0, max=1.5)


@dataclass(frozen=True)
class SpeedHold:
    """Coast mode: wheel torques hold the entry speed, then release."""

    proportional_n_m_s_m: float = param("N*m*s/m", min=0.0, max=1e5)
    integral_n_m_m: float = param("N*m/m", min=0.0, max=1e6)
    max_torque_n_m: float = param("N*m", min=0.0, max=1e4)


@dataclass(frozen=True)
class Accelerometers:
    """The CES's three vertical body accelerometers, reference-frame points."""

    sensor_1_m: Vec3 = param("m")
    sensor_2_m: Vec3 = param("m")
    sensor_3_m: Vec3 = param("m")


@dataclass(frozen=True)
class Limits:
    """Divergence thresholds: beyond them the run stops with PlantDivergedError."""

    max_speed_mps: float = param("m/s", min=10.0, max=1000.0, default=150.0)
    max_angular_rate_rad_s: float = param("rad/s", min=1.0, max=1000.0, default=30.0)
    max_wheel_speed_rad_s: float = param("rad/s", min=10.0, max=10000.0, default=600.0)


@dataclass(frozen=True)
class _CoreVehicle:
    """The validated tables of a vehicle file (everything but mechanisms)."""

    name: str
    description: str
    bodies: Bodies
    front_wheel: WheelEnd
    rear_wheel: WheelEnd
    geometry: Geometry
    tire: TireSetup
    front: Axle
    rear: Axle
    steering: Steering
    brakes: Brakes
    surface: Surface
    speed_hold: SpeedHold
    accelerometers: Accelerometers
    limits: Limits = field(default_factory=Limits)
    gvwr_kg: float | None = param("kg", min=500.0, max=10000.0, default=None,
                                  doc="gross vehicle weight rating (FMVSS 126 picks the responsiveness threshold by it)")


@dataclass(frozen=True)
class Vehicle(_CoreVehicle):
    """A complete vehicle definition: the validated tables plus its mechanisms."""

    #: Directory of the vehicle file (relative tire paths resolve here).
    base_dir: str = "."
    #: Switched-on mechanisms: ``{name: params}`` (read-only mapping).
    mechanisms: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def tire_path(self) -> Path:
        return (Path(self.base_dir) / self.tire.file).resolve()


_CORE = tuple(f.name for f in dataclasses.fields(_CoreVehicle))


def load_vehicle(path: str | Path) -> Vehicle:
    """Load and validate a vehicle file.

    A relative ``path`` is read from the working directory, else from the toolkit's own folder: the
    bundled ``datasets/vehicles/...`` (the commands' default) works from any directory.

    Raises
    ------
    trackreplay.errors.ConfigError
        Missing, unknown, mistyped or out-of-range key (names key and file).
    """
    path = Path(path)
    if not path.is_absolute() and not path.exists() and (BUNDLED_ROOT / path).is_file():
        path = BUNDLED_ROOT / path
    data = P.read_toml(path)
    return from_dict(data, file=path, base_dir=str(path.parent.resolve()))


def from_dict(data: Mapping[str, Any], *, file: str | Path = "<memory>", base_dir: str = ".") -> Vehicle:
    """Build a :class:`Vehicle` from a parsed vehicle file."""
    registry = hooks.registry()
    clash = set(_CORE) & set(registry)
    if clash:  # pragma: no cover - a programming error, caught by the tests
        raise RuntimeError(f"mechanism name(s) {sorted(clash)} clash with vehicle-file tables")
    core, mechs = {}, {}
    for key, value in data.items():
        if key in registry:
            mechs[key] = P.build(registry[key].Params, value, file=file, prefix=key)
        else:
            core[key] = value
    core.pop("base_dir", None)
    core.pop("mechanisms", None)
    vehicle = P.build(_CoreVehicle, core, file=file)
    kwargs = {name: getattr(vehicle, name) for name in _CORE}
    _check_consistency(vehicle, file)
    return Vehicle(**kwargs, base_dir=base_dir, mechanisms=MappingProxyType(mechs))


def to_dict(vehicle: Vehicle) -> dict:
    """Plain TOML-able dict of a vehicle (core tables plus switched-on mechanisms)."""
    out = {name: P.to_dict(getattr(vehicle, name)) for name in _CORE}
    for name, prm in vehicle.mechanisms.items():
        out[name] = P.to_dict(prm)
    return out


def dumps(vehicle: Vehicle) -> str:
    """TOML text of a vehicle (for run attachments and augmented vehicle files)."""
    import tomli_w
    return tomli_w.dumps(to_dict(vehicle))


def override(vehicle: Vehicle, dotted: str, value: Any, *, file: str = "--set") -> Vehicle:
    """Return a copy of ``vehicle`` with ``dotted`` set to ``value``.

    ``dotted`` is ``section.key`` (``surface.friction_coefficient``) or
    ``MECHANISM.PARAM``; setting a parameter of an absent mechanism switches it
    on with its defaults. String values are parsed as TOML values.
    """
    if isinstance(value, str):
        value = P.parse_value(value)
    data = to_dict(vehicle)
    parts = dotted.split(".")
    if parts[0] not in data and parts[0] not in hooks.registry():
        raise ConfigError(file, "unknown table", where=f"key '{dotted}'")
    node = data
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(file, "not a table", where=f"key '{dotted}'")
    node[parts[-1]] = value
    return from_dict(data, file=file, base_dir=vehicle.base_dir)


def inertia_tensor(body: BodyInertia):
    """Inertia tensor of ``body`` about its CG (products given as ``Ixy = int(x y dm)``), kg*m^2."""
    import numpy as np

    return np.array([[body.ixx_kg_m2, -body.ixy_kg_m2, -body.ixz_kg_m2],
                     [-body.ixy_kg_m2, body.iyy_kg_m2, -body.iyz_kg_m2],
                     [-body.ixz_kg_m2, -body.iyz_kg_m2, body.izz_kg_m2]])


def principal_moments(body: BodyInertia) -> tuple[float, float, float]:
    """Principal moments of inertia of ``body`` (ascending), kg*m^2."""
    import numpy as np

    a, b, c = (float(x) for x in np.linalg.eigvalsh(inertia_tensor(body)))
    return a, b, c


def is_rigid_body(body: BodyInertia) -> bool:
    """Whether ``body``'s inertia tensor is one a mass distribution can have: no principal
    moment exceeds the sum of the other two (pybullet zeroes a tensor that fails this, silently)."""
    a, b, c = principal_moments(body)
    return a >= -1e-12 and a + b >= c * (1.0 - 1e-9)


def _check_bodies(bodies: Bodies, file) -> None:
    for f in dataclasses.fields(bodies):
        body = getattr(bodies, f.name)
        if isinstance(body, BodyInertia) and not is_rigid_body(body):
            moments = ", ".join(f"{m:.6g}" for m in principal_moments(body))
            raise ConfigError(file, f"not the inertia of a rigid body: principal moments {moments} kg*m^2 "
                              "(one exceeds the sum of the other two)", where=f"key 'bodies.{f.name}'")


def _check_consistency(v: "_CoreVehicle", file) -> None:
    _check_bodies(v.bodies, file)
    if v.steering.rack_travel_limit_m > RACK_TABLE_LIMIT_M + 1e-12:
        raise ConfigError(file, f"rack stop {v.steering.rack_travel_limit_m} m is beyond the plant's kinematic "
                          f"tables (solved to +-{RACK_TABLE_LIMIT_M} m of rack travel)",
                          where="key 'steering.rack_travel_limit_m'")
    for axle_name in ("front", "rear"):
        axle = getattr(v, axle_name)
        s, d = axle.spring, axle.damper
        key = f"{axle_name}.spring"
        if len(s.deflection_m) != len(s.force_n) or len(s.force_n) < 2:
            raise ConfigError(file, "deflection_m and force_n need the same length (>= 2)", where=f"key '{key}'")
        if any(b <= a for a, b in zip(s.deflection_m, s.deflection_m[1:])):
            raise ConfigError(file, "deflection_m must be strictly increasing", where=f"key '{key}.deflection_m'")
        if any(b < a for a, b in zip(s.force_n, s.force_n[1:])):
            raise ConfigError(file, "spring force must not fall with deflection", where=f"key '{key}.force_n'")
        at_design = float(np.interp(0.0, s.deflection_m, s.force_n))
        if not s.deflection_m[0] <= 0.0 <= s.deflection_m[-1] or abs(at_design) > 1e-6 * max(map(abs, s.force_n)):
            # the table is the change from the static force: off (0, 0) it would shift the ride height
            raise ConfigError(file, f"the spring table is the force change from the design length: it must pass "
                                    f"through (0 m, 0 N), it gives {at_design:.6g} N at 0 m", where=f"key '{key}.force_n'")
        for branch in ("bump", "rebound"):
            vel = getattr(d, f"{branch}_velocity_m_s")
            frc = getattr(d, f"{branch}_force_n")
            key = f"{axle_name}.damper.{branch}"
            keys = f"keys '{key}_velocity_m_s', '{key}_force_n'"
            if len(vel) != len(frc) or len(vel) < 2:
                raise ConfigError(file, "velocity and force tables need the same length (>= 2)", where=keys)
            if vel[0] != 0.0 or frc[0] != 0.0:
                raise ConfigError(file, "a damper branch starts at (0 m/s, 0 N)", where=keys)
            if any(b <= a for a, b in zip(vel, vel[1:])) or any(b < a for a, b in zip(frc, frc[1:])):
                raise ConfigError(file, "velocity must increase and force must not fall", where=keys)
    g = v.geometry
    if g.cg_behind_front_axle_m >= g.wheelbase_m:
        raise ConfigError(file, "CG must lie between the axles", where="key 'geometry.cg_behind_front_axle_m'")
    # The hard points must agree with the published dimensions the file states.
    for axle_name, track in (("front", g.front_track_m), ("rear", g.rear_track_m)):
        wc = getattr(v, axle_name).kinematics.hardpoints.wheel_centre
        key = f"{axle_name}.kinematics.hardpoints.wheel_centre"
        if abs(2.0 * wc[1] - track) > 2e-3:
            raise ConfigError(file, f"wheel centres {2.0 * wc[1]:.4f} m apart, geometry says {track} m track",
                              where=f"key '{key}'")
        if abs(wc[2] - g.design_wheel_centre_height_m) > 2e-3:
            raise ConfigError(file, f"wheel centre at {wc[2]} m, geometry says ride height "
                              f"{g.design_wheel_centre_height_m} m", where=f"key '{key}'")
    x_rear = v.rear.kinematics.hardpoints.wheel_centre[0] - v.front.kinematics.hardpoints.wheel_centre[0]
    if abs(-x_rear - g.wheelbase_m) > 2e-3:
        raise ConfigError(file, f"wheel centres {-x_rear:.4f} m apart lengthwise, wheelbase {g.wheelbase_m} m",
                          where="key 'rear.kinematics.hardpoints.wheel_centre'")
