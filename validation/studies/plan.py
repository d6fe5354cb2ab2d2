"""Which runs a study makes: amplitudes x directions x configurations, as batch jobs.

A configuration is a label and a :class:`replay.simulate.SimulationSetup`
(vehicle, ESC, CES). Every run is a Sine with Dwell
(:class:`replay.maneuvers.SineWithDwell`, FMVSS 126 S7.9) written as MCAP to
``DIR/runs/<label>/swd-<amplitude>deg-<direction>.mcap`` with the study and
the configuration in its metadata.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from replay.batch import SimulationJob
from replay.maneuvers import SineWithDwell
from replay.simulate import SimulationSetup

DIRECTIONS = ("ccw", "cw")
DEFAULT_AMPLITUDES = "80:300:20"


def parse_amplitudes(text: str) -> tuple[float, ...]:
    """``"80:300:20"`` (start:stop:step, stop included) or ``"80,160,300"`` -> amplitudes, deg.

    Raises
    ------
    ValueError
        Not numbers, a step that is not positive, or an amplitude outside (0, 1000] deg.
    """
    text = text.strip()
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not step > 0 or stop < start:
                raise ValueError(f"amplitudes {text!r}: need start <= stop and a positive step")
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            values = tuple(round(start + k * step, 6) for k in range(n))
        else:
            values = tuple(float(p) for p in text.split(",") if p.strip())
    except ValueError as exc:
        raise ValueError(str(exc) or f"amplitudes {text!r}: expected START:STOP:STEP or A,B,C (deg)") from None
    if not values:
        raise ValueError(f"amplitudes {text!r}: no amplitude given")
    bad = [v for v in values if not (math.isfinite(v) and 0.0 < v <= 1000.0)]
    if bad:
        raise ValueError(f"amplitude {bad[0]:g} deg out of range (0, 1000]")
    values = tuple(sorted(set(values)))
    # A run's file and id name its amplitude to 0.1 deg: two that round alike would be one run.
    for a, b in zip(values, values[1:]):
        if amplitude_tag(a) == amplitude_tag(b):
            raise ValueError(f"amplitudes {a:g} and {b:g} deg name one run ({amplitude_tag(a)} deg): "
                             "give amplitudes at least 0.1 deg apart")
    return values


@dataclass(frozen=True)
class Configuration:
    """One arm of a study: a label (``esc-off``, ``esc-thesis``, ``ces``, ...) and its setup."""

    label: str
    setup: SimulationSetup


@dataclass(frozen=True)
class PlannedRun:
    """A run of a study: what it is and where its MCAP file goes."""

    configuration: Configuration
    amplitude_deg: float
    direction: str
    path: Path
    run_id: str


def amplitude_tag(amplitude_deg: float) -> str:
    """``80`` -> ``080``, ``45.9`` -> ``045.9`` (file names sort by amplitude)."""
    whole = f"{amplitude_deg:05.1f}"
    return whole[:-2] if whole.endswith(".0") else whole


def plan_runs(study: str, configurations: list[Configuration], amplitudes: tuple[float, ...], out_dir: Path,
              directions: tuple[str, ...] = DIRECTIONS) -> list[PlannedRun]:
    """Every (configuration, direction, amplitude) of a study, in that nesting order."""
    runs = []
    for config in configurations:
        for direction in directions:
            for amplitude in amplitudes:
                name = f"swd-{amplitude_tag(amplitude)}deg-{direction}"
                runs.append(PlannedRun(config, amplitude, direction,
                                       Path(out_dir) / "runs" / config.label / f"{name}.mcap",
                                       f"{study}-{config.label}-{name}"))
    return runs


def job(run: PlannedRun, study: str) -> SimulationJob:
    """The batch job of a planned run (study and configuration go into the run's metadata)."""
    maneuver = SineWithDwell(amplitude_deg=run.amplitude_deg, direction=run.direction)
    extra = (("study", study), ("configuration", run.configuration.label))
    return SimulationJob(maneuver, run.configuration.setup, str(run.path), run.run_id, extra)
