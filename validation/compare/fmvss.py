"""FMVSS 126 for the comparison: exact BOS/COS for alignment, and the metrics side by side.

:mod:`validation.fmvss126` evaluates one Sine with Dwell run from its
DataFrame, metadata and measurement record (:func:`measure_swd`, S7.11;
:func:`judge`, S5.2). It is imported lazily: when it is missing, the
comparison falls back to its own small BOS and the side-by-side hook
returns None (the comparison's notes say so).
"""

from __future__ import annotations

import importlib
from typing import Any

NOT_AVAILABLE = "FMVSS 126 side by side: validation.fmvss126 (measure_swd) is not available"

# Scalar fields of an SwdMeasurement shown side by side (times in run time, s; rates rad/s).
MEASUREMENT_FIELDS = ("amplitude_deg", "direction", "bos_s", "reversal_s", "cos_s", "entry_speed_kmh",
                      "peak_time_s", "peak_yaw_rate", "yaw_rate_1", "yaw_rate_2", "ratio_1", "ratio_2",
                      "displacement_m", "spin_out")


def _module():
    try:
        return importlib.import_module("validation.fmvss126")
    except ImportError:
        return None


def available() -> bool:
    m = _module()
    return m is not None and hasattr(m, "measure_swd")


def measure(run):
    """The S7.11 measurement of one run, or None when validation.fmvss126 is not available.

    Parameters
    ----------
    run
        An object with ``metadata``, ``measurement`` and ``to_pandas()``
        (an open :class:`~replay.runfile.Run` or a
        :class:`~validation.compare.comparison.LoadedRun`).
    """
    m = _module()
    if m is None or not hasattr(m, "measure_swd"):
        return None
    return m.measure_swd(run.to_pandas(), run.metadata, run.measurement)


def events(measurement) -> tuple[float | None, float | None]:
    """(BOS, COS) in run time, s, of a measurement (None where not found)."""
    if measurement is None:
        return None, None
    return measurement.bos_s, measurement.cos_s


def summary(measurement, gvwr_kg: float | None) -> dict[str, Any]:
    """Flat dict of one run's FMVSS 126 numbers and its lateral-stability verdict."""
    m = _module()
    out = {name: getattr(measurement, name) for name in MEASUREMENT_FIELDS}
    out["valid"] = measurement.valid
    result = m.judge(measurement, None, None, gvwr_kg) if hasattr(m, "judge") else None
    out["pass_lateral_stability"] = None if result is None else result.pass_stability
    out["reasons"] = "; ".join(measurement.reasons)
    return out


def side_by_side(rec_measurement, sim_measurement, rec_meta, sim_meta) -> dict[str, Any] | None:
    """``{"rec": summary, "sim": summary}`` of two measurements, or None if either is missing."""
    if rec_measurement is None or sim_measurement is None:
        return None
    return {"rec": summary(rec_measurement, rec_meta.gvwr_kg),
            "sim": summary(sim_measurement, sim_meta.gvwr_kg or rec_meta.gvwr_kg)}


def fmvss_side_by_side(rec_run, sim_run) -> dict[str, Any] | None:
    """FMVSS 126 metrics of a recording and a simulation of one Sine with Dwell, side by side.

    Returns None (see :data:`NOT_AVAILABLE`) while validation.fmvss126 is
    not there. Responsiveness needs the series' A and is not judged here;
    lateral stability is.
    """
    return side_by_side(measure(rec_run), measure(sim_run), rec_run.metadata, sim_run.metadata)
