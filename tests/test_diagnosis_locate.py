"""Locate (issue 9): each recording is compared with its own nominal replay.

A file list takes every third run as held out, so the splits interleave, and so do
most manifests (the shipped one does). The problem holds its replays train first,
then held out; a locate over the recordings in file order paired run k's recording
with another run's replay (the demo's findings compared the 80 deg recording with
the 100 deg replay, without an error: Sine with Dwell runs are of one length).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from plant.vehicle import DEFAULT_VEHICLE, load_vehicle
from trackreplay import catalog
from validation.diagnosis.candidates import recalibrations
from validation.diagnosis.dataset import Observation, RunInfo, load_runs, observe
from validation.diagnosis.evaluate import Evaluator
from validation.diagnosis.locate import locate, noise_floors
from validation.diagnosis.pipeline import nominal_findings
from validation.diagnosis.problem import Problem

VALIDATION = Path(__file__).resolve().parents[1] / "datasets" / "expedition-2003-trc" / "validation"
RUNS = ("002-swd-080.0deg-ccw-80kmh", "003-swd-100.0deg-ccw-80kmh", "004-swd-120.0deg-ccw-80kmh")
YAW_RATE = catalog.get("yaw_rate").name


@pytest.fixture(scope="module")
def interleaved():
    """The nominal problem of three shipped runs given as files: train, held out, train."""
    observations = [observe(r) for r in load_runs([str(VALIDATION / f"{n}.mcap") for n in RUNS])]
    train = [o for o in observations if o.info.split == "train"]
    hold = [o for o in observations if o.info.split == "holdout"]
    nominal = load_vehicle(DEFAULT_VEHICLE)
    with Evaluator(1) as ev:
        problem = Problem(train, hold, noise_floors(observations), nominal, ev, recalibrations(nominal))
        problem.prepare()
    return observations, problem


def test_the_splits_of_a_file_list_interleave(interleaved):
    observations, _ = interleaved
    assert [o.info.split for o in observations] == ["train", "holdout", "train"]


def test_findings_compare_each_recording_with_its_own_replay(interleaved):
    observations, problem = interleaved
    own = {o.info.path: s for o, s in zip(problem.train + problem.holdout,
                                          problem.sims_nominal_train + problem.sims_nominal_holdout)}
    found = {f.channel: f.size_sigmas for f in nominal_findings(problem)}
    paired = {f.channel: f.size_sigmas for f in locate(observations, [own[o.info.path] for o in observations],
                                                       problem.floors)}
    assert found == pytest.approx(paired, rel=1e-9)   # the same pairs, summed in another order
    # In file order, the 100 deg recording met the 120 deg replay: measured 40 noise floors of yaw-rate
    # residual against 21 for its own (the true car is not the nominal: that part is the model's).
    file_order = {f.channel: f.size_sigmas for f in locate(observations, problem.sims_nominal_train
                                                           + problem.sims_nominal_holdout, problem.floors)}
    assert found[YAW_RATE] < 0.7 * file_order[YAW_RATE], (found[YAW_RATE], file_order[YAW_RATE])


def test_a_replay_that_diverged_at_once_is_left_out_not_a_crash():
    t = np.arange(200) / 50.0
    info = RunInfo("x.mcap", "train", "off", "swd", "ccw", 100.0, 80.0)
    ob = Observation(info, t, 0.0, 1.0, {YAW_RATE: np.sin(t)}, {}, (0.1, 0.8))
    half = {YAW_RATE: 0.5 * np.sin(t)}
    diverged = {YAW_RATE: np.full(t.size, np.nan)}
    alone = locate([ob], [half], {YAW_RATE: 1e-3})
    both = locate([ob, ob], [half, diverged], {YAW_RATE: 1e-3})
    assert [f.size_sigmas for f in both] == pytest.approx([f.size_sigmas for f in alone])
    assert both[0].numbers["rms_residual"] == pytest.approx(float(np.sqrt(np.mean((0.5 * np.sin(t)) ** 2))))

