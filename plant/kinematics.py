"""Double A-arm suspension kinematics solved from hard points.

A corner is a lower and an upper control arm, each turning about the line
through its two chassis pivots, a knuckle held by the two outer ball joints,
and a tie rod (front: inner end on the steering rack; rear: the toe link, inner
end on the subframe) of fixed length from the chassis to the knuckle. For a
given wheel travel and rack travel the loops are closed in closed form:

1. the lower arm angle places the lower ball joint;
2. the upper ball joint is where the upper arm's circle meets the sphere of
   ball-joint distance about the lower ball joint (a circle-sphere cut,
   solved exactly with ``A cos t + B sin t = D``);
3. the knuckle turns about the new kingpin axis until the tie-rod outer point
   is at tie-rod length from the inner point (the same cut).

The lower arm angle that gives the requested wheel-centre travel is found by
Newton's method on that exact chain, so every solved pose satisfies the
link-length constraints to rounding error (about 1e-15 m) and the travel to
1e-13 m. Pure Python floats: no NumPy in the chain, which makes one pose a
few tens of microseconds.

Frames and signs (ISO 8855 vehicle frame at design ride height): origin on the
ground below the front axle centre at mid-track, x forward, y left, z up. The
hard points are those of the LEFT corner; the right corner mirrors them about
the x-z plane. Wheel travel is the wheel-centre z change relative to the body,
+ in bump (compression). Rack travel is + to the left, for both corners (the
rack is one body). Camber is + with the wheel top outward (SAE/ISO usage for
each wheel). Steer (road-wheel angle, toe) is the rotation about +z, + to the
left, for both wheels (so toe-in is negative on the left wheel and positive on
the right). The spin axis returned points to the vehicle's left (the wheel's
ISO y axis); positive spin about it rolls the wheel forward.

Plant use: :func:`build_corner_curves` tabulates every quantity the plant
needs on a uniform grid of wheel travel (and rack travel for a steered
corner), and :meth:`CornerCurves.interpolate` evaluates them bilinearly in the
1 ms step loop with plain floats and no allocation. The front table is a full
2-D table rather than a separable approximation: the cross terms (bump steer
changing with rack position, camber with steer through caster and kingpin
inclination, the steered wheel centre moving) are of the same order as the
bump-steer curve itself at the rack travels of a Sine with Dwell (about 4 mm
per 10 deg of hand wheel), and a bilinear lookup costs the same four index
reads as a separable one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Sequence

from trackreplay.params import param

Vec3 = tuple[float, float, float]
Side = Literal["left", "right"]
Mount = Literal["lower_arm", "upper_arm", "knuckle"]

_TOL_TRAVEL = 1e-13  # m, Newton stop on wheel-centre travel
_H_ANGLE = 1e-6  # rad, step of the central differences in arm angle


# --------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class CornerHardPoints:
    """Hard points of one LEFT double A-arm corner, ISO vehicle frame, m.

    The right corner mirrors these about the x-z plane. ``spin_axis`` is the
    wheel's spin-axis direction at design, pointing outward (+y side for this
    left corner); it need not be normalised.
    """

    lower_arm_front: Vec3 = param("m", doc="lower control arm front chassis pivot")
    lower_arm_rear: Vec3 = param("m", doc="lower control arm rear chassis pivot")
    lower_ball_joint: Vec3 = param("m", doc="lower control arm outer ball joint (on the knuckle)")
    upper_arm_front: Vec3 = param("m", doc="upper control arm front chassis pivot")
    upper_arm_rear: Vec3 = param("m", doc="upper control arm rear chassis pivot")
    upper_ball_joint: Vec3 = param("m", doc="upper control arm outer ball joint (on the knuckle)")
    tie_rod_inner: Vec3 = param("m", doc="tie rod inner joint: on the rack (front) or toe-link chassis joint (rear)")
    tie_rod_outer: Vec3 = param("m", doc="tie rod / toe link outer joint on the knuckle")
    wheel_centre: Vec3 = param("m", doc="wheel centre at design ride height")
    spin_axis: Vec3 = param("1", doc="spin-axis direction at design, pointing outward")
    spring_lower: Vec3 = param("m", doc="spring lower seat")
    spring_upper: Vec3 = param("m", doc="spring upper seat (on the body)")
    damper_lower: Vec3 = param("m", doc="damper lower mount")
    damper_upper: Vec3 = param("m", doc="damper upper mount (on the body)")
    arb_link: Vec3 = param("m", doc="anti-roll bar drop-link attachment")
    spring_lower_on: Mount = param("1", default="lower_arm", doc="body carrying the spring lower seat")
    damper_lower_on: Mount = param("1", default="lower_arm", doc="body carrying the damper lower mount")
    arb_link_on: Mount = param("1", default="lower_arm", doc="body carrying the drop-link attachment")


@dataclass(frozen=True)
class AxleKinematics:
    """Kinematic description of one axle (both corners by mirror symmetry).

    Parameters
    ----------
    hardpoints : CornerHardPoints
        Left corner.
    steered : bool
        True when ``tie_rod_inner`` sits on the steering rack.
    rack_gain : float
        Rack travel per hand-wheel angle, m/rad (0 for an unsteered axle).
        The pinion's hand is taken from the geometry so that a positive
        (left) hand-wheel angle gives a positive (left) road-wheel angle.
    """

    hardpoints: CornerHardPoints
    steered: bool = param("1", default=False, doc="tie-rod inner points move with the rack")
    rack_gain: float = param("m/rad", min=0.0, max=0.05, default=0.0,
                             doc="rack travel per hand-wheel angle (c-factor / 2 pi)")


# --------------------------------------------------------------------------
# Pose
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class CornerPose:
    """Solved pose of one corner, ISO vehicle frame (body-fixed), m and rad."""

    travel: float  #: m, wheel-centre z change, + bump
    rack_travel: float  #: m, + left
    lower_arm_angle: float  #: rad, about lower_arm_front -> lower_arm_rear (right corner: of the mirror image)
    upper_arm_angle: float  #: rad, about upper_arm_front -> upper_arm_rear (right corner: of the mirror image)
    lower_ball_joint: Vec3
    upper_ball_joint: Vec3
    tie_rod_inner: Vec3
    tie_rod_outer: Vec3
    wheel_centre: Vec3
    spin_axis: Vec3  #: unit, pointing to the vehicle's left
    contact_point: Vec3  #: lowest point of the wheel circle of design rolling radius
    camber: float  #: rad, + top outward
    steer: float  #: rad, about +z, + left
    spring_lower: Vec3
    damper_lower: Vec3
    arb_link: Vec3
    spring_length: float  #: m
    damper_length: float  #: m


# --------------------------------------------------------------------------
# Small vector helpers on tuples (faster than NumPy for 3-vectors)
# --------------------------------------------------------------------------


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _norm(a):
    return math.sqrt(_dot(a, a))


def _unit(a):
    n = _norm(a)
    return (a[0] / n, a[1] / n, a[2] / n)


def _dist(a, b):
    return _norm(_sub(a, b))


def _rotate(v, axis, angle):
    """Rodrigues: rotate vector ``v`` about unit ``axis`` by ``angle`` (right hand)."""
    c, s = math.cos(angle), math.sin(angle)
    kxv = _cross(axis, v)
    kdv = _dot(axis, v) * (1.0 - c)
    return (v[0] * c + kxv[0] * s + axis[0] * kdv,
            v[1] * c + kxv[1] * s + axis[1] * kdv,
            v[2] * c + kxv[2] * s + axis[2] * kdv)


def _mirror(p):
    return (p[0], -p[1], p[2])


# --------------------------------------------------------------------------
# Solver
# --------------------------------------------------------------------------


class _Circle:
    """A point turning about a fixed axis: centre, radius and in-plane basis."""

    __slots__ = ("centre", "e1", "e2", "r")

    def __init__(self, origin, axis, point):
        along = _dot(_sub(point, origin), axis)
        self.centre = _add(origin, _scale(axis, along))
        radial = _sub(point, self.centre)
        self.r = _norm(radial)
        self.e1 = _scale(radial, 1.0 / self.r)
        self.e2 = _cross(axis, self.e1)

    def at(self, angle):
        c, s = math.cos(angle), math.sin(angle)
        r = self.r
        return (self.centre[0] + r * (c * self.e1[0] + s * self.e2[0]),
                self.centre[1] + r * (c * self.e1[1] + s * self.e2[1]),
                self.centre[2] + r * (c * self.e1[2] + s * self.e2[2]))

    def cut(self, target, length, near=0.0):
        """Angle where the circle is ``length`` from ``target``, branch nearest ``near``."""
        d = _sub(self.centre, target)
        a = 2.0 * self.r * _dot(self.e1, d)
        b = 2.0 * self.r * _dot(self.e2, d)
        rhs = length * length - _dot(d, d) - self.r * self.r
        rho = math.hypot(a, b)
        if rho == 0.0 or abs(rhs) > rho:
            raise ValueError("suspension loop cannot close (link too short or too long for this pose)")
        base = math.atan2(b, a)
        half = math.acos(rhs / rho)
        best = None
        for cand in (base + half, base - half):
            wrapped = (cand - near + math.pi) % (2.0 * math.pi) - math.pi + near
            if best is None or abs(wrapped - near) < abs(best - near):
                best = wrapped
        return best


class CornerSolver:
    """Closed-loop kinematics of one corner; build once, solve many poses.

    Parameters
    ----------
    axle : AxleKinematics
    side : {"left", "right"}
        The right corner is solved as the mirror image of the left one.
    """

    def __init__(self, axle: AxleKinematics, side: Side = "left"):
        if side not in ("left", "right"):
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        self.axle = axle
        self.side = side
        hp = axle.hardpoints
        p = {name: tuple(float(v) for v in getattr(hp, name)) for name in (
            "lower_arm_front", "lower_arm_rear", "lower_ball_joint", "upper_arm_front", "upper_arm_rear",
            "upper_ball_joint", "tie_rod_inner", "tie_rod_outer", "wheel_centre", "spin_axis",
            "spring_lower", "spring_upper", "damper_lower", "damper_upper", "arb_link")}
        self._p = p
        self._lower_origin = p["lower_arm_front"]
        self._lower_axis = _unit(_sub(p["lower_arm_rear"], p["lower_arm_front"]))
        self._upper_origin = p["upper_arm_front"]
        self._upper_axis = _unit(_sub(p["upper_arm_rear"], p["upper_arm_front"]))
        self._upper_circle = _Circle(self._upper_origin, self._upper_axis, p["upper_ball_joint"])
        self.kingpin_length = _dist(p["upper_ball_joint"], p["lower_ball_joint"])
        self.tie_rod_length = _dist(p["tie_rod_outer"], p["tie_rod_inner"])
        self._kingpin0 = _unit(_sub(p["upper_ball_joint"], p["lower_ball_joint"]))
        self._spin0 = _unit(p["spin_axis"])
        if self._spin0[1] <= 0.0:
            raise ValueError("spin_axis of the left corner must point outward (+y)")
        # Rolling radius: distance from wheel centre to the ground in the wheel plane.
        self.rolling_radius = p["wheel_centre"][2] / math.sqrt(1.0 - self._spin0[2] ** 2)
        self._mounts = {"spring_lower": hp.spring_lower_on, "damper_lower": hp.damper_lower_on,
                        "arb_link": hp.arb_link_on}
        self._design_travel_z = p["wheel_centre"][2]
        # Rack direction that gives left road-wheel steer for a left hand-wheel angle.
        self._rack_sign = 1.0
        self._design_lower_lever = None
        if axle.steered:
            # _chain is the left geometry whatever the side; the pinion's hand is the same for both.
            ds = self._chain(0.0, 1e-4).steer - self._chain(0.0, -1e-4).steer
            self._rack_sign = 1.0 if ds > 0.0 else -1.0

    # -- the exact chain at a given lower-arm angle --------------------------

    def _knuckle(self, lower_angle: float, rack_left: float):
        """Close the loops at a lower-arm angle: the knuckle's placement (left-corner geometry).

        Returns ``(lbj, ubj, upper_angle, tri, tro, tilt_axis, tilt, kingpin, psi)``: the knuckle
        maps a design point ``p`` to ``lbj + rot(kingpin, psi)(rot(tilt_axis, tilt)(p - lbj0))``.
        """
        p = self._p
        lbj = _add(self._lower_origin, _rotate(_sub(p["lower_ball_joint"], self._lower_origin),
                                               self._lower_axis, lower_angle))
        upper_angle = self._upper_circle.cut(lbj, self.kingpin_length)
        ubj = self._upper_circle.at(upper_angle)
        kingpin = _unit(_sub(ubj, lbj))
        # Minimal rotation taking the design kingpin axis onto the current one ...
        k0 = self._kingpin0
        cr = _cross(k0, kingpin)
        sn = _norm(cr)
        if sn > 1e-15:
            tilt_axis = _scale(cr, 1.0 / sn)
            tilt = math.atan2(sn, _dot(k0, kingpin))
        else:
            tilt_axis, tilt = (1.0, 0.0, 0.0), 0.0
        # ... then the knuckle turns about the kingpin until the tie rod fits.
        tri = p["tie_rod_inner"]
        if self.axle.steered:
            tri = (tri[0], tri[1] + rack_left, tri[2])
        tro_rel = _rotate(_sub(p["tie_rod_outer"], p["lower_ball_joint"]), tilt_axis, tilt)
        steer_circle = _Circle(lbj, kingpin, _add(lbj, tro_rel))
        psi = steer_circle.cut(tri, self.tie_rod_length)
        return lbj, ubj, upper_angle, tri, steer_circle.at(psi), tilt_axis, tilt, kingpin, psi

    def _to_design(self, knuckle, point):
        """Design-frame knuckle point that sits at ``point`` in the placement ``knuckle``."""
        lbj, _, _, _, _, tilt_axis, tilt, kingpin, psi = knuckle
        rel = _rotate(_rotate(_sub(point, lbj), kingpin, -psi), tilt_axis, -tilt)
        return _add(self._p["lower_ball_joint"], rel)

    def _to_world(self, knuckle, point):
        lbj, _, _, _, _, tilt_axis, tilt, kingpin, psi = knuckle
        return _add(lbj, _rotate(_rotate(_sub(point, self._p["lower_ball_joint"]), tilt_axis, tilt), kingpin, psi))

    def _chain(self, lower_angle: float, rack_left: float) -> CornerPose:
        """Pose of the LEFT-corner geometry at a lower-arm angle (rack + left in this geometry)."""
        p = self._p
        knuckle = self._knuckle(lower_angle, rack_left)
        lbj, ubj, upper_angle, tri, tro, tilt_axis, tilt, kingpin, psi = knuckle

        def knuckle_point(point):
            return self._to_world(knuckle, point)

        def knuckle_dir(vec):
            return _rotate(_rotate(vec, tilt_axis, tilt), kingpin, psi)

        wc = knuckle_point(p["wheel_centre"])
        spin = _unit(knuckle_dir(self._spin0))  # outward for the left corner
        camber = -math.asin(max(-1.0, min(1.0, spin[2])))
        steer = math.atan2(-spin[0], spin[1])
        # Lowest point of the wheel circle: in-plane direction closest to -z.
        down = (-spin[2] * spin[0], -spin[2] * spin[1], -spin[2] * spin[2] + 1.0)
        down = _scale(_unit(down), -1.0)
        contact = _add(wc, _scale(down, self.rolling_radius))

        def mounted(name):
            on = self._mounts[name]
            if on == "lower_arm":
                return _add(self._lower_origin, _rotate(_sub(p[name], self._lower_origin),
                                                        self._lower_axis, lower_angle))
            if on == "upper_arm":
                return _add(self._upper_origin, _rotate(_sub(p[name], self._upper_origin),
                                                        self._upper_axis, upper_angle))
            return knuckle_point(p[name])

        sl, dl, arb = mounted("spring_lower"), mounted("damper_lower"), mounted("arb_link")
        return CornerPose(
            travel=wc[2] - self._design_travel_z, rack_travel=rack_left, lower_arm_angle=lower_angle,
            upper_arm_angle=upper_angle, lower_ball_joint=lbj, upper_ball_joint=ubj, tie_rod_inner=tri,
            tie_rod_outer=tro, wheel_centre=wc, spin_axis=spin, contact_point=contact, camber=camber,
            steer=steer, spring_lower=sl, damper_lower=dl, arb_link=arb,
            spring_length=_dist(sl, p["spring_upper"]), damper_length=_dist(dl, p["damper_upper"]))

    def _travel_at(self, lower_angle, rack_left):
        return self._chain(lower_angle, rack_left).travel

    def _lower_angle_for(self, travel: float, rack_left: float, guess: float = 0.0) -> float:
        """Newton on the lower-arm angle for the wheel-centre travel.

        A trial angle where a loop cannot close (past a toggle) halves the
        step, so Newton never leaves the assembled region.
        """
        angle = guess
        try:
            err = self._travel_at(angle, rack_left) - travel
        except ValueError:
            angle, err = 0.0, self._travel_at(0.0, rack_left) - travel
        for _ in range(60):
            if abs(err) < _TOL_TRAVEL:
                return angle
            try:
                slope = (self._travel_at(angle + _H_ANGLE, rack_left)
                         - self._travel_at(angle - _H_ANGLE, rack_left)) / (2.0 * _H_ANGLE)
            except ValueError:
                slope = self._lever()
            step = max(-0.2, min(0.2, err / slope))  # rad; keeps Newton on the design branch
            for _ in range(30):
                try:
                    new_err = self._travel_at(angle - step, rack_left) - travel
                    break
                except ValueError:
                    step *= 0.5
            else:
                break
            angle -= step
            err = new_err
        raise ValueError(f"wheel travel {travel:.4f} m at rack travel {rack_left:.4f} m is not reachable "
                         "(a suspension loop cannot close)")

    # -- public ---------------------------------------------------------------

    def solve(self, travel: float, rack_travel: float = 0.0) -> CornerPose:
        """Pose at wheel travel (m, + bump) and rack travel (m, + left)."""
        rack_left = rack_travel if self.side == "left" else -rack_travel
        guess = travel / self._lever()
        pose = self._chain(self._lower_angle_for(travel, rack_left, guess), rack_left)
        return pose if self.side == "left" else _mirror_pose(pose, rack_travel)

    def derivatives(self, travel: float, rack_travel: float = 0.0) -> dict[str, float]:
        """Rates per wheel travel at fixed rack (body frame).

        Keys: ``spring_ratio``, ``damper_ratio``, ``arb_ratio`` (drop-link z),
        ``contact_dx``, ``contact_dy``, ``contact_dz`` (lowest point of the
        wheel: the path of a lateral tire force), ``wheel_centre_dx`` (the
        path of a longitudinal force on a free-rolling wheel) and ``brake_dx``
        (the knuckle-fixed point at the contact patch: the path of a braking
        force whose torque the knuckle reacts). With the virtual-work relation
        ``F_z = -(F_x dx + F_y dy)`` they give the jacking and anti-pitch
        forces a prismatic corner otherwise loses.

        Spring and damper ratios are returned as compression per wheel travel
        (``-dL/dtravel``), the usual motion-ratio sign. ``contact_dy`` is the
        OUTWARD lateral motion (the same sign on both corners: > 0 means the
        contact point moves outward in bump; multiply by -1 on a right corner
        for the body-frame y). The x and z rates are body frame.
        """
        rack_left = rack_travel if self.side == "left" else -rack_travel
        angle = self._lower_angle_for(travel, rack_left, travel / self._lever())
        hi = self._chain(angle + _H_ANGLE, rack_left)
        lo = self._chain(angle - _H_ANGLE, rack_left)
        dt = hi.travel - lo.travel
        # The knuckle-fixed point now at the contact patch (where a brake force acts on a locked wheel).
        here = self._chain(angle, rack_left)
        patch = self._to_design(self._knuckle(angle, rack_left), here.contact_point)
        patch_hi = self._to_world(self._knuckle(angle + _H_ANGLE, rack_left), patch)
        patch_lo = self._to_world(self._knuckle(angle - _H_ANGLE, rack_left), patch)
        return {
            "spring_ratio": -(hi.spring_length - lo.spring_length) / dt,
            "damper_ratio": -(hi.damper_length - lo.damper_length) / dt,
            "arb_ratio": (hi.arb_link[2] - lo.arb_link[2]) / dt,
            "contact_dx": (hi.contact_point[0] - lo.contact_point[0]) / dt,
            "contact_dy": (hi.contact_point[1] - lo.contact_point[1]) / dt,  # left geometry: outward
            "contact_dz": (hi.contact_point[2] - lo.contact_point[2]) / dt,
            "wheel_centre_dx": (hi.wheel_centre[0] - lo.wheel_centre[0]) / dt,
            "brake_dx": (patch_hi[0] - patch_lo[0]) / dt,
        }

    def rack_travel(self, hand_wheel_angle: float) -> float:
        """Rack travel (m, + left) for a hand-wheel angle (rad, + left)."""
        return self._rack_sign * self.axle.rack_gain * hand_wheel_angle

    @property
    def rack_sign(self) -> float:
        """+1 or -1: rack travel (+ left) per + hand-wheel angle, from the geometry (-1 for a rack behind the axle)."""
        return self._rack_sign

    def _lever(self) -> float:
        if self._design_lower_lever is None:
            self._design_lower_lever = (self._travel_at(_H_ANGLE, 0.0) - self._travel_at(-_H_ANGLE, 0.0)) \
                / (2.0 * _H_ANGLE)
        return self._design_lower_lever


def _mirror_pose(pose: CornerPose, rack_travel: float) -> CornerPose:
    """Left-geometry pose mirrored to the right corner (camber keeps its sign, steer flips)."""
    s = pose.spin_axis  # outward on the mirrored (left) geometry -> outward on the right after mirroring
    spin_left = (-s[0], s[1], -s[2])  # mirror (x, -y, z), then flip to point left
    return CornerPose(
        travel=pose.travel, rack_travel=rack_travel, lower_arm_angle=pose.lower_arm_angle,
        upper_arm_angle=pose.upper_arm_angle, lower_ball_joint=_mirror(pose.lower_ball_joint),
        upper_ball_joint=_mirror(pose.upper_ball_joint), tie_rod_inner=_mirror(pose.tie_rod_inner),
        tie_rod_outer=_mirror(pose.tie_rod_outer), wheel_centre=_mirror(pose.wheel_centre), spin_axis=spin_left,
        contact_point=_mirror(pose.contact_point), camber=pose.camber, steer=-pose.steer,
        spring_lower=_mirror(pose.spring_lower), damper_lower=_mirror(pose.damper_lower),
        arb_link=_mirror(pose.arb_link), spring_length=pose.spring_length, damper_length=pose.damper_length)


def solve_corner(axle: AxleKinematics, travel: float, rack_travel: float = 0.0, side: Side = "left") -> CornerPose:
    """One-off pose of a corner; for many poses build a :class:`CornerSolver` once."""
    return CornerSolver(axle, side).solve(travel, rack_travel)


# --------------------------------------------------------------------------
# Tabulated curves for the plant
# --------------------------------------------------------------------------

#: Quantities of a :class:`CornerCurves` table, in the order of ``interpolate``'s output.
QUANTITIES = (
    "wheel_centre_x", "wheel_centre_y", "wheel_centre_z",  # m, body frame
    "spin_axis_x", "spin_axis_y", "spin_axis_z",  # 1, pointing left (not renormalised by interpolation)
    "camber", "steer",  # rad
    "spring_length", "damper_length",  # m
    "spring_ratio", "damper_ratio",  # 1, compression per wheel travel
    "arb_link_x", "arb_link_y", "arb_link_z",  # m
    "arb_ratio",  # 1, drop-link z per wheel travel
    "contact_x", "contact_y", "contact_z",  # m, lowest point of the wheel
    "contact_dx", "contact_dy",  # 1, contact-point x (body frame) and OUTWARD y per wheel travel (jacking)
    "wheel_centre_dx", "brake_dx",  # 1, x per travel of the wheel centre and of the knuckle point at the patch
)
Q = {name: i for i, name in enumerate(QUANTITIES)}  #: name -> index into QUANTITIES


class CornerCurves:
    """Kinematic table of one corner on a uniform (travel, rack) grid.

    ``values[q][i * n_rack + j]`` is quantity ``q`` at travel ``travel_min +
    i * travel_step`` and rack travel ``rack_min + j * rack_step``. An
    unsteered corner has ``n_rack == 1``. Outside the grid the edge cell is
    extended linearly (continuous values, no clamping kinks).
    """

    __slots__ = ("corner", "travel_min", "travel_step", "n_travel", "rack_min", "rack_step", "n_rack",
                 "values", "_n_q")

    def __init__(self, corner: str, travel_min: float, travel_step: float, n_travel: int,
                 rack_min: float, rack_step: float, n_rack: int, values: list[list[float]]):
        self.corner = corner
        self.travel_min, self.travel_step, self.n_travel = travel_min, travel_step, n_travel
        self.rack_min, self.rack_step, self.n_rack = rack_min, rack_step, n_rack
        self.values = values
        self._n_q = len(values)

    def interpolate(self, travel: float, rack_travel: float, out: list[float]) -> None:
        """Write every quantity at (travel m, rack m) into ``out`` (len(QUANTITIES)); allocates nothing."""
        u = (travel - self.travel_min) / self.travel_step
        i = int(u)
        if i < 0:
            i = 0
        elif i > self.n_travel - 2:
            i = self.n_travel - 2
        fu = u - i
        nr = self.n_rack
        if nr == 1:
            k0 = i
            k1 = i + 1
            gu = 1.0 - fu
            for q in range(self._n_q):
                col = self.values[q]
                out[q] = gu * col[k0] + fu * col[k1]
            return
        v = (rack_travel - self.rack_min) / self.rack_step
        j = int(v)
        if j < 0:
            j = 0
        elif j > nr - 2:
            j = nr - 2
        fv = v - j
        k00 = i * nr + j
        k10 = k00 + nr
        w00 = (1.0 - fu) * (1.0 - fv)
        w01 = (1.0 - fu) * fv
        w10 = fu * (1.0 - fv)
        w11 = fu * fv
        for q in range(self._n_q):
            col = self.values[q]
            out[q] = w00 * col[k00] + w01 * col[k00 + 1] + w10 * col[k10] + w11 * col[k10 + 1]

    def value(self, quantity: int, travel: float, rack_travel: float = 0.0) -> float:
        """One quantity (index from :data:`Q`) at (travel, rack); allocates nothing."""
        u = (travel - self.travel_min) / self.travel_step
        i = min(max(int(u), 0), self.n_travel - 2)
        fu = u - i
        col = self.values[quantity]
        nr = self.n_rack
        if nr == 1:
            return (1.0 - fu) * col[i] + fu * col[i + 1]
        v = (rack_travel - self.rack_min) / self.rack_step
        j = min(max(int(v), 0), nr - 2)
        fv = v - j
        k = i * nr + j
        return ((1.0 - fu) * ((1.0 - fv) * col[k] + fv * col[k + 1])
                + fu * ((1.0 - fv) * col[k + nr] + fv * col[k + nr + 1]))


#: The plant's kinematic tables are solved to this rack travel either way (m); a vehicle's rack stop
#: must lie within it (:func:`plant.vehicle.load_vehicle` checks): beyond, the plant would read the
#: tables off their ends, and on the Expedition the inner wheel's loop no longer closes at 0.09 m.
RACK_TABLE_LIMIT_M = 0.065


def build_corner_curves(axle: AxleKinematics, side: Side, corner: str = "",
                        travel_range: tuple[float, float] = (-0.14, 0.18), travel_step: float = 0.01,
                        rack_range: tuple[float, float] = (-RACK_TABLE_LIMIT_M, RACK_TABLE_LIMIT_M),
                        rack_step: float = 0.005) -> CornerCurves:
    """Tabulate a corner's kinematics for the plant.

    Parameters
    ----------
    axle : AxleKinematics
    side : {"left", "right"}
    corner : str
        Label stored with the table (``"fl"`` ...).
    travel_range, travel_step : m
        Wheel-travel grid (+ bump). The default covers the K&C sweeps and the
        bump stops with margin.
    rack_range, rack_step : m
        Rack-travel grid, used only for a steered axle. The default +-0.065 m
        (about +-470 deg of hand wheel on the Expedition, whose inner wheel is
        then at 31 deg) is where the plant should put its rack stops; it
        covers the 300 deg of the FMVSS 126 / seed manoeuvres with margin.
    """
    solver = CornerSolver(axle, side)
    n_t = int(round((travel_range[1] - travel_range[0]) / travel_step)) + 1
    if axle.steered:
        n_r = int(round((rack_range[1] - rack_range[0]) / rack_step)) + 1
        racks = [rack_range[0] + j * rack_step for j in range(n_r)]
        rack_min = rack_range[0]
    else:
        n_r, racks, rack_min, rack_step = 1, [0.0], 0.0, 1.0
    values: list[list[float]] = [[0.0] * (n_t * n_r) for _ in QUANTITIES]
    for i in range(n_t):
        travel = travel_range[0] + i * travel_step
        for j, rack in enumerate(racks):
            pose = solver.solve(travel, rack)
            der = solver.derivatives(travel, rack)
            row = (*pose.wheel_centre, *pose.spin_axis, pose.camber, pose.steer, pose.spring_length,
                   pose.damper_length, der["spring_ratio"], der["damper_ratio"], *pose.arb_link,
                   der["arb_ratio"], *pose.contact_point, der["contact_dx"], der["contact_dy"],
                   der["wheel_centre_dx"], der["brake_dx"])
            k = i * n_r + j
            for q, val in enumerate(row):
                values[q][k] = float(val)
    return CornerCurves(corner or side, travel_range[0], travel_step, n_t, rack_min, rack_step, n_r, values)


def build_vehicle_curves(front: AxleKinematics, rear: AxleKinematics, **grid) -> dict[str, CornerCurves]:
    """Tables of the four corners, keyed ``fl``, ``fr``, ``rl``, ``rr`` (grid keywords as above).

    Takes about 0.3 s per steered corner; build once per vehicle, not per step.
    """
    return {"fl": build_corner_curves(front, "left", "fl", **grid),
            "fr": build_corner_curves(front, "right", "fr", **grid),
            "rl": build_corner_curves(rear, "left", "rl", **grid),
            "rr": build_corner_curves(rear, "right", "rr", **grid)}


# --------------------------------------------------------------------------
# Axle figures: roll centre, motion ratios, steering ratio, K&C sweeps
# --------------------------------------------------------------------------


def roll_centre_height(axle: AxleKinematics, travel: float = 0.0) -> float:
    """Kinematic roll-centre height (m above ground) at symmetric wheel travel.

    The front-view instant centre of each wheel lies on the normal, through the
    contact point, to the contact point's velocity in the y-z plane; by
    symmetry the two normals meet on the centre line.
    """
    solver = CornerSolver(axle, "left")
    pose = solver.solve(travel)
    der = solver.derivatives(travel)
    cy, cz = pose.contact_point[1], pose.contact_point[2]
    return cz + cy * der["contact_dy"] / der["contact_dz"]


def motion_ratios(axle: AxleKinematics, travel: float = 0.0) -> dict[str, float]:
    """Spring, damper and drop-link motion ratios (compression per wheel travel) at ``travel``."""
    der = CornerSolver(axle, "left").derivatives(travel)
    return {"spring": der["spring_ratio"], "damper": der["damper_ratio"], "arb_link": der["arb_ratio"]}


def rack_travel(axle: AxleKinematics, hand_wheel_angle: float) -> float:
    """Rack travel (m, + left) for a hand-wheel angle (rad, + left): ``rack_sign * rack_gain * angle``."""
    return CornerSolver(axle, "left").rack_travel(hand_wheel_angle)


def road_wheel_angles(axle: AxleKinematics, hand_wheel_angle: float,
                      solvers: tuple[CornerSolver, CornerSolver] | None = None) -> tuple[float, float]:
    """Left and right road-wheel angles (rad, + left) at design ride for a hand-wheel angle (rad)."""
    left, right = solvers or (CornerSolver(axle, "left"), CornerSolver(axle, "right"))
    rack = left.rack_travel(hand_wheel_angle)
    return left.solve(0.0, rack).steer, right.solve(0.0, rack).steer


def steering_ratio(axle: AxleKinematics, hand_wheel_deg: Sequence[float] | None = None) -> tuple[float, float]:
    """Overall steering ratio from the geometry, as the seed fits it.

    Fits hand-wheel angle (deg) = slope * mean road-wheel angle (deg) + offset
    by least squares over ``hand_wheel_deg`` (default: -50 ... 300 deg in 5 deg
    steps, the sweep of the seed's Figure 3.13).

    Returns
    -------
    slope : float
        Steering ratio, 1.
    offset : float
        deg of hand wheel.
    """
    if not axle.steered:
        raise ValueError("steering_ratio needs a steered axle")
    if hand_wheel_deg is None:
        hand_wheel_deg = [-50.0 + 5.0 * k for k in range(71)]
    solvers = (CornerSolver(axle, "left"), CornerSolver(axle, "right"))
    xs, ys = [], []
    for hw in hand_wheel_deg:
        sl, sr = road_wheel_angles(axle, math.radians(hw), solvers)
        xs.append(math.degrees(0.5 * (sl + sr)))
        ys.append(float(hw))
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    slope = sxy / sxx
    return slope, my - slope * mx


def bounce_sweep(axle: AxleKinematics, travels: Sequence[float]) -> list[CornerPose]:
    """Left-corner poses over a symmetric bounce (both wheels the same travel), rack centred."""
    solver = CornerSolver(axle, "left")
    return [solver.solve(t) for t in travels]


@dataclass(frozen=True)
class RollPoint:
    """One point of a kinematic roll sweep (body rolled over fixed wheel pads).

    Angles in rad. ``roll_angle`` is + about +x (left side up), so the left
    wheel rebounds. Camber relative to the ground adds the body roll to the
    body-relative camber (left: minus, right: plus). ``roll_camber`` is the
    axle's mean wheel-plane inclination to the ground, + with the tops leaning
    left: ``(camber_left_ground - camber_right_ground) / 2``. ``roll_steer`` is
    the mean road-wheel angle (+ left).
    """

    roll_angle: float
    travel_left: float
    travel_right: float
    steer_left: float
    steer_right: float
    camber_left: float  #: relative to the body
    camber_right: float
    camber_left_ground: float
    camber_right_ground: float
    roll_steer: float
    roll_camber: float


def roll_sweep(axle: AxleKinematics, roll_angles: Sequence[float]) -> list[RollPoint]:
    """Kinematic roll test: opposite wheel travels, roll = atan((z_right - z_left) / track)."""
    left, right = CornerSolver(axle, "left"), CornerSolver(axle, "right")
    track = 2.0 * left._p["wheel_centre"][1]
    out = []
    for phi in roll_angles:
        dz = 0.5 * track * math.tan(phi)
        pl, pr = left.solve(-dz), right.solve(dz)
        gl, gr = pl.camber - phi, pr.camber + phi
        out.append(RollPoint(phi, -dz, dz, pl.steer, pr.steer, pl.camber, pr.camber, gl, gr,
                             0.5 * (pl.steer + pr.steer), 0.5 * (gl - gr)))
    return out
