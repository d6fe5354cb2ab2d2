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
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from trackreplay.bench import Comparison, benchmark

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
            "false_discovery": false / len(seeds), "seeds": len(seeds)}


def recovery_table(mechanisms, noise_levels, seeds, pool, workdir) -> list[dict]:
    """The table's rows; each printed as soon as its cell is done (a long run shows its progress)."""
    print(HEADER, flush=True)
    rows = []
    for name, (key, truth) in mechanisms.items():
        for noise in noise_levels:
            rows.append(one_cell(name, key, truth, noise, seeds, pool, workdir))
            print(_row(rows[-1]), flush=True)
    return rows


HEADER = ("| mechanism | noise | seeds | top-1 | median param. error | false discoveries/run |\n"
          "|---|---|---|---|---|---|")


def _row(r) -> str:
    err = "-" if math.isnan(r["median_error"]) else f"{100 * r['median_error']:.1f} %"
    return (f"| {r['mechanism']} | {r['noise']} | {r['seeds']} | {100 * r['top1']:.0f} % | {err} | "
            f"{r['false_discovery']:.2f} |")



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
    print(f"diagnosis recovery: proving-ground diagnosis campaign, the {len(recovery_runs())} runs without ESC "
          f"(of 12), --perturb default, noise {', '.join(levels)} the default, seeds {', '.join(map(str, seeds))}"
          + (" (quick: one cell, no 12-run timing)" if quick else ""), flush=True)
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(WORKERS) as pool:
        rows = recovery_table(mechs, levels, seeds, pool, tmp)
        twelve = math.nan if quick else time_full_campaign(pool, tmp)
    if not quick:
        print(f"time to diagnose the 12-run diagnosis campaign on {WORKERS} cores: {twelve:.0f} s (target <= 180 s)")
    top1 = statistics.mean(r["top1"] for r in rows)
    return [Comparison("time to diagnose 12 runs", "s", ("target", 180.0), {"diagnose": twelve}),
            Comparison("mean top-1 identification", "1", ("perfect", 1.0), {"diagnosis": top1})]
