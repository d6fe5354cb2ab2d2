"""Locate (issue 9): each recording is compared with its own nominal replay.

A file list takes every third run as held out, so the splits interleave, and so do
most manifests (the shipped one does). The problem holds its replays train first,
then held out; a locate over the recordings in file order paired run k's recording
with another run's replay (the demo's findings compared the 80 deg recording with
the 100 deg replay, without an error: Sine with Dwell runs are of one length).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from plant.vehicle import DEFAULT_VEHICLE, load_vehicle
from trackreplay import catalog
from validation.diagnosis.candidates import recalibrations
from validation.diagnosis.dataset import Observation, RunInfo, load_runs, observe
from validation.diagnosis.evaluate import Evaluator
from validation.diagnosis.locate import LIMIT_SIDESLIP_RAD, Finding, limit_findings, locate, noise_floors
from validation.diagnosis.pipeline import nominal_findings
from validation.diagnosis.report import sentences
from validation.diagnosis.problem import Problem

VALIDATION = Path(__file__).resolve().parents[1] / "datasets" / "expedition-2003-trc" / "validation"
RUNS = ("002-swd-080.0deg-ccw-80kmh", "003-swd-100.0deg-ccw-80kmh", "004-swd-120.0deg-ccw-80kmh")
YAW_RATE = catalog.get("yaw_rate").name
SIDESLIP = catalog.get("sideslip_angle").name
SPEED = catalog.get("speed").name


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
    found = {f.channel: f.size_sigmas for f in nominal_findings(problem) if f.kind == "residual"}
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


def _swd(path: str, split: str, peak_sideslip: float, at: float = 2.5, width: float = 0.6,
         speed: float = 22.0) -> Observation:
    """A Sine with Dwell observation (steer start 1 s, 50 Hz) whose recorded sideslip peaks at
    ``peak_sideslip`` (rad) ``at`` s; the dwell is 1.71-2.93 s, after COS from there to 8 s."""
    t = np.arange(0.0, 8.0, 0.02)
    beta = peak_sideslip * np.exp(-((t - at) / width) ** 2)
    return Observation(RunInfo(path, split, "off", "swd", "ccw", 220.0, 80.0), t, 0.0, 1.0,
                       {SIDESLIP: beta, YAW_RATE: np.sin(t), SPEED: np.full(t.size, speed)}, {}, (0.1, 0.8))


def test_the_runs_past_the_limit_are_a_finding_of_their_own():
    """Recordings whose sideslip stays past 0.35 rad after the steer are named, with the signed peak,
    the time from the steer start, the window and the split; the stable runs beside them are not (the
    proof's ESC runs reach 0.25 rad), and a run without a recorded sideslip is not counted."""
    no_sideslip = Observation(RunInfo("a/006-sis.mcap", "train", "off", "sis", "ccw", None, 80.0),
                              np.arange(0.0, 8.0, 0.02), 0.0, 1.0, {YAW_RATE: np.zeros(400)}, {}, (0.1, 0.8))
    runs = [_swd("a/007-swd.mcap", "train", 0.24), _swd("a/008-swd.mcap", "train", -0.70),
            _swd("b/008-swd.mcap", "holdout", 0.50, at=8.5, width=2.0), no_sideslip]
    (limit,) = limit_findings(runs)
    assert limit.kind == "limit" and limit.channel == SIDESLIP and limit.size_sigmas == 0.0
    first, second = limit.numbers["runs"]
    assert first == {"run": "008-swd", "path": "a/008-swd.mcap", "split": "train", "peak_rad": -0.7,
                     "t_after_steer_s": 1.5, "window": "dwell"}
    # still sliding when the record ends: its peak is the last sample, in the last window
    assert (second["path"], second["window"], second["t_after_steer_s"]) == ("b/008-swd.mcap", "after COS", 6.98)
    assert limit.window == "dwell"     # the worst run's
    assert limit.description.startswith("2 of 3 runs with a recorded sideslip go past the limit")
    assert "008-swd (train) 0.70 rad 1.5 s after the steer start, in the dwell window" in limit.description


def test_a_spike_a_slide_before_the_steer_or_at_walking_pace_is_not_past_the_limit():
    spike = _swd("spike.mcap", "train", 0.0)
    spike.values[SIDESLIP][150:153] = 0.9                   # 3 samples, 0.06 s: a sensor spike
    assert limit_findings([spike]) == []
    assert limit_findings([_swd("pre.mcap", "train", 0.6, at=0.3, width=0.2)]) == []   # before the steer start
    assert limit_findings([_swd("slow.mcap", "train", 0.6, speed=2.0)]) == []
    assert limit_findings([_swd("b.mcap", "train", LIMIT_SIDESLIP_RAD * 0.99)]) == []
    nan = _swd("nan.mcap", "train", 0.0)
    nan.values[SIDESLIP][:] = np.nan
    assert limit_findings([nan]) == [] and limit_findings([]) == []


def test_a_limit_finding_is_a_sentence_of_its_own_not_where_the_residual_lies():
    residual = Finding(YAW_RATE, "dwell", [0.0, 1.2], "|a_y| 6-inf m/s^2", "yaw_rate: ...", 9.0, {})
    (limit,) = limit_findings([_swd("a/008-swd.mcap", "train", 0.7)])
    said = sentences(SimpleNamespace(verdict="unexplained", findings=[residual, limit]))
    assert said[0].startswith("Yaw rate: the residual is 9.0 times the noise floor")
    assert said[1].startswith("1 of 1 runs with a recorded sideslip go past the limit")
    assert "(in yaw_rate)" in said[2]


def test_the_shipped_runs_stay_within_the_limit(interleaved):
    observations, problem = interleaved
    assert all(SIDESLIP in o.values for o in observations)
    assert limit_findings(observations) == []
    assert all(f.kind == "residual" for f in nominal_findings(problem))
