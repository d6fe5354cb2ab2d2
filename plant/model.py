"""The plant's multibody: mass properties, link tree, and its URDF.

Structure (and why)
-------------------
The chassis is the floating base. Each corner is a *knuckle* link on a
prismatic joint along the body's z axis (the wheel travel DOF) carrying a
*wheel* link on a revolute joint about the body's y axis (the spin DOF). The
steering rack is a prismatic link along y, driven by a position servo.

The double A-arm linkage itself is not built in PyBullet: its closed loops
would need point-to-point constraints, which the engine solves iteratively
(drift, solver-iteration cost, softness under the 10 kN loads of a limit
manoeuvre) and which would at least triple the step cost. Instead the loops
are solved exactly once from the hard points (:mod:`plant.kinematics`) and
applied through tables (:mod:`plant.suspension`): camber and steer enter the
tire model, the contact point's path gives the jacking and anti-pitch
forces on the travel DOF (with the knuckle's pitch, the brakes' anti-dive),
and the strut motion ratios turn strut forces into
wheel forces. One DOF per corner is what the linkage has anyway, so nothing
is lost but the arms' own rotational inertia.

Control-arm masses are lumped (see ``bodies.unsprung_arm_fraction`` in the
vehicle file): an arm pivoting on the chassis carries, by kinetic energy,
one third of its mass at the ball joint; that part rides on the knuckle, the
rest on the chassis at the arm's inner pivots, so the total mass and the
static corner loads are kept.

The whole vehicle's CG (the vehicle file's ``geometry``) fixes where the
chassis CG is: the chassis CG is placed so that chassis, lumped arms, rack
and corners together have that CG. The chassis inertia is the seed's tensor
(about its own CG) plus the parallel-axis terms of the lumped arm parts.

No body has a collision shape: wheels never touch a PyBullet ground. The
road is flat and analytic, and the tire model gives every contact force.

Links and joints are named (``chassis``, ``knuckle_fl``, ``suspension_fl``,
``wheel_fl``, ``spin_fl``, ``rack``); the plant looks them up by name.
Mechanisms may add links to the :class:`ModelSpec` before it is written out
(the ``build`` attach point of :mod:`plant.hooks`).
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field

import numpy as np

from plant.vehicle import inertia_tensor
from trackreplay.catalog import CORNERS

Vec3 = tuple[float, float, float]


@dataclass
class LinkSpec:
    """One link and the joint to its parent.

    ``origin`` is the joint frame in the parent's link frame (axes parallel),
    ``com`` the link's CG in its own frame; ``inertia`` is the tensor about the
    CG as ``(ixx, iyy, izz, ixy, ixz, iyz)`` tensor elements (off-diagonal
    elements are minus the product integrals).
    """

    name: str
    parent: str
    joint: str
    joint_type: str  # "prismatic", "revolute", "continuous", "fixed"
    origin: Vec3
    axis: Vec3 = (0.0, 0.0, 1.0)
    mass: float = 0.0
    inertia: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    com: Vec3 = (0.0, 0.0, 0.0)
    limits: tuple[float, float] | None = None


@dataclass
class ModelSpec:
    """The link tree before it becomes a PyBullet multibody.

    Attributes
    ----------
    base : LinkSpec
        The chassis (``parent``/``joint`` unused). Its link frame is the
        vehicle reference frame (ISO, origin on the ground below the front
        axle at mid-track, design position).
    links : list of LinkSpec
    """

    base: LinkSpec
    links: list[LinkSpec] = field(default_factory=list)

    def link(self, name: str) -> LinkSpec:
        if name == self.base.name:
            return self.base
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(f"no link {name!r} in the model")

    def add_link(self, link: LinkSpec) -> None:
        if any(l.name == link.name or l.joint == link.joint for l in self.links):
            raise ValueError(f"duplicate link or joint name {link.name!r}/{link.joint!r}")
        self.links.append(link)

    def to_urdf(self) -> str:
        """URDF text of the tree (parents before children)."""
        order, placed = [], {self.base.name}
        pending = list(self.links)
        while pending:
            progressed = False
            for link in list(pending):
                if link.parent in placed:
                    order.append(link)
                    placed.add(link.name)
                    pending.remove(link)
                    progressed = True
            if not progressed:
                raise ValueError(f"links without a parent in the model: {[l.name for l in pending]}")
        out = ['<?xml version="1.0"?>', '<robot name="vehicle">', _urdf_link(self.base)]
        for link in order:
            out.append(_urdf_link(link))
            out.append(_urdf_joint(link))
        out.append("</robot>")
        return "\n".join(out)


def _f(v: float) -> str:
    return repr(float(v))


def _urdf_link(link: LinkSpec) -> str:
    ixx, iyy, izz, ixy, ixz, iyz = link.inertia
    x, y, z = link.com
    return (f'<link name="{link.name}"><inertial><origin xyz="{_f(x)} {_f(y)} {_f(z)}" rpy="0 0 0"/>'
            f'<mass value="{_f(link.mass)}"/><inertia ixx="{_f(ixx)}" ixy="{_f(ixy)}" ixz="{_f(ixz)}" '
            f'iyy="{_f(iyy)}" iyz="{_f(iyz)}" izz="{_f(izz)}"/></inertial></link>')


def _urdf_joint(link: LinkSpec) -> str:
    x, y, z = link.origin
    ax, ay, az = link.axis
    lim = ""
    if link.limits is not None:
        lim = f'<limit lower="{_f(link.limits[0])}" upper="{_f(link.limits[1])}" effort="0" velocity="1000"/>'
    elif link.joint_type in ("prismatic", "revolute"):
        lim = '<limit lower="0" upper="-1" effort="0" velocity="1000"/>'  # lower > upper: no limit
    return (f'<joint name="{link.joint}" type="{link.joint_type}"><parent link="{link.parent}"/>'
            f'<child link="{link.name}"/><origin xyz="{_f(x)} {_f(y)} {_f(z)}" rpy="0 0 0"/>'
            f'<axis xyz="{_f(ax)} {_f(ay)} {_f(az)}"/>{lim}</joint>')


def load_urdf(client, spec: ModelSpec, fixed_base: bool = False) -> int:
    """Write the spec to a private temporary URDF and load it; returns the body id.

    ``fixed_base`` fixes the chassis in space (K&C rigs).
    """
    text = spec.to_urdf()
    fd, path = tempfile.mkstemp(prefix="trackreplay-vehicle-", suffix=".urdf")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        flags = client.URDF_USE_INERTIA_FROM_FILE
        return client.loadURDF(path, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], useFixedBase=fixed_base, flags=flags)
    finally:
        os.unlink(path)


# ---------------------------------------------------------------------------- mass properties


@dataclass(frozen=True)
class MassProperties:
    """Where the masses of the model sit (vehicle reference frame)."""

    chassis_mass: float
    chassis_cg: Vec3
    chassis_inertia: tuple[float, float, float, float, float, float]  # tensor elements about chassis_cg
    knuckle_mass: dict  # corner -> kg (non-spinning unsprung, incl. lumped arms)
    wheel_mass: dict  # corner -> kg (spinning)
    wheel_spin_inertia: dict  # corner -> kg m^2
    rack_mass: float
    rack_position: Vec3
    total_mass: float
    total_cg: Vec3
    static_wheel_load: dict  # corner -> N, tire normal load at rest
    static_spring_force: dict  # corner -> N, generalised suspension force at design (sprung load)


def _point(m: float, d) -> np.ndarray:
    d = np.asarray(d, float)
    return m * (float(d @ d) * np.eye(3) - np.outer(d, d))


def mass_properties(vehicle, wheel_centres: dict, gravity: float) -> MassProperties:
    """Masses, CGs, inertias and static loads of the model.

    Parameters
    ----------
    vehicle : plant.vehicle.Vehicle
    wheel_centres : dict
        corner -> design wheel-centre position (reference frame), m.
    gravity : float
        m/s^2.
    """
    b = vehicle.bodies
    f = b.unsprung_arm_fraction
    g = vehicle.geometry
    knuckle_mass, wheel_mass, spin_inertia = {}, {}, {}
    corner_parts, chassis_parts = [], []  # (mass, position) of everything but the seed's chassis body
    for c in CORNERS:
        axle = "front" if c[0] == "f" else "rear"
        arms = (getattr(b, f"{axle}_upper_arm"), getattr(b, f"{axle}_lower_arm"))
        hp = getattr(vehicle, axle).kinematics.hardpoints
        side = 1.0 if c[1] == "l" else -1.0
        wheel = getattr(vehicle, f"{axle}_wheel")
        knuckle = getattr(b, f"{axle}_knuckle")
        arm_total = sum(a.mass_kg for a in arms)
        knuckle_mass[c] = knuckle.mass_kg - wheel.spin_mass_kg + f * arm_total
        wheel_mass[c] = wheel.spin_mass_kg
        spin_inertia[c] = wheel.spin_inertia_kg_m2
        if knuckle_mass[c] <= 0.0:
            raise ValueError(f"{axle}_wheel.spin_mass_kg exceeds the knuckle mass")
        wc = np.asarray(wheel_centres[c], float)
        corner_parts.append((knuckle.mass_kg + f * arm_total, wc))
        for arm, pivots in zip(arms, (("upper_arm_front", "upper_arm_rear"), ("lower_arm_front", "lower_arm_rear"))):
            p = 0.5 * (np.asarray(getattr(hp, pivots[0])) + np.asarray(getattr(hp, pivots[1])))
            p[1] *= side
            chassis_parts.append(((1.0 - f) * arm.mass_kg, p))
    hp_f = vehicle.front.kinematics.hardpoints
    rack_pos = (float(hp_f.tie_rod_inner[0]), 0.0, float(hp_f.tie_rod_inner[2]))
    parts = corner_parts + chassis_parts + [(b.rack.mass_kg, np.asarray(rack_pos))]
    total = b.chassis.mass_kg + sum(m for m, _ in parts)
    cg = np.array([-g.cg_behind_front_axle_m, g.cg_lateral_m, g.cg_height_m])
    body_cg = (total * cg - sum(m * p for m, p in parts)) / b.chassis.mass_kg
    # Chassis link: the seed's body plus the chassis-side arm parts.
    m_link = b.chassis.mass_kg + sum(m for m, _ in chassis_parts)
    link_cg = (b.chassis.mass_kg * body_cg + sum(m * p for m, p in chassis_parts)) / m_link
    tensor = inertia_tensor(b.chassis) + _point(b.chassis.mass_kg, body_cg - link_cg)
    for m, p in chassis_parts:
        tensor = tensor + _point(m, p - link_cg)
    # Static loads: moment balance about the rear axle, then each axle's load split left and right by
    # the CG's lateral offset over the axle's track (the roll moment balance; 50/50 for a centred CG).
    x_f = float(np.mean([wheel_centres[c][0] for c in ("fl", "fr")]))
    x_r = float(np.mean([wheel_centres[c][0] for c in ("rl", "rr")]))
    front_axle = total * gravity * (cg[0] - x_r) / (x_f - x_r)
    rear_axle = total * gravity - front_axle
    static_load, static_spring = {}, {}
    for c in CORNERS:
        axle_load = front_axle if c[0] == "f" else rear_axle
        track = wheel_centres[c[0] + "l"][1] - wheel_centres[c[0] + "r"][1]
        share = 0.5 + (1.0 if c[1] == "l" else -1.0) * float(cg[1]) / track
        static_load[c] = share * axle_load
        static_spring[c] = static_load[c] - (knuckle_mass[c] + wheel_mass[c]) * gravity
    return MassProperties(
        chassis_mass=float(m_link), chassis_cg=tuple(float(v) for v in link_cg),
        chassis_inertia=(tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2]),
        knuckle_mass=knuckle_mass, wheel_mass=wheel_mass, wheel_spin_inertia=spin_inertia,
        rack_mass=b.rack.mass_kg, rack_position=rack_pos, total_mass=float(total),
        total_cg=tuple(float(v) for v in cg), static_wheel_load=static_load, static_spring_force=static_spring)


def build_spec(vehicle, mp: MassProperties, wheel_centres: dict) -> ModelSpec:
    """The nominal link tree (chassis, four corners, rack)."""
    base = LinkSpec("chassis", "", "", "fixed", (0.0, 0.0, 0.0), mass=mp.chassis_mass,
                    inertia=mp.chassis_inertia, com=mp.chassis_cg)
    spec = ModelSpec(base)
    b = vehicle.bodies
    for c in CORNERS:
        axle_name = "front" if c[0] == "f" else "rear"
        axle = getattr(vehicle, axle_name)
        kn = getattr(b, f"{axle_name}_knuckle")
        share = mp.knuckle_mass[c] / kn.mass_kg
        spec.add_link(LinkSpec(
            f"knuckle_{c}", "chassis", f"suspension_{c}", "prismatic", tuple(wheel_centres[c]), (0.0, 0.0, 1.0),
            mass=mp.knuckle_mass[c],
            # The knuckle only translates relative to the body: its own inertia barely matters.
            inertia=(share * kn.ixx_kg_m2, share * kn.izz_kg_m2, share * kn.izz_kg_m2, 0.0, 0.0, 0.0),
            limits=(-axle.rebound_limit_m, axle.jounce_limit_m)))
        i_spin = mp.wheel_spin_inertia[c]
        spec.add_link(LinkSpec(
            f"wheel_{c}", f"knuckle_{c}", f"spin_{c}", "continuous", (0.0, 0.0, 0.0), (0.0, 1.0, 0.0),
            mass=mp.wheel_mass[c],
            # A wheel and tire: diametral inertia about 0.55 of the polar one.
            inertia=(0.55 * i_spin, i_spin, 0.55 * i_spin, 0.0, 0.0, 0.0)))
    r = b.rack
    limit = vehicle.steering.rack_travel_limit_m
    spec.add_link(LinkSpec("rack", "chassis", "rack", "prismatic", mp.rack_position, (0.0, 1.0, 0.0),
                           mass=r.mass_kg, inertia=(r.ixx_kg_m2, r.iyy_kg_m2, r.izz_kg_m2, 0.0, 0.0, 0.0),
                           limits=(-limit, limit)))
    return spec


def quat_pitch(theta: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation ``theta`` about +y (ISO pitch, + nose down)."""
    return (0.0, math.sin(0.5 * theta), 0.0, math.cos(0.5 * theta))
