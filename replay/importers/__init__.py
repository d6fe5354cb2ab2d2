"""Import test-track recordings (CSV, Racelogic VBOX, ASAM MDF4) into the run format.

:func:`read_recording` reads a file into catalog channels (SI, ISO 8855) and
the run's metadata; :func:`import_recording` also writes the run file. The
input is opened read-only and never modified; the output appears only when
everything succeeded (atomic rename). Metadata is taken from the file (its
own start time and date, never the clock), so importing the same file with
the same options gives the same bytes.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from replay.importers.common import ChannelMap, Converted, convert, load_map
from replay.runfile import Measurement, RunMetadata, write_run
from trackreplay import __version__
from trackreplay.errors import InputError, refuse_overwrite

DATASETS = Path(__file__).resolve().parents[2] / "datasets"
DEFAULT_MAPS = {"vbo": DATASETS / "maps" / "racelogic_vbox.toml"}
SUFFIXES = {".csv": "csv", ".vbo": "vbo", ".mf4": "mf4", ".mdf": "mf4"}
FORMATS = ("csv", "vbo", "mf4")


@dataclass(frozen=True)
class ImportOptions:
    """The options of ``trackreplay import``.

    Attributes
    ----------
    format : {'csv', 'vbo', 'mf4'}, optional
        Default: from the file suffix.
    convention : {'iso', 'sae'}
        Axis convention of the source (``sae``: y right, z down).
    map_path : Path, optional
        Channel map; VBOX files default to the Racelogic map.
    meta : dict of str to str
        ``--meta key=value`` entries for the ``run`` record (they win).
    sensor_position_m : tuple of 3 floats, optional
        Inertial sensor position from the CG, ISO body axes, m.
    accel_frame : {'body', 'corrected'}
        How the accelerations were measured (test-track default: body-fixed).
    """

    format: str | None = None
    convention: str = "iso"
    map_path: Path | None = None
    meta: dict[str, str] = field(default_factory=dict)
    sensor_position_m: tuple[float, float, float] | None = None
    accel_frame: str = "body"


@dataclass(frozen=True)
class Recording:
    """A recording read into the run's terms (not yet written)."""

    frame: pd.DataFrame
    extra_units: dict[str, str]
    metadata: RunMetadata
    measurement: Measurement


def detect_format(path: Path, given: str | None) -> str:
    if given is not None:
        if given not in FORMATS:
            raise InputError(path, f"unknown format {given!r} (known: {', '.join(FORMATS)})")
        return given
    try:
        return SUFFIXES[path.suffix.lower()]
    except KeyError:
        raise InputError(path, f"cannot tell the format from the suffix {path.suffix!r}; pass --format "
                               f"({'|'.join(FORMATS)})") from None


def _reader(fmt: str):
    if fmt == "csv":
        from replay.importers.csv import read_csv
        return read_csv
    if fmt == "vbo":
        from replay.importers.vbo import read_vbo
        return read_vbo
    from replay.importers.mf4 import read_mf4
    return read_mf4


def read_recording(src: str | Path, options: ImportOptions = ImportOptions()) -> Recording:
    """Read ``src`` into catalog channels and run metadata; see the module docstring."""
    src = Path(src)
    fmt = detect_format(src, options.format)
    map_path = options.map_path or DEFAULT_MAPS.get(fmt)
    chmap = load_map(map_path) if map_path is not None else None
    table = _reader(fmt)(src, chmap)
    converted = convert(table, chmap, options.convention)
    record = _run_record(src, fmt, chmap, table.metadata, converted, options.meta)
    try:
        metadata = RunMetadata.from_record(record)
        metadata.to_record()
    except (ValueError, KeyError) as exc:
        raise InputError("--meta", str(exc.args[0] if exc.args else exc)) from None
    try:
        measurement = Measurement(sensor_position_m=options.sensor_position_m, accel_frame=options.accel_frame,
                                  convention=options.convention)
    except ValueError as exc:
        raise InputError("--sensor-position/--accel-frame", str(exc)) from None
    return Recording(converted.frame, converted.extra_units, metadata, measurement)


def import_recording(src: str | Path, out: str | Path, options: ImportOptions = ImportOptions()) -> Recording:
    """Read ``src`` and write the run file ``out`` (never a partial file)."""
    src, out = Path(src), Path(out)
    refuse_overwrite(src, out)
    rec = read_recording(src, options)
    rec = with_quality_findings(rec)
    write_run(out, rec.frame, rec.metadata, rec.measurement, extra_units=rec.extra_units or None)
    return rec


def with_quality_findings(rec: Recording) -> Recording:
    """``rec`` with the data-quality findings stored in its metadata (the data are not touched)."""
    from replay.quality import check_frame, findings_to_metadata

    findings = check_frame(rec.frame, rec.measurement)
    extra = dict(rec.metadata.extra)
    extra.update(findings_to_metadata(findings))
    return Recording(rec.frame, rec.extra_units, rec.metadata.replace(extra=extra), rec.measurement)


def _run_record(src: Path, fmt: str, chmap: ChannelMap | None, file_meta: dict[str, str], converted: Converted,
                meta: dict[str, str]) -> dict[str, str]:
    record = {"run_id": src.stem, "source": "test-track", "software_version": __version__,
              "imported_from": src.name, "source_format": fmt, "source_sha256": _sha256(src)}
    if chmap is not None:
        record["channel_map"] = chmap.path.name
    renamed = {k: v for k, v in converted.sources.items() if k != v}
    if renamed:
        record["column_sources"] = json.dumps(renamed, sort_keys=True)
    if converted.ignored:
        record["ignored_columns"] = json.dumps(list(converted.ignored))
    record.update(file_meta)
    record.update(meta)
    return record


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def parse_meta(items: list[str]) -> dict[str, str]:
    """``["vehicle=expedition-2003", ...]`` -> dict; a malformed item is an error."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError("--meta", f"expected key=value, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def parse_position(text: str) -> tuple[float, float, float]:
    """``"1.2,0,-0.3"`` -> (1.2, 0.0, -0.3) m."""
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(v == v and abs(v) != float("inf") for v in values):
        raise InputError("--sensor-position", f"expected x,y,z in m, got {text!r}")
    return values  # type: ignore[return-value]
