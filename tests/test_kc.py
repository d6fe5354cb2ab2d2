"""K&C rigs on the plant: every curve inside the seed's plot ranges and filling them; steering ratio 20.11."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from trackreplay.cli import main
from trackreplay.units import DEG

from plant.kc import SEED_RANGES, run_test
from plant.vehicle import DEFAULT_VEHICLE, load_vehicle

FILL = 0.7  # a force or moment curve must reach at least this share of the seed's plot range


@pytest.fixture(scope="module")
def results():
    v = load_vehicle(DEFAULT_VEHICLE)
    return {t: run_test(v, t) for t in ("bounce-front", "bounce-rear", "roll-front", "roll-rear")}


def _inside(values, lo, hi):
    return float(np.min(values)) >= lo - 1e-9 and float(np.max(values)) <= hi + 1e-9


@pytest.mark.parametrize("test,corners", [("bounce-front", ("fl", "fr")), ("bounce-rear", ("rl", "rr"))])
def test_bounce_curves_inside_and_filling_the_seed_ranges(results, test, corners):
    r, rng = results[test], SEED_RANGES[test]
    lo, hi = rng["deflection_m"]
    for c in corners:
        z = r.columns[f"suspension_deflection_{c}"]
        assert z.min() == pytest.approx(lo, abs=0.005) and z.max() == pytest.approx(hi, abs=0.005)
        force = r.columns[f"wheel_load_change_{c}"]
        assert _inside(force, *rng["force_n"])
        assert max(abs(force.min()), force.max()) >= FILL * rng["force_n"][1]
        assert np.all(np.diff(force) > 0)  # a spring: load rises with deflection
        # Steer + left on both wheels: the seed's curve is the left wheel's; the right wheel mirrors it.
        sign = 1.0 if c[1] == "l" else -1.0
        assert _inside(sign * r.columns[f"road_wheel_angle_{c}"] / DEG, *rng["steer_deg"])
        assert _inside(r.columns[f"camber_angle_{c}"] / DEG, *rng["camber_deg"])
    f = r.figures
    # Wheel rate and ride frequency of the class (1.1-1.4 Hz with the tire in series).
    assert 1.1 <= f["ride_frequency_hz"] <= 1.4
    # Bump camber: the wheel top leans in with bump on a double A-arm.
    assert all(g < 0 for g in f["bump_camber_gradient_deg_m"].values())
    # Left and right mirror each other.
    a, b = (r.columns[f"road_wheel_angle_{c}"] for c in corners)
    np.testing.assert_allclose(a, -b, atol=1e-6)


@pytest.mark.parametrize("test,corners", [("roll-front", ("fl", "fr")), ("roll-rear", ("rl", "rr"))])
def test_roll_curves_inside_and_filling_the_seed_ranges(results, test, corners):
    r, rng = results[test], SEED_RANGES[test]
    roll = r.columns["roll_angle"] / DEG
    assert roll.min() == pytest.approx(-5.0, abs=1e-3) and roll.max() == pytest.approx(5.0, abs=1e-3)
    moment = r.columns[f"axle_roll_moment_{test.split('-')[1]}"]
    assert _inside(moment, *rng["moment_n_m"])
    assert min(-moment.min(), moment.max()) >= FILL * rng["moment_n_m"][1]
    assert np.all(np.diff(moment) > 0)
    # Roll steer: the axle's mean road-wheel angle; roll camber: its mean wheel lean to the ground.
    steer = 0.5 * (r.columns[f"road_wheel_angle_{corners[0]}"] + r.columns[f"road_wheel_angle_{corners[1]}"]) / DEG
    assert _inside(steer, *rng["steer_deg"])
    lean = 0.5 * (r.columns[f"camber_angle_{corners[0]}"] - r.columns[f"camber_angle_{corners[1]}"]) / DEG
    assert _inside(lean, *rng["camber_deg"])
    assert r.figures["roll_stiffness_n_m_deg"] > 0


def test_front_carries_more_roll_stiffness_than_rear(results):
    front = results["roll-front"].figures["roll_stiffness_n_m_deg"]
    rear = results["roll-rear"].figures["roll_stiffness_n_m_deg"]
    assert 0.55 < front / (front + rear) < 0.7  # seed ranges: 10000 vs 6000 N*m at 5 deg


def test_steering_ratio_cli_writes_csv_and_json(tmp_path):
    out, js, png = tmp_path / "sr.csv", tmp_path / "sr.json", tmp_path / "sr.png"
    assert main(["kc", "steering-ratio", "-o", str(out), "--json", str(js), "--plot", str(png)]) == 0
    with open(out) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["steering_wheel_angle[deg]", "road_wheel_angle_fl[deg]", "road_wheel_angle_fr[deg]"]
    data = np.array(rows[1:], dtype=float)
    assert data[0, 0] == pytest.approx(-50.0) and data[-1, 0] == pytest.approx(300.0)
    fig = json.loads(js.read_text())["figures"]
    assert fig["steering_ratio"] == pytest.approx(fig["stated_ratio"], abs=0.3) and fig["stated_ratio"] == 20.11
    mean = 0.5 * (data[:, 1] + data[:, 2])
    slope, offset = np.polyfit(mean, data[:, 0], 1)
    assert slope == pytest.approx(fig["steering_ratio"], rel=1e-4)
    assert abs(offset) < 2.0  # deg of hand wheel (seed: 0.62)
    # Left turn: the inner (left) wheel steers more (Ackermann).
    assert data[-1, 1] > data[-1, 2] > 0
    assert png.stat().st_size > 1000


def test_measured_ratio_is_selectable(tmp_path):
    from plant.vehicle import override

    v = override(load_vehicle(DEFAULT_VEHICLE), "steering.use_ratio", "measured")
    r = run_test(v, "steering-ratio", points=8)
    assert r.figures["steering_ratio"] == pytest.approx(19.71, abs=0.3)
    assert r.figures["stated_ratio"] == 19.71   # the file's measured ratio, the one in use


def test_cli_reports_bad_vehicle_file_in_one_line(tmp_path, capsys):
    bad = tmp_path / "v.toml"
    bad.write_text("name = 1\n")
    assert main(["kc", "roll-front", "-o", str(tmp_path / "x.csv"), "--vehicle", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.csv").exists()
