"""Typed metadata records of a run.

An MCAP metadata record is a name and a string map. A run carries two:

- ``run``: :class:`RunMetadata`, where the run came from and what it is;
- ``measurement``: :class:`Measurement`, how the inertial channels were
  measured, which analysis reads instead of assuming.

The full vehicle/controller configuration travels as a TOML attachment
(:data:`CONFIG_ATTACHMENT`).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from typing import Mapping

RUN_RECORD = "run"
MEASUREMENT_RECORD = "measurement"
CONFIG_ATTACHMENT = "config.toml"
TOML_MEDIA_TYPE = "application/toml"

SOURCES = ("simulation", "test-track")
DIRECTIONS = ("ccw", "cw")
ACCEL_FRAMES = ("body", "corrected")


@dataclass(frozen=True)
class RunMetadata:
    """The ``run`` record.

    Attributes
    ----------
    run_id : str
    source : {'simulation', 'test-track'}
    vehicle : str
        Vehicle id (for example ``expedition-2003``).
    maneuver : str
        ``swd``, ``sis``, ``steady_state``, ``replay``, ``kc``, ``unknown``, ...
    amplitude_deg : float, optional
        Commanded steering amplitude, deg.
    direction : {'ccw', 'cw'}, optional
        Direction of the first turn (``ccw`` = left).
    entry_speed_kmh : float, optional
    gvwr_kg : float, optional
    created_at : str
        ISO 8601 UTC.
    software_version : str
    seed : int, optional
    parameters : dict
        Maneuver and run parameters (JSON-encoded in the record).
    replays_run_id, replays_sha256 : str, optional
        For a simulation: the recording it replays.
    start_time_utc : str, optional
        Absolute time of ``log_time`` 0 when the recording had one.
    extra : dict
        More keys, kept verbatim.
    """

    run_id: str
    source: str
    vehicle: str = "unknown"
    maneuver: str = "unknown"
    amplitude_deg: float | None = None
    direction: str | None = None
    entry_speed_kmh: float | None = None
    gvwr_kg: float | None = None
    created_at: str = ""
    software_version: str = ""
    seed: int | None = None
    parameters: Mapping[str, object] = field(default_factory=dict)
    replays_run_id: str | None = None
    replays_sha256: str | None = None
    start_time_utc: str | None = None
    extra: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self):
        if self.source not in SOURCES:
            raise ValueError(f"run source must be one of {SOURCES}, got {self.source!r}")
        if self.direction is not None and self.direction not in DIRECTIONS:
            raise ValueError(f"direction must be one of {DIRECTIONS}, got {self.direction!r}")

    def to_record(self) -> dict[str, str]:
        out: dict[str, str] = {}
        for f in dataclasses.fields(self):
            if f.name == "extra":
                continue
            v = getattr(self, f.name)
            if v is None:
                continue
            if f.name == "parameters":
                out[f.name] = json.dumps(dict(v), sort_keys=True)
            else:
                out[f.name] = repr(float(v)) if isinstance(v, float) else str(v)   # a NumPy float reprs as np.float64(...)
        for k, v in sorted(self.extra.items()):
            if k in out:
                raise ValueError(f"extra metadata key {k!r} shadows a fixed key")
            out[k] = str(v)
        return out

    @classmethod
    def from_record(cls, record: Mapping[str, str]) -> "RunMetadata":
        known = {f.name: f for f in dataclasses.fields(cls)}
        kwargs: dict = {}
        extra = {}
        for k, v in record.items():
            if k not in known or k == "extra":
                extra[k] = v
            elif k in ("amplitude_deg", "entry_speed_kmh", "gvwr_kg"):
                kwargs[k] = float(v)
            elif k == "seed":
                kwargs[k] = int(v)
            elif k == "parameters":
                kwargs[k] = json.loads(v)
            else:
                kwargs[k] = v
        missing = [f.name for f in known.values() if f.name not in kwargs and f.name != "extra"
                   and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
        if missing:
            raise KeyError(f"no {', '.join(repr(m) for m in missing)} in the run record")
        return cls(extra=extra, **kwargs)

    def replace(self, **changes) -> "RunMetadata":
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Measurement:
    """The ``measurement`` record: how the inertial channels were measured.

    Attributes
    ----------
    sensor_position_m : tuple of 3 floats, optional
        Inertial sensor position relative to the CG in the ISO body frame
        (x forward, y left, z up), m. ``None`` when unknown.
    accel_frame : {'body', 'corrected'}
        ``body``: accelerations are body-fixed readings and include gravity
        through roll and pitch; ``corrected``: already at the CG in the road
        plane (a simulation's ideal values).
    convention : {'iso', 'sae'}
        Axis convention of the source before import (data are ISO after it).
    antialias : tuple of (str, int, float)
        The logger's stated anti-alias filter of channels: (catalog name,
        order, cutoff Hz) of a Butterworth low-pass run causally before
        sampling. A channel not listed has none stated.
    """

    sensor_position_m: tuple[float, float, float] | None = None
    accel_frame: str = "body"
    convention: str = "iso"
    antialias: tuple[tuple[str, int, float], ...] = ()

    def __post_init__(self):
        if self.accel_frame not in ACCEL_FRAMES:
            raise ValueError(f"accel_frame must be one of {ACCEL_FRAMES}, got {self.accel_frame!r}")
        if self.convention not in ("iso", "sae"):
            raise ValueError(f"convention must be 'iso' or 'sae', got {self.convention!r}")
        if self.sensor_position_m is not None and len(self.sensor_position_m) != 3:
            raise ValueError("sensor_position_m needs 3 values")
        for name, order, cutoff in self.antialias:
            if not (isinstance(order, int) and 1 <= order <= 8):
                raise ValueError(f"anti-alias filter order of {name} must be 1..8, got {order!r}")
            if not (isinstance(cutoff, (int, float)) and math.isfinite(cutoff) and cutoff > 0.0):
                raise ValueError(f"anti-alias cutoff of {name} must be a positive frequency, got {cutoff!r}")

    def filter_of(self, channel: str) -> tuple[int, float] | None:
        """(order, cutoff Hz) of ``channel``'s stated anti-alias filter, or None."""
        for name, order, cutoff in self.antialias:
            if name == channel:
                return order, cutoff
        return None

    @classmethod
    def ideal(cls) -> "Measurement":
        """A simulation's ideal CG values."""
        return cls(sensor_position_m=(0.0, 0.0, 0.0), accel_frame="corrected", convention="iso")

    def to_record(self) -> dict[str, str]:
        out = {"accel_frame": self.accel_frame, "convention": self.convention}
        if self.sensor_position_m is not None:
            out["sensor_position_m"] = ",".join(repr(float(v)) for v in self.sensor_position_m)
        if self.antialias:
            out["antialias"] = ",".join(f"{n}={int(k)}@{float(f)!r}" for n, k, f in self.antialias)
        return out

    @classmethod
    def from_record(cls, record: Mapping[str, str]) -> "Measurement":
        pos = record.get("sensor_position_m")
        position = tuple(float(v) for v in pos.split(",")) if pos else None
        filters = []
        for item in filter(None, record.get("antialias", "").split(",")):
            name, _, spec = item.partition("=")
            order, _, cutoff = spec.partition("@")
            try:
                filters.append((name.strip(), int(order), float(cutoff)))
            except ValueError:
                raise ValueError(f"antialias: {item!r} is not NAME=ORDER@CUTOFF_HZ") from None
        return cls(sensor_position_m=position, accel_frame=record.get("accel_frame", "body"),
                   convention=record.get("convention", "iso"), antialias=tuple(filters))
