"""Attach points for optional physics and sensor models (issue 7's mechanisms).

A *mechanism* is a small class that the vehicle file switches on with one
top-level table named after it (``[tire_relaxation]``, ``[brake_hydraulics]``
...). It registers itself here with :func:`register`; the vehicle loader
builds its parameters from that table with :attr:`Mechanism.Params`, and the
plant calls its methods at fixed, named points of the step loop. The loop's
structure never changes: for each point the plant keeps a tuple of the bound
methods that override it, so a point with no mechanism costs one empty
``for`` loop per step.

Named points, in loop order (see :meth:`plant.plant.Plant.step`)
----------------------------------------------------------------
``build(spec)``
    Before the multibody is created: may add links or joints to the
    :class:`plant.model.ModelSpec` (a body-mount DOF between frame and body).
``attach(plant)``
    After the multibody exists: look up joints by name, preallocate state.
``reset(plant)``
    Before every run, after the plant's own reset.
``actuators(plant)``  [every plant step]
    Actuator dynamics on the commanded inputs: may rewrite
    ``plant.brake_pressure[i]`` (Pa, from ``plant.brake_pressure_command[i]``)
    and ``plant.rack_travel_target`` (m).
``steer(plant)``  [every plant step]
    Compliance on the road-wheel angles: may add to
    ``plant.steer_compliance[i]`` (rad, + left) using last step's tire forces
    ``plant.fy[i]``, ``plant.mz[i]``.
``slip(plant)``  [every plant step]
    Tire-input dynamics: may rewrite ``plant.slip_angle[i]`` (rad) and
    ``plant.slip_ratio[i]`` before the tire model is evaluated (relaxation).
``tire_forces(plant)``  [every plant step]
    After the tire model: may rewrite ``plant.fx/fy/fz/mz[i]`` (N, N*m, in the
    wheel's road frame) before they are applied.
``damper(plant)``  [every plant step]
    May rewrite ``plant.damper_force[i]`` (N along the strut, + resisting
    compression) before it is applied (friction, frequency dependence).
``forces(plant)``  [every plant step]
    Extra external forces through ``plant.client`` (aero drag, body mounts).
``outputs(plant, outputs)``  [every output update]
    Sensor models: rewrite values of the ``outputs`` dict in place.

Not a point but asked once per reset: ``resistance(plant, speed_mps)``, the
steady force (N) against straight running, which the speed hold starts
trimmed against (aero drag, rolling resistance).

Indices ``i`` run over :data:`trackreplay.catalog.CORNERS` (fl, fr, rl, rr).
All per-corner buffers are preallocated Python lists of floats; a mechanism
writes into them and allocates nothing per step.
"""

from __future__ import annotations

import importlib
from typing import Any, ClassVar, Mapping

#: The loop points, in the order the plant calls them every step.
STEP_POINTS = ("actuators", "steer", "slip", "tire_forces", "damper", "forces")
#: All attach points.
POINTS = ("build", "attach", "reset") + STEP_POINTS + ("outputs",)

MECHANISMS: dict[str, type["Mechanism"]] = {}

# The library of mechanisms (issue 7) lives in this package when present.
LIBRARY_PACKAGE = "plant.mechanisms"


class Mechanism:
    """Base class of an optional mechanism.

    Class attributes
    ----------------
    name : str
        Fixed mechanism name, also the vehicle-file table name and the
        ``NAME.PARAM`` prefix of ``--set``.
    kind : str
        ``"physics"`` or ``"measurement"`` (measurement models touch outputs only).
    Params : type
        Frozen parameter dataclass (fields declared with
        :func:`trackreplay.params.param`).
    signature : Mapping
        Which channels it mainly affects, and in which band or regime (data,
        used by the diagnosis).
    outputs_keep_history : bool
        Its ``outputs`` carries state from one update to the next (a filter): the
        bus then refreshes every output at every exchange, so that the history it
        sees is complete. A hook that depends only on the present state leaves it
        ``False``, and outputs no controller reads are computed only when read.
    outputs_read_motion : bool
        Its ``outputs`` reads only the motion outputs (:data:`plant.plant.BASIC_OUTPUT_NAMES`),
        whatever it writes: a run that logs a few channels may then leave the outputs
        nobody reads uncomputed (:meth:`plant.plant.Plant.limit_outputs`).

    Subclasses override only the points they use; the others cost nothing.
    """

    name: ClassVar[str] = ""
    kind: ClassVar[str] = "physics"
    Params: ClassVar[type] = type(None)
    signature: ClassVar[Mapping[str, Any]] = {}
    outputs_keep_history: ClassVar[bool] = False
    outputs_read_motion: ClassVar[bool] = False

    def __init__(self, params: Any):
        self.params = params

    # -- build time ---------------------------------------------------------
    def build(self, spec) -> None:
        """Modify the model spec before the multibody is created."""

    def attach(self, plant) -> None:
        """Look up joints, preallocate buffers."""

    def reset(self, plant) -> None:
        """Return to the initial state."""

    def resistance(self, plant, speed_mps: float) -> float:
        """Steady longitudinal force against straight running at ``speed_mps``, N (the speed hold
        starts trimmed against it: a vehicle enters a maneuver after holding its speed for long)."""
        return 0.0

    # -- every plant step ---------------------------------------------------
    def actuators(self, plant) -> None:
        """Actuator dynamics on the commanded inputs."""

    def steer(self, plant) -> None:
        """Compliance steer."""

    def slip(self, plant) -> None:
        """Tire-input dynamics."""

    def tire_forces(self, plant) -> None:
        """Modify tire forces before application."""

    def damper(self, plant) -> None:
        """Modify strut damper forces."""

    def forces(self, plant) -> None:
        """Apply extra external forces."""

    # -- every output update ------------------------------------------------
    def outputs(self, plant, outputs: dict) -> None:
        """Sensor models on the outputs."""


def register(cls: type[Mechanism]) -> type[Mechanism]:
    """Class decorator: add a mechanism to the registry under ``cls.name``."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no mechanism name")
    if cls.name in MECHANISMS and MECHANISMS[cls.name] is not cls:
        raise ValueError(f"mechanism {cls.name!r} registered twice")
    MECHANISMS[cls.name] = cls
    return cls


def registry() -> dict[str, type[Mechanism]]:
    """The registered mechanisms, importing the library package once if it exists."""
    try:
        importlib.import_module(LIBRARY_PACKAGE)
    except ModuleNotFoundError as exc:
        if exc.name != LIBRARY_PACKAGE:
            raise
    return MECHANISMS


def bound_points(mechanisms) -> dict[str, tuple]:
    """``{point: (bound method, ...)}`` of the points each mechanism overrides."""
    out = {}
    for point in POINTS:
        base = getattr(Mechanism, point)
        out[point] = tuple(getattr(m, point) for m in mechanisms if getattr(type(m), point) is not base)
    return out
