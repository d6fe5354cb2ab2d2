"""The .rrd files, read back with the pinned SDK's own reader (rerun.chunk.RrdReader).

Checks the entities, the values at chosen times against the analytic
signals, the pulse markers and events, the 3D poses, and the blueprint's
panels.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from test_compare_synth import (BRAKE_PULSES, ROLL_GAIN, YAW_DELAY, YAW_GAIN, Perturbation, signals, steering,
                                threshold_onset, write_synthetic)
from trackreplay.cli import main
from validation import rerun_view
from validation.compare import compare_files

CONTROL = "rerun.controls.RowId"


def read_entities(path):
    """{entity: {"time": ns array or None, component: list}} merged over chunks."""
    store = RrdReader(path).stream().collect()
    out: dict[str, dict] = {}
    for chunk in store.stream().to_chunks():
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if n != CONTROL]
        key = chunk.entity_path + ("#static" if chunk.is_static else "")
        entry = out.setdefault(key, {})
        for n in names:
            col = batch.column(n)
            if n == "time":
                values = col.cast(pa.int64()).to_numpy()
                entry["time"] = np.concatenate([entry.get("time", np.empty(0, np.int64)), values])
            else:
                entry.setdefault(n, []).extend(col.to_pylist())
    return out


def read_views(path):
    """{view name: (class, origin, contents)} of the file's blueprint."""
    reader = RrdReader(path)
    stores = reader.blueprints()
    assert len(stores) == 1
    rows: dict[str, dict] = {}
    for chunk in reader.stream(store=stores[0]).collect().stream().to_chunks():
        d = chunk.to_record_batch().to_pydict()
        entity = chunk.entity_path.removesuffix("/ViewContents")
        for k, v in d.items():
            if k.startswith(("ViewBlueprint:", "ViewContents:", "ContainerBlueprint:")):
                rows.setdefault(entity, {})[k] = v[-1]
    views = {}
    for entity, r in rows.items():
        if "ViewBlueprint:display_name" in r:
            views[r["ViewBlueprint:display_name"][0]] = (r["ViewBlueprint:class_identifier"][0],
                                                        r["ViewBlueprint:space_origin"][0],
                                                        list(rows.get(entity, {}).get("ViewContents:query", [])))
    containers = {r.get("ContainerBlueprint:display_name", [None])[0]: r for r in rows.values()
                  if "ContainerBlueprint:container_kind" in r}
    return views, containers


def scalar_at(entity, tau_s):
    """(logged time s, value) of the sample nearest ``tau_s``."""
    t = entity["time"] / 1e9
    i = int(np.argmin(np.abs(t - tau_s)))
    return t[i], entity["Scalars:scalars"][i][0]


@pytest.fixture(scope="module")
def comparison_rrd(tmp_path_factory):
    d = tmp_path_factory.mktemp("rrd")
    rec = write_synthetic(d / "rec.mcap")
    sim = write_synthetic(d / "sim.mcap", source="simulation", run_id="sim-1", replays=rec,
                          perturbation=Perturbation(gains={"roll_angle": 1.2}, brake_shift_s={"fl": 0.1}))
    c = compare_files(rec, sim)
    out = d / "cmp.rrd"
    rerun_view.write_comparison(out, c)
    return {"path": out, "comparison": c, "rec": rec, "sim": sim, "dir": d}


def test_entities_of_a_comparison(comparison_rrd):
    ents = read_entities(comparison_rrd["path"])
    for label in ("rec", "sim"):
        for name in ("yaw_rate", "lateral_acceleration", "roll_angle", "roll_rate", "pitch_rate", "pitch_angle",
                     "brake_pressure_fl", "brake_pressure_rr"):
            assert f"/{label}/{name}" in ents
            assert f"/{label}/{name}#static" in ents  # series style
        assert f"/{label}/brake_pulses/fl" in ents and f"/{label}/brake_pulses/rl" in ents
        assert f"/{label}/brake_pulses/fr" not in ents  # no pulse on FR
        assert f"/{label}/events" in ents
        for part in ("vehicle", "vehicle/body#static", "vehicle/wheels#static", "path#static"):
            assert f"/world/{label}/{part}" in ents
    assert {e for e in ents if e.startswith("/residual/") and not e.endswith("#static")} == {
        f"/residual/{n}" for n in comparison_rrd["comparison"].resampled}


def test_values_at_chosen_times(comparison_rrd):
    ents = read_entities(comparison_rrd["path"])
    al = comparison_rrd["comparison"].result.alignment
    bos = al.rec_origin_s
    # Recorded yaw rate on the shared timeline = the analytic signal at run time tau + BOS.
    for tau in (0.25, 0.5, 1.3):
        t, v = scalar_at(ents["/rec/yaw_rate"], tau)
        assert abs(t - tau) <= 0.0025
        assert v == pytest.approx(YAW_GAIN * float(steering(np.array([t + bos - YAW_DELAY]))[0]), rel=1e-6, abs=1e-9)
    # Roll: simulation = 1.2 recording at the same instant; residual = 0.2 recording.
    t_rec, v_rec = scalar_at(ents["/rec/roll_angle"], 0.35)
    t_sim, v_sim = scalar_at(ents["/sim/roll_angle"], t_rec)
    assert t_sim == pytest.approx(t_rec, abs=1e-9) and v_sim == pytest.approx(1.2 * v_rec, rel=1e-12)
    t_res, v_res = scalar_at(ents["/residual/roll_angle"], 0.35)
    assert v_res == pytest.approx(0.2 * ROLL_GAIN * float(steering(np.array([t_res + bos]))[0]), rel=1e-4)
    # Time before BOS is negative on the duration timeline.
    assert ents["/rec/yaw_rate"]["time"][0] / 1e9 == pytest.approx(-bos, abs=1e-9)


def test_pulse_markers_and_events(comparison_rrd):
    ents = read_entities(comparison_rrd["path"])
    bos = comparison_rrd["comparison"].result.alignment.rec_origin_s
    onset, duration, peak = BRAKE_PULSES["fl"][0]
    expected = threshold_onset(onset, duration, peak, 0.1e6) - bos
    rec_t = ents["/rec/brake_pulses/fl"]["time"][0] / 1e9
    sim_t = ents["/sim/brake_pulses/fl"]["time"][0] / 1e9
    assert rec_t == pytest.approx(expected, abs=2e-4)
    assert sim_t - rec_t == pytest.approx(0.1, abs=2e-9)
    assert ents["/rec/brake_pulses/fl"]["Scalars:scalars"][0][0] == pytest.approx(0.1e6, rel=1e-9)
    events = ents["/rec/events"]
    texts = [t[0] for t in events["TextLog:text"]]
    assert len(texts) == 2 and texts[0].startswith("rec FL brake pulse") and texts[1].startswith("rec RL")
    assert events["time"][0] / 1e9 == pytest.approx(rec_t, abs=1e-9)
    assert "peak 4.00 MPa" in texts[0]


def test_poses_follow_the_path_heading_roll_and_pitch(comparison_rrd):
    ents = read_entities(comparison_rrd["path"])
    bos = comparison_rrd["comparison"].result.alignment.rec_origin_s
    veh = ents["/world/rec/vehicle"]
    t = veh["time"] / 1e9
    i = int(np.argmin(np.abs(t - 1.0)))
    frame = signals(np.array([t[i] + bos]))
    x, y, z = veh["Transform3D:translation"][i][0]
    shape = rerun_view.VehicleShape()
    # Rerun stores translations and quaternions as float32: 1e-5 m at 66 m, 1e-7 on a unit quaternion.
    assert (x, y) == pytest.approx((frame["position_x"].iloc[0], frame["position_y"].iloc[0]), abs=2e-5)
    assert z == pytest.approx(shape.cg_height_m)
    qx, qy, qz, qw = veh["Transform3D:quaternion"][i][0]
    # Body x axis rotated by the quaternion: (cos psi cos theta, sin psi cos theta, -sin theta).
    fwd = np.array([1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qw * qz), 2 * (qx * qz - qw * qy)])
    psi, theta = frame["heading"].iloc[0], frame["pitch_angle"].iloc[0]
    assert fwd == pytest.approx([math.cos(psi) * math.cos(theta), math.sin(psi) * math.cos(theta),
                                 -math.sin(theta)], abs=1e-6)
    # Body y axis z component = sin(roll) cos(pitch): + roll puts the right side down (left side up).
    left_z = 2 * (qy * qz + qw * qx)
    phi = frame["roll_angle"].iloc[0]
    assert abs(phi) > 0.05  # a real roll angle at this instant (about -4.8 deg)
    assert left_z == pytest.approx(math.sin(phi) * math.cos(theta), abs=1e-6)
    body = ents["/world/rec/vehicle/body#static"]
    assert body["Boxes3D:half_sizes"][0][0] == pytest.approx([shape.length_m / 2, shape.width_m / 2,
                                                              shape.body_height_m / 2])
    assert len(ents["/world/rec/vehicle/wheels#static"]["Boxes3D:centers"][0]) == 4
    strip = ents["/world/rec/path#static"]["LineStrips3D:strips"][0][0]
    assert len(strip) == veh["time"].size


def test_blueprint_panels(comparison_rrd):
    views, containers = read_views(comparison_rrd["path"])
    for title, name in (("Yaw rate", "yaw_rate"), ("Lateral acceleration", "lateral_acceleration"),
                        ("Roll angle", "roll_angle"), ("Roll rate", "roll_rate"), ("Pitch angle", "pitch_angle"),
                        ("Pitch rate", "pitch_rate")):
        assert views[title] == ("TimeSeries", "/", [f"/rec/{name}", f"/sim/{name}"])
    cls, _origin, contents = views["Brake pressure FL"]
    assert cls == "TimeSeries"
    assert contents == ["/rec/brake_pressure_fl", "/rec/brake_pulses/fl", "/sim/brake_pressure_fl",
                        "/sim/brake_pulses/fl"]
    assert views["Brake pressure FR"][2] == ["/rec/brake_pressure_fr", "/sim/brake_pressure_fr"]
    assert views["Paths and poses"][:2] == ("3D", "/world")
    assert views["Residuals (sim - rec)"][0] == "TimeSeries" and "/residual/roll_angle" in views["Residuals (sim - rec)"][2]
    assert views["Brake pulse events"] == ("TextLog", "/", ["/rec/events", "/sim/events"])
    assert len(containers["Response"]["ContainerBlueprint:contents"]) == 9
    assert len(containers["Brakes"]["ContainerBlueprint:contents"]) == 4


def test_view_command_writes_the_same_layout_for_any_runs(comparison_rrd, tmp_path, monkeypatch):
    out = tmp_path / "v.rrd"
    assert main(["view", str(comparison_rrd["rec"]), str(comparison_rrd["sim"]), "-o", str(out)]) == 0
    ents = read_entities(out)
    assert "/rec/yaw_rate" in ents and "/sim/roll_angle" in ents and "/world/sim/vehicle" in ents
    assert not any(e.startswith("/residual") for e in ents)
    views, _ = read_views(out)
    assert views["Yaw rate"][2] == ["/rec/yaw_rate", "/sim/yaw_rate"] and "Residuals (sim - rec)" not in views
    # Each run from its own BOS: the same analytic yaw rate at the same shared time.
    t_rec, v_rec = scalar_at(ents["/rec/yaw_rate"], 0.5)
    t_sim, v_sim = scalar_at(ents["/sim/yaw_rate"], t_rec)
    assert v_sim == pytest.approx(v_rec, rel=1e-12)
    # No display and no -o: the file is written next to where we are, named after the first run.
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.chdir(tmp_path)
    assert not rerun_view.display_available()
    assert main(["view", str(comparison_rrd["rec"]), str(comparison_rrd["rec"])]) == 0
    ents = read_entities(tmp_path / "rec.rrd")
    assert "/rec1/yaw_rate" in ents and "/rec2/yaw_rate" in ents
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".")]   # no staging file left


def test_quaternions_use_iso_signs():
    q = rerun_view.quaternions_xyzw(np.array([0.0]), np.array([0.0]), np.array([math.pi / 2]))
    assert q[0] == pytest.approx([0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)])
    q = rerun_view.quaternions_xyzw(np.array([0.1]), np.array([0.2]), np.array([0.3]))
    assert np.linalg.norm(q[0]) == pytest.approx(1.0)


def test_rerun_is_imported_by_the_adapter_only():
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    importers = set()
    for package in ("trackreplay", "plant", "esc", "ces", "replay", "validation"):
        for f in (root / package).rglob("*.py"):
            for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                         [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
                if any(n.split(".")[0] == "rerun" for n in names):
                    importers.add(str(f.relative_to(root)))
    assert importers == {"validation/rerun_view.py"}
