"""Quasi-static kinematics-and-compliance rigs (the seed's section 3.2), run on the plant.

Every rig runs the full :class:`plant.plant.Plant` with the tire friction at
zero (the free-floating wheel pads of SEA's SPMD) and the steering wheel
locked (the rack servo holds its position). The rig measures the
*suspension*: the pads follow the wheel centres, i.e. the tire's vertical
deflection is taken out (its stiffness is raised :data:`PAD_STIFFNESS_FACTOR`
times in the rig), as the seed's roll test rolls "the chassis with respect to
the wheels". Body roll is then the suspension roll, and the camber measured
to the ground is the kinematic roll camber. The chassis is held by the rig
at a prescribed pose: the chassis is a fixed base (``Plant(fixed_chassis=True)``) whose pose the rig
sets between equilibria (exact: no constraint compliance, no base acceleration);
the wheels settle on the pads under their springs, dampers, anti-roll bars,
tire vertical stiffness and gravity. Each point is an equilibrium: the rig
steps the pose, waits until the wheel travel rates have died out, and
records.

Tests (``TESTS``):

``bounce-front``, ``bounce-rear``
    The body is lowered and raised; per wheel: suspension deflection (wheel
    travel), change of the pad load, road-wheel steer and camber.
``roll-front``, ``roll-rear``
    The body is rolled about the longitudinal line on the ground at
    mid-track; per axle: the roll moment the pads resist about the axle
    centre, steer and camber of each wheel, against the body roll angle.
    Roll steer and roll camber figures are axle means: the mean road-wheel
    angle and the mean wheel lean to the ground, ``(camber_l - camber_r)/2``.
``steering-ratio``
    Body at design height, hand wheel swept over the seed's -50...300 deg;
    road-wheel angles of both front wheels. Fitted as the seed did:
    hand-wheel angle = ratio * mean road-wheel angle + offset. ``stated_ratio``
    is the vehicle file's own (``steering.overall_ratio_model``, or
    ``overall_ratio_measured`` with ``use_ratio = "measured"``): the geometry
    sets the plant's ratio, and the rig shows whether it meets the statement.

:func:`run_test` returns a :class:`KCResult` with the curve (catalog
channel names, SI units) and the fitted figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from trackreplay import catalog
from trackreplay.units import DEG

TESTS = ("bounce-front", "bounce-rear", "roll-front", "roll-rear", "steering-ratio")

# Seed ranges (thesis-facts.md, section 3.2): x range and y limits of each plot.
SEED_RANGES = {
    "bounce-front": {"deflection_m": (-0.10, 0.15), "force_n": (-8000.0, 8000.0),
                     "steer_deg": (-0.8, 0.8), "camber_deg": (-4.0, 1.0)},
    "bounce-rear": {"deflection_m": (-0.10, 0.10), "force_n": (-8000.0, 8000.0),
                    "steer_deg": (-1.6, 0.4), "camber_deg": (-6.0, 6.0)},
    "roll-front": {"roll_deg": (-5.0, 5.0), "moment_n_m": (-10000.0, 10000.0),
                   "steer_deg": (-0.5, 0.5), "camber_deg": (-4.0, 4.0)},
    "roll-rear": {"roll_deg": (-5.0, 5.0), "moment_n_m": (-6000.0, 6000.0),
                  "steer_deg": (-0.5, 0.5), "camber_deg": (-4.0, 4.0)},
    "steering-ratio": {"hand_wheel_deg": (-50.0, 300.0), "ratio": 20.111, "offset_deg": 0.6187,
                       "measured_ratio": 19.71},
}

PAD_STIFFNESS_FACTOR = 20.0  # tire vertical stiffness (and damping) multiplier in the rig
SETTLE_MAX_S = 0.6  # s, longest wait for one equilibrium
SETTLE_MIN_S = 0.05  # s
SETTLE_RATE = 2e-5  # m/s, wheel travel rate counted as settled


@dataclass
class KCResult:
    """One rig run.

    Attributes
    ----------
    test : str
    columns : dict
        ``{catalog channel name: numpy array}`` in SI units, in CSV column order.
    figures : dict
        Fitted figures (floats, units in the key names).
    """

    test: str
    columns: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)


class Rig:
    """Holds a frictionless, steering-locked plant's chassis at prescribed poses."""

    def __init__(self, vehicle, step_s: float = 0.001):
        from plant.plant import Plant

        self.plant = Plant(vehicle, friction_scale=0.0, step_s=step_s, fixed_chassis=True)
        # Pads that follow the wheel centres: a 20x stiffer tire (5 MN/m, still far below the
        # 1 ms step's explicit stability limit for a 67 kg wheel end).
        self.tire_stiffness = self.plant.kz
        self.plant.kz *= PAD_STIFFNESS_FACTOR
        self.plant.cz *= PAD_STIFFNESS_FACTOR ** 0.5
        self.plant.reset(entry_speed_mps=0.0)
        c = self.plant.client
        body = self.plant.body
        pos, orn = c.getBasePositionAndOrientation(body)
        # Design pose of the chassis link frame (vehicle reference frame) in the world.
        inv_pos, inv_orn = c.invertTransform(self.plant._inertial_pos, self.plant._inertial_orn)
        self._ref_pos, self._ref_orn = c.multiplyTransforms(pos, orn, inv_pos, inv_orn)
        self.roll_line_y = self._ref_pos[1]

    def close(self) -> None:
        self.plant.close()

    def hold(self, heave_m: float = 0.0, roll_rad: float = 0.0) -> None:
        """Put the chassis at design pose + ``heave_m`` (up) and ``roll_rad`` about the ground x axis."""
        c = self.plant.client
        q_roll = c.getQuaternionFromEuler((roll_rad, 0.0, 0.0))
        # Roll about the reference frame's x axis (on the ground at mid-track), then heave.
        ref_pos = (self._ref_pos[0], self._ref_pos[1], self._ref_pos[2] + heave_m)
        pos, orn = c.multiplyTransforms(ref_pos, self._ref_orn, (0.0, 0.0, 0.0), q_roll)
        self._pose = c.multiplyTransforms(pos, orn, self.plant._inertial_pos, self.plant._inertial_orn)
        self._reimpose()

    def _reimpose(self) -> None:
        c, body = self.plant.client, self.plant.body
        c.resetBasePositionAndOrientation(body, *self._pose)
        self.plant._sense()

    def settle(self) -> None:
        """Step until the wheels are at rest on their pads."""
        p = self.plant
        n_min = int(round(SETTLE_MIN_S / p.dt))
        n_max = int(round(SETTLE_MAX_S / p.dt))
        for k in range(n_max):
            p.step()
            if k >= n_min and max(abs(r) for r in p.travel_rate) < SETTLE_RATE:
                break
        p.update_outputs()

    def steer(self, hand_wheel_rad: float) -> None:
        self.plant.inputs[catalog.get("steering_wheel_angle").name] = hand_wheel_rad


def _fit(x, y):
    """Least-squares slope and intercept."""
    slope, intercept = np.polyfit(np.asarray(x, float), np.asarray(y, float), 1)
    return float(slope), float(intercept)


def _bounce(vehicle, axle: str, points: int) -> KCResult:
    test = f"bounce-{axle}"
    lo, hi = SEED_RANGES[test]["deflection_m"]
    corners = ("fl", "fr") if axle == "front" else ("rl", "rr")
    rig = Rig(vehicle)
    try:
        p = rig.plant
        ids = [catalog.CORNERS.index(c) for c in corners]
        # Body heave that puts the wheel travel at z (the stiff pads add about 1 %);
        # corrected per point by secant steps.
        heave = []
        rows = []
        for z in np.linspace(lo, hi, points):
            h = -z * 1.01
            for _ in range(3):
                rig.hold(heave_m=h)
                rig.settle()
                zm = float(np.mean([p.travel[i] for i in ids]))
                if abs(zm - z) < 5e-4:
                    break
                h -= (z - zm) * 1.01
            heave.append(h)
            o = p.outputs
            rows.append([o[catalog.corner(stem, c)] for stem in
                         ("suspension_deflection", "wheel_load_change", "road_wheel_angle", "camber_angle")
                         for c in corners])
        kt = rig.tire_stiffness  # the real tire, in series for the ride frequency
    finally:
        rig.close()
    a = np.array(rows)
    cols = {}
    for k, stem in enumerate(("suspension_deflection", "wheel_load_change", "road_wheel_angle", "camber_angle")):
        for j, c in enumerate(corners):
            cols[catalog.corner(stem, c)] = a[:, 2 * k + j]
    z = 0.5 * (a[:, 0] + a[:, 1])
    f = 0.5 * (a[:, 2] + a[:, 3])
    near = np.abs(z) <= 0.03
    rate, _ = _fit(z[near], f[near])
    steer_l, _ = _fit(z, a[:, 4])
    camber_l, _ = _fit(z, a[:, 6])
    steer_r, _ = _fit(z, a[:, 5])
    camber_r, _ = _fit(z, a[:, 7])
    sprung = p.mass.static_spring_force[corners[0]] / p.gravity
    figures = {
        "wheel_rate_at_design_n_m": rate,
        "ride_frequency_hz": math.sqrt(rate * kt / (rate + kt) / sprung) / (2.0 * math.pi),
        "bump_steer_gradient_deg_m": {corners[0]: steer_l / DEG, corners[1]: steer_r / DEG},
        "bump_camber_gradient_deg_m": {corners[0]: camber_l / DEG, corners[1]: camber_r / DEG},
        "max_force_change_n": float(np.max(f)),
        "min_force_change_n": float(np.min(f)),
        "deflection_range_m": [float(np.min(z)), float(np.max(z))],
    }
    return KCResult(test, cols, figures)


def _roll(vehicle, axle: str, points: int) -> KCResult:
    test = f"roll-{axle}"
    lo, hi = SEED_RANGES[test]["roll_deg"]
    corners = ("fl", "fr") if axle == "front" else ("rl", "rr")
    moment_name = catalog.get(f"axle_roll_moment_{axle}").name
    rig = Rig(vehicle)
    try:
        p = rig.plant
        ids = [catalog.CORNERS.index(c) for c in corners]
        rows = []
        for phi in np.linspace(lo, hi, points) * DEG:
            rig.hold(roll_rad=float(phi))
            rig.settle()
            o = p.outputs
            # Moment of the vertical pad loads about the rig's roll line (ground, mid-track);
            # zero at rest by symmetry.
            moment = -sum((p._cp[i][1] - rig.roll_line_y) * p.fz[i] for i in ids)
            rows.append([o["roll_angle"], moment]
                        + [o[catalog.corner(stem, c)] for stem in
                           ("road_wheel_angle", "camber_angle", "suspension_deflection") for c in corners])
    finally:
        rig.close()
    a = np.array(rows)
    cols = {catalog.get("roll_angle").name: a[:, 0], moment_name: a[:, 1]}
    for k, stem in enumerate(("road_wheel_angle", "camber_angle", "suspension_deflection")):
        for j, c in enumerate(corners):
            cols[catalog.corner(stem, c)] = a[:, 2 + 2 * k + j]
    roll = a[:, 0]
    near = np.abs(roll) <= 2.0 * DEG
    rate, _ = _fit(roll[near] / DEG, a[near, 1])
    steer = {c: _fit(roll / DEG, a[:, 2 + j] / DEG)[0] for j, c in enumerate(corners)}
    camber = {c: _fit(roll / DEG, a[:, 4 + j] / DEG)[0] for j, c in enumerate(corners)}
    mean_steer = 0.5 * (a[:, 2] + a[:, 3])
    mean_lean = 0.5 * (a[:, 4] - a[:, 5])  # + with the tops leaning left, as the body rolls right down
    figures = {
        "roll_stiffness_n_m_deg": rate,
        "roll_steer_gradient_deg_deg": _fit(roll / DEG, mean_steer / DEG)[0],
        "roll_camber_gradient_deg_deg": _fit(roll / DEG, mean_lean / DEG)[0],
        "roll_steer_gradient_per_wheel_deg_deg": steer,
        "roll_camber_gradient_per_wheel_deg_deg": camber,
        "max_moment_n_m": float(np.max(a[:, 1])),
        "min_moment_n_m": float(np.min(a[:, 1])),
    }
    return KCResult(test, cols, figures)


def _steering_ratio(vehicle, points: int) -> KCResult:
    lo, hi = SEED_RANGES["steering-ratio"]["hand_wheel_deg"]
    rig = Rig(vehicle)
    try:
        p = rig.plant
        rig.hold()
        rows = []
        for hw in np.linspace(lo, hi, points) * DEG:
            rig.steer(float(hw))
            rig.settle()
            o = p.outputs
            rows.append([o["steering_wheel_angle"], o["road_wheel_angle_fl"], o["road_wheel_angle_fr"]])
    finally:
        rig.close()
    a = np.array(rows)
    cols = {"steering_wheel_angle": a[:, 0], "road_wheel_angle_fl": a[:, 1], "road_wheel_angle_fr": a[:, 2]}
    mean = 0.5 * (a[:, 1] + a[:, 2])
    ratio, offset = _fit(mean / DEG, a[:, 0] / DEG)
    figures = {
        "steering_ratio": ratio,
        "offset_deg": offset,
        "steering_ratio_fl": _fit(a[:, 1] / DEG, a[:, 0] / DEG)[0],
        "steering_ratio_fr": _fit(a[:, 2] / DEG, a[:, 0] / DEG)[0],
        "seed_model_ratio": SEED_RANGES["steering-ratio"]["ratio"],
        "seed_measured_ratio": SEED_RANGES["steering-ratio"]["measured_ratio"],
        # what the vehicle file says the plant's ratio is (use_ratio picks which), to hold the rig against
        "stated_ratio": (vehicle.steering.overall_ratio_measured if vehicle.steering.use_ratio == "measured"
                         else vehicle.steering.overall_ratio_model),
    }
    return KCResult("steering-ratio", cols, figures)


def run_test(vehicle, test: str, points: int | None = None) -> KCResult:
    """Run one rig test on ``vehicle`` (a :class:`plant.vehicle.Vehicle`)."""
    if test == "bounce-front":
        return _bounce(vehicle, "front", points or 26)
    if test == "bounce-rear":
        return _bounce(vehicle, "rear", points or 21)
    if test == "roll-front":
        return _roll(vehicle, "front", points or 21)
    if test == "roll-rear":
        return _roll(vehicle, "rear", points or 21)
    if test == "steering-ratio":
        return _steering_ratio(vehicle, points or 36)
    raise ValueError(f"unknown K&C test {test!r}; one of {', '.join(TESTS)}")
