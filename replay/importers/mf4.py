"""ASAM MDF4 (``.mf4``) files, read with asammdf.

Every channel keeps its own time stamps (its channel group's master, s):
the run's time axis is the union of all of them, and a channel is "not
sampled" at the instants of the other groups. Nothing is resampled (asammdf
resamples only when asked to, or when signals of different rates are
appended together; reading never does here). Names and units come from the
file; with ``--map`` they map to catalog names like CSV columns.

Channels whose samples are not numbers (text, byte arrays, structures), or
that hold samples the logger marked invalid (invalidation bits), are an
error unless the map lists them under ``ignore``.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import sys
from pathlib import Path

import numpy as np

from replay.importers.common import (MAX_TIME_NS, ChannelMap, RawTable, check_finite, check_time_order,
                                     one_line, read_bytes)
from trackreplay.errors import InputError


def read_mf4(path: str | Path, chmap: ChannelMap | None = None) -> RawTable:
    """Read an MDF4 file into a :class:`RawTable`."""
    path = Path(path)
    read_bytes(path)  # empty and unreadable files fail here with the usual message
    signals, metadata = _signals(path)
    ignore = chmap.ignore if chmap is not None else frozenset()
    seen: dict[str, str] = {}
    kept = []
    for sig in signals:
        place = f"channel '{sig.name}' (group {sig.group_index})"
        if sig.name in ignore:
            kept.append((sig, place, None))
            continue
        if sig.name in seen:
            raise InputError(path, f"duplicate channel {sig.name!r} (also {seen[sig.name]})", where=place)
        seen[sig.name] = place
        if sig.samples.dtype.kind not in "fiub" or sig.samples.ndim != 1:
            raise InputError(path, f"samples are not numbers (dtype {sig.samples.dtype}); list the channel under "
                                   "'ignore' in the --map file to leave it out", where=place)
        t = np.asarray(sig.timestamps, dtype=np.float64)
        if not np.all(np.isfinite(t)):
            raise InputError(path, "time stamp is not finite", where=place)
        if t.size and np.abs(t).max() >= MAX_TIME_NS / 1e9:
            raise InputError(path, f"time stamp {float(np.abs(t).max())!r} s out of range (int64 ns)", where=place)
        ns = np.round(t * 1e9).astype(np.int64)
        check_time_order(path, ns, lambda i, place=place, t=t: f"{place}, t={float(t[i])!r} s")
        _check_valid(path, sig, t, place)
        vals = sig.samples.astype(np.float64)
        check_finite(path, vals, place, lambda i, t=t: f"t={float(t[i])!r} s")
        kept.append((sig, place, (ns, vals)))
    columns = [(sig, place, data) for sig, place, data in kept if data is not None]
    if not columns:
        raise InputError(path, "no numeric channels")
    time_ns = np.unique(np.concatenate([data[0] for _, _, data in columns]))
    values = np.full((time_ns.size, len(columns)), np.nan)
    for k, (_, _, (ns, vals)) in enumerate(columns):
        values[np.searchsorted(time_ns, ns), k] = vals

    def row_place(i: int) -> str:
        return f"t={int(time_ns[i]) / 1e9!r} s"

    names = [sig.name for sig, _, _ in columns] + [sig.name for sig, _, data in kept if data is None]
    # Ignored channels stay in the table (as not sampled) so that the map decides, visibly.
    values = np.hstack([values, np.full((time_ns.size, len(names) - len(columns)), np.nan)])
    units = [(sig.unit or None) for sig, _, _ in columns] + [None] * (len(names) - len(columns))
    places = [p for _, p, _ in columns] + [p for _, p, d in kept if d is None]
    return RawTable(path=path, names=names, units=units, time_ns=time_ns, values=values, places=places,
                    metadata=metadata, row_place=row_place)


def _check_valid(path: Path, sig, t: np.ndarray, place: str) -> None:
    """Samples the logger marked invalid (MDF4 invalidation bits) hold no measurement: an error, like a NaN."""
    bits = getattr(sig, "invalidation_bits", None)
    if bits is None:
        return
    bits = np.asarray(bits, dtype=bool)
    if bits.any():
        i = int(np.argmax(bits))
        raise InputError(path, f"{int(bits.sum())} sample(s) marked invalid by the logger, the first at "
                               f"t={float(t[i])!r} s; list the channel under 'ignore' in the --map file to leave "
                               "it out", where=place)


def _open(mdf_class, path: Path):
    """Open with asammdf; a file it cannot read is an InputError.

    asammdf 8.8's ``MDF4.__del__`` raises AttributeError on an object whose
    ``__init__`` failed, which Python prints as "Exception ignored in ..."
    after our one-line error. That one report is swallowed while the failed
    object is collected; everything else reaches the previous hook.
    """
    previous = sys.unraisablehook

    def hook(unraisable):
        if not (isinstance(unraisable.exc_value, AttributeError) and "MDF" in repr(unraisable.object)):
            previous(unraisable)

    sys.unraisablehook = hook
    try:
        try:
            return mdf_class(path)
        except Exception as exc:  # asammdf raises many types for a file that is not MDF
            failure = one_line(exc)
        gc.collect()
    finally:
        sys.unraisablehook = previous
    raise InputError(path, f"not a readable MDF file: {failure}")


def _signals(path: Path):
    """All non-master signals and what the header says about the recording."""
    from asammdf import MDF  # imported here: asammdf is slow to import and only MF4 needs it

    with _quiet_asammdf():
        return _read_signals(MDF, path)


@contextlib.contextmanager
def _quiet_asammdf():
    """asammdf logs what it dislikes to stderr; the InputError says it, on one line."""
    logger = logging.getLogger("asammdf")
    disabled = logger.disabled
    logger.disabled = True
    try:
        yield
    finally:
        logger.disabled = disabled


def _read_signals(MDF, path: Path):
    mdf = _open(MDF, path)
    try:
        signals = list(mdf.iter_channels(skip_master=True))
        meta = {"logger": "ASAM MDF", "mdf_version": str(mdf.version)}
        start = mdf.header.start_time
        if start is not None:
            meta["start_time_utc"] = start.isoformat().replace("+00:00", "Z")
            meta["created_at"] = meta["start_time_utc"]
    except Exception as exc:
        raise InputError(path, f"cannot read the MDF channels: {one_line(exc)}") from None
    finally:
        mdf.close()
    return signals, meta
