"""An ESC run's motion is replayed from its recorded caliper pressures, which place a model ESC's
1 ms pressure steps only to within the DAQ's 5 ms sample: the diagnosis weights that motion by how
far it moves when the pressures are read a sample later (measured, not assumed)."""

from __future__ import annotations

import numpy as np
import pytest

from plant.vehicle import DEFAULT_VEHICLE, load_vehicle
from replay.proving_ground import generate_campaign
from replay.proving_ground.campaigns import diagnosis_runs
from trackreplay import catalog
from validation.diagnosis.candidates import recalibrations
from validation.diagnosis.dataset import ESC_REPLAY, SWITCHED_CHANNELS, RunInfo, observe
from validation.diagnosis.evaluate import Evaluator
from validation.diagnosis.locate import noise_floors
from validation.diagnosis.problem import Problem

ROLL_RATE = catalog.get("roll_rate").name
CREATED_AT = "2025-01-15T00:00:00Z"


@pytest.fixture(scope="module")
def esc_run(tmp_path_factory):
    """The diagnosis campaign's 260 deg Sine with Dwell with ESC on, the nominal car (no perturbation),
    default noise: the replay's only misfit is the pressure log's."""
    plan = [r for r in diagnosis_runs() if r.esc != "off" and r.amplitude_deg == 260.0]
    folder = tmp_path_factory.mktemp("esc")
    generate_campaign("diagnosis", folder, runs=plan, perturb="none", noise="default", seed=11,
                      workers=1, progress=None, created_at=CREATED_AT)
    path = next(folder.rglob("*.mcap"))
    ob = observe(RunInfo(str(path), "train", ESC_REPLAY, "swd", "cw", 260.0, 80.0))
    floors = noise_floors([ob])
    nominal = load_vehicle(DEFAULT_VEHICLE)
    with Evaluator(workers=1) as ev:
        problem = Problem([ob], [], floors, nominal, ev, recalibrations(nominal))
        problem.prepare()
    return ob, floors, problem.sims_nominal_train[0]


def test_reconstruction_is_set_on_the_motion_and_below_the_floor_before_the_first_brake_pulse(esc_run):
    ob, floors, _ = esc_run
    assert ob.info.esc != "off" and ob.pressure_interval_s == pytest.approx(0.005, rel=0.01)
    assert set(ob.reconstruction) == {c for c in ob.values if c not in SWITCHED_CHANNELS}
    first = min(tp[np.argmax(p - p[:50].mean() > 5e5)] for tp, p in (ob.native[c] for c in SWITCHED_CHANNELS))
    before = ob.t < first - 0.05
    assert before.sum() > 20
    for c, moved in ob.reconstruction.items():
        # no pressure yet, only the transducers' noise (measured: at most 0.2 floors, on a_x)
        assert np.all(np.abs(moved[before]) < 0.25 * floors[c]), c
    # After it, a one-sample shift moves the roll rate by several noise floors.
    assert np.max(np.abs(ob.reconstruction[ROLL_RATE])) > 3 * floors[ROLL_RATE]


def test_the_true_car_fits_its_esc_run_to_the_floor_once_the_reconstruction_is_weighted(esc_run):
    ob, floors, sim = esc_run
    r = ob.values[ROLL_RATE] - sim[ROLL_RATE]
    floor_only = float(np.mean((r / floors[ROLL_RATE]) ** 2))
    weighted = float(np.mean((r / ob.sigma(ROLL_RATE, floors[ROLL_RATE])) ** 2))
    assert np.all(ob.sigma(ROLL_RATE, floors[ROLL_RATE]) >= floors[ROLL_RATE])
    # Reduced chi-square of the true car (measured 7.4 on noise floors only, 0.80 weighted).
    assert floor_only > 5.0
    assert weighted < 1.5


def test_a_motion_column_completed_by_its_pressure_replay_is_the_whole_forward_difference(esc_run):
    """The fit's Jacobian columns replay an ESC run's motion alone (the step leaves the pressure rows
    of such a column out); the final Jacobian's are completed by the modelled pressures' replay at
    the same points, and equal, to the bit, the forward difference of whole replays."""
    import math

    from validation.diagnosis.fit import RECAL_FD_STEP, _Model

    ob, floors, _ = esc_run
    nominal = load_vehicle(DEFAULT_VEHICLE)
    cg = [rc for rc in recalibrations(nominal) if rc.name == "cg_height"]
    with Evaluator(workers=1) as ev:
        problem = Problem([ob], [], floors, nominal, ev, cg)
        model = _Model(problem, [], [])
        z, h = np.zeros(1), np.array([math.log1p(RECAL_FD_STEP)])
        r, _ = model.evaluate([z])[0]
        before = ev.count
        motion = model.jacobian(z, r, h, np.ones(1))
        completed = model.completed(motion)
        assert ev.count - before == 2            # a motion replay, then a pressure replay
        whole = (model.evaluate([z + h])[0][0] - r) / h[0]
    pressures = np.append(problem.switched_rows([ob]), False)   # the prior row is smooth
    assert pressures.sum() > 100
    assert not motion[pressures].any()
    assert np.abs(whole[pressures]).max() > 1.0   # a CG higher by the fit's step moves the modelled pressures
    assert np.array_equal(completed[:, 0], whole)
    assert np.array_equal(motion[~pressures], completed[~pressures])


def test_measurement_variants_share_one_replay_and_read_as_if_each_were_replayed(esc_run):
    """Vehicles that differ in measurement mechanisms alone (the sensor's position, lag) are one
    replay per run, seen through each one's instrument: to the bit what a replay of each gives."""
    from validation.diagnosis.candidates import mechanism_candidates

    ob, _, _ = esc_run
    nominal = load_vehicle(DEFAULT_VEHICLE)
    library = {c.name: c for c in mechanism_candidates(nominal)}
    variants = [library[n].vehicle(nominal, library[n].probe()) for n in ("sensor_offset", "sensor_lag")]
    with Evaluator(workers=1) as ev:
        together = ev.run([nominal] + variants, [ob])
        assert ev.count == 1
        alone = [ev.run([v], [ob])[0][0] for v in variants]
    for shared, own in zip(together[1:], alone):
        assert set(shared[0]) == set(own) == set(ob.values)
        for c in own:
            assert np.array_equal(shared[0][c], own[c], equal_nan=True), c
    # ... and each is its own instrument's reading: the lever arm and the lag move a_y
    ay = catalog.get("lateral_acceleration").name
    for shared in together[1:]:
        assert np.nanmax(np.abs(shared[0][ay] - together[0][0][ay])) > 0.05


def test_a_measurement_column_rides_along_with_its_centre(esc_run):
    """A measurement variable's forward difference needs no replay of its own: the fit's Jacobian and
    its completion are then the same, to the bit, as those of a model that replays the column."""
    import math

    from validation.diagnosis.candidates import mechanism_candidates
    from validation.diagnosis.fit import MECH_FD_STEP, RECAL_FD_STEP, _Model

    ob, floors, _ = esc_run
    nominal = load_vehicle(DEFAULT_VEHICLE)
    offset = next(c for c in mechanism_candidates(nominal) if c.name == "sensor_offset")
    cg = [rc for rc in recalibrations(nominal) if rc.name == "cg_height"]
    steps = np.array([MECH_FD_STEP * abs(offset.main.typical), math.log1p(RECAL_FD_STEP)])
    upper = np.array([offset.main.upper, 1.0])
    z = np.array([offset.main.typical, 0.0])
    with Evaluator(workers=1) as ev:
        problem = Problem([ob], [], floors, nominal, ev, cg)
        columns = []
        for riding in (True, False):
            model = _Model(problem, [offset], list(offset.variables), *((steps, upper) if riding else ()))
            r, _ = model.evaluate([z])[0]
            before = ev.count
            J = model.completed(model.jacobian(z, r, steps, upper))
            columns.append(J)
            replays = ev.count - before
            # riding along: the cg column's motion and pressures; else the offset's two as well
            assert replays == (2 if riding else 4), (riding, replays)
            assert model.count == (1 + 2 if riding else 1 + 4)
    assert np.array_equal(columns[0], columns[1])
    assert np.abs(columns[0][:, 0]).max() > 1.0


def test_the_baseline_starts_from_the_nominal_replays(esc_run):
    """The recalibration-only fit's first point is the nominal vehicle, already replayed when the
    problem was prepared: it is not replayed again, and a replay would give the same bits."""
    from validation.diagnosis.fit import _Model

    ob, floors, _ = esc_run
    nominal = load_vehicle(DEFAULT_VEHICLE)
    with Evaluator(workers=1) as ev:
        problem = Problem([ob], [], floors, nominal, ev, recalibrations(nominal))
        problem.prepare()
        before = ev.count
        r, sims = _Model(problem, [], []).evaluate([problem.delta_ref])[0]
        assert ev.count == before
        again = ev.run([problem.recalibrated(nominal, problem.delta_ref)], [ob])[0][0]
    assert sims[0] is problem.sims_nominal_train[0]
    for c, x in again.items():
        assert np.array_equal(x, sims[0][c], equal_nan=True), c


def test_an_esc_run_whose_replay_raised_is_not_taken_for_its_motion(esc_run):
    """A whole replay that raised is NaN in every channel, motion included, where the open-loop motion
    replay alone may not be: a motion column is then replayed, not served from it."""
    from validation.diagnosis.fit import _key, _Model

    ob, floors, sim = esc_run
    nominal = load_vehicle(DEFAULT_VEHICLE)
    with Evaluator(workers=1) as ev:
        model = _Model(Problem([ob], [], floors, nominal, ev, recalibrations(nominal)[:1]), [], [])
    key = _key(np.zeros(1))
    model._cache[(key, "all")] = [{c: np.full_like(x, np.nan) for c, x in sim.items()}]
    assert model._cached((key, "motion")) is None
    model._cache[(key, "all")] = [sim]
    motion = model._cached((key, "motion"))[0]
    assert set(motion) == {c for c in sim if c not in SWITCHED_CHANNELS} and motion[ROLL_RATE] is sim[ROLL_RATE]
