"""The dataset-driven regression: every run replayed with the nominal model, scored, judged, compared.

:func:`regress` evaluates each run of a dataset (:mod:`.evaluate`) over a
process pool with a progress bar, reusing cached results (:mod:`.cache`),
forms the FMVSS 126 verdicts of every campaign for the recordings and the
simulations (:mod:`.series`), and compares all of it with the stored
baseline (:mod:`.baseline`). Results come back in manifest order whatever
the completion order, and a cached result is the JSON of a computed one, so
serial, parallel and cached regressions give identical numbers.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from replay.batch import Progress, default_jobs
from replay.proving_ground.dataset import Manifest, load_manifest
from replay.runfile.reader import file_sha256
from trackreplay.errors import InputError
from validation.regress import baseline as B
from validation.regress.cache import Cache, code_version, configuration, default_cache_dir, run_key
from validation.regress.evaluate import RunTask, evaluate
from validation.regress.series import series_verdict

JUDGED = ("pass_stability", "pass_responsiveness")  # per-run metrics that need the whole campaign


@dataclass
class RegressionResult:
    """A regression of one dataset.

    Attributes
    ----------
    dataset : str
    runs : dict
        ``{run_id: {metric: value}}`` in manifest order.
    campaigns : dict
        ``{campaign: {metric: value}}``, per side (``rec``, ``sim``): the verdict,
        the SIS runs' own A, the final amplitude and the number of failed runs.
        Both sides are judged on the series the test drove: the recordings' A.
    moved : list of Moved
        Beyond tolerance against the baseline (empty without one).
    baseline_path : Path or None
        The baseline compared with (None without one).
    default_baseline : Path or None
        Where the dataset keeps its baseline (``<dataset root>/baseline.json``).
    computed, cached : int
        Runs evaluated now, and taken from the cache.
    wall_time_s : float
    notes : dict
        ``{run_id: [notes of the comparison]}``.
    """

    dataset: str
    runs: dict
    campaigns: dict
    moved: list = field(default_factory=list)
    baseline_path: Path | None = None
    computed: int = 0
    cached: int = 0
    wall_time_s: float = 0.0
    notes: dict = field(default_factory=dict)
    code_version: str = ""
    default_baseline: Path | None = None

    @property
    def passed(self) -> bool:
        return not self.moved

    def document(self, tolerances: dict | None = None) -> dict:
        """The baseline layout of this result (what ``--update-baseline`` stores)."""
        return {"dataset": self.dataset, "code_version": self.code_version,
                "tolerances": dict(tolerances or B.DEFAULT_TOLERANCES), "runs": self.runs,
                "campaigns": self.campaigns}

    def to_json(self) -> dict:
        return {**self.document(), "moved": [m.to_dict() for m in self.moved], "computed": self.computed,
                "cached": self.cached, "wall_time_s": self.wall_time_s, "notes": self.notes,
                "baseline": str(self.baseline_path) if self.baseline_path else None}


def tasks(manifest: Manifest, overrides: Sequence[tuple[str, str]] = (), run_ids=None) -> list[RunTask]:
    """One task per run of ``manifest`` (or of the listed run ids), in manifest order."""
    wanted = set(run_ids) if run_ids is not None else None
    out = []
    for r in manifest.runs:
        if wanted is not None and r.run_id not in wanted:
            continue
        if not r.path.is_file():
            raise InputError(r.path, f"run {r.run_id} of the manifest is missing")
        out.append(RunTask(r.run_id, str(r.path), r.campaign, r.maneuver, r.esc, r.ces, manifest.vehicle_file,
                           tuple((str(k), str(v)) for k, v in overrides)))
    if wanted is not None and len(out) != len(wanted):
        unknown = sorted(wanted - {t.run_id for t in out})
        raise InputError(manifest.path, f"no run(s) {', '.join(unknown)} in the manifest")
    return out


def _keys(task_list: list[RunTask], manifest: Manifest) -> list[str]:
    code = code_version()
    shas = {r.run_id: r.sha256 for r in manifest.runs}
    keys = []
    for t in task_list:
        actual = file_sha256(t.path)
        if actual != shas[t.run_id]:
            raise InputError(t.path, f"sha256 {actual[:12]}... differs from the manifest's {shas[t.run_id][:12]}...: "
                                     "the recording changed (`trackreplay datasets verify`)")
        keys.append(run_key(actual, configuration(t.vehicle_file, t.esc, t.ces, t.overrides), code,
                            (t.run_id, t.campaign, t.maneuver)))
    return keys


def evaluate_all(task_list: list[RunTask], keys: list[str], cache: Cache, workers: int,
                 progress=sys.stderr) -> tuple[list[dict], int]:
    """Every task's result (cached or computed now), in task order; and how many came from the cache."""
    results: list[dict | None] = [cache.get(k) for k in keys]
    todo = [i for i, r in enumerate(results) if r is None]
    hits = len(task_list) - len(todo)
    bar = Progress(len(todo), f"regress ({hits} from the cache)" if hits else "regress", progress if todo else None)
    if workers <= 1 or len(todo) <= 1:
        for i in todo:
            results[i] = evaluate(task_list[i])
            cache.put(keys[i], results[i])
            bar.advance()
    else:
        with ProcessPoolExecutor(max_workers=min(workers, len(todo))) as pool:
            futures = {pool.submit(evaluate, task_list[i]): i for i in todo}
            for fut in as_completed(futures):
                i = futures[fut]
                results[i] = fut.result()
                cache.put(keys[i], results[i])  # at once: an interrupted regression resumes here
                bar.advance()
    # A cached result is the JSON of a computed one: give both the same (JSON) types.
    import json

    return [json.loads(json.dumps(r, sort_keys=True)) for r in results], hits


def campaign_verdicts(results: list[dict]) -> tuple[dict, dict]:
    """Per campaign and side: A, final amplitude, verdict; and each SwD run's judgment metrics."""
    campaigns: dict[str, dict] = {}
    judged: dict[str, dict] = {}
    for name in dict.fromkeys(r["campaign"] for r in results):
        members = [r for r in results if r["campaign"] == name]
        swd = [r for r in members if r["maneuver"] == "swd"]
        sis = [r for r in members if r["maneuver"] == "sis"]
        if not swd:
            continue
        gvwr = next((r["gvwr_kg"] for r in members if r.get("gvwr_kg") is not None), None)
        out = {}
        a_rec = None
        for side in ("rec", "sim"):
            # The simulations are judged on the series the test drove (the recordings' A); their own A is shown.
            v = series_verdict([r["fmvss"][side] for r in swd], [r["fmvss"][side] for r in sis], gvwr,
                               a_deg=a_rec if side == "sim" else None)
            a_rec = v["a_deg"] if side == "rec" else a_rec
            out[f"{side}.verdict"] = v["verdict"]
            out[f"{side}.a_deg"] = v["own_a_deg"]
            out[f"{side}.final_amplitude_deg"] = v["final_amplitude_deg"]
            out[f"{side}.failed_runs"] = sum(1 for j in v["runs"].values()
                                             if j["pass_stability"] is False or j["pass_responsiveness"] is False)
            for r in swd:
                j = v["runs"][r["fmvss"][side]["run_id"]]
                judged.setdefault(r["run_id"], {})[f"fmvss.{side}.pass_stability"] = j["pass_stability"]
                judged[r["run_id"]][f"fmvss.{side}.pass_responsiveness"] = j["pass_responsiveness"]
        campaigns[name] = out
    return campaigns, judged


def regress(dataset, *, baseline=None, jobs: int | None = None, cache_dir=None, use_cache: bool = True,
            overrides: Sequence[tuple[str, str]] = (), run_ids: Sequence[str] | None = None,
            progress=sys.stderr) -> RegressionResult:
    """Regress a dataset against its baseline.

    Parameters
    ----------
    dataset : path
        Dataset directory (or its ``manifest.toml``).
    baseline : path, optional
        Default ``<dataset>/baseline.json``; a missing default baseline
        gives a result with nothing compared (``baseline_path`` None).
    jobs : int, optional
        Worker processes (default: the machine's cores).
    cache_dir : path, optional
        Default ``.cache/regress`` (``use_cache=False``: no cache).
    overrides : list of (key, value)
        Vehicle overrides of the nominal model (a what-if: "does +3 % CG
        height move the metrics?").
    run_ids : list of str, optional
        Only these runs (campaign verdicts are then not compared).

    Returns
    -------
    RegressionResult
    """
    started = time.perf_counter()
    manifest = load_manifest(dataset)
    task_list = tasks(manifest, overrides, run_ids)
    keys = _keys(task_list, manifest)
    cache = Cache((Path(cache_dir) if cache_dir else default_cache_dir()) if use_cache else None)
    workers = default_jobs() if jobs is None else max(1, int(jobs))
    results, hits = evaluate_all(task_list, keys, cache, workers, progress)
    campaigns, judged = campaign_verdicts(results) if run_ids is None else ({}, {})
    runs, notes = {}, {}
    for r in results:
        metrics = dict(r["metrics"])
        metrics.update(judged.get(r["run_id"], {}))
        runs[r["run_id"]] = dict(sorted(metrics.items()))
        notes[r["run_id"]] = r["notes"]
    out = RegressionResult(manifest.name, runs, campaigns, computed=len(results) - hits, cached=hits,
                           notes=notes, code_version=code_version())
    out.default_baseline = Path(manifest.root) / B.BASELINE_FILE
    path = Path(baseline) if baseline else out.default_baseline
    if baseline or path.is_file():
        stored = B.load(path)
        out.baseline_path = path
        if run_ids is not None:  # a part of a campaign is not judged: leave the series judgments out
            stored = {**stored, "runs": {k: {m: v for m, v in metrics.items() if B.kind(m) not in JUDGED}
                                         for k, metrics in stored["runs"].items()}}
        out.moved = B.moved(out.document(stored.get("tolerances")), stored,
                            only_runs=[t.run_id for t in task_list] if run_ids is not None else None)
    out.wall_time_s = time.perf_counter() - started
    return out
