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
from validation.diagnosis.locate import SPIN_SIDESLIP_RAD, locate, noise_floors, spin_findings
from validation.diagnosis.pipeline import nominal_findings
from validation.diagnosis.problem import Problem

VALIDATION = Path(__file__).resolve().parents[1] / "datasets" / "expedition-2003-trc" / "validation"
RUNS = ("002-swd-080.0deg-ccw-80kmh", "003-swd-100.0deg-ccw-80kmh", "004-swd-120.0deg-ccw-80kmh")
YAW_RATE = catalog.get("yaw_rate").name
SIDESLIP = catalog.get("sideslip_angle").name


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



def _swd(path: str, split: str, peak_sideslip: float) -> Observation:
    """A Sine with Dwell observation (steer start 1 s) whose recorded sideslip peaks at ``peak_sideslip``
    (rad) 2.5 s in, in the dwell (1.71-2.93 s)."""
    t = np.arange(0.0, 8.0, 0.02)
    beta = peak_sideslip * np.exp(-((t - 2.5) / 0.6) ** 2)
    return Observation(RunInfo(path, split, "off", "swd", "ccw", 220.0, 80.0), t, 0.0, 1.0,
                       {SIDESLIP: beta, YAW_RATE: np.sin(t)}, {}, (0.1, 0.8))


def test_a_run_that_spins_is_a_finding_of_its_own():
    """A recording whose sideslip passes 0.35 rad is named, with its peak, time and split; the stable
    runs beside it are not (the proof's ESC runs reach 0.25 rad)."""
    runs = [_swd("a/007-swd.mcap", "train", 0.24), _swd("a/008-swd.mcap", "train", -0.70),
            _swd("a/012-swd.mcap", "holdout", 0.05)]
    (spin,) = spin_findings(runs)
    assert spin.kind == "spin" and spin.channel == SIDESLIP and spin.size_sigmas == 0.0
    assert list(spin.numbers["runs"]) == ["008-swd.mcap"]
    assert spin.numbers["runs"]["008-swd.mcap"] == {"split": "train", "peak_rad": 0.7, "t_s": 2.5}
    assert spin.window == "dwell"
    assert "1 of 3 runs spin" in spin.description and "008-swd.mcap (train) 0.70 rad at 2.5 s" in spin.description
    assert spin_findings([_swd("b.mcap", "train", SPIN_SIDESLIP_RAD * 0.99)]) == []
    assert spin_findings([Observation(runs[0].info, runs[0].t, 0.0, 1.0, {YAW_RATE: runs[0].t}, {}, (0.1, 0.8))]) == []


def test_the_shipped_runs_do_not_spin(interleaved):
    observations, problem = interleaved
    assert all(SIDESLIP in o.values for o in observations)
    assert spin_findings(observations) == []
    assert all(f.kind == "residual" for f in nominal_findings(problem))
