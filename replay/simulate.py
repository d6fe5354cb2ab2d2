"""Run a maneuver on the plant: an Input, a Recorder and a bare loop (FMPy-style).

- the **Input** is the driver: a maneuver wrapped as a controller
  (:class:`replay.maneuvers.Driver`) or a replayed steering trace;
- the **Recorder** samples the bus outputs and the controllers' internal
  states every output step into preallocated arrays;
- :func:`simulate` is the bare loop: step the bus, record every N-th
  communication, stop at the maneuver's end.

Validation is not here: this module only produces runs.
"""

from __future__ import annotations

import hashlib
import math
import os
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone

import numpy as np
import pandas as pd

from replay.runfile import Measurement, RunMetadata, write_run
from trackreplay import __version__, catalog


class Recorder:
    """Samples named signals into a preallocated table.

    Parameters
    ----------
    names : sequence of str
        Catalog channel names to record, in column order.
    capacity : int
        Number of rows to preallocate.
    """

    def __init__(self, names, capacity: int):
        self.names = tuple(names)
        self._data = np.full((capacity, len(self.names)), np.nan)
        self._time = np.full(capacity, np.nan)
        self._row = 0

    def sample(self, t: float, *sources) -> None:
        """Record one row at ``t`` from mappings ``sources`` (later ones win)."""
        if self._row >= len(self._time):
            raise RuntimeError("recorder capacity exceeded")
        row = self._data[self._row]
        for j, name in enumerate(self.names):
            for src in sources:
                v = src.get(name)
                if v is not None:
                    row[j] = v
        self._time[self._row] = t
        self._row += 1

    def frame(self) -> pd.DataFrame:
        """Recorded rows as a time-indexed DataFrame (SI, catalog names)."""
        n = self._row
        index = pd.Index(self._time[:n].copy(), name=catalog.TIME)
        frame = pd.DataFrame(self._data[:n].copy(), index=index, columns=list(self.names))
        return frame.dropna(axis=1, how="all")


@dataclass
class SimulationResult:
    """A simulated run before it is written: samples, metadata and timing."""

    frame: pd.DataFrame
    metadata: RunMetadata
    config_toml: str
    wall_time_s: float
    simulated_s: float
    stopped_early_at_s: float | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def real_time_factor(self) -> float:
        return self.simulated_s / self.wall_time_s if self.wall_time_s > 0 else math.inf

    def write(self, path) -> None:
        """Write the run as MCAP (atomic)."""
        write_run(path, self.frame, self.metadata, Measurement.ideal(), config_toml=self.config_toml)


def created_at() -> str:
    """ISO 8601 UTC creation time; ``SOURCE_DATE_EPOCH`` pins it for reproducible bytes."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    moment = datetime.fromtimestamp(int(epoch), tz=timezone.utc) if epoch else datetime.now(timezone.utc)
    return moment.strftime("%Y-%m-%dT%H:%M:%SZ")


def run_loop(bus, driver, recorder: Recorder, duration_s: float, output_every: int, state_sources=()):
    """The bare loop: step the bus until ``duration_s`` or the driver finishes.

    Returns the time the driver asked to stop (or ``None``).
    """
    recorder.sample(bus.time_s, bus.outputs, *state_sources)
    n = 0
    while bus.time_s < duration_s - 1e-12:
        bus.step()
        n += 1
        if n % output_every == 0:
            recorder.sample(bus.time_s, bus.outputs, *state_sources)
        if bus.time_s >= getattr(driver, "finished_at_s", math.inf):
            return bus.time_s
    return None


DEFAULT_VEHICLE = "datasets/vehicles/expedition-2003.toml"
ESC_CHOICES = ("thesis", "reference", "off", "recorded")


@dataclass(frozen=True)
class SimulationSetup:
    """Everything that determines a simulated run (and so its numbers).

    Attributes
    ----------
    vehicle_file : str
    esc : {'thesis', 'reference', 'off', 'recorded'}
        ``recorded``: a replay's recorded brake pressures, open loop (the
        controller is passed to :func:`simulate` as ``brake_controller``).
    ces : bool
    overrides : tuple of (str, str)
        ``--set NAME.PARAM=VALUE`` pairs, applied in order.
    output_rate_hz : float
        Logging rate (the seed's "communications per output step").
    communication_interval_s : float
        Controller exchange interval.
    plant_step_s : float
    """

    vehicle_file: str = DEFAULT_VEHICLE
    esc: str = "off"
    ces: bool = False
    overrides: tuple[tuple[str, str], ...] = ()
    output_rate_hz: float = 200.0
    communication_interval_s: float = 0.001
    plant_step_s: float = 0.001

    def __post_init__(self):
        if self.esc not in ESC_CHOICES:
            raise ValueError(f"esc must be one of {ESC_CHOICES}, got {self.esc!r}")
        every = self.communication_interval_s * self.output_rate_hz
        if self.output_rate_hz <= 0 or abs(1.0 / every - round(1.0 / every)) > 1e-9:
            raise ValueError("the output interval must be a whole number of communication intervals")

    @property
    def output_every(self) -> int:
        return int(round(1.0 / (self.output_rate_hz * self.communication_interval_s)))


def load_setup_vehicle(setup: SimulationSetup):
    """The vehicle of ``setup`` with its overrides applied (validated)."""
    from plant.vehicle import load_vehicle, override

    vehicle = load_vehicle(setup.vehicle_file)
    for key, value in setup.overrides:
        vehicle = override(vehicle, key, value)
    return vehicle


def build_controllers(setup: SimulationSetup, vehicle, brake_controller=None):
    """ESC and CES controllers of ``setup`` (explicit zero brakes when ESC is off).

    ``brake_controller`` writes the brake pressure commands when
    ``setup.esc == 'recorded'`` (a replay's recorded pressures, open loop).
    """
    from plant import ConstantInputs

    dt = setup.communication_interval_s
    controllers = []
    if setup.esc == "recorded":
        if brake_controller is None:
            raise ValueError("esc 'recorded' needs the recorded brake pressures (brake_controller=)")
        controllers.append(brake_controller)
    elif setup.esc == "off":
        controllers.append(ConstantInputs.no_brakes())
    else:
        from esc import make_esc

        controllers.append(make_esc(setup.esc, dt))
    if setup.ces:
        from ces.controller import CesController

        controllers.append(CesController(dt=dt))
    return controllers


def config_toml(setup: SimulationSetup, vehicle, controllers) -> str:
    """The full configuration of a run, attached to it as TOML."""
    import tomli_w

    from plant.vehicle import to_dict

    doc = {"run": {"vehicle_file": setup.vehicle_file, "esc": setup.esc, "ces": setup.ces,
                   "overrides": [f"{k}={v}" for k, v in setup.overrides],
                   "output_rate_hz": setup.output_rate_hz,
                   "communication_interval_s": setup.communication_interval_s,
                   "plant_step_s": setup.plant_step_s},
           "vehicle": to_dict(vehicle)}
    for c in controllers:
        cfg = getattr(c, "config", None)
        if cfg is not None:
            doc.setdefault("controllers", {})[c.name] = _toml_safe(cfg())
    return tomli_w.dumps(_toml_safe(doc))


def _toml_safe(value):
    if isinstance(value, dict) or hasattr(value, "items"):
        return {str(k): _toml_safe(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_toml_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def simulate(maneuver, setup: SimulationSetup = SimulationSetup(), *, run_id: str | None = None,
             vehicle=None, extra_metadata: dict | None = None, brake_controller=None,
             record: tuple[str, ...] | None = None) -> SimulationResult:
    """Run ``maneuver`` on the plant with the controllers of ``setup``.

    Parameters
    ----------
    maneuver : SineWithDwell, SlowlyIncreasingSteer or RecordedSteering
    setup : SimulationSetup
    run_id : str, optional
        Defaults to a name built from the maneuver and setup.
    vehicle : Vehicle, optional
        Use this vehicle instead of loading ``setup.vehicle_file``.
    brake_controller : Controller, optional
        Writes the brake pressure commands when ``setup.esc == 'recorded'``.
    record : tuple of str, optional
        Record only these channels (default every output): sampling is a
        Python loop per channel, so a fast 1 kHz log of a few channels asks
        for them.

    Returns
    -------
    SimulationResult
    """
    from plant import Bus, Plant

    from replay.maneuvers import Driver

    vehicle = vehicle if vehicle is not None else load_setup_vehicle(setup)
    controllers = build_controllers(setup, vehicle, brake_controller)
    driver = Driver(maneuver)
    plant = Plant(vehicle, semi_active_dampers=setup.ces, step_s=setup.plant_step_s)
    try:
        bus = Bus(plant, [driver, *controllers], communication_interval_s=setup.communication_interval_s)
        entry = maneuver.entry_speed_kmh / 3.6
        bus.reset(entry_speed_mps=entry, speed_hold_until_s=maneuver.speed_hold_until_s)
        names = list(plant.output_names)
        for c in controllers:
            names += [n for n in getattr(c, "states", {}) if n not in names]
        if record is not None:
            names = [n for n in names if n in set(record)]
            bus.read_only(names)
        capacity = int(maneuver.duration_s * setup.output_rate_hz) + 2
        recorder = Recorder(names, capacity)
        states = [c.states for c in controllers if getattr(c, "states", None)]
        started = time.perf_counter()
        stopped = run_loop(bus, driver, recorder, maneuver.duration_s, setup.output_every, states)
        wall = time.perf_counter() - started
    finally:
        plant.close()
    frame = recorder.frame()
    meta = maneuver.metadata()
    parameters = dict(meta.get("parameters", {}))
    parameters.update({"esc": setup.esc, "ces": setup.ces, "overrides": [f"{k}={v}" for k, v in setup.overrides],
                       "output_rate_hz": setup.output_rate_hz})
    run_id = run_id or default_run_id(maneuver, setup)
    metadata = RunMetadata(
        run_id=run_id, source="simulation", vehicle=vehicle_id(setup.vehicle_file),
        maneuver=meta["maneuver"], amplitude_deg=meta.get("amplitude_deg"), direction=meta.get("direction"),
        entry_speed_kmh=meta.get("entry_speed_kmh"), gvwr_kg=getattr(vehicle, "gvwr_kg", None),
        created_at=created_at(), software_version=__version__, seed=0, parameters=parameters,
        extra={k: str(v) for k, v in (extra_metadata or {}).items()})
    return SimulationResult(frame=frame, metadata=metadata, config_toml=config_toml(setup, vehicle, controllers),
                            wall_time_s=wall, simulated_s=float(frame.index[-1]), stopped_early_at_s=stopped)


def vehicle_id(vehicle_file: str) -> str:
    """``datasets/vehicles/expedition-2003.toml`` -> ``expedition-2003``."""
    from pathlib import Path

    return Path(vehicle_file).stem


def default_run_id(maneuver, setup: SimulationSetup) -> str:
    meta = maneuver.metadata()
    parts = [meta["maneuver"]]
    if meta.get("amplitude_deg") is not None:
        parts.append(f"{meta['amplitude_deg']:g}deg")
    if meta.get("direction"):
        parts.append(meta["direction"])
    parts.append(f"{meta.get('entry_speed_kmh', 0):g}kmh")
    parts.append(f"esc-{setup.esc}")
    parts.append("ces" if setup.ces else "passive")
    if setup.overrides:  # a what-if is another run: name it apart, stably
        text = ";".join(f"{k}={v}" for k, v in setup.overrides)
        parts.append("set-" + hashlib.sha1(text.encode()).hexdigest()[:8])
    return "-".join(parts)
