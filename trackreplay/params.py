"""Parameter files: TOML in, frozen dataclasses out, validated on load.

Vehicle, controller and maneuver parameters live in TOML files under
``datasets/``. In code each is a frozen dataclass whose fields declare their
unit and plausible range with :func:`param`. :func:`load` reads a file,
checks every key (missing, unknown, wrong type, out of range) and names the
key and file in the error. :func:`override` applies ``--set a.b.c=value``
overrides with the same checks, and :func:`to_dict` / :func:`dumps` write a
configuration back (for run attachments and augmented vehicle files).

Optional tables: a field typed ``SomeParams | None`` with default ``None`` is
switched on by the presence of its table in the file.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import tomli_w

from trackreplay.errors import ConfigError

T = TypeVar("T")


def param(unit: str = "1", *, min: float | None = None, max: float | None = None,
          default: Any = dataclasses.MISSING, doc: str = "") -> Any:
    """Declare a parameter field with its unit and plausible range.

    Parameters
    ----------
    unit : str
        SI unit of the value (``"1"`` for dimensionless).
    min, max : float, optional
        Inclusive bounds; a value outside them is a load error.
    default : optional
        Default when the key is absent; without one the key is required.
    doc : str
        One-line description (shown by ``trackreplay mechanisms``).
    """
    meta = {"unit": unit, "min": min, "max": max, "doc": doc}
    if isinstance(default, (list, dict)):
        raise TypeError("mutable defaults are not allowed in frozen parameters")
    return dataclasses.field(default=default, metadata=meta)


def load(cls: type[T], path: str | Path, table: str | None = None) -> T:
    """Load and validate ``cls`` from the TOML file ``path``.

    Parameters
    ----------
    cls : dataclass type
    path : str or Path
    table : str, optional
        Read only this top-level table of the file.
    """
    data = read_toml(path)
    if table is not None:
        if table not in data:
            raise ConfigError(path, f"missing table [{table}]", where=f"key '{table}'")
        data = data[table]
    return build(cls, data, file=path)


def read_toml(path: str | Path) -> dict:
    """Parse a TOML file; syntax errors name the file, line and column."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(p, f"cannot read: {exc.strerror}") from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(p, f"not UTF-8 text (byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(p, f"invalid TOML: {exc}") from None


def build(cls: type[T], mapping: Any, *, file: str | Path = "<memory>", prefix: str = "") -> T:
    """Build ``cls`` from a mapping, validating every key."""
    if not isinstance(mapping, dict):
        raise ConfigError(file, f"expected a table, got {type(mapping).__name__}", where=_where(prefix or cls.__name__))
    hints, fields = _fields(cls)
    unknown = set(mapping) - set(fields)
    if unknown:
        key = sorted(unknown)[0]
        near = difflib.get_close_matches(key, list(fields), n=3)
        hint = f"; did you mean {', '.join(near)}?" if near else f"; known keys: {', '.join(fields)}"
        raise ConfigError(file, "unknown key" + hint, where=_where(_join(prefix, key)))
    values = {}
    for name, f in fields.items():
        key = _join(prefix, name)
        if name not in mapping:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(file, "missing key", where=_where(key))
            continue
        values[name] = _convert(hints[name], mapping[name], f, file, key)
    return cls(**values)


@functools.lru_cache(maxsize=None)
def _fields(cls: type) -> tuple[dict, dict]:
    """``cls``'s resolved type hints and its init fields by name (resolving the hints is the slow part
    of a build, and a class does not change)."""
    return typing.get_type_hints(cls), {f.name: f for f in dataclasses.fields(cls) if f.init}


def override(obj: T, dotted: str, value: Any, *, file: str = "--set") -> T:
    """Return a copy of ``obj`` with ``dotted`` (``a.b.c``) set to ``value``.

    ``value`` may be a string (as typed on the command line); it is parsed as
    a TOML value. Setting a key inside an absent optional table switches the
    table on with its defaults.
    """
    if isinstance(value, str):
        value = parse_value(value)
    data = to_dict(obj)
    node = data
    parts = dotted.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(file, "not a table", where=_where(dotted))
    node[parts[-1]] = value
    return build(type(obj), data, file=file)


def parse_value(text: str) -> Any:
    """Parse one TOML value (``0.5``, ``true``, ``"x"``, ``[1, 2]``); bare words are strings."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def to_dict(obj: Any) -> Any:
    """Plain TOML-able dict of a parameter dataclass (``None`` tables dropped)."""
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if v is None:
                continue
            out[f.name] = to_dict(v)
        return out
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


def dumps(obj: Any) -> str:
    """TOML text of a parameter dataclass."""
    return tomli_w.dumps(to_dict(obj))


def describe(cls: type) -> dict[str, dict]:
    """``{field: {unit, min, max, default, doc}}`` of a parameter dataclass."""
    out = {}
    for f in dataclasses.fields(cls):
        meta = dict(f.metadata)
        default = None if f.default is dataclasses.MISSING else f.default
        out[f.name] = {"unit": meta.get("unit", "1"), "min": meta.get("min"), "max": meta.get("max"),
                       "default": default, "doc": meta.get("doc", "")}
    return out


def _convert(tp: Any, value: Any, f: dataclasses.Field, file, key: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        if len(args) == 1:
            return _convert(args[0], value, f, file, key)
        for a in args:
            try:
                return _convert(a, value, f, file, key)
            except ConfigError:
                continue
        raise ConfigError(file, f"value {value!r} matches none of {args}", where=_where(key))
    if dataclasses.is_dataclass(tp):
        return build(tp, value, file=file, prefix=key)
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(file, f"expected an array, got {value!r}", where=_where(key))
        args = typing.get_args(tp)
        item_tp = args[0]
        if len(args) != 2 or args[1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(file, f"expected {len(args)} values, got {len(value)}", where=_where(key))
            return tuple(_convert(a, v, f, file, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
        return tuple(_convert(item_tp, v, f, file, f"{key}[{i}]") for i, v in enumerate(value))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(file, f"expected a number, got {value!r}", where=_where(key))
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(file, f"value {value} is not finite", where=_where(key))
        _check_range(value, f, file, key)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(file, f"expected an integer, got {value!r}", where=_where(key))
        _check_range(value, f, file, key)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(file, f"expected true or false, got {value!r}", where=_where(key))
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(file, f"expected a string, got {value!r}", where=_where(key))
        return value
    if typing.get_origin(tp) is typing.Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            raise ConfigError(file, f"value {value!r} is not one of {', '.join(map(repr, choices))}", where=_where(key))
        return value
    raise TypeError(f"unsupported parameter type {tp!r} for {key}")  # pragma: no cover


def _check_range(value: float, f: dataclasses.Field, file, key: str) -> None:
    lo, hi = f.metadata.get("min"), f.metadata.get("max")
    unit = f.metadata.get("unit", "")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ConfigError(file, f"value {value} {unit} out of range [{lo}, {hi}]", where=_where(key))


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _where(key: str) -> str:
    return f"key '{key}'"
