"""A dataset directory: ``manifest.toml``, one MCAP per run, and the ``truth.toml`` sidecar.

``manifest.toml`` (read by the regression and the diagnosis)::

    name = "expedition-2003-trc"
    vehicle_file = "../vehicles/expedition-2003.toml"   # relative to the manifest
    campaigns = ["fmvss126", "validation"]

    [[runs]]
    file = "fmvss126/003-sis-fmvss-ccw-80kmh-3.mcap"
    sha256 = "..."
    campaign = "fmvss126"
    maneuver = "sis"           # swd | sis
    variant = "fmvss"          # sis only
    amplitude_deg = 48.5       # swd only
    direction = "ccw"
    entry_speed_kmh = 80.0
    esc = "thesis"             # thesis | reference | off
    ces = false
    split = "holdout"          # train | holdout

``truth.toml`` holds what the recordings do not: the effects, the
perturbations, the seed and the true sensor. The toolkit's analysis commands
never read it (only a report that compares a diagnosis with it, after the
diagnosis has run, and the tests).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from replay.runfile.reader import file_sha256
from trackreplay.errors import InputError, atomic_output, is_staging

MANIFEST_FILE = "manifest.toml"
TRUTH_FILE = "truth.toml"
_RUN_KEYS = ("file", "sha256", "campaign", "maneuver", "variant", "amplitude_deg", "direction", "entry_speed_kmh",
             "esc", "ces", "split", "run_id")


@dataclass(frozen=True)
class ManifestRun:
    """One run of a dataset (``path`` is absolute, resolved against the manifest's directory)."""

    file: str
    sha256: str
    campaign: str
    maneuver: str
    direction: str
    entry_speed_kmh: float
    esc: str
    ces: bool
    split: str
    run_id: str
    amplitude_deg: float | None = None
    variant: str | None = None
    root: str = "."

    @property
    def path(self) -> Path:
        return Path(self.root) / self.file

    def to_toml(self) -> dict:
        out = {}
        for key in _RUN_KEYS:
            v = getattr(self, key)
            if v is not None:
                out[key] = v
        return out


@dataclass(frozen=True)
class Manifest:
    """A dataset: its name, the nominal vehicle file (absolute) and its runs."""

    name: str
    vehicle_file: str
    runs: tuple[ManifestRun, ...]
    campaigns: tuple[str, ...] = ()
    root: str = "."
    description: str = ""
    extra: dict = field(default_factory=dict)

    def split(self, which: str) -> list[ManifestRun]:
        """The runs of split ``which`` (``train`` or ``holdout``)."""
        return [r for r in self.runs if r.split == which]

    def campaign(self, which: str) -> list[ManifestRun]:
        return [r for r in self.runs if r.campaign == which]

    @property
    def path(self) -> Path:
        return Path(self.root) / MANIFEST_FILE


def _rel(path: Path, root: Path) -> str:
    """``path`` relative to ``root`` when both lie in one tree (a dataset in the repository), else absolute."""
    import os

    a, b = path.resolve(), root.resolve()
    try:
        common = Path(os.path.commonpath([a, b]))
    except ValueError:  # another drive
        return str(a)
    if len(common.parts) < 3:  # only "/" or one top directory in common: keep it absolute
        return str(a)
    return Path(os.path.relpath(a, b)).as_posix()


def write_manifest(root, name: str, vehicle_file, runs: list[ManifestRun], campaigns: list[str],
                   description: str = "", final_root=None) -> Path:
    """Write ``root/manifest.toml`` (atomically); ``vehicle_file`` is stored relative to ``final_root``
    (where the dataset will be read from, when ``root`` is a staging directory; default ``root``)."""
    import tomli_w

    root = Path(root)
    doc = {"name": name, "description": description,
           "vehicle_file": _rel(Path(vehicle_file), Path(final_root) if final_root is not None else root),
           "campaigns": list(campaigns), "runs": [r.to_toml() for r in runs]}
    path = root / MANIFEST_FILE
    with atomic_output(path) as tmp:
        tmp.write_text(_header("manifest") + tomli_w.dumps(doc), encoding="utf-8")
    return path


def write_truth(root, truth: dict) -> Path:
    """Write ``root/truth.toml`` (atomically)."""
    import tomli_w

    path = Path(root) / TRUTH_FILE
    with atomic_output(path) as tmp:
        tmp.write_text(_header("truth") + tomli_w.dumps(truth), encoding="utf-8")
    return path


def _header(kind: str) -> str:
    if kind == "truth":
        return ("# The proving ground's truth: effects, perturbations, seed and the true sensor of this dataset.\n"
                "# The recordings carry none of it. The toolkit's analysis commands never read this file.\n\n")
    return "# A trackreplay dataset: one MCAP per run (sha256 checked by `trackreplay datasets verify`).\n\n"


def load_manifest(path) -> Manifest:
    """Read a dataset's manifest (``path`` is the directory or its ``manifest.toml``).

    Raises
    ------
    InputError
        No manifest, bad TOML, a missing key or a bad value (names the run).
    """
    path = Path(path)
    if path.is_dir():
        path = path / MANIFEST_FILE
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(path, "no manifest: not a dataset directory (expected manifest.toml)") from None
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, f"bad TOML: {exc}") from None
    root = path.parent.resolve()
    for key in ("name", "vehicle_file", "runs"):
        if key not in doc:
            raise InputError(path, f"manifest has no {key!r}")
    runs = []
    for i, r in enumerate(doc["runs"]):
        where = f"runs[{i}]"
        try:
            runs.append(ManifestRun(
                file=str(r["file"]), sha256=str(r["sha256"]), campaign=str(r.get("campaign", "")),
                maneuver=str(r["maneuver"]), direction=str(r["direction"]),
                entry_speed_kmh=float(r["entry_speed_kmh"]), esc=str(r.get("esc", "off")),
                ces=bool(r.get("ces", False)), split=str(r.get("split", "train")),
                run_id=str(r.get("run_id", Path(str(r["file"])).stem)),
                amplitude_deg=float(r["amplitude_deg"]) if "amplitude_deg" in r else None,
                variant=str(r["variant"]) if "variant" in r else None, root=str(root)))
        except KeyError as exc:
            raise InputError(path, f"run has no {exc.args[0]!r}", where=where) from None
        except (TypeError, ValueError) as exc:
            raise InputError(path, f"bad value: {exc}", where=where) from None
        if runs[-1].split not in ("train", "holdout"):
            raise InputError(path, f"split must be 'train' or 'holdout', got {runs[-1].split!r}", where=where)
    vehicle = (root / doc["vehicle_file"]).resolve()
    return Manifest(name=str(doc["name"]), vehicle_file=str(vehicle), runs=tuple(runs),
                    campaigns=tuple(doc.get("campaigns", ())), root=str(root),
                    description=str(doc.get("description", "")))


def read_truth(path) -> dict:
    """The ``truth.toml`` of a dataset (``path`` is the directory or the file). For reports and tests only."""
    path = Path(path)
    if path.is_dir():
        path = path / TRUTH_FILE
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(path, "no truth.toml sidecar") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, f"bad TOML: {exc}") from None


@dataclass(frozen=True)
class Verification:
    """``trackreplay datasets verify``: each run's state."""

    ok: tuple[str, ...]
    changed: tuple[tuple[str, str, str], ...]  # (file, expected, actual)
    missing: tuple[str, ...]
    unlisted: tuple[str, ...]

    @property
    def passed(self) -> bool:
        return not self.changed and not self.missing


def verify_dataset(path) -> Verification:
    """Check every run's sha256 against the manifest; list MCAP files the manifest does not name."""
    m = load_manifest(path)
    ok, changed, missing = [], [], []
    for r in m.runs:
        if not r.path.is_file():
            missing.append(r.file)
            continue
        digest = file_sha256(r.path)
        (ok.append(r.file) if digest == r.sha256 else changed.append((r.file, r.sha256, digest)))
    listed = {Path(r.file).as_posix() for r in m.runs}
    root = Path(m.root)
    # a campaign being added to the dataset now is staged inside it (trackreplay.errors.is_staging)
    found = (p.relative_to(root) for p in root.rglob("*.mcap"))
    unlisted = sorted(rel.as_posix() for rel in found
                      if rel.as_posix() not in listed and not any(is_staging(part) for part in rel.parts))
    return Verification(tuple(ok), tuple(changed), tuple(missing), tuple(unlisted))
