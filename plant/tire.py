"""Magic Formula tire: PAC2002 (MF-Tyre 5.2 style) steady-state forces and moments.

One :class:`MagicFormulaTire` turns the contact-patch state of one wheel
(normal load, slip ratio, slip angle, inclination angle) into the
longitudinal force, lateral force and aligning moment, with the equations of
the PAC2002 tire property file format (Pacejka, *Tire and Vehicle Dynamics*,
2nd ed. 2006, sect. 4.3.2, the MF-Tyre 5.x equations; the same equations as
the MSC Adams PAC2002 model): pure slip, combined slip through the weighting
functions G, load sensitivity, camber, the aligning moment from pneumatic
trail and residual moment, and every scaling factor. Coefficients come from a
TOML tire property file (``datasets/tires/``) with the .tir names as keys,
loaded by :meth:`TireParams.load`.

Axes and signs: TYDEX/ISO 8855 wheel axes W (x forward along the wheel
heading in the road plane, y left, z up), forces on the tire from the road:

- slip angle ``alpha = atan(vy / |vx|)`` of the contact point, in rad;
  a positive alpha gives a NEGATIVE lateral force (``Fy ~ -K_ya * alpha``;
  the file has PKY1 < 0, which :class:`LateralParams` enforces);
- slip ratio ``kappa = -(vx - omega * R_e) / |vx|``, + driving (Fx > 0);
- inclination angle ``gamma`` (argument ``camber``): the angle of the wheel
  plane from the vertical, POSITIVE FOR A RIGHT-HAND ROTATION ABOUT x_W, i.e.
  with the top of the wheel leaning toward -y (to the right, seen from
  behind). That is the sign the .tir data implies: with PKY1 < 0 the file's
  PHY3 > 0 and PVY3 < 0 both make a positive gamma push the tire to -y, and a
  tire's camber thrust points the way its top leans. In vehicle terms (camber
  angle + top outward, the catalog's ``camber_angle``), ``gamma = -camber``
  on a left wheel and ``gamma = +camber`` on a right wheel; use
  :func:`inclination_angle`.
- aligning moment Mz about z_W (+ turns the wheel to the left): a positive
  slip angle gives a positive (self-aligning) Mz at small slip.

Left and right tires: the file is measured on the side ``TYRESIDE`` (LEFT).
A tire built with ``side`` set to the other side evaluates the mirrored
characteristic ``Fy(alpha, gamma) -> -Fy(-alpha, -gamma)`` (also Mz), as
Adams does for a mirrored tire, so that the asymmetric terms (ply steer,
conicity: PHY1, PVY1, QHZ1, ...) cancel between the left and right wheels of
a symmetric vehicle. ``side=None`` uses the characteristic as written.

Choices where the sources leave room (all documented at the formula):

- alpha and gamma enter as such, not as tan(alpha) and sin(gamma) (the
  book's alpha*, gamma*): as in Chrono's ChPac02Tire and CommonRoad's
  tire_model; the difference is below 1 % for |alpha| < 10 deg.
- every curvature factor E is limited to E <= 1 (PAC2002 constraint; the
  file's REX1 = 1.644 would otherwise make G_xa rise back to 1 near 30 deg);
- Fz is clamped to [0, FZMAX]: above FZMAX the forces are those at FZMAX,
  at Fz <= 0 the tire produces nothing. Between 0 and FZMIN the formulas
  are evaluated as they are, so an unloading wheel loses grip continuously.
- slip ratio, slip angle and inclination are limited to the file's KPU,
  ALP and CAM ranges.
- ``mu_scale`` (road friction) multiplies LMUX and LMUY everywhere they
  appear (peak, vertical shifts, the LKY/LMUY trail factors, residual
  moment); the slip stiffnesses do not change with it, so a slippery road
  gives the same small-slip response and a lower, earlier peak. With
  ``mu_scale = 0`` every force and moment is exactly zero (K&C rigs).

Speed: the model is compiled (:func:`mf_forces`, numba, no fastmath: the
same bits as the plain-Python form) over a vector of the load-independent
constants built once per tire (:func:`tire_constants`); the plant calls it
four times per 1 ms step from its compiled loop (:mod:`plant.loop`), and
:meth:`MagicFormulaTire.forces` wraps it for Python callers (under 1 us).
Overturning moment Mx (QSX*, all zero in the shipped file) is not modelled; rolling resistance My is
available separately (:meth:`MagicFormulaTire.rolling_resistance_moment`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from numba import njit

from trackreplay import params
from trackreplay.errors import ConfigError

_TWO_OVER_PI = 2.0 / math.pi


# --------------------------------------------------------------------------- parameters


def _c(unit: str = "1", doc: str = "", **kw) -> float:
    """A Magic Formula coefficient (any sign unless bounded)."""
    return params.param(unit, doc=doc, **kw)


def _scale(doc: str, lo: float = 0.0) -> float:
    """A scaling factor lambda (default 1, range [lo, 10])."""
    return params.param("1", min=lo, max=10.0, default=1.0, doc=doc)


@dataclass(frozen=True)
class ModelParams:
    """[model]: file format, use mode, reference speed, input ranges."""

    PROPERTY_FILE_FORMAT: Literal["PAC2002"] = params.param(doc="tire property file format")
    USE_MODE: int = params.param(min=-14, max=14, doc="Adams use mode (informational; combined slip is always evaluated)")
    VXLOW: float = params.param("m/s", min=0.0, max=20.0, doc="speed below which slip is ill-defined (used by the plant)")
    LONGVL: float = params.param("m/s", min=0.1, max=100.0, doc="reference speed (rolling resistance)")
    TYRESIDE: Literal["LEFT", "RIGHT"] = params.param(doc="side the tire characteristic was measured on")
    KPUMIN: float = params.param("1", min=-10.0, max=0.0, doc="lower limit of slip ratio")
    KPUMAX: float = params.param("1", min=0.0, max=10.0, doc="upper limit of slip ratio")
    ALPMIN: float = params.param("rad", min=-1.6, max=0.0, doc="lower limit of slip angle")
    ALPMAX: float = params.param("rad", min=0.0, max=1.6, doc="upper limit of slip angle")
    CAMMIN: float = params.param("rad", min=-1.0, max=0.0, doc="lower limit of inclination angle")
    CAMMAX: float = params.param("rad", min=0.0, max=1.0, doc="upper limit of inclination angle")


@dataclass(frozen=True)
class DimensionParams:
    """[dimension]: tire and rim geometry."""

    UNLOADED_RADIUS: float = params.param("m", min=0.1, max=1.5, doc="free tire radius R0")
    WIDTH: float = params.param("m", min=0.05, max=1.5, doc="nominal section width")
    ASPECT_RATIO: float = params.param("1", min=0.1, max=1.5, doc="nominal aspect ratio")
    RIM_RADIUS: float = params.param("m", min=0.05, max=1.2, doc="nominal rim radius")
    RIM_WIDTH: float = params.param("m", min=0.05, max=1.5, doc="rim width")


@dataclass(frozen=True)
class VerticalParams:
    """[vertical]: vertical stiffness and damping, rolling radius, load range."""

    VERTICAL_STIFFNESS: float = params.param("N/m", min=1e4, max=1e8, doc="tire vertical stiffness Cz")
    VERTICAL_DAMPING: float = params.param("N*s/m", min=0.0, max=1e5, doc="tire vertical damping")
    BREFF: float = _c(doc="low-load stiffness of effective rolling radius", min=0.0, max=100.0)
    DREFF: float = _c(doc="peak value of effective rolling radius", min=0.0, max=10.0)
    FREFF: float = _c(doc="high-load stiffness of effective rolling radius", min=-10.0, max=10.0)
    FNOMIN: float = params.param("N", min=100.0, max=1e6, doc="nominal wheel load")
    FZMIN: float = params.param("N", min=0.0, max=1e6, doc="minimum allowed wheel load (informational)")
    FZMAX: float = params.param("N", min=100.0, max=1e6, doc="maximum allowed wheel load; forces are held above it")


@dataclass(frozen=True)
class ScalingParams:
    """[scaling]: the lambda scaling factors (1 = as fitted)."""

    LFZO: float = _scale("scale of nominal (rated) load", lo=0.01)
    LCX: float = _scale("scale of Fx shape factor", lo=0.01)
    LMUX: float = _scale("scale of Fx peak friction coefficient", lo=0.001)
    LEX: float = _scale("scale of Fx curvature factor")
    LKX: float = _scale("scale of Fx slip stiffness", lo=0.001)
    LHX: float = _scale("scale of Fx horizontal shift")
    LVX: float = _scale("scale of Fx vertical shift")
    LGAX: float = _scale("scale of camber for Fx")
    LCY: float = _scale("scale of Fy shape factor", lo=0.01)
    LMUY: float = _scale("scale of Fy peak friction coefficient", lo=0.001)
    LEY: float = _scale("scale of Fy curvature factor")
    LKY: float = _scale("scale of Fy cornering stiffness", lo=0.001)
    LHY: float = _scale("scale of Fy horizontal shift")
    LVY: float = _scale("scale of Fy vertical shift")
    LGAY: float = _scale("scale of camber for Fy")
    LTR: float = _scale("scale of peak of pneumatic trail")
    LRES: float = _scale("scale for offset of residual torque")
    LGAZ: float = _scale("scale of camber for Mz")
    LXAL: float = _scale("scale of alpha influence on Fx")
    LYKA: float = _scale("scale of kappa influence on Fy")
    LVYKA: float = _scale("scale of kappa induced Fy")
    LS: float = _scale("scale of moment arm of Fx")
    LSGKP: float = _scale("scale of relaxation length of Fx", lo=0.001)
    LSGAL: float = _scale("scale of relaxation length of Fy", lo=0.001)
    LGYR: float = _scale("scale of gyroscopic torque (not modelled)")
    LMX: float = _scale("scale of overturning couple (not modelled)")
    LVMX: float = _scale("scale of Mx vertical shift (not modelled)")
    LMY: float = _scale("scale of rolling resistance torque")


@dataclass(frozen=True)
class LongitudinalParams:
    """[longitudinal]: pure and combined longitudinal slip, relaxation."""

    PCX1: float = _c(doc="shape factor Cfx", min=0.1, max=3.0)
    PDX1: float = _c(doc="longitudinal friction mux at Fznom", min=0.05, max=5.0)
    PDX2: float = _c(doc="variation of mux with load")
    PDX3: float = _c("1/rad^2", doc="variation of mux with camber squared")
    PEX1: float = _c(doc="curvature Efx at Fznom")
    PEX2: float = _c(doc="variation of Efx with load")
    PEX3: float = _c(doc="variation of Efx with load squared")
    PEX4: float = _c(doc="Efx for positive and negative slip")
    PKX1: float = _c(doc="slip stiffness Kfx/Fz at Fznom", min=0.1, max=200.0)
    PKX2: float = _c(doc="variation of Kfx/Fz with load")
    PKX3: float = _c(doc="exponent in Kfx/Fz with load")
    PHX1: float = _c(doc="horizontal shift Shx at Fznom")
    PHX2: float = _c(doc="variation of Shx with load")
    PVX1: float = _c(doc="vertical shift Svx/Fz at Fznom")
    PVX2: float = _c(doc="variation of Svx/Fz with load")
    RBX1: float = _c(doc="slope factor of combined slip Fx reduction")
    RBX2: float = _c(doc="variation of that slope with kappa")
    RCX1: float = _c(doc="shape factor of combined slip Fx reduction", min=0.01, max=3.0)
    REX1: float = _c(doc="curvature factor of combined Fx")
    REX2: float = _c(doc="curvature factor of combined Fx with load")
    RHX1: float = _c("rad", doc="shift factor of combined slip Fx reduction")
    PTX1: float = _c(doc="relaxation length sigma_kappa/Fz at Fznom (x R0/Fz0)", min=0.0, max=100.0)
    PTX2: float = _c(doc="variation of sigma_kappa/Fz with load")
    PTX3: float = _c(doc="variation of sigma_kappa/Fz with exponent of load")


@dataclass(frozen=True)
class LateralParams:
    """[lateral]: pure and combined lateral slip, relaxation (PKY1 < 0: ISO/TYDEX W axes)."""

    PCY1: float = _c(doc="shape factor Cfy", min=0.1, max=3.0)
    PDY1: float = _c(doc="lateral friction muy at Fznom", min=0.05, max=5.0)
    PDY2: float = _c(doc="variation of muy with load")
    PDY3: float = _c("1/rad^2", doc="variation of muy with camber squared")
    PEY1: float = _c(doc="curvature Efy at Fznom")
    PEY2: float = _c(doc="variation of Efy with load")
    PEY3: float = _c(doc="zero-order camber dependency of Efy (asymmetry)")
    PEY4: float = _c("1/rad", doc="variation of Efy with camber")
    PKY1: float = _c(doc="maximum of cornering stiffness Kfy/Fznom; < 0 in ISO/TYDEX W axes", min=-200.0, max=-0.1)
    PKY2: float = _c(doc="load at which Kfy reaches its maximum, /Fznom", min=0.05, max=50.0)
    PKY3: float = _c("1/rad", doc="variation of Kfy/Fznom with camber")
    PHY1: float = _c("rad", doc="horizontal shift Shy at Fznom")
    PHY2: float = _c("rad", doc="variation of Shy with load")
    PHY3: float = _c(doc="variation of Shy with camber")
    PVY1: float = _c(doc="vertical shift Svy/Fz at Fznom")
    PVY2: float = _c(doc="variation of Svy/Fz with load")
    PVY3: float = _c("1/rad", doc="variation of Svy/Fz with camber")
    PVY4: float = _c("1/rad", doc="variation of Svy/Fz with camber and load")
    RBY1: float = _c(doc="slope factor of combined Fy reduction")
    RBY2: float = _c(doc="variation of that slope with alpha")
    RBY3: float = _c("rad", doc="shift of alpha in that slope")
    RCY1: float = _c(doc="shape factor of combined Fy reduction", min=0.01, max=3.0)
    REY1: float = _c(doc="curvature factor of combined Fy")
    REY2: float = _c(doc="curvature factor of combined Fy with load")
    RHY1: float = _c(doc="shift factor of combined Fy reduction")
    RHY2: float = _c(doc="shift factor of combined Fy reduction with load")
    RVY1: float = _c(doc="kappa-induced side force Svyk/(muy Fz) at Fznom")
    RVY2: float = _c(doc="variation of Svyk/(muy Fz) with load")
    RVY3: float = _c("1/rad", doc="variation of Svyk/(muy Fz) with camber")
    RVY4: float = _c(doc="variation of Svyk/(muy Fz) with alpha")
    RVY5: float = _c(doc="variation of Svyk/(muy Fz) with kappa")
    RVY6: float = _c(doc="variation of Svyk/(muy Fz) with atan(kappa)")
    PTY1: float = _c(doc="peak of relaxation length sigma_alpha/R0", min=0.0, max=100.0)
    PTY2: float = _c(doc="load at which sigma_alpha peaks, /Fznom", min=0.05, max=50.0)


@dataclass(frozen=True)
class AligningParams:
    """[aligning]: aligning moment (pneumatic trail, residual moment, Fx arm)."""

    QBZ1: float = _c(doc="trail slope factor at Fznom")
    QBZ2: float = _c(doc="variation of trail slope with load")
    QBZ3: float = _c(doc="variation of trail slope with load squared")
    QBZ4: float = _c("1/rad", doc="variation of trail slope with camber")
    QBZ5: float = _c("1/rad", doc="variation of trail slope with |camber|")
    QBZ9: float = _c(doc="slope factor Br of residual moment")
    QBZ10: float = _c(doc="slope factor Br of residual moment, x By Cy")
    QCZ1: float = _c(doc="shape factor Ct of pneumatic trail", min=0.01, max=3.0)
    QDZ1: float = _c(doc="peak trail Dtrail = Dt Fz / Fz0' x R0")
    QDZ2: float = _c(doc="variation of peak trail with load")
    QDZ3: float = _c("1/rad", doc="variation of peak trail with camber")
    QDZ4: float = _c("1/rad^2", doc="variation of peak trail with camber squared")
    QDZ6: float = _c(doc="peak residual moment Dmr/(Fz R0)")
    QDZ7: float = _c(doc="variation of Dmr/(Fz R0) with load")
    QDZ8: float = _c("1/rad", doc="variation of Dmr/(Fz R0) with camber")
    QDZ9: float = _c("1/rad", doc="variation of Dmr/(Fz R0) with camber and load")
    QEZ1: float = _c(doc="trail curvature Et at Fznom")
    QEZ2: float = _c(doc="variation of Et with load")
    QEZ3: float = _c(doc="variation of Et with load squared")
    QEZ4: float = _c(doc="variation of Et with sign of alpha_t")
    QEZ5: float = _c("1/rad", doc="variation of Et with camber and sign of alpha_t")
    QHZ1: float = _c("rad", doc="trail horizontal shift Sht at Fznom")
    QHZ2: float = _c("rad", doc="variation of Sht with load")
    QHZ3: float = _c(doc="variation of Sht with camber")
    QHZ4: float = _c(doc="variation of Sht with camber and load")
    SSZ1: float = _c(doc="nominal value of s/R0 (Fx moment arm)")
    SSZ2: float = _c(doc="variation of s/R0 with Fy/Fznom")
    SSZ3: float = _c("1/rad", doc="variation of s/R0 with camber")
    SSZ4: float = _c("1/rad", doc="variation of s/R0 with load and camber")
    QTZ1: float = _c(doc="gyroscopic torque constant (transient; not modelled)")
    MBELT: float = params.param("kg", min=0.0, max=1000.0, doc="belt mass (transient; not modelled)")


@dataclass(frozen=True)
class RollingParams:
    """[rolling]: rolling resistance moment My."""

    QSY1: float = _c(doc="rolling resistance torque coefficient", min=0.0, max=1.0)
    QSY2: float = _c(doc="rolling resistance depending on Fx")
    QSY3: float = _c(doc="rolling resistance depending on speed")
    QSY4: float = _c(doc="rolling resistance depending on speed^4")


@dataclass(frozen=True)
class TireParams:
    """A PAC2002 tire property file: every coefficient under its .tir name.

    Load with :meth:`load`; the TOML tables are ``[model]``, ``[dimension]``,
    ``[vertical]``, ``[scaling]``, ``[longitudinal]``, ``[lateral]``,
    ``[aligning]`` and ``[rolling]``, keyed by the exact upper-case .tir names.
    """

    model: ModelParams
    dimension: DimensionParams
    vertical: VerticalParams
    scaling: ScalingParams
    longitudinal: LongitudinalParams
    lateral: LateralParams
    aligning: AligningParams
    rolling: RollingParams

    @classmethod
    def load(cls, path: str | Path) -> "TireParams":
        """Load and validate a TOML tire property file.

        Raises
        ------
        trackreplay.errors.ConfigError
            A missing, unknown, mistyped or out-of-range key, or an
            inconsistent pair (named key and file).
        """
        p = Path(path)
        try:
            st = p.stat()
        except OSError:
            return _load_tire(cls, str(path), None)    # the load names the file and why it cannot be read
        return _load_tire(cls, str(path), (str(p.resolve()), st.st_mtime_ns, st.st_size))

    def check(self, path: str | Path = "<memory>") -> None:
        """Cross-key consistency checks (single keys are checked on load)."""
        d, v, lo, la, m = self.dimension, self.vertical, self.longitudinal, self.lateral, self.model
        if d.RIM_RADIUS >= d.UNLOADED_RADIUS:
            raise ConfigError(path, f"RIM_RADIUS {d.RIM_RADIUS} m is not below UNLOADED_RADIUS "
                                    f"{d.UNLOADED_RADIUS} m", where="key 'dimension.RIM_RADIUS'")
        if v.FZMAX <= v.FZMIN:
            raise ConfigError(path, f"FZMAX {v.FZMAX} N is not above FZMIN {v.FZMIN} N",
                              where="key 'vertical.FZMAX'")
        # The peak friction must stay positive over the load and camber range,
        # else B = K/(C D) changes sign inside the range.
        fz0 = v.FNOMIN * self.scaling.LFZO
        dfz_max = (v.FZMAX - fz0) / fz0
        cam2 = max(m.CAMMIN ** 2, m.CAMMAX ** 2)
        for key, p1, p2, p3, lg in (("longitudinal.PDX2", lo.PDX1, lo.PDX2, lo.PDX3, self.scaling.LGAX),
                                    ("lateral.PDY2", la.PDY1, la.PDY2, la.PDY3, self.scaling.LGAY)):
            for dfz in (-1.0, dfz_max):
                if (p1 + p2 * dfz) <= 0.0 or (1.0 - p3 * cam2 * lg * lg) <= 0.0:
                    raise ConfigError(path, f"peak friction not positive at Fz = {fz0 * (1 + dfz):.0f} N "
                                            "or at the camber limit", where=f"key '{key}'")

    @property
    def nominal_load_n(self) -> float:
        """Fz0' = FNOMIN * LFZO, the load every load-dependent term refers to (N)."""
        return self.vertical.FNOMIN * self.scaling.LFZO


def inclination_angle(camber_angle: float, side: Literal["left", "right"]) -> float:
    """ISO wheel-axis inclination angle gamma from a vehicle camber angle.

    Parameters
    ----------
    camber_angle : float
        Camber angle, rad, + with the top of the wheel outward (catalog
        ``camber_angle``).
    side : {"left", "right"}
        The wheel's side of the vehicle.

    Returns
    -------
    float
        gamma, rad, + for a wheel top leaning to the vehicle's right
        (right-hand rotation about x_W): ``-camber`` on the left,
        ``+camber`` on the right.
    """
    if side == "left":
        return -camber_angle
    if side == "right":
        return camber_angle
    raise ValueError(f"side must be 'left' or 'right', not {side!r}")


# --------------------------------------------------------------------------- model


class MagicFormulaTire:
    """PAC2002 steady-state tire of one wheel.

    Parameters
    ----------
    params : TireParams
    mu_scale : float
        Road friction factor (>= 0) multiplying LMUX and LMUY; 0 makes the
        tire frictionless (all outputs exactly 0).
    side : {"left", "right"} or None
        Mounting side. When it differs from the file's TYRESIDE the mirrored
        characteristic is used (see the module docstring). ``None``: as
        written in the file.

    Notes
    -----
    :meth:`forces` is bound once per instance to the precomputed constant
    vector :attr:`constants` (speed); setting :attr:`mu_scale` rebuilds both.
    """

    def __init__(self, params: TireParams, mu_scale: float = 1.0, *,
                 side: Literal["left", "right"] | None = None):
        if side not in (None, "left", "right"):
            raise ValueError(f"side must be 'left', 'right' or None, not {side!r}")
        self.params = params
        self.side = side
        self.mirrored = side is not None and side.upper() != params.model.TYRESIDE
        self.mu_scale = mu_scale  # builds self.forces

    # ----------------------------------------------------------------- friction

    @property
    def mu_scale(self) -> float:
        """Road friction factor multiplying LMUX and LMUY (>= 0)."""
        return self._mu_scale

    @mu_scale.setter
    def mu_scale(self, value: float) -> None:
        value = float(value)
        if not (value >= 0.0 and math.isfinite(value)):
            raise ValueError(f"mu_scale must be a finite number >= 0, got {value!r}")
        self._mu_scale = value
        self.constants = tire_constants(self.params, value, self.mirrored)
        self.forces = _bind_forces(self.constants)

    def forces(self, fz: float, slip_ratio: float, slip_angle: float,
               camber: float) -> tuple[float, float, float]:  # pragma: no cover - replaced per instance
        """Steady-state combined-slip force and moment on the tire.

        Parameters
        ----------
        fz : float
            Normal load, N (+ pressing the tire on the road); <= 0: no force.
        slip_ratio : float
            kappa = -(vx - omega R_e)/|vx|, + driving.
        slip_angle : float
            alpha = atan(vy/|vx|) of the contact point, rad (+ gives Fy < 0).
        camber : float
            Inclination angle gamma, rad, + top leaning to -y_W (see
            :func:`inclination_angle`).

        Returns
        -------
        (fx, fy, mz) : tuple of float
            N, N, N*m in the wheel axes W.
        """
        raise NotImplementedError  # replaced in __init__ by _bind_forces

    # ----------------------------------------------------------------- geometry and stiffness

    @property
    def unloaded_radius_m(self) -> float:
        """Free radius R0 (m)."""
        return self.params.dimension.UNLOADED_RADIUS

    @property
    def vertical_stiffness_n_m(self) -> float:
        """Vertical stiffness Cz (N/m)."""
        return self.params.vertical.VERTICAL_STIFFNESS

    @property
    def vertical_damping_n_s_m(self) -> float:
        """Vertical damping (N*s/m)."""
        return self.params.vertical.VERTICAL_DAMPING

    @property
    def nominal_load_n(self) -> float:
        """Fz0' = FNOMIN * LFZO (N)."""
        return self.params.nominal_load_n

    def _load(self, fz: float) -> float:
        return min(max(fz, 0.0), self.params.vertical.FZMAX)

    def _dfz(self, fz: float) -> float:
        fz0 = self.params.nominal_load_n
        return (fz - fz0) / fz0

    def effective_rolling_radius(self, fz: float) -> float:
        """Effective rolling radius R_e (m) at normal load ``fz`` (N).

        PAC2002 / MF-Tyre 5.x form (without the speed-dependent radius growth): ``R_e = R0 - rho_Fz0 (DREFF atan(BREFF rho_d) + FREFF rho_d)``
        with the nominal deflection ``rho_Fz0 = FNOMIN/Cz`` and the
        dimensionless deflection ``rho_d = (Fz/Cz)/rho_Fz0 = Fz/FNOMIN``.
        R_e = R0 at Fz <= 0; Fz is clamped at FZMAX.
        """
        v = self.params.vertical
        rho_d = self._load(fz) / v.FNOMIN
        rho_fz0 = v.FNOMIN / v.VERTICAL_STIFFNESS
        return self.unloaded_radius_m - rho_fz0 * (v.DREFF * math.atan(v.BREFF * rho_d) + v.FREFF * rho_d)

    def cornering_stiffness(self, fz: float, camber: float = 0.0) -> float:
        """Cornering stiffness |K_ya| = |dFy/dalpha| at alpha_y = 0 (N/rad, > 0).

        ``K_ya = PKY1 Fz0' sin(2 atan(Fz/(PKY2 Fz0'))) (1 - PKY3 |gamma_y|) LKY``
        (PAC2002). It is the slope of the pure-slip curve at its centre
        alpha = -S_Hy (about 1e-3 rad from 0); friction (mu_scale) does not
        change it. 0 at Fz <= 0.
        """
        p, s = self.params, self.params.scaling
        fz = self._load(fz)
        fz0 = p.nominal_load_n
        x = fz / (p.lateral.PKY2 * fz0)
        gy = abs(camber) * s.LGAY
        return abs(p.lateral.PKY1 * fz0 * (2.0 * x / (1.0 + x * x)) * (1.0 - p.lateral.PKY3 * gy) * s.LKY)

    def longitudinal_slip_stiffness(self, fz: float) -> float:
        """Longitudinal slip stiffness K_xk = dFx/dkappa at kappa_x = 0 (N, > 0).

        ``K_xk = Fz (PKX1 + PKX2 dfz) exp(PKX3 dfz) LKX`` (PAC2002).
        """
        p = self.params
        fz = self._load(fz)
        dfz = self._dfz(fz)
        lo = p.longitudinal
        return fz * (lo.PKX1 + lo.PKX2 * dfz) * math.exp(lo.PKX3 * dfz) * p.scaling.LKX

    def peak_friction(self, fz: float, camber: float = 0.0) -> tuple[float, float]:
        """Peak friction coefficients (mu_x, mu_y) = (D_x/Fz, D_y/Fz), including mu_scale."""
        p, s = self.params, self.params.scaling
        dfz = self._dfz(self._load(fz))
        lo, la = p.longitudinal, p.lateral
        mux = (lo.PDX1 + lo.PDX2 * dfz) * (1.0 - lo.PDX3 * (camber * s.LGAX) ** 2) * s.LMUX * self._mu_scale
        muy = (la.PDY1 + la.PDY2 * dfz) * (1.0 - la.PDY3 * (camber * s.LGAY) ** 2) * s.LMUY * self._mu_scale
        return mux, muy

    def lateral_relaxation_length(self, fz: float, camber: float = 0.0) -> float:
        """Lateral relaxation length sigma_alpha (m).

        PAC2002: ``sigma_a = PTY1 sin(2 atan(Fz/(PTY2 Fz0'))) (1 - PKY3 |gamma|) R0 LFZO LSGAL``
        (the LFZO on R0 as in the Adams PAC2002 documentation and Chrono's
        ChPac02Tire). Fz is clamped to [0, FZMAX], so it is 0 for an unloaded
        wheel: a caller that divides by it must apply its own floor.
        """
        p, s = self.params, self.params.scaling
        fz = self._load(fz)
        x = fz / (p.lateral.PTY2 * p.nominal_load_n)
        return (p.lateral.PTY1 * (2.0 * x / (1.0 + x * x)) * (1.0 - p.lateral.PKY3 * abs(camber * s.LGAY))
                * self.unloaded_radius_m * s.LFZO * s.LSGAL)

    def longitudinal_relaxation_length(self, fz: float) -> float:
        """Longitudinal relaxation length sigma_kappa (m).

        PAC2002: ``sigma_k = Fz (PTX1 + PTX2 dfz) exp(-PTX3 dfz) (R0/Fz0') LSGKP``
        (Adams PAC2002 documentation; Chrono's ChPac02Tire writes
        ``exp(+PTX3 dfz)``, 1.3 % apart at 6.6 kN for the shipped file).
        0 at Fz <= 0.
        """
        p = self.params
        fz = self._load(fz)
        dfz = self._dfz(fz)
        lo = p.longitudinal
        return (fz * (lo.PTX1 + lo.PTX2 * dfz) * math.exp(-lo.PTX3 * dfz)
                * (self.unloaded_radius_m / p.nominal_load_n) * p.scaling.LSGKP)

    def rolling_resistance_moment(self, fz: float, fx: float, vx: float) -> float:
        """Rolling resistance moment My about the spin axis y_W (N*m).

        ``My = -sgn(vx) R0 Fz (QSY1 + QSY2 Fx/Fz0' + QSY3 |vx/LONGVL| + QSY4 (vx/LONGVL)^4) LMY``:
        it opposes forward rolling (which is + spin about y_W); 0 at vx = 0.
        """
        p = self.params
        if vx == 0.0:
            return 0.0
        fz = self._load(fz)
        r = p.rolling
        u = vx / p.model.LONGVL
        my = (self.unloaded_radius_m * fz * p.scaling.LMY
              * (r.QSY1 + r.QSY2 * fx / p.nominal_load_n + r.QSY3 * abs(u) + r.QSY4 * u ** 4))
        return -my if vx > 0.0 else my

    def forces_array(self, fz, slip_ratio, slip_angle, camber):
        """Vectorised :meth:`forces` for analysis and plots (NumPy broadcasting).

        Evaluates the scalar model point by point (no second implementation
        to keep in step), so it costs the same few us per point.

        Returns
        -------
        (fx, fy, mz) : tuple of numpy.ndarray
            Broadcast shape of the inputs.
        """
        import numpy as np

        b = np.broadcast(np.asarray(fz, float), np.asarray(slip_ratio, float),
                         np.asarray(slip_angle, float), np.asarray(camber, float))
        out = np.empty((3,) + b.shape)
        flat = out.reshape(3, -1)
        f = self.forces
        for i, (a, k, s, g) in enumerate(b):
            flat[:, i] = f(float(a), float(k), float(s), float(g))
        return out[0], out[1], out[2]


def _bind_forces(c):
    """``forces(fz, slip_ratio, slip_angle, camber)`` over the constant vector ``c``."""
    def forces(fz: float, slip_ratio: float, slip_angle: float, camber: float) -> tuple[float, float, float]:
        # float(): one compiled signature whatever number types the caller passes.
        return mf_forces(c, float(fz), float(slip_ratio), float(slip_angle), float(camber))
    forces.__doc__ = MagicFormulaTire.forces.__doc__
    return forces


#: Layout of a tire's constant vector (:func:`tire_constants`), read by :func:`mf_forces`.
TIRE_CONSTANTS = ('frictionless', 'mirrored', 'fz0', 'inv_fz0', 'fzmax', 'kmin', 'kmax', 'amin', 'amax', 'gmin', 'gmax', 'cx', 'mux_0', 'mux_1', 'pdx3', 'pex1', 'pex2', 'pex3', 'pex4', 'pkx1', 'pkx2', 'pkx3', 'phx1', 'phx2', 'pvx1', 'pvx2', 'cy', 'muy_0', 'muy_1', 'pdy3', 'pey1', 'pey2', 'pey3', 'pey4', 'kya_amp', 'kya_inv', 'pky3', 'phy1', 'phy2', 'phy3', 'pvy1', 'pvy2', 'pvy3', 'pvy4', 'rbx1', 'rbx2', 'rcx1', 'rex1', 'rex2', 'rhx1', 'rby1', 'rby2', 'rby3', 'rcy1', 'rey1', 'rey2', 'rhy1', 'rhy2', 'rvy1', 'rvy2', 'rvy3', 'rvy4', 'rvy5', 'rvy6', 'lvyka', 'qhz1', 'qhz2', 'qhz3', 'qhz4', 'qbz1', 'qbz2', 'qbz3', 'qbz4', 'qbz5', 'qcz1', 'qdz1', 'qdz2', 'qdz3', 'qdz4', 'qdz6', 'qdz7', 'qdz8', 'qdz9', 'qez1', 'qez2', 'qez3', 'qez4', 'qez5', 'qbz9', 'qbz10', 'ssz1', 'ssz2', 'ssz3', 'ssz4')


def tire_constants(p: TireParams, mu_scale: float, mirrored: bool):
    """The load-independent constants of one tire as a float64 vector (layout :data:`TIRE_CONSTANTS`).

    Every factor that does not depend on the inputs is folded here (scaling
    factors, Fz0', R0, mu_scale), so :func:`mf_forces` does arithmetic and
    ``math`` calls only. ``mu_scale == 0`` gives the frictionless tire.
    """
    import numpy as np

    lo, la, al, s, v, m = p.longitudinal, p.lateral, p.aligning, p.scaling, p.vertical, p.model
    out = np.zeros(len(TIRE_CONSTANTS))
    if mu_scale == 0.0:
        out[0] = 1.0
        return out
    frictionless = 0.0
    mirrored = 1.0 if mirrored else 0.0

    fz0 = v.FNOMIN * s.LFZO            # Fz0', nominal load
    inv_fz0 = 1.0 / fz0
    fzmax = v.FZMAX
    r0 = p.dimension.UNLOADED_RADIUS
    kmin, kmax = m.KPUMIN, m.KPUMAX
    amin, amax = m.ALPMIN, m.ALPMAX
    gmin, gmax = m.CAMMIN, m.CAMMAX
    lmux = s.LMUX * mu_scale           # road friction multiplies lambda_mu
    lmuy = s.LMUY * mu_scale

    # pure longitudinal slip
    cx = lo.PCX1 * s.LCX
    mux_0, mux_1 = lo.PDX1 * lmux, lo.PDX2 * lmux
    pdx3 = lo.PDX3 * s.LGAX * s.LGAX   # gamma_x = gamma LGAX, squared
    pex1, pex2, pex3, pex4 = lo.PEX1 * s.LEX, lo.PEX2 * s.LEX, lo.PEX3 * s.LEX, lo.PEX4
    pkx1, pkx2, pkx3 = lo.PKX1 * s.LKX, lo.PKX2 * s.LKX, lo.PKX3
    phx1, phx2 = lo.PHX1 * s.LHX, lo.PHX2 * s.LHX
    pvx1, pvx2 = lo.PVX1 * s.LVX * lmux, lo.PVX2 * s.LVX * lmux

    # pure lateral slip
    cy = la.PCY1 * s.LCY
    muy_0, muy_1 = la.PDY1 * lmuy, la.PDY2 * lmuy
    pdy3 = la.PDY3 * s.LGAY * s.LGAY
    pey1, pey2 = la.PEY1 * s.LEY, la.PEY2 * s.LEY
    pey3, pey4 = la.PEY3, la.PEY4 * s.LGAY
    kya_amp = la.PKY1 * fz0 * s.LKY    # PKY1 FNOMIN LFZO LKY
    kya_inv = 1.0 / (la.PKY2 * fz0)
    pky3 = la.PKY3 * s.LGAY
    phy1, phy2, phy3 = la.PHY1 * s.LHY, la.PHY2 * s.LHY, la.PHY3 * s.LGAY
    pvy1, pvy2 = la.PVY1 * s.LVY * lmuy, la.PVY2 * s.LVY * lmuy
    pvy3, pvy4 = la.PVY3 * s.LGAY * lmuy, la.PVY4 * s.LGAY * lmuy
    lgay = s.LGAY

    # combined slip
    rbx1, rbx2, rcx1, rex1, rex2, rhx1 = lo.RBX1 * s.LXAL, lo.RBX2, lo.RCX1, lo.REX1, lo.REX2, lo.RHX1
    rby1, rby2, rby3, rcy1 = la.RBY1 * s.LYKA, la.RBY2, la.RBY3, la.RCY1
    rey1, rey2, rhy1, rhy2 = la.REY1, la.REY2, la.RHY1, la.RHY2
    rvy1, rvy2, rvy3, rvy4 = la.RVY1, la.RVY2, la.RVY3, la.RVY4
    rvy5, rvy6, lvyka = la.RVY5, la.RVY6, s.LVYKA

    # aligning moment; gamma_z = gamma LGAZ
    lgaz = s.LGAZ
    qhz1, qhz2, qhz3, qhz4 = al.QHZ1, al.QHZ2, al.QHZ3 * lgaz, al.QHZ4 * lgaz
    kmu = s.LKY / lmuy
    qbz1, qbz2, qbz3 = al.QBZ1 * kmu, al.QBZ2 * kmu, al.QBZ3 * kmu
    qbz4, qbz5 = al.QBZ4 * lgaz, al.QBZ5 * lgaz
    qcz1 = al.QCZ1
    dtk = r0 * inv_fz0 * s.LTR          # D_t = Fz (QDZ1 + QDZ2 dfz)(...) R0/Fz0' LTR
    qdz1, qdz2 = al.QDZ1 * dtk, al.QDZ2 * dtk
    qdz3, qdz4 = al.QDZ3 * lgaz, al.QDZ4 * lgaz * lgaz
    drk = r0 * lmuy                     # D_r = Fz (...) R0 LMUY
    qdz6, qdz7 = al.QDZ6 * s.LRES * drk, al.QDZ7 * s.LRES * drk
    qdz8, qdz9 = al.QDZ8 * lgaz * drk, al.QDZ9 * lgaz * drk
    qez1, qez2, qez3, qez4, qez5 = al.QEZ1, al.QEZ2, al.QEZ3, al.QEZ4, al.QEZ5 * lgaz
    qbz9 = al.QBZ9 * kmu
    qbz10 = al.QBZ10
    sk = r0 * s.LS                      # s = R0 (SSZ1 + SSZ2 Fy/Fz0' + (SSZ3 + SSZ4 dfz) gamma_z) LS
    ssz1, ssz2 = al.SSZ1 * sk, al.SSZ2 * sk * inv_fz0
    ssz3, ssz4 = al.SSZ3 * lgaz * sk, al.SSZ4 * lgaz * sk

    loc = locals()
    out[:] = [float(loc[n]) for n in TIRE_CONSTANTS]
    return out


@njit(cache=True)
def mf_forces(c, fz, slip_ratio, slip_angle, camber):
    """``(fx, fy, mz)`` of the tire with constants ``c`` (:func:`tire_constants`) at one state.

    Compiled (numba, no fastmath: IEEE arithmetic in source order, the same
    libm as ``math``), so it gives the same bits as the plain-Python form.
    """
    if c[0] != 0.0:                     # frictionless (mu_scale = 0)
        return (0.0, 0.0, 0.0)
    frictionless = c[0]
    mirrored = c[1]
    fz0 = c[2]
    inv_fz0 = c[3]
    fzmax = c[4]
    kmin = c[5]
    kmax = c[6]
    amin = c[7]
    amax = c[8]
    gmin = c[9]
    gmax = c[10]
    cx = c[11]
    mux_0 = c[12]
    mux_1 = c[13]
    pdx3 = c[14]
    pex1 = c[15]
    pex2 = c[16]
    pex3 = c[17]
    pex4 = c[18]
    pkx1 = c[19]
    pkx2 = c[20]
    pkx3 = c[21]
    phx1 = c[22]
    phx2 = c[23]
    pvx1 = c[24]
    pvx2 = c[25]
    cy = c[26]
    muy_0 = c[27]
    muy_1 = c[28]
    pdy3 = c[29]
    pey1 = c[30]
    pey2 = c[31]
    pey3 = c[32]
    pey4 = c[33]
    kya_amp = c[34]
    kya_inv = c[35]
    pky3 = c[36]
    phy1 = c[37]
    phy2 = c[38]
    phy3 = c[39]
    pvy1 = c[40]
    pvy2 = c[41]
    pvy3 = c[42]
    pvy4 = c[43]
    rbx1 = c[44]
    rbx2 = c[45]
    rcx1 = c[46]
    rex1 = c[47]
    rex2 = c[48]
    rhx1 = c[49]
    rby1 = c[50]
    rby2 = c[51]
    rby3 = c[52]
    rcy1 = c[53]
    rey1 = c[54]
    rey2 = c[55]
    rhy1 = c[56]
    rhy2 = c[57]
    rvy1 = c[58]
    rvy2 = c[59]
    rvy3 = c[60]
    rvy4 = c[61]
    rvy5 = c[62]
    rvy6 = c[63]
    lvyka = c[64]
    qhz1 = c[65]
    qhz2 = c[66]
    qhz3 = c[67]
    qhz4 = c[68]
    qbz1 = c[69]
    qbz2 = c[70]
    qbz3 = c[71]
    qbz4 = c[72]
    qbz5 = c[73]
    qcz1 = c[74]
    qdz1 = c[75]
    qdz2 = c[76]
    qdz3 = c[77]
    qdz4 = c[78]
    qdz6 = c[79]
    qdz7 = c[80]
    qdz8 = c[81]
    qdz9 = c[82]
    qez1 = c[83]
    qez2 = c[84]
    qez3 = c[85]
    qez4 = c[86]
    qez5 = c[87]
    qbz9 = c[88]
    qbz10 = c[89]
    ssz1 = c[90]
    ssz2 = c[91]
    ssz3 = c[92]
    ssz4 = c[93]
    if not fz > 0.0:                # also catches NaN: no load, no force
        return (0.0, 0.0, 0.0)
    if fz > fzmax:
        fz = fzmax
    kappa = kmin if slip_ratio < kmin else (kmax if slip_ratio > kmax else slip_ratio)
    alpha = amin if slip_angle < amin else (amax if slip_angle > amax else slip_angle)
    gamma = gmin if camber < gmin else (gmax if camber > gmax else camber)
    if mirrored != 0.0:
        alpha = -alpha
        gamma = -gamma
    dfz = (fz - fz0) * inv_fz0
    gamma2 = gamma * gamma

    # --- pure longitudinal
    kappa_x = kappa + phx1 + phx2 * dfz
    dx = (mux_0 + mux_1 * dfz) * (1.0 - pdx3 * gamma2) * fz
    ex = pex1 + (pex2 + pex3 * dfz) * dfz
    if kappa_x > 0.0:
        ex *= 1.0 - pex4
    elif kappa_x < 0.0:
        ex *= 1.0 + pex4
    if ex > 1.0:
        ex = 1.0
    kxk = fz * (pkx1 + pkx2 * dfz) * math.exp(pkx3 * dfz)
    u = kxk / (cx * dx) * kappa_x
    fx0 = dx * math.sin(cx * math.atan(u - ex * (u - math.atan(u)))) + fz * (pvx1 + pvx2 * dfz)

    # --- pure lateral
    shy = phy1 + phy2 * dfz + phy3 * gamma
    svy = fz * (pvy1 + pvy2 * dfz + (pvy3 + pvy4 * dfz) * gamma)
    alpha_y = alpha + shy
    muy = (muy_0 + muy_1 * dfz) * (1.0 - pdy3 * gamma2)
    dy = muy * fz
    ey = pey1 + pey2 * dfz
    if alpha_y > 0.0:
        ey *= 1.0 - (pey3 + pey4 * gamma)
    elif alpha_y < 0.0:
        ey *= 1.0 + (pey3 + pey4 * gamma)
    if ey > 1.0:
        ey = 1.0
    x = fz * kya_inv
    kya = kya_amp * (2.0 * x / (1.0 + x * x)) * (1.0 - pky3 * abs(gamma))  # math.sin(2 atan x)
    by = kya / (cy * dy)
    u = by * alpha_y
    fy0 = dy * math.sin(cy * math.atan(u - ey * (u - math.atan(u)))) + svy

    # --- combined: Fx = G_xa Fx0 (math.cos(atan x) = 1/math.sqrt(1 + x^2))
    w = rbx2 * kappa
    bxa = rbx1 / math.sqrt(1.0 + w * w)
    exa = rex1 + rex2 * dfz
    if exa > 1.0:
        exa = 1.0
    u = bxa * (alpha + rhx1)
    u0 = bxa * rhx1
    fx = fx0 * (math.cos(rcx1 * math.atan(u - exa * (u - math.atan(u))))
                / math.cos(rcx1 * math.atan(u0 - exa * (u0 - math.atan(u0)))))

    # --- combined: Fy = G_yk Fy0 + S_Vyk
    w = rby2 * (alpha - rby3)
    byk = rby1 / math.sqrt(1.0 + w * w)
    eyk = rey1 + rey2 * dfz
    if eyk > 1.0:
        eyk = 1.0
    shyk = rhy1 + rhy2 * dfz
    u = byk * (kappa + shyk)
    u0 = byk * shyk
    gyk = (math.cos(rcy1 * math.atan(u - eyk * (u - math.atan(u))))
           / math.cos(rcy1 * math.atan(u0 - eyk * (u0 - math.atan(u0)))))
    w = rvy4 * alpha
    svyk = (muy * fz * (rvy1 + rvy2 * dfz + rvy3 * gamma) / math.sqrt(1.0 + w * w)
            * math.sin(rvy5 * math.atan(rvy6 * kappa)) * lvyka)
    fy = gyk * fy0 + svyk

    # --- aligning moment: Mz = -t F'y + Mzr + s Fx
    alpha_t = alpha + qhz1 + qhz2 * dfz + (qhz3 + qhz4 * dfz) * gamma
    alpha_r = alpha + shy + svy / kya
    bt = (qbz1 + (qbz2 + qbz3 * dfz) * dfz) * (1.0 + qbz4 * gamma + qbz5 * abs(gamma))
    dt = fz * (qdz1 + qdz2 * dfz) * (1.0 + qdz3 * gamma + qdz4 * gamma2)
    et = (qez1 + (qez2 + qez3 * dfz) * dfz) * (1.0 + (qez4 + qez5 * gamma)
                                               * _TWO_OVER_PI * math.atan(bt * qcz1 * alpha_t))
    if et > 1.0:
        et = 1.0
    br = qbz9 + qbz10 * by * cy
    dr = fz * (qdz6 + qdz7 * dfz + (qdz8 + qdz9 * dfz) * gamma)
    # equivalent slip angles fold the longitudinal slip into the trail
    kk = kxk / kya * kappa
    kk *= kk
    ta = math.tan(alpha_t)
    a_teq = math.atan(math.sqrt(ta * ta + kk))
    if alpha_t < 0.0:
        a_teq = -a_teq
    elif alpha_t == 0.0:
        a_teq = 0.0
    ta = math.tan(alpha_r)
    a_req = math.atan(math.sqrt(ta * ta + kk))
    if alpha_r < 0.0:
        a_req = -a_req
    elif alpha_r == 0.0:
        a_req = 0.0
    ca = math.cos(alpha)
    u = bt * a_teq
    trail = dt * math.cos(qcz1 * math.atan(u - et * (u - math.atan(u)))) * ca
    w = br * a_req
    mzr = dr / math.sqrt(1.0 + w * w) * ca
    arm = ssz1 + ssz2 * fy + (ssz3 + ssz4 * dfz) * gamma
    mz = -trail * (fy - svyk) + mzr + arm * fx

    if mirrored != 0.0:
        return (fx, -fy, -mz)
    return (fx, fy, mz)


@functools.lru_cache(maxsize=8)
def _load_tire(cls, path: str, stamp) -> TireParams:
    """A tire file's parameters, once per file version (``stamp``: where it is, its mtime and size) and process:
    every replay builds a plant, and parsing the file was a quarter of the build."""
    tire = params.load(cls, path)
    tire.check(path)
    return tire
