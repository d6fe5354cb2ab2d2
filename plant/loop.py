"""The plant's per-step arithmetic, compiled (numba): corner kinematics, slips, tires, forces.

:class:`plant.plant.Plant` keeps the engine calls, the hook points and the
bookkeeping in Python and hands the float work of a step to these kernels.
They read and write the plant's preallocated per-corner buffers in place
(one float64 array ``buf[ROW, corner]``; ``plant.fy`` etc. are row views of
it, so a mechanism writing ``plant.fy[i]`` writes what the next kernel reads)
and allocate nothing.

Results are the same bits as the plain-Python loop they replace: no
fastmath (no reassociation, no fused multiply-add), every expression in the
same order, and ``math`` functions from the same libm. Compiled once per
machine (``cache=True``: the machine code is kept in ``__pycache__``).

Stages (the hook points of :mod:`plant.hooks` sit between them):

- :func:`actuate`: brake pressures from the commands, damper velocities and
  forces (passive curves or the semi-active commands);
- :func:`corner_forces`: linearly implicit wheel spin, travel-joint forces,
  the tire wrench on the chassis;
- :func:`body`: chassis axes, road-plane heading, divergence check;
- :func:`corners`: tables, wheel centres, normal loads, contact points, slips;
- :func:`tires`: the four Magic Formula evaluations;
- :func:`sense`: ``body`` + ``corners`` + ``tires`` in one call (no hooks between).
"""

from __future__ import annotations

import math

from numba import njit

from plant.suspension import (ARB_DISP, ARB_RATIO, CAMBER2, CP_DX, CP_DY, DAMPER_RATIO, KNUCKLE_PITCH, N1, N2,
                              SPRING_Q, STEER2, WC_DY)
from plant.tire import mf_forces

# Rows of the per-corner buffer ``buf[row, corner]`` (Plant exposes each as an attribute).
ROWS = ("travel", "travel_rate", "wheel_speed", "steer", "camber", "steer_compliance", "inclination",
        "fz", "fx", "fy", "mz", "slip_angle", "slip_ratio", "vx_wheel", "vy_wheel", "rolling_radius",
        "damper_force", "damper_velocity", "damper_displacement", "brake_pressure", "brake_pressure_command",
        "drive_torque", "fx_applied", "heading_x", "heading_y", "fx_slope", "wheel_torque")
(TRAVEL, TRAVEL_RATE, WHEEL_SPEED, STEER, CAMBER, STEER_COMPLIANCE, INCLINATION, FZ, FX, FY, MZ, SLIP_ANGLE,
 SLIP_RATIO, VX_WHEEL, VY_WHEEL, ROLLING_RADIUS, DAMPER_FORCE, DAMPER_VELOCITY, DAMPER_DISPLACEMENT,
 BRAKE_PRESSURE, BRAKE_PRESSURE_COMMAND, DRIVE_TORQUE, FX_APPLIED, HEADING_X, HEADING_Y, FX_SLOPE,
 WHEEL_TORQUE) = range(len(ROWS))

# Columns of the per-corner constants ``cpar[corner, col]``.
PARAMS = ("brake_gain", "mu_on", "spin_inertia_dt", "ysign", "wc_x", "wc_y", "wc_z", "t0", "t_inv", "nt",
          "k_inv", "nk", "r0", "r_inv", "nr", "arb_rate")
(P_BRAKE_GAIN, P_MU_ON, P_SPIN_INERTIA_DT, P_YSIGN, P_WC_X, P_WC_Y, P_WC_Z, P_T0, P_T_INV, P_NT, P_K_INV, P_NK,
 P_R0, P_R_INV, P_NR, P_ARB_RATE) = range(len(PARAMS))

# Plant-wide constants ``glob[k]``.
GLOBALS = ("r0", "kz", "cz", "re0", "rea", "reb", "rec", "vlow", "w0", "kx_per_n")
G_R0, G_KZ, G_CZ, G_RE0, G_REA, G_REB, G_REC, G_VLOW, G_W0, G_KXN = range(len(GLOBALS))


# --------------------------------------------------------------------------- step: actuators, dampers, forces


@njit(cache=True)
def _piecewise(x, y, slope, n, v):
    # plant.curves.PiecewiseLinear.__call__ (bisect_right, end segments extended).
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if v < x[mid]:
            hi = mid
        else:
            lo = mid + 1
    i = lo - 1
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    return y[i] + slope[i] * (v - x[i])


@njit(cache=True)
def actuate(buf, b1, p0, p1, p2, p3, semi, d0, d1, d2, d3, dmp_x, dmp_y, dmp_s, dmp_n):
    """Brake pressures ``max(command, 0)`` (Pa) and damper velocity and force per corner.

    ``d0..d3``: the semi-active damper force commands (used when ``semi``).
    Damper curves: ``dmp_*[corner, branch]`` with branch 0 bump, 1 rebound.
    """
    for i in range(4):
        p = p0 if i == 0 else (p1 if i == 1 else (p2 if i == 2 else p3))
        p = p if p > 0.0 else 0.0
        buf[BRAKE_PRESSURE_COMMAND, i] = p
        buf[BRAKE_PRESSURE, i] = p
    for i in range(4):
        vd = b1[i, DAMPER_RATIO] * buf[TRAVEL_RATE, i]
        buf[DAMPER_VELOCITY, i] = vd
        if semi:
            buf[DAMPER_FORCE, i] = d0 if i == 0 else (d1 if i == 1 else (d2 if i == 2 else d3))
        elif vd >= 0.0:
            buf[DAMPER_FORCE, i] = _piecewise(dmp_x[i, 0], dmp_y[i, 0], dmp_s[i, 0], dmp_n[i, 0], vd)
        else:
            buf[DAMPER_FORCE, i] = -_piecewise(dmp_x[i, 1], dmp_y[i, 1], dmp_s[i, 1], dmp_n[i, 1], -vd)


@njit(cache=True)
def corner_forces(buf, b1, cp, R, pos, td, torques, cpar, glob):
    """Wheel spin (linearly implicit), travel-joint forces into ``torques[0:8]``; returns the
    chassis wrench ``(fx, fy, fz, mx, my, mz)`` (world axes, N and N*m about the chassis CG)."""
    ex0, ex1, ex2 = R[0], R[3], R[6]
    ey0, ey1, ey2 = R[1], R[4], R[7]
    ez0, ez1, ez2 = R[2], R[5], R[8]
    cgx, cgy, cgz = pos[0], pos[1], pos[2]
    w0 = glob[G_W0]
    vlow = glob[G_VLOW]
    sfx = sfy = sfz = smx = smy = smz = 0.0
    for i in range(4):
        buf[DRIVE_TORQUE, i] = td
        tmax = cpar[i, P_BRAKE_GAIN] * buf[BRAKE_PRESSURE, i]
        if tmax > 0.0:
            th = math.tanh(buf[WHEEL_SPEED, i] / w0)
            tb = -tmax * th
            bd = tmax / w0 * (1.0 - th * th)
        else:
            tb = bd = 0.0
        re = buf[ROLLING_RADIUS, i]
        vx = buf[VX_WHEEL, i]
        vv = vx if vx > vlow else (-vx if -vx > vlow else vlow)
        # Slip stiffness bound times R_e / V: dFx per rad/s of wheel speed.
        kw = buf[FX_SLOPE, i] * re / vv
        idt = cpar[i, P_SPIN_INERTIA_DT]
        fx0 = buf[FX, i]
        # wheel_torque: extra spin torque from mechanisms (rolling resistance), inside the implicit update.
        dw = (td + tb + buf[WHEEL_TORQUE, i] - re * fx0) / (idt + kw * re + bd)
        fxw = fx0 + kw * dw
        buf[FX_APPLIED, i] = fxw
        torques[4 + i] = idt * dw
        # Tire force in world axes (wheel heading, lateral, up) at the contact point.
        hx, hy = buf[HEADING_X, i], buf[HEADING_Y, i]
        fyw = buf[FY, i]
        gx = fxw * hx - fyw * hy
        gy = fxw * hy + fyw * hx
        gz = buf[FZ, i]
        # Travel joint: spring + damper, plus the tire force's share along the joint
        # (the force is moved onto the chassis below) and the jacking/anti-pitch term
        # F . d(r_contact)/dz beyond the joint direction; the knuckle takes the brake
        # torque's reaction, which works on its pitch (anti-dive). The wheel's spin is
        # absolute, so the drive and the road's torques do not (they are the body's).
        cdx, cdy = b1[i, CP_DX], b1[i, CP_DY]
        torques[i] = (gx * (ez0 + ex0 * cdx + ey0 * cdy)
                      + gy * (ez1 + ex1 * cdx + ey1 * cdy)
                      + gz * (ez2 + ex2 * cdx + ey2 * cdy)
                      - (tb - bd * dw) * b1[i, KNUCKLE_PITCH]
                      - b1[i, SPRING_Q] - buf[DAMPER_FORCE, i] * b1[i, DAMPER_RATIO])
        rx, ry = cp[i, 0] - cgx, cp[i, 1] - cgy
        sfx += gx
        sfy += gy
        sfz += gz
        smx += ry * gz + cgz * gy
        smy -= cgz * gx + rx * gz
        smz += rx * gy - ry * gx + buf[MZ, i]
    for a in range(2):
        l, r = 2 * a, 2 * a + 1
        f_link = cpar[l, P_ARB_RATE] * (b1[l, ARB_DISP] - b1[r, ARB_DISP])
        torques[l] -= f_link * b1[l, ARB_RATIO]
        torques[r] += f_link * b1[r, ARB_RATIO]
    return (sfx, sfy, sfz, smx, smy, smz)


# --------------------------------------------------------------------------- sensing


@njit(cache=True)
def body(m, rit, R, v, w, js_pos, js_vel, limits):
    """Chassis axes ``R`` (row-major world <- body) from the inertial frame's matrix ``m``.

    Returns ``(ok, cos heading, sin heading, roll)``; ``ok`` False: a non-finite or
    runaway state (nothing else is computed; the caller names it).
    """
    vm, wm, sm = limits[0], limits[1], limits[2]
    if not (-vm < v[0] < vm and -vm < v[1] < vm and -vm < v[2] < vm
            and -wm < w[0] < wm and -wm < w[1] < wm and -wm < w[2] < wm
            and -sm < js_vel[4] < sm and -sm < js_vel[5] < sm and -sm < js_vel[6] < sm and -sm < js_vel[7] < sm
            and -1.0 < js_pos[0] < 1.0 and -1.0 < js_pos[1] < 1.0 and -1.0 < js_pos[2] < 1.0
            and -1.0 < js_pos[3] < 1.0):
        return False, 1.0, 0.0, 0.0
    for r in (0, 3, 6):
        m0, m1, m2 = m[r], m[r + 1], m[r + 2]
        R[r] = m0 * rit[0] + m1 * rit[3] + m2 * rit[6]
        R[r + 1] = m0 * rit[1] + m1 * rit[4] + m2 * rit[7]
        R[r + 2] = m0 * rit[2] + m1 * rit[5] + m2 * rit[8]
    n = math.sqrt(R[0] * R[0] + R[3] * R[3])
    ch, sh = R[0] / n, R[3] / n
    return True, ch, sh, math.atan2(R[7], R[8])


@njit(cache=True)
def _lookup(i, travel, rack, b, cpar, tab1, tab2):
    # plant.suspension.CornerTables.lookup: the 1-D table, then steer and camber.
    c = cpar[i]
    t1 = tab1[i]
    u = (travel - c[P_T0]) * c[P_T_INV]
    k = int(u) if u > 0.0 else 0
    nt = int(c[P_NT])
    if k > nt - 2:
        k = nt - 2
    f = u - k
    g = 1.0 - f
    a = k * N1
    bb = a + N1
    for q in range(N1):
        b[i, q] = g * t1[a + q] + f * t1[bb + q]
    u = (travel - c[P_T0]) * c[P_K_INV]
    k = int(u) if u > 0.0 else 0
    nk = int(c[P_NK])
    if k > nk - 2:
        k = nk - 2
    fu = u - k
    t2 = tab2[i]
    nr = int(c[P_NR])
    if nr == 1:
        a = k * N2
        g = 1.0 - fu
        b[i, N1] = g * t2[a] + fu * t2[a + 2]
        b[i, N1 + 1] = g * t2[a + 1] + fu * t2[a + 3]
        return
    vr = (rack - c[P_R0]) * c[P_R_INV]
    j = int(vr) if vr > 0.0 else 0
    if j > nr - 2:
        j = nr - 2
    fv = vr - j
    k00 = (k * nr + j) * N2
    k10 = k00 + nr * N2
    w00 = (1.0 - fu) * (1.0 - fv)
    w01 = (1.0 - fu) * fv
    w10 = fu * (1.0 - fv)
    w11 = fu * fv
    b[i, N1] = w00 * t2[k00] + w01 * t2[k00 + 2] + w10 * t2[k10] + w11 * t2[k10 + 2]
    b[i, N1 + 1] = w00 * t2[k00 + 1] + w01 * t2[k00 + 3] + w10 * t2[k10 + 1] + w11 * t2[k10 + 3]


@njit(cache=True)
def corners(pos, v, w, js_pos, js_vel, R, ch, sh, roll, buf, b1, cp, cpar, glob, tab1, tab2):
    """Tables, wheel centres, normal loads, headings, contact points and slips of the four corners."""
    vlow = glob[G_VLOW]
    r0, kz, cz = glob[G_R0], glob[G_KZ], glob[G_CZ]
    re0, rea, reb, rec = glob[G_RE0], glob[G_REA], glob[G_REB], glob[G_REC]
    R0, R1, R2, R3, R4, R5, R6, R7, R8 = R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]
    px0, py0, pz0 = pos[0], pos[1], pos[2]
    v0, v1, v2 = v[0], v[1], v[2]
    w0, w1, w2 = w[0], w[1], w[2]
    rack = js_pos[8]
    for i in range(4):
        z, zd = js_pos[i], js_vel[i]
        buf[TRAVEL, i] = z
        buf[TRAVEL_RATE, i] = zd
        om = js_vel[4 + i]
        buf[WHEEL_SPEED, i] = om
        _lookup(i, z, rack, b1, cpar, tab1, tab2)
        delta = b1[i, STEER2] + buf[STEER_COMPLIANCE, i]
        buf[STEER, i] = delta
        ys = cpar[i, P_YSIGN]
        camber = b1[i, CAMBER2] - ys * roll
        buf[CAMBER, i] = camber
        gam = -ys * camber  # ISO inclination: + top leaning to the right
        buf[INCLINATION, i] = gam
        # Wheel centre: design point (lateral shift from the table) moved by the travel,
        # rigid with the body otherwise; its velocity from the body's and the travel rate.
        ox, oy, oz = cpar[i, P_WC_X], cpar[i, P_WC_Y], cpar[i, P_WC_Z]
        oy += b1[i, WC_DY]
        oz += z
        rx = R0 * ox + R1 * oy + R2 * oz
        ry = R3 * ox + R4 * oy + R5 * oz
        rz = R6 * ox + R7 * oy + R8 * oz
        px, py, pz = px0 + rx, py0 + ry, pz0 + rz
        kvx = v0 + w1 * rz - w2 * ry + zd * R2
        kvy = v1 + w2 * rx - w0 * rz + zd * R5
        kvz = v2 + w0 * ry - w1 * rx + zd * R8
        # Normal load from the height above the road along the wheel plane.
        defl = r0 - pz * (1.0 + 0.5 * camber * camber)  # 1/cos(camber) to 2nd order
        load = kz * defl - cz * kvz if defl > 0.0 else 0.0
        if load < 0.0:
            load = 0.0
        buf[FZ, i] = load
        # Slip-stiffness bound for the implicit spin update (a slip-lag mechanism may scale it).
        buf[FX_SLOPE, i] = glob[G_KXN] * load * cpar[i, P_MU_ON]
        # Wheel heading in the road plane.
        cd, sd = math.cos(delta), math.sin(delta)
        ex = ch * cd - sh * sd
        ey = sh * cd + ch * sd
        buf[HEADING_X, i] = ex
        buf[HEADING_Y, i] = ey
        # Contact point: below the wheel centre, shifted across by the inclination.
        lat = pz * gam
        cx = px - ey * lat
        cy = py + ex * lat
        cp[i, 0] = cx
        cp[i, 1] = cy
        # Slip velocity at the contact point: the point moving with the knuckle, plus
        # its kinematic path d(r_contact)/dz times the travel rate.
        qx, qy = cx - px, cy - py
        pdx, pdy = b1[i, CP_DX] * zd, b1[i, CP_DY] * zd
        vcx = kvx - w1 * pz - w2 * qy + R0 * pdx + R1 * pdy
        vcy = kvy + w2 * qx + w0 * pz + R3 * pdx + R4 * pdy
        vxw = vcx * ex + vcy * ey
        vyw = vcy * ex - vcx * ey
        buf[VX_WHEEL, i] = vxw
        buf[VY_WHEEL, i] = vyw
        vv = vxw if vxw > vlow else (-vxw if -vxw > vlow else vlow)
        re = re0 - rea * math.atan(reb * load) - rec * load
        buf[ROLLING_RADIUS, i] = re
        buf[SLIP_ANGLE, i] = math.atan(vyw / vv)
        buf[SLIP_RATIO, i] = (om * re - vxw) / vv


@njit(cache=True)
def tires(buf, tire_c):
    """Magic Formula forces of the four tires (constants ``tire_c[corner]``) into fx, fy, mz."""
    for i in range(4):
        fx, fy, mz = mf_forces(tire_c[i], buf[FZ, i], buf[SLIP_RATIO, i], buf[SLIP_ANGLE, i], buf[INCLINATION, i])
        buf[FX, i] = fx
        buf[FY, i] = fy
        buf[MZ, i] = mz


@njit(cache=True)
def sense(m, rit, R, pos, v, w, js_pos, js_vel, limits, buf, b1, cp, cpar, glob, tab1, tab2, tire_c):
    """:func:`body`, :func:`corners` and :func:`tires` in one call; returns what ``body`` does."""
    ok, ch, sh, roll = body(m, rit, R, v, w, js_pos, js_vel, limits)
    if ok:
        corners(pos, v, w, js_pos, js_vel, R, ch, sh, roll, buf, b1, cp, cpar, glob, tab1, tab2)
        tires(buf, tire_c)
    return ok, ch, sh, roll
