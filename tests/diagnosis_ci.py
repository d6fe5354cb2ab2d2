"""The CI part of the diagnosis proof (issue 9): its campaign and the diagnosis fixture.

Each dataset is a proving-ground ``diagnosis`` campaign generated here
(:func:`replay.proving_ground.generate_campaign`: the test vehicle with only the given
effect on, ``--perturb default --noise default``, the full data-acquisition chain), into a
module-scoped tmp dir, and diagnosed through the real plant. The diagnosis never reads
``truth.toml``; the tests compare against the magnitudes they set.

The cases are in two files, tests/test_diagnosis.py (the single mechanisms) and
tests/test_diagnosis_cases.py (null, overlapping pair, out of library), of about the same
time, so that `make test`'s two workers diagnose side by side.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ProcessPoolExecutor

import pytest

from plant.vehicle import DEFAULT_VEHICLE, load_vehicle
from replay.proving_ground import generate_campaign
from replay.proving_ground.campaigns import diagnosis_runs
from validation.diagnosis.pipeline import diagnose

SEED = 11
CREATED_AT = "2025-01-15T00:00:00Z"  # pinned: the same arguments give the same recordings
# A smaller diagnosis campaign, so that `make test` stays within its 30 minutes on a slow 2-core
# machine (the proof, tests/test_diagnosis_proof.py, diagnoses all 12 runs as they are): no ESC runs
# (they are there for brake_hydraulics, which only the proof covers); two training runs, Sine with
# Dwell both ways at two speeds (80 km/h 140 deg ccw, 100 km/h 90 deg cw), so that a replay of the
# training set is one round of the 2-worker pool; the three held-out runs (SwD both ways at 80 and
# 100 km/h, and an SIS); 1.25 s of straight running before the steer (the shortest the FMVSS zeroing
# range allows; the noise floors come from 0.1-1.1 s of it) and at most 1 s of logging after it.
CI_TRAIN = {(80.0, 140.0, "ccw"), (100.0, 90.0, "cw")}   # (km/h, deg, first turn)
CI_RUNS = [dataclasses.replace(r, pre_steer_s=1.25, post_steer_s=min(r.post_steer_s, 1.0))
           for r in diagnosis_runs() if r.esc == "off"
           and (r.split == "holdout" or (r.entry_speed_kmh, r.amplitude_deg, r.direction) in CI_TRAIN)]


BAR = "front.anti_roll_bar.torsional_rate_n_m_rad"


def split_effect(effect: str) -> tuple[str, float]:
    """``NAME.PARAM=VALUE`` -> (``NAME.PARAM``, value)."""
    key, _, value = effect.partition("=")
    return key, float(value)


def stiffer_front_bar() -> str:
    """A front anti-roll bar 1.8x the nominal: neither a library mechanism nor a recalibration."""
    rate = load_vehicle(DEFAULT_VEHICLE).front.anti_roll_bar.torsional_rate_n_m_rad
    return f"{BAR}={1.8 * rate!r}"


def fitted_params(dx) -> dict[str, float]:
    """``NAME.PARAM`` -> fitted value (SI) over the diagnosis's winners."""
    return {var.key: x for h in dx.winners for var, x in zip(h.fit.variables(), h.fit.values)}


@pytest.fixture(scope="module")
def diagnosed(tmp_path_factory):
    """``diagnosed(name, effects)``: the diagnosis of a CI campaign with ``effects`` (generated and
    diagnosed once per module, over one 2-worker pool)."""
    root = tmp_path_factory.mktemp("diagnosis")
    results = {}
    with ProcessPoolExecutor(2) as pool:
        def get(name: str, effects) -> object:
            if name not in results:
                folder = root / name
                generate_campaign("diagnosis", folder, runs=CI_RUNS, effects=list(effects), perturb="default",
                                  noise="default", seed=SEED, workers=2, progress=None, created_at=CREATED_AT)
                results[name] = diagnose([str(folder)], pool=pool, workers=2)
            return results[name]

        yield get
