"""Every bad input of the issue, through the real CLI: one line naming file and place, exit 2, no output."""

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader

from replay.runfile import Measurement, RunMetadata, write_run
from trackreplay.cli import main

HEADER = "time[s],yaw_rate[deg/s],speed[km/h]"


def run_cli(capsys, args, out):
    """Run the CLI; check exit code 2, a one-line error, and that ``out`` (and no temp file) exists."""
    rc = main(args)
    err = capsys.readouterr().err
    assert rc == 2
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert not out.exists()
    if out.parent.exists():
        assert [p.name for p in out.parent.iterdir()] == []
    return err


def import_error(tmp_path, capsys, name, content, *extra, encoding="utf-8"):
    src = tmp_path / name
    src.write_bytes(content.encode(encoding) if isinstance(content, str) else content)
    before = src.read_bytes()
    out = tmp_path / "out" / "run.mcap"
    err = run_cli(capsys, ["import", str(src), "-o", str(out), *extra], out)
    assert src.read_bytes() == before  # never modified
    assert err.startswith(f"trackreplay import: error: {src}")
    return err


CSV_CASES = {
    "empty file": ("", "empty file", None),
    "only blank lines": ("\n\n  \n", "empty file", None),
    "a byte-order mark only": ("\ufeff\n", "no header row", "line 1"),
    "missing time column": ("yaw_rate[deg/s],speed[km/h]\n1,2\n", "no time column", "line 1"),
    "unknown unit": ("time[s],yaw_rate[furlong/s]\n0,1\n", "unknown unit 'furlong/s'", "column 'yaw_rate[furlong/s]'"),
    "unit of another dimension": ("time[s],speed[deg]\n0,1\n", "does not convert", "column 'speed[deg]'"),
    "time unit not a time": ("time[m],speed[m/s]\n0,1\n", "does not convert", "column 'time[m]'"),
    "duplicate column": (f"{HEADER},yaw_rate[rad/s]\n0,1,2,3\n", "duplicate column 'yaw_rate'", "line 1, column 4"),
    "non-numeric cell": (f"{HEADER}\n0,1,2\n0.01,abc,2\n", "not a number: 'abc'", "line 3, column 'yaw_rate[deg/s]'"),
    "NaN": (f"{HEADER}\n0,1,2\n0.01,1,NaN\n", "'NaN' is not finite", "line 3, column 'speed[km/h]'"),
    "inf": (f"{HEADER}\n0,1,2\n0.01,-inf,2\n", "'-inf' is not finite", "line 3, column 'yaw_rate[deg/s]'"),
    "non-monotonic time": (f"{HEADER}\n0,1,2\n0.02,1,2\n0.01,1,2\n", "non-monotonic time stamp t=0.01 s", "line 4"),
    "duplicate time": (f"{HEADER}\n0,1,2\n0.01,1,2\n0.010,1,2\n", "duplicate time stamp t=0.01 s", "line 4"),
    "non-numeric time": (f"{HEADER}\n0,1,2\nnoon,1,2\n", "time cell not a number", "line 3, column 'time[s]'"),
    "negative time": (f"{HEADER}\n-0.5,1,2\n0,1,2\n", "negative time", "line 2"),
    "rows of different lengths": (f"{HEADER}\n0,1,2\n0.01,1\n", "row has 2 cells, the header has 3", "line 3"),
    "unknown channel without a map": ("time[s],yaw_rat[deg/s]\n0,1\n",
                                      "unknown channel 'yaw_rat' and no --map; closest catalog names: yaw_rate",
                                      "column 'yaw_rat[deg/s]'"),
    "no samples at a time stamp": (f"{HEADER}\n0,1,2\n0.01,,\n", "no channel sampled at t=0.01 s", "line 3"),
    "header without unit": ("time[s],yaw_rate\n0,1\n", "no unit for 'yaw_rate'", "column 'yaw_rate'"),
}


@pytest.mark.parametrize("case", sorted(CSV_CASES))
def test_csv(tmp_path, capsys, case):
    content, message, where = CSV_CASES[case]
    err = import_error(tmp_path, capsys, "bad.csv", content)
    assert message in err
    if where:
        assert f"({where})" in err


def test_map_naming_a_column_not_in_the_file(tmp_path, capsys):
    mp = tmp_path / "m.toml"
    mp.write_text('[channels]\n"Yaw Rate" = "yaw_rate"\nLatAcc = { name = "lateral_acceleration", unit = "g" }\n')
    err = import_error(tmp_path, capsys, "a.csv", "time[s],Yaw Rate[deg/s],Lat Acc[g]\n0,1,2\n", "--map", str(mp))
    assert "names column 'LatAcc', which is not in the file; closest columns: Lat Acc" in err


def test_map_naming_a_channel_not_in_the_catalog(tmp_path, capsys):
    mp = tmp_path / "m.toml"
    mp.write_text('[channels]\nYR = "yaw_rates"\n')
    out = tmp_path / "out" / "run.mcap"
    src = tmp_path / "a.csv"
    src.write_text("time[s],YR[deg/s]\n0,1\n")
    err = run_cli(capsys, ["import", str(src), "-o", str(out), "--map", str(mp)], out)
    assert f"{mp} (key 'channels.YR'): 'yaw_rates' is not a catalog channel; closest: yaw_rate" in err


def test_two_columns_mapping_to_one_channel(tmp_path, capsys):
    mp = tmp_path / "m.toml"
    mp.write_text('[channels]\nYR = "yaw_rate"\n')
    err = import_error(tmp_path, capsys, "a.csv", "time[s],YR[deg/s],yaw_rate[deg/s]\n0,1,2\n", "--map", str(mp))
    assert "both map to 'yaw_rate'" in err


def test_bad_meta(tmp_path, capsys):
    src = tmp_path / "a.csv"
    src.write_text(f"{HEADER}\n0,1,2\n")
    out = tmp_path / "out" / "run.mcap"
    err = run_cli(capsys, ["import", str(src), "-o", str(out), "--meta", "direction=up"], out)
    assert "--meta" in err and "direction must be one of" in err
    err = run_cli(capsys, ["import", str(src), "-o", str(out), "--meta", "novalue"], out)
    assert "expected key=value" in err
    err = run_cli(capsys, ["import", str(src), "-o", str(out), "--sensor-position", "1,2"], out)
    assert "expected x,y,z" in err


def test_output_over_input_is_refused(tmp_path, capsys):
    src = tmp_path / "a.csv"
    src.write_text(f"{HEADER}\n0,1,2\n")
    before = src.read_bytes()
    assert main(["import", str(src), "-o", str(src)]) == 2
    assert "would overwrite the input" in capsys.readouterr().err
    assert src.read_bytes() == before


VBO = ("File created on 14/06/2024 at 10:00:00\r\n\r\n[header]\r\nsatellites\r\ntime\r\nvelocity kmh\r\n\r\n"
       "[comments]\r\nLog Rate (Hz) : 100.00\r\n\r\n[column names]\r\nsats time velocity\r\n\r\n[data]\r\n"
       "011 100000.00 072.000\r\n011 100000.01 072.500\r\n")


@pytest.mark.parametrize("section", ["header", "column names", "data"])
def test_vbo_missing_section(tmp_path, capsys, section):
    text = VBO.replace(f"[{section}]", "[something else]")
    err = import_error(tmp_path, capsys, "bad.vbo", text)
    assert f"missing section [{section}]" in err and "(whole file)" in err


@pytest.mark.parametrize("row,message,where", [
    ("011 100000.01", "row has 2 values, [column names] has 3", "line 16"),
    ("011 10000x.01 072.5", "time '10000x.01' is not HHMMSS.sss", "line 16, column 'time'"),
    ("011 100000.00 072.5", "duplicate time stamp t=0.0 s", "line 16"),
    ("011 100000.01 fast", "not a number: 'fast'", "line 16, column 3 'velocity'"),
])
def test_vbo_bad_rows(tmp_path, capsys, row, message, where):
    text = VBO.replace("011 100000.01 072.500", row)
    err = import_error(tmp_path, capsys, "bad.vbo", text)
    assert message in err and f"({where})" in err


def test_vbo_empty(tmp_path, capsys):
    assert "empty file" in import_error(tmp_path, capsys, "e.vbo", b"")


def test_mf4_empty_garbage_and_truncated(tmp_path, capsys):
    from asammdf import MDF, Signal
    assert "empty file" in import_error(tmp_path, capsys, "e.mf4", b"")
    assert "not a readable MDF file" in import_error(tmp_path, capsys, "g.mf4", b"MDF     4.10 garbage" * 10)
    good = tmp_path / "good.mf4"
    mdf = MDF(version="4.10")
    mdf.append([Signal(np.arange(100.0), np.arange(100) / 100.0, name="yaw_rate", unit="rad/s")])
    mdf.save(good, overwrite=True)
    mdf.close()
    data = good.read_bytes()
    good.unlink()
    assert "not a readable MDF file" in import_error(tmp_path, capsys, "cut.mf4", data[: len(data) // 2])


def test_mf4_nan_sample(tmp_path, capsys):
    from asammdf import MDF, Signal
    src = tmp_path / "nan.mf4"
    mdf = MDF(version="4.10")
    t = np.arange(4) / 10.0
    mdf.append([Signal(np.array([0.0, 1.0, np.nan, 2.0]), t, name="yaw_rate", unit="rad/s")])
    mdf.save(src, overwrite=True)
    mdf.close()
    out = tmp_path / "out" / "run.mcap"
    err = run_cli(capsys, ["import", str(src), "-o", str(out)], out)
    assert "not finite" in err and "t=0.2 s" in err and "channel 'yaw_rate'" in err


# --- run files (info, export) ------------------------------------------------

@pytest.fixture
def good_run(tmp_path):
    t = np.arange(3000) / 1000.0
    df = pd.DataFrame({"yaw_rate": np.sin(t), "speed": 20 + t}, index=pd.Index(t, name="time"))
    return write_run(tmp_path / "good.mcap", df, RunMetadata(run_id="g", source="simulation"), Measurement.ideal())


def run_error(tmp_path, capsys, run_path, verb="export"):
    out = tmp_path / "out" / "table.csv"
    args = ["export", str(run_path), "-o", str(out)] if verb == "export" else ["info", str(run_path)]
    rc = main(args)
    captured = capsys.readouterr()
    assert rc == 2
    assert captured.err.count("\n") == 1 and captured.err.startswith(f"trackreplay {verb}: error: {run_path}")
    assert not out.exists() and not (tmp_path / "out").exists()
    return captured.err


@pytest.mark.parametrize("verb", ["export", "info"])
def test_empty_mcap(tmp_path, capsys, verb):
    p = tmp_path / "empty.mcap"
    p.write_bytes(b"")
    assert "empty file" in run_error(tmp_path, capsys, p, verb)


@pytest.mark.parametrize("verb", ["export", "info"])
def test_truncated_mcap(tmp_path, capsys, good_run, verb):
    p = tmp_path / "cut.mcap"
    p.write_bytes(good_run.read_bytes()[:-100])
    err = run_error(tmp_path, capsys, p, verb)
    assert "truncated MCAP file" in err and f"(byte {p.stat().st_size})" in err


@pytest.mark.parametrize("verb", ["export", "info"])
def test_crc_corrupt_mcap(tmp_path, capsys, good_run, verb):
    with open(good_run, "rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[0]
    data_start = chunk.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4 + 4 + len(chunk.compression) + 8
    data = bytearray(good_run.read_bytes())
    data[data_start + 40] ^= 0x01  # one bit inside the chunk's compressed records
    p = tmp_path / "crc.mcap"
    p.write_bytes(bytes(data))
    err = run_error(tmp_path, capsys, p, verb)
    assert "corrupt MCAP data" in err and "t=0.000000..2.999000 s" in err


def test_not_an_mcap(tmp_path, capsys):
    p = tmp_path / "text.mcap"
    p.write_text("time[s],yaw_rate[rad/s]\n0,1\n")
    assert "bad magic" in run_error(tmp_path, capsys, p)


def test_export_unknown_suffix(tmp_path, capsys, good_run):
    out = tmp_path / "out" / "table.xlsx"
    err = run_cli(capsys, ["export", str(good_run), "-o", str(out)], out)
    assert "unknown output format '.xlsx'" in err


@pytest.mark.parametrize("again", [False, True])
def test_replay_over_its_own_input_is_refused(tmp_path, capsys, good_run, again):
    before = good_run.read_bytes()
    args = ["replay", "--again", str(good_run)] if again else ["replay", str(good_run)]
    assert main(args + ["-o", str(good_run)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"trackreplay replay: error: {good_run}") and "would overwrite the input" in err
    assert good_run.read_bytes() == before


def test_diagnose_an_esc_run_without_its_caliper_pressures(tmp_path, capsys, good_run):
    t = np.arange(3000) / 1000.0
    df = pd.DataFrame({"yaw_rate": np.sin(t), "speed": 20 + t}, index=pd.Index(t, name="time"))
    esc = write_run(tmp_path / "esc.mcap", df, RunMetadata(run_id="e", source="test-track", parameters={"esc": "thesis"}),
                    Measurement.ideal())
    out = tmp_path / "out" / "d.json"
    assert main(["diagnose", str(good_run), str(esc), "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"trackreplay diagnose: error: {esc}") and "needs its recorded caliper pressures" in err
    assert "brake_pressure_fl" in err and not out.exists() and not out.parent.exists()


def test_diagnose_without_a_held_out_run(tmp_path, capsys, good_run):
    second = tmp_path / "second.mcap"
    second.write_bytes(good_run.read_bytes())
    out = tmp_path / "out" / "d.json"
    assert main(["diagnose", str(good_run), str(second), "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no run in the 'holdout' split" in err and not out.parent.exists()


def test_mf4_sample_marked_invalid_by_the_logger(tmp_path, capsys):
    from asammdf import MDF, Signal
    src = tmp_path / "invalid.mf4"
    mdf = MDF(version="4.10")
    t = np.arange(4) / 10.0
    # the logger flagged the third sample: its value (5.0) is no measurement, and was imported as one
    mdf.append([Signal(np.array([0.0, 1.0, 5.0, 2.0]), t, name="yaw_rate", unit="rad/s",
                       invalidation_bits=np.array([False, False, True, False]))])
    mdf.save(src, overwrite=True)
    mdf.close()
    out = tmp_path / "out" / "run.mcap"
    err = run_cli(capsys, ["import", str(src), "-o", str(out)], out)
    assert "1 sample(s) marked invalid by the logger" in err and "t=0.2 s" in err and "channel 'yaw_rate'" in err


def test_a_run_record_without_its_run_id(tmp_path, capsys):
    from mcap.writer import Writer
    p = tmp_path / "no-id.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("run", {"source": "simulation"})
        w.finish()
    err = run_error(tmp_path, capsys, p, "info")
    assert "bad metadata" in err and "'run_id'" in err and "record 'run'" in err


def test_repair_of_a_run_with_unreadable_repairs_metadata(tmp_path, capsys):
    t = np.arange(0, 3, 0.01)
    frame = pd.DataFrame({"yaw_rate": np.sin(t)}, index=pd.Index(t, name="time"))
    src = write_run(tmp_path / "r.mcap", frame, RunMetadata("r1", "simulation", extra={"repairs": "{not json"}),
                    Measurement.ideal())
    out = tmp_path / "out" / "fixed.mcap"
    err = run_cli(capsys, ["repair", str(src), "-o", str(out), "--despike", "yaw_rate"], out)
    assert err.startswith(f"trackreplay repair: error: {src}") and "unreadable 'repairs' metadata" in err


@pytest.mark.parametrize("perturb", ["none", "default"])
def test_proving_ground_with_a_negative_seed_writes_nothing(tmp_path, capsys, perturb):
    out = tmp_path / "pg"
    assert main(["proving-ground", "--campaign", "diagnosis", "-o", str(out), "--seed", "-1",
                 "--perturb", perturb]) == 2
    assert "--seed must be a non-negative integer" in capsys.readouterr().err
    assert not out.exists()
