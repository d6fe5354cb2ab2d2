"""The candidate library: every mechanism of :mod:`plant.mechanisms` plus recalibrations.

A candidate has fit variables. A mechanism's main parameter (its signature's
``main_param``) is its fit variable; the mechanism is switched on with its other
parameters at their typical values. Positive parameters are fitted in log scale within
their plausible range (the mechanism's ``min``..``max``, a zero ``min`` replaced by
typical/30); signed ones (offsets, angles) linearly.

Recalibrations are plain parameter misfits of the nominal vehicle (mass, CG height, yaw
inertia, tire cornering stiffness when the vehicle file has such a key, road friction);
they are fitted with every candidate, as log factors, so that a misfit is not mistaken
for a mechanism, and are reported as recalibrations.

``grows`` says whether the mechanism's effect grows with its main parameter (+1: a
relaxation length, a compliance) or with its inverse (-1: a mount stiffness); the
screening uses it to turn a projected amount into a first parameter estimate.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from plant.vehicle import is_rigid_body, override

# Parameters whose effect grows as they fall (stiffnesses: the compliance is the effect).
INVERSE_EFFECT = ("roll_stiffness", "pitch_stiffness", "series_stiffness", "stiffness")
# Recalibrations: (name, vehicle key, prior: 1-sigma relative uncertainty of the analyst's value).
# What is known of a test vehicle before it is driven [assumed, the figures the proving ground's
# perturbations are built from]: a test mass weighed to 1-2 % (instrumentation, fuel, driver), a CG
# height to about 3 % (NCAP-type measurement repeatability), a yaw inertia to about 5 %, a tire's
# cornering stiffness to about 5 % (tire-to-tire spread and wear), a dry surface's friction to
# about 4 % from day to day. Without such priors a CG height 15 % too high mimics a roll compliance.
# Cornering stiffness is included only when the vehicle has a key for it (see recalibrations()).
RECALIBRATIONS = (
    ("mass", "bodies.chassis.mass_kg", 0.02),
    ("cg_height", "geometry.cg_height_m", 0.03),
    ("yaw_inertia", "bodies.chassis.izz_kg_m2", 0.05),
    ("road_friction", "surface.friction_coefficient", 0.04),
)
CORNERING_STIFFNESS_KEYS = ("tire.cornering_stiffness_scale", "tire.lateral_stiffness_scale", "tire.cy_scale")


@dataclass(frozen=True)
class FitVar:
    """One fit variable: a vehicle key in SI, fitted as ``z`` (log or linear) within bounds."""

    key: str
    unit: str
    typical: float
    lower: float
    upper: float
    log: bool

    def to_z(self, value: float) -> float:
        return math.log(value) if self.log else value

    def from_z(self, z: float) -> float:
        return math.exp(z) if self.log else z

    @property
    def z_bounds(self) -> tuple[float, float]:
        return self.to_z(self.lower), self.to_z(self.upper)


@dataclass(frozen=True)
class Candidate:
    """A mechanism candidate (the recalibrations are :class:`Recalibration`)."""

    name: str
    kind: str           # physics | measurement
    variables: tuple    # FitVar, main parameter first
    grows: int
    signature: dict

    @property
    def main(self) -> FitVar:
        return self.variables[0]

    def vehicle(self, nominal, values) -> object:
        """``nominal`` with this mechanism on at ``values`` (SI, one per variable)."""
        v = nominal
        for var, x in zip(self.variables, values):
            v = override(v, var.key, float(min(max(x, var.lower), var.upper)))
        return v

    def probe(self) -> tuple:
        return tuple(var.typical for var in self.variables)


@dataclass(frozen=True)
class Recalibration:
    """A plain parameter misfit, fitted as a log factor on the nominal value."""

    name: str
    key: str
    nominal: float
    prior: float        # 1-sigma of the log factor (relative uncertainty of the nominal value)
    max_factor: float = math.inf   # the largest factor the vehicle admits (see recalibrations())

    def vehicle(self, base, factor: float):
        return override(base, self.key, self.nominal * factor)


def mechanism_candidates(nominal=None) -> list[Candidate]:
    """Every library mechanism that the nominal vehicle does not already have on."""
    from plant import mechanisms

    have = set(getattr(nominal, "mechanisms", {}) or {})
    out = []
    for cls in mechanisms.library():
        if cls.name in have:
            continue
        main = cls.signature["main_param"]
        fields = {f.name: f for f in dataclasses.fields(cls.Params)}
        f = fields[main]
        meta = f.metadata
        typical = float(meta.get("typical", f.default))
        lo, hi = meta.get("min"), meta.get("max")
        lo = -abs(typical) * 10 if lo is None else float(lo)
        hi = abs(typical) * 10 if hi is None else float(hi)
        log = lo >= 0 and typical > 0
        if log:
            lo = max(lo, typical / 30.0)
        var = FitVar(f"{cls.name}.{main}", meta.get("unit", "1"), typical, lo, hi, log)
        grows = -1 if any(main.endswith(s) for s in INVERSE_EFFECT) else 1
        out.append(Candidate(cls.name, cls.kind, (var,), grows, dict(cls.signature)))
    return out


def recalibrations(nominal) -> list[Recalibration]:
    """The recalibration variables available on ``nominal``."""
    out = []
    items = list(RECALIBRATIONS)
    for key in CORNERING_STIFFNESS_KEYS:
        if _get(nominal, key) is not None:
            items.append(("cornering_stiffness", key, 0.05))
            break
    for name, key, rel in items:
        value = _get(nominal, key)
        if value is not None and value > 0:
            out.append(Recalibration(name, key, float(value), rel, _max_factor(nominal, key)))
    return out


def _max_factor(nominal, key: str) -> float:
    """The largest factor on ``key`` that leaves the chassis a rigid body (inf for other keys).

    The nominal chassis's yaw moment is 14 % below the sum of its roll and pitch moments: a yaw
    inertia 15 % up, with the others kept, is no mass distribution at all (pybullet then zeroes
    the tensor and the replay is garbage). Held 1 % inside that limit.
    """
    prefix = "bodies.chassis."
    if not key.startswith(prefix) or not key.endswith("_kg_m2"):
        return math.inf
    field_name = key[len(prefix):]
    body = nominal.bodies.chassis

    def rigid(factor):
        return is_rigid_body(dataclasses.replace(body, **{field_name: getattr(body, field_name) * factor}))

    lo, hi = 1.0, 4.0
    if rigid(hi):
        return math.inf
    for _ in range(50):   # bisection to 1e-12: the limit is a root of a 3x3 eigenvalue condition
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rigid(mid) else (lo, mid)
    return lo * 0.99


def _get(obj, dotted: str):
    for part in dotted.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            return None
    return obj if isinstance(obj, (int, float)) else None
