"""The regression's result cache: one JSON per run, keyed by everything that determines it.

Key = sha256 of: the recording's sha256, the nominal vehicle and controller
configuration as the replay builds it (the full ``config.toml`` text with
overrides applied, and the tire file's sha256), and the code version (a hash
of the source files of ``plant``, ``esc``, ``ces``, ``replay``,
``validation`` and the base modules of ``trackreplay``). A cached result is
used only when all of them are the same, so a second regression with nothing
changed reads JSON only, and an interrupted one resumes where it stopped
(each run's result is written, atomically, as soon as it is known).

Location: ``.cache/regress/`` in the repository (``TRACKREPLAY_CACHE`` sets
another cache root).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

from trackreplay.errors import atomic_output

ROOT = Path(__file__).resolve().parents[2]
CODE_PACKAGES = ("plant", "esc", "ces", "replay", "validation")
BASE_MODULES = ("__init__.py", "catalog.py", "units.py", "params.py", "errors.py", "cosim.py")
CACHE_VERSION = 1


def default_cache_dir() -> Path:
    root = os.environ.get("TRACKREPLAY_CACHE")
    return (Path(root) if root else ROOT / ".cache") / "regress"


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """sha256 over the source files that compute a regression's numbers (path and content)."""
    files = [p for pkg in CODE_PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))]
    files += [ROOT / "trackreplay" / m for m in BASE_MODULES if (ROOT / "trackreplay" / m).is_file()]
    h = hashlib.sha256()
    for p in files:
        h.update(p.relative_to(ROOT).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


@functools.lru_cache(maxsize=64)
def configuration(vehicle_file: str, esc: str, ces: bool, overrides: tuple) -> str:
    """The nominal model's configuration text for a replay (vehicle with overrides, controllers, tire sha256)."""
    from replay.runfile.reader import file_sha256
    from replay.simulate import SimulationSetup, build_controllers, config_toml, load_setup_vehicle

    setup = SimulationSetup(vehicle_file=vehicle_file, esc=esc, ces=ces, overrides=overrides)
    vehicle = load_setup_vehicle(setup)
    text = config_toml(setup, vehicle, build_controllers(setup, vehicle))
    return text + f"\n# tire sha256 {file_sha256(vehicle.tire_path)}\n"


def run_key(recording_sha256: str, config_text: str, code: str, identity: tuple = ()) -> str:
    """The cache key of one run's result. ``identity`` (run id, campaign, maneuver) is in it: the result
    carries them and the evaluation branches on the maneuver, so two manifest entries of one file, or an
    entry whose maneuver was edited, are results of their own."""
    doc = {"v": CACHE_VERSION, "recording": recording_sha256, "config": config_text, "code": code,
           "identity": list(identity)}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


class Cache:
    """JSON results under ``directory``, one file per key (``None``: caching off)."""

    def __init__(self, directory: Path | None):
        self.directory = Path(directory) if directory is not None else None

    def get(self, key: str) -> dict | None:
        if self.directory is None:
            return None
        path = self.directory / f"{key}.json"
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None  # absent or damaged: recompute

    def put(self, key: str, result: dict) -> None:
        if self.directory is None:
            return
        with atomic_output(self.directory / f"{key}.json") as tmp:
            tmp.write_text(json.dumps(result, sort_keys=True), encoding="utf-8")
