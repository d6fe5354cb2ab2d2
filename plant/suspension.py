"""Per-corner suspension tables for the step loop.

The double A-arm geometry is solved once, at plant build, by
:mod:`plant.kinematics` (loop closure from the hard points); this module turns
those solutions and the vehicle file's force elements into two compact
tables per corner that the 1 ms loop reads with plain float arithmetic:

- a 2-D table over (wheel travel, rack travel) of road-wheel steer and camber
  (relative to the body), because bump steer and camber change with the rack
  position on the steered axle (a 1-D table on the rear axle);
- a 1-D table over wheel travel of everything else: the wheel-centre's
  lateral shift from its design position, the contact point's x and y motion per
  wheel travel (slip velocity and jacking: the roll centre), the generalised
  spring force (static preload included), the damper motion ratio and
  displacement, the anti-roll-bar drop-link displacement and ratio, and the
  knuckle's pitch per travel (about the spin axis): the brake torque's
  reaction works on it (an outboard brake's anti-dive, which the contact
  path alone leaves out).

Generalised forces: the corner's one DOF is the wheel travel ``z`` (+ bump);
a strut force ``F`` along a strut whose compression is ``s(z)`` acts on it
as ``F ds/dz`` (virtual work), so the tables carry ``ds/dz`` from the
geometry rather than a constant motion ratio.

Grids are uniform, so a lookup is one index computation and a few
multiply-adds; outside the grid the end cell is extended linearly. The step
loop's lookup of both tables is compiled (:func:`plant.loop._lookup`, the
same arithmetic as :meth:`CornerTables.lookup1` and
:meth:`CornerTables.steer_camber`).
"""

from __future__ import annotations

import functools

from plant import kinematics as K
from plant.curves import DamperCharacteristic, PiecewiseLinear

# 1-D table layout (per grid point, interleaved).
WC_DY, CP_DX, CP_DY, SPRING_Q, DAMPER_RATIO, ARB_DISP, ARB_RATIO, KNUCKLE_PITCH = range(8)
N1 = 8
# 2-D table layout.
STEER, CAMBER = 0, 1
N2 = 2
# The merged lookup buffer: the 1-D quantities, then steer and camber.
STEER2, CAMBER2 = N1, N1 + 1
NBUF = N1 + 2

TRAVEL_RANGE = (-0.14, 0.18)  # m; covers the K&C sweeps and the bump stops with margin
RACK_RANGE = (-K.RACK_TABLE_LIMIT_M, K.RACK_TABLE_LIMIT_M)  # m; about +-470 deg of hand wheel
KIN_TRAVEL_STEP = 0.01  # m, loop-closure grid
KIN_RACK_STEP = 0.005  # m
FINE_TRAVEL_STEP = 0.002  # m, 1-D force table grid (resolves the bump-stop kinks)


@functools.lru_cache(maxsize=16)
def _curves(axle: K.AxleKinematics, side: str) -> K.CornerCurves:
    # Solving the loops is the slow part of a plant build (a fraction of a
    # second per steered corner); the same geometry is solved once per process.
    return K.build_corner_curves(axle, side, travel_range=TRAVEL_RANGE, travel_step=KIN_TRAVEL_STEP,
                                 rack_range=RACK_RANGE, rack_step=KIN_RACK_STEP)


@functools.lru_cache(maxsize=16)
def _travel_rows(axle: K.AxleKinematics, side: str) -> tuple:
    """Per point of the fine travel grid: the 1-D table's geometric quantities (all but the spring
    force), the strut compression from design (m) and the spring's ratio ds/dz."""
    curves = _curves(axle, side)
    Q = K.Q
    v0 = lambda q, t: curves.value(Q[q], t, 0.0)  # noqa: E731 - local shorthand
    ysign = 1.0 if side == "left" else -1.0
    wc0_y, spring_len0, arb0 = v0("wheel_centre_y", 0.0), v0("spring_length", 0.0), v0("arb_link_z", 0.0)
    t_lo, t_hi = TRAVEL_RANGE
    nt = int(round((t_hi - t_lo) / FINE_TRAVEL_STEP)) + 1
    rows = []
    for i in range(nt):
        t = t_lo + i * FINE_TRAVEL_STEP
        # The knuckle's pitch (about +y) per travel: the knuckle-fixed point at the patch, R below the
        # centre, moves -R dtheta/dz further along x than the centre.
        knuckle_pitch = (v0("wheel_centre_dx", t) - v0("brake_dx", t)) / (v0("wheel_centre_z", t) - v0("contact_z", t))
        geometry = (v0("wheel_centre_y", t) - wc0_y, v0("contact_dx", t), ysign * v0("contact_dy", t),
                    v0("damper_ratio", t), v0("arb_link_z", t) - arb0, v0("arb_ratio", t), knuckle_pitch)
        rows.append((tuple(float(x) for x in geometry), spring_len0 - v0("spring_length", t), v0("spring_ratio", t)))
    return tuple(rows)


class CornerTables:
    """Everything the step loop needs from one corner's geometry and force elements.

    Parameters
    ----------
    axle_kinematics : plant.kinematics.AxleKinematics
    side : {"left", "right"}
    spring : PiecewiseLinear
        Strut spring force change (N) from the design force against strut
        compression from the design length (m).
    static_wheel_force : float
        Generalised spring force at design (N): the sprung load of the corner.
    damper : DamperCharacteristic
    """

    __slots__ = ("side", "ysign", "t0", "t_inv", "nt", "tab1", "r0", "r_inv", "nr", "tab2", "k_inv", "nk",
                 "curves", "damper", "wheel_centre", "design_spring_ratio", "design_damper_ratio",
                 "design_arb_ratio", "_damper_len0", "_q_damper_length")

    def __init__(self, axle_kinematics: K.AxleKinematics, side: str, spring: PiecewiseLinear,
                 static_wheel_force: float, damper: DamperCharacteristic):
        self.side = side
        self.ysign = 1.0 if side == "left" else -1.0
        curves = _curves(axle_kinematics, side)
        self.curves = curves
        self.damper = damper
        Q = K.Q
        v0 = lambda q, t: curves.value(Q[q], t, 0.0)  # noqa: E731 - local shorthand
        wc0 = (v0("wheel_centre_x", 0.0), v0("wheel_centre_y", 0.0), v0("wheel_centre_z", 0.0))
        self.wheel_centre = wc0
        self._damper_len0 = v0("damper_length", 0.0)
        self._q_damper_length = Q["damper_length"]
        self.design_spring_ratio = v0("spring_ratio", 0.0)
        self.design_damper_ratio = v0("damper_ratio", 0.0)
        self.design_arb_ratio = v0("arb_ratio", 0.0)
        strut_static = static_wheel_force / self.design_spring_ratio

        # 1-D table on the fine travel grid: the geometry's rows (once per geometry), the spring force
        # from this vehicle's preload.
        tab1 = []
        for row, s, ratio in _travel_rows(axle_kinematics, side):
            force = (strut_static + spring(s)) * ratio
            tab1 += (row[0], row[1], row[2], float(force), row[3], row[4], row[5], row[6])
        nt = len(tab1) // N1
        self.t0, self.t_inv, self.nt, self.tab1 = TRAVEL_RANGE[0], 1.0 / FINE_TRAVEL_STEP, nt, tab1

        # 2-D (travel x rack) table of steer and camber on the loop-closure grid.
        self.nr = curves.n_rack
        self.r0 = curves.rack_min
        self.r_inv = 1.0 / curves.rack_step
        n2 = curves.n_travel * curves.n_rack
        tab2 = [0.0] * (n2 * N2)
        st, cb = curves.values[Q["steer"]], curves.values[Q["camber"]]
        for k in range(n2):
            tab2[k * N2 + STEER] = st[k]
            tab2[k * N2 + CAMBER] = cb[k]
        self.tab2 = tab2
        self.k_inv = 1.0 / curves.travel_step
        self.nk = curves.n_travel

    # ------------------------------------------------------------------ lookups

    def lookup1(self, travel: float, out: list) -> None:
        """Write the 1-D quantities at ``travel`` (m) into ``out[0:N1]``."""
        u = (travel - self.t0) * self.t_inv
        i = int(u) if u > 0.0 else 0
        if i > self.nt - 2:
            i = self.nt - 2
        f = u - i
        g = 1.0 - f
        tab = self.tab1
        a = i * N1
        b = a + N1
        out[0] = g * tab[a] + f * tab[b]
        out[1] = g * tab[a + 1] + f * tab[b + 1]
        out[2] = g * tab[a + 2] + f * tab[b + 2]
        out[3] = g * tab[a + 3] + f * tab[b + 3]
        out[4] = g * tab[a + 4] + f * tab[b + 4]
        out[5] = g * tab[a + 5] + f * tab[b + 5]
        out[6] = g * tab[a + 6] + f * tab[b + 6]
        out[7] = g * tab[a + 7] + f * tab[b + 7]

    def damper_displacement(self, travel: float) -> float:
        """Damper compression from its design length (m) at ``travel`` (outputs only)."""
        return self._damper_len0 - self.curves.value(self._q_damper_length, travel, 0.0)
    def steer_camber(self, travel: float, rack: float, out: list) -> None:
        """Write road-wheel steer and camber (rad, body-relative) into ``out[0:2]``."""
        u = (travel - self.t0) * self.k_inv
        i = int(u) if u > 0.0 else 0
        if i > self.nk - 2:
            i = self.nk - 2
        fu = u - i
        tab = self.tab2
        nr = self.nr
        if nr == 1:
            a = i * N2
            b = a + N2
            g = 1.0 - fu
            out[0] = g * tab[a] + fu * tab[b]
            out[1] = g * tab[a + 1] + fu * tab[b + 1]
            return
        v = (rack - self.r0) * self.r_inv
        j = int(v) if v > 0.0 else 0
        if j > nr - 2:
            j = nr - 2
        fv = v - j
        k00 = (i * nr + j) * N2
        k01 = k00 + N2
        k10 = k00 + nr * N2
        k11 = k10 + N2
        w00 = (1.0 - fu) * (1.0 - fv)
        w01 = (1.0 - fu) * fv
        w10 = fu * (1.0 - fv)
        w11 = fu * fv
        out[0] = w00 * tab[k00] + w01 * tab[k01] + w10 * tab[k10] + w11 * tab[k11]
        out[1] = w00 * tab[k00 + 1] + w01 * tab[k01 + 1] + w10 * tab[k10 + 1] + w11 * tab[k11 + 1]


def spring_curve(spring) -> PiecewiseLinear:
    """Strut spring curve from a :class:`plant.vehicle.SpringCurve`."""
    return PiecewiseLinear(spring.deflection_m, spring.force_n)


def damper_curve(damper) -> DamperCharacteristic:
    """Strut damper characteristic from a :class:`plant.vehicle.DamperCurve`."""
    return DamperCharacteristic(damper.bump_velocity_m_s, damper.bump_force_n,
                                damper.rebound_velocity_m_s, damper.rebound_force_n)
