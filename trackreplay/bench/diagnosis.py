"""Diagnosis benchmark: recovery rate (mechanism x noise level x seeds) and time to diagnose.

For each mechanism of :data:`MECHANISMS` and noise level of :data:`NOISE_LEVELS` (x0.5 .. x4
the default) it generates proving-ground ``diagnosis`` campaigns with each seed of
:data:`SEEDS` (:func:`replay.proving_ground.generate_campaign`, ``--perturb default``), only
that mechanism on, and records top-1 identification, the median error of the main parameter
(over the runs that named it) and the false-discovery rate (significant mechanisms that were
not put in, per diagnosis). To stay affordable the recovery table uses the campaign's nine
runs without ESC (:data:`RECOVERY_RUNS`: none of these mechanisms needs braking). It also
times the diagnosis of the full 12-run campaign on this machine's 2 cores (target: 3 min).
The table is printed (markdown) for the README.

The whole table takes about an hour here (32 diagnoses of 9 runs, 1.5-5 min each), so it resumes: each
cell's result goes to :data:`RESULTS` as soon as it is done, keyed by the git trees of the
code and data it ran on (:func:`code_identity`), and a later run reuses a cell only when
those are unchanged and committed (the printed row says when it was measured).
"""

from __future__ import annotations

import datetime
import hashlib
import json
import math
import statistics
import subprocess
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from trackreplay.bench import Comparison, benchmark
from trackreplay.errors import TrackreplayError, atomic_output

#: mechanism -> (main parameter, value put in). Four mechanisms (32 diagnoses of 9 runs, about
#: 50 min on 2 cores); the other eight are covered case by case by ``make proof``.
MECHANISMS = {
    "body_mount_compliance": ("body_mount_compliance.roll_stiffness", 2.5e5),
    "steering_compliance": ("steering_compliance.compliance", 3.0e-5),
    "accelerometer_gravity": ("accelerometer_gravity.gravity_scale", 1.0),
    "sensor_offset": ("sensor_offset.offset_x", -0.8),
}
NOISE_LEVELS = ("x0.5", "x1", "x2", "x4")
SEEDS = (21, 22)
TIMING_SEED = 31
TIMING_EFFECT = "body_mount_compliance.roll_stiffness=2.5e5"
WORKERS = 2
CREATED_AT = "2025-01-15T00:00:00Z"  # pinned: the same arguments give the same recordings
ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "out" / "bench-diagnosis.json"
CODE_DIRS = ("plant", "esc", "ces", "replay", "validation", "datasets", "trackreplay", "pyproject.toml")


def recovery_runs():
    """The diagnosis campaign without its ESC runs (9 of 12: 6 train, 3 holdout)."""
    from replay.proving_ground.campaigns import diagnosis_runs

    return [r for r in diagnosis_runs() if r.esc == "off"]


def _generate(folder, effects, noise, seed, runs=None):
    from replay.proving_ground import generate_campaign

    generate_campaign("diagnosis", folder, runs=runs, effects=effects, perturb="default", noise=noise, seed=seed,
                      workers=WORKERS, progress=None, created_at=CREATED_AT)


def one_cell(name, key, truth, noise, seeds, pool, workdir) -> dict:
    """Top-1 rate, median main-parameter error and false discoveries per run of one table cell."""
    from validation.diagnosis.pipeline import diagnose

    hits, errors, false = 0, [], 0
    for seed in seeds:
        folder = Path(workdir) / f"{name}-{noise}-{seed}"
        _generate(folder, [f"{key}={truth!r}"], noise, seed, runs=recovery_runs())
        dx = diagnose([str(folder)], pool=pool, workers=WORKERS)
        top = dx.winners[0].fit if dx.winners else None
        if top is not None and [c.name for c in top.candidates] == [name]:
            hits += 1
            value = dict(zip([v.key for v in top.variables()], top.values))[key]
            errors.append(abs(value - truth) / abs(truth))
        false += len({c.name for h in dx.hypotheses if h.significant for c in h.fit.candidates} - {name})
    return {"mechanism": name, "noise": noise, "top1": hits / len(seeds),
            "median_error": statistics.median(errors) if errors else math.nan,
            "false_discovery": false / len(seeds), "seeds": list(seeds)}


def recovery_table(mechanisms, noise_levels, seeds, pool, workdir, store=None) -> list[dict]:
    """The table's rows; each printed as soon as its cell is done (a long run shows its progress).
    With ``store`` (:class:`CellStore`), cells measured on the same code are reused and new ones saved."""
    print(HEADER, flush=True)
    rows = []
    for name, (key, truth) in mechanisms.items():
        for noise in noise_levels:
            cell = {"mechanism": name, "key": key, "truth": truth, "noise": noise, "seeds": list(seeds)}
            row = store.get(cell) if store is not None else None
            if row is None:
                row = one_cell(name, key, truth, noise, seeds, pool, workdir)
                if store is not None:
                    row = store.put(cell, row)
            rows.append(row)
            print(_row(rows[-1]), flush=True)
    return rows


def code_identity(root: Path = ROOT) -> str | None:
    """The git trees of :data:`CODE_DIRS` at HEAD, hashed; None when git is missing or any of them has
    uncommitted changes (then nothing is reused or stored: a result must name the code it came from)."""
    try:
        git = ["git", "-C", str(root)]
        dirty = subprocess.run(git + ["status", "--porcelain", "--", *CODE_DIRS], capture_output=True,
                               text=True, check=True).stdout.strip()
        trees = subprocess.run(git + ["rev-parse", *[f"HEAD:{d}" for d in CODE_DIRS]], capture_output=True,
                               text=True, check=True).stdout.split()
        head = subprocess.run(git + ["rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    if dirty or len(trees) != len(CODE_DIRS):
        return None
    return hashlib.sha1(" ".join(trees).encode()).hexdigest()[:12] + " " + head


class CellStore:
    """Finished cells in :data:`RESULTS` (JSON), reused while the code they ran on is unchanged."""

    def __init__(self, path: Path = RESULTS, identity: str | None = None):
        self.path = path
        self.identity = identity
        self.code = identity.split()[0] if identity else None
        self.cells = self._read()

    def _read(self) -> list[dict]:
        """The stored cells; a file that is not this store's is an error (never overwritten unasked)."""
        if not self.path.exists():
            return []
        need = ("mechanism", "key", "truth", "noise", "seeds", "top1", "median_error", "false_discovery", "code")
        try:
            cells = json.loads(self.path.read_text(encoding="utf-8"))["cells"]
            bad = next((i for i, c in enumerate(cells) if not (isinstance(c, dict) and all(k in c for k in need))),
                       None)
        except (ValueError, KeyError, TypeError) as e:
            raise TrackreplayError(f"{self.path}: not a diagnosis bench result file ({e}); "
                                   "remove it to start the table afresh") from None
        if bad is not None:
            raise TrackreplayError(f"{self.path}: cell {bad} lacks one of {', '.join(need)}; "
                                   "remove the file to start the table afresh")
        return cells

    @staticmethod
    def _same(a: dict, b: dict) -> bool:
        return all(a.get(k) == b.get(k) for k in ("mechanism", "key", "truth", "noise", "seeds"))

    def get(self, cell: dict) -> dict | None:
        if self.code is None:
            return None
        for c in self.cells:
            if self._same(c, cell) and c.get("code") == self.code:
                return {**c, "median_error": math.nan if c["median_error"] is None else c["median_error"]}
        return None

    def put(self, cell: dict, row: dict) -> dict:
        row = {**cell, **row, "code": self.code, "commit": self.identity.split()[1] if self.identity else "-",
               "date": datetime.date.today().isoformat()}
        if self.code is None:
            return row
        self.cells = [c for c in self.cells if not self._same(c, cell)] + [row]
        stored = [{**c, "median_error": None if _nan(c["median_error"]) else c["median_error"]} for c in self.cells]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_output(self.path) as tmp:
            tmp.write_text(json.dumps({"cells": stored}, indent=1) + "\n", encoding="utf-8")
        return row


def _nan(x) -> bool:
    return x is None or (isinstance(x, float) and math.isnan(x))


HEADER = ("| mechanism | noise | seeds | top-1 | median param. error | false discoveries/run | measured |\n"
          "|---|---|---|---|---|---|---|")


def _row(r) -> str:
    err = "-" if math.isnan(r["median_error"]) else f"{100 * r['median_error']:.1f} %"
    return (f"| {r['mechanism']} | {r['noise']} | {len(r['seeds'])} | {100 * r['top1']:.0f} % | {err} | "
            f"{r['false_discovery']:.2f} | {r.get('date', '-')} {r.get('commit', '')} |")



def time_full_campaign(pool, workdir) -> float:
    """Wall time to diagnose the full 12-run diagnosis campaign (generation not counted), s."""
    from validation.diagnosis.pipeline import diagnose

    folder = Path(workdir) / "twelve"
    _generate(folder, [TIMING_EFFECT], "default", TIMING_SEED)
    started = time.perf_counter()
    diagnose([str(folder)], pool=pool, workers=WORKERS)
    return time.perf_counter() - started


@benchmark("diagnosis", "diagnosis recovery rate (mechanism x noise x seeds) and time for 12 runs")
def run(quick: bool) -> list[Comparison]:
    mechs = dict(list(MECHANISMS.items())[:1]) if quick else MECHANISMS
    levels = ("x1",) if quick else NOISE_LEVELS
    seeds = SEEDS[:1] if quick else SEEDS
    store = None if quick else CellStore(identity=code_identity())   # a bad store fails before any work
    print(f"diagnosis recovery: proving-ground diagnosis campaign, the {len(recovery_runs())} runs without ESC "
          f"(of 12), --perturb default, noise {', '.join(levels)} the default, seeds {', '.join(map(str, seeds))}"
          + (" (quick: one cell, no 12-run timing)" if quick else ""), flush=True)
    if store is not None and store.code is None:
        print("(uncommitted code changes or no git: no cell is reused or stored)", flush=True)
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(WORKERS) as pool:
        rows = recovery_table(mechs, levels, seeds, pool, tmp, store)
        twelve = math.nan if quick else time_full_campaign(pool, tmp)
    if not quick:
        print(f"time to diagnose the 12-run diagnosis campaign on {WORKERS} cores: {twelve:.0f} s (target <= 180 s)")
    top1 = statistics.mean(r["top1"] for r in rows)
    return [Comparison("time to diagnose 12 runs", "s", ("target", 180.0), {"diagnose": twelve}),
            Comparison("mean top-1 identification", "1", ("perfect", 1.0), {"diagnosis": top1})]
