"""The run format: round trips, deterministic bytes, metadata, selective reads, corruption."""

import hashlib
import re

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from mcap.reader import make_reader

from replay.runfile import Measurement, RunMetadata, RunWriter, open_run, write_run
from replay.runfile.decode import decode_doubles
from replay.runfile.schema import message_class
from replay.runfile.summary import format_summary, summarize
from trackreplay import catalog
from trackreplay.errors import InputError

META = RunMetadata(run_id="swd-080-ccw", source="simulation", vehicle="expedition-2003", maneuver="swd",
                   amplitude_deg=180.0, direction="ccw", entry_speed_kmh=80.0, gvwr_kg=3152.0,
                   created_at="2024-06-14T14:05:12Z", software_version="0.1.0", seed=7,
                   parameters={"frequency_hz": 0.7, "dwell_s": 0.5}, replays_run_id="track-17",
                   replays_sha256="ab" * 32, extra={"operator": "rig 2", "note": "ünïcode ok"})


def frame(n=2000, rate=1000.0):
    """Multi-topic, multi-rate frame: brake pressure at a tenth of the rate (NaN = not sampled)."""
    t = np.arange(n) / rate
    rng = np.random.default_rng(3)
    brake = np.full(n, np.nan)
    brake[::10] = rng.uniform(0, 8e6, n // 10)
    return pd.DataFrame({
        "speed": 22.0 + rng.standard_normal(n),
        "yaw_rate": rng.standard_normal(n) * 0.3,
        "lateral_acceleration": np.concatenate([[-0.0, 0.0, 1e-300, -1e308], rng.standard_normal(n - 4)]),
        "steering_wheel_angle": np.sin(2 * np.pi * 0.7 * t) * np.pi,
        "brake_pressure_fl": brake,
    }, index=pd.Index(t, name="time"))


def test_round_trip_is_exact(tmp_path):
    df = frame()
    p = write_run(tmp_path / "r.mcap", df, META, Measurement.ideal())
    with open_run(p) as r:
        back = r.to_pandas()
    # Times i/1000 are whole ns: they read back exactly; values bit for bit (incl. -0.0 and extremes).
    assert back.index.name == "time"
    np.testing.assert_array_equal(back.index.to_numpy(), df.index.to_numpy())
    for name in df.columns:
        np.testing.assert_array_equal(back[name].to_numpy(), df[name].to_numpy())
    assert np.signbit(back["lateral_acceleration"].iloc[0])
    assert back["brake_pressure_fl"].notna().sum() == 200


def test_time_rounds_to_integer_ns(tmp_path):
    df = pd.DataFrame({"yaw_rate": [1.0, 2.0, 3.0]}, index=pd.Index([0.0, 0.1 + 0.2, 1 / 3], name="time"))
    with open_run(write_run(tmp_path / "r.mcap", df, META, Measurement.ideal())) as r:
        back = r.to_pandas()
        assert back.index.tolist() == [0.0, 0.3, 333333333 / 1e9]  # 0.30000000000000004 -> 300000000 ns
        assert r.start_ns == 0 and r.end_ns == 333_333_333


def test_bytes_are_deterministic(tmp_path):
    df = frame(500)
    a = write_run(tmp_path / "a.mcap", df, META, Measurement.ideal(), config_toml="[vehicle]\nmass_kg = 2600.0\n")
    b = write_run(tmp_path / "b.mcap", df.copy(), META, Measurement.ideal(),
                  config_toml="[vehicle]\nmass_kg = 2600.0\n")
    assert a.read_bytes() == b.read_bytes()
    c = write_run(tmp_path / "c.mcap", df.assign(yaw_rate=df.yaw_rate + 1e-12), META, Measurement.ideal(),
                  config_toml="[vehicle]\nmass_kg = 2600.0\n")
    assert c.read_bytes() != a.read_bytes()


def test_metadata_measurement_and_attachment_round_trip(tmp_path):
    toml = "[vehicle]\nname = \"Expedition — 2003\"\nmass_kg = 2600.0\n"
    meas = Measurement(sensor_position_m=(0.35, -0.1, 0.42), accel_frame="body", convention="sae")
    p = write_run(tmp_path / "r.mcap", frame(100), META, meas, config_toml=toml)
    with open_run(p) as r:
        assert r.metadata == META
        assert r.measurement == meas
        assert r.config_toml == toml
        assert r.sha256 == hashlib.sha256(p.read_bytes()).hexdigest()
        assert r.metadata.parameters == {"frequency_hz": 0.7, "dwell_s": 0.5}
    with open(p, "rb") as f:  # plain MCAP readers see the fixed keys as strings
        rec = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert rec["run"]["amplitude_deg"] == "180.0" and rec["run"]["direction"] == "ccw"
    assert rec["measurement"]["sensor_position_m"] == "0.35,-0.1,0.42"


def test_channels_topics_and_selective_reads(tmp_path):
    df = frame()
    with open_run(write_run(tmp_path / "r.mcap", df, META, Measurement.ideal())) as r:
        assert list(r.channels) == ["speed", "yaw_rate", "lateral_acceleration", "steering_wheel_angle",
                                    "brake_pressure_fl"]  # only channels with samples, catalog order
        assert r.channels["yaw_rate"].unit == "rad/s" and r.channels["brake_pressure_fl"].topic == "/brakes"
        assert r.topics == {"/vehicle/motion": 2000, "/driver/steering": 2000, "/brakes": 200}
        assert r.duration_s == pytest.approx(1.999)
        win = r.to_pandas(topics=["/brakes"], start=0.5, end=0.6)
        assert list(win.columns) == ["brake_pressure_fl"]
        assert win.index[0] == 0.5 and win.index[-1] == 0.59 and len(win) == 10  # end exclusive
        gap = r.to_pandas(start=0.501, end=0.509)  # no brake sample in here: the column is still there
        assert list(gap.columns) == list(r.channels) and gap["brake_pressure_fl"].isna().all() and len(gap) == 8
        one = r.to_pandas(channels=["yaw_rate"], start=1.0)
        np.testing.assert_array_equal(one["yaw_rate"].to_numpy(), df["yaw_rate"].to_numpy()[1000:])
        with pytest.raises(InputError, match="closest: yaw_rate"):
            r.to_pandas(channels=["yaw_rat"])
        with pytest.raises(InputError, match="no topic '/esc'"):
            r.to_pandas(topics=["/esc"])


def test_iter_samples_streams_in_time_order(tmp_path):
    df = frame(50)
    with open_run(write_run(tmp_path / "r.mcap", df, META, Measurement.ideal())) as r:
        samples = list(r.iter_samples(topics=["/brakes", "/driver/steering"]))
    times = [t for t, _, _ in samples]
    assert times == sorted(times) and len(samples) == 50 + 5
    t, topic, values = samples[0]
    assert t == 0.0 and topic in ("/brakes", "/driver/steering")
    steer = [v["steering_wheel_angle"] for _, tp, v in samples if tp == "/driver/steering"]
    np.testing.assert_array_equal(steer, df["steering_wheel_angle"].to_numpy())


def test_to_arrow_carries_units(tmp_path):
    with open_run(write_run(tmp_path / "r.mcap", frame(100), META, Measurement.ideal())) as r:
        table = r.to_arrow(topics=["/vehicle/motion"])
    assert table.schema.field("time").metadata[b"unit"] == b"s"
    assert table.schema.field("yaw_rate").metadata[b"unit"] == b"rad/s"
    assert table.schema.field("yaw_rate").type == pa.float64()


def test_incremental_writer_and_extras(tmp_path):
    p = tmp_path / "inc.mcap"
    with RunWriter(p, META, Measurement.ideal(), extra_units={"Temp": "degC"}) as w:
        for i in range(10):
            w.add(i * 0.01, "/vehicle/motion", {"yaw_rate": 0.1 * i, "speed": float("nan")})
            if i % 5 == 0:
                w.add(i * 0.01, "/extra", {"Temp": 30.0 + i})
    with open_run(p) as r:
        assert list(r.channels) == ["yaw_rate", "Temp"]  # speed was never sampled (NaN)
        assert r.channels["Temp"].unit == "degC" and r.channels["Temp"].topic == "/extra"
        df = r.to_pandas()
    assert df["Temp"].dropna().tolist() == [30.0, 35.0]
    assert df["yaw_rate"].iloc[3] == pytest.approx(0.3)


def test_summary_rates_per_channel(tmp_path):
    with open_run(write_run(tmp_path / "r.mcap", frame(), META, Measurement.ideal())) as r:
        s = summarize(r)
    rates = {c.name: c.rate_hz for c in s.channels}
    assert rates["yaw_rate"] == pytest.approx(1000.0) and rates["brake_pressure_fl"] == pytest.approx(100.0)
    text = format_summary(s)
    assert "brake_pressure_fl" in text and "100 Hz" in text and "run_id = swd-080-ccw" in text


@pytest.mark.parametrize("bad", [
    dict(extra_units={"vert-vel": "km/h"}),       # not a protobuf identifier
    dict(extra_units={"yaw_rate": "deg/s"}),      # shadows a catalog channel
])
def test_writer_rejects_bad_extras_without_leaving_files(tmp_path, bad):
    with pytest.raises(ValueError):
        RunWriter(tmp_path / "x.mcap", META, Measurement.ideal(), **bad)
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_nothing(tmp_path):
    df = frame(20)
    with pytest.raises(ValueError, match="increase strictly"):
        write_run(tmp_path / "x.mcap", pd.concat([df, df.iloc[:1]]), META, Measurement.ideal())
    with pytest.raises(KeyError, match="unknown topic"):
        with RunWriter(tmp_path / "y.mcap", META, Measurement.ideal()) as w:
            w.add(0.0, "/vehicle/motion", {"yaw_rate": 1.0})
            w.add(0.0, "/nonsense", {"yaw_rate": 1.0})
    with pytest.raises(ValueError, match="negative"):
        with RunWriter(tmp_path / "z.mcap", META, Measurement.ideal()) as w:
            w.add(-0.001, "/vehicle/motion", {"yaw_rate": 1.0})
    assert list(tmp_path.iterdir()) == []


def test_vectorized_decoder_matches_protobuf():
    """/tires has 24 fields: tags of 1 and 2 bytes in one message."""
    cls, _ = message_class(catalog.TOPIC_TIRES)
    names = [f.name for f in cls.DESCRIPTOR.fields]
    rng = np.random.default_rng(1)
    msgs = []
    for _ in range(300):
        present = [n for n in names if rng.random() < 0.4]
        msgs.append({n: float(rng.standard_normal()) for n in present})
    payloads = [cls(**m).SerializeToString(deterministic=True) for m in msgs] + [b""]
    out = decode_doubles(payloads, {f.number: f.name for f in cls.DESCRIPTOR.fields})
    for name in names:
        expected = [(i, m[name]) for i, m in enumerate(msgs) if name in m]
        idx, vals = out.get(name, (np.array([], int), np.array([])))
        assert list(zip(idx.tolist(), vals.tolist())) == expected
    # Not plain doubles (a varint field, wire type 0): the caller falls back to protobuf.
    assert decode_doubles([b"\x08\x01"], {1: "x"}) is None
    assert decode_doubles([b"\x09\x00\x00"], {1: "x"}) is None  # truncated double


def _chunk_data_offset(path):
    with open(path, "rb") as f:
        c = make_reader(f).get_summary().chunk_indexes[0]
    # Chunk record: opcode, length, start, end, uncompressed size, crc, compression string, records length.
    return c.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4 + 4 + len(c.compression) + 8, c


def test_corrupt_chunk_is_caught_with_file_and_time(tmp_path):
    p = write_run(tmp_path / "r.mcap", frame(), META, Measurement.ideal())
    offset, chunk = _chunk_data_offset(p)
    data = bytearray(p.read_bytes())
    data[offset + chunk.compressed_size // 2] ^= 0xFF
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with open_run(bad) as r:  # the summary is intact: opening works, reading the chunk does not
        with pytest.raises(InputError) as err:
            r.to_pandas()
    msg = str(err.value)
    assert str(bad) in msg and "t=0.000000..1.999000 s" in msg
    assert "crc" in msg.lower() or "corrupt" in msg.lower()


def test_truncated_file_is_caught_on_open(tmp_path):
    p = write_run(tmp_path / "r.mcap", frame(), META, Measurement.ideal())
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(p.read_bytes()[: p.stat().st_size * 2 // 3])
    with pytest.raises(InputError, match="truncated"):
        open_run(cut)


def test_bench_runfile_quick(capsys):
    from trackreplay.bench import discover
    from trackreplay.cli import main
    assert "runfile" in discover()
    assert main(["bench", "runfile", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "== runfile" in out and "1.00x (baseline)" in out
    assert out.count("mcap run file") == 4  # write, read, window read, size: each as a ratio to Parquet
    assert main(["bench", "nonesuch"]) == 2


@pytest.fixture
def small_chunks(monkeypatch):
    """Many chunks from a small run: 4 KiB chunks instead of 1 MiB."""
    import replay.runfile.writer as writer
    monkeypatch.setattr(writer, "CHUNK_SIZE", 4096)


def test_indexed_read_equals_library_read_across_chunks(tmp_path, small_chunks):
    df = frame()
    with open_run(write_run(tmp_path / "r.mcap", df, META, Measurement.ideal())) as r:
        assert len(r._summary.chunk_indexes) > 20
        for topics, start, end in [(None, None, None), (["/brakes"], 0.333, 1.2345), (None, 1.0, None),
                                   (["/vehicle/motion", "/driver/steering"], None, 0.05), (None, 1.9995, None)]:
            fast = r.columns(topics, start, end)
            slow = r._columns_by_library(r._select_topics(topics), start, end)
            assert sorted(fast) == sorted(slow)
            for name in fast:
                order_f, order_s = np.argsort(fast[name][0]), np.argsort(slow[name][0])
                np.testing.assert_array_equal(fast[name][0][order_f], slow[name][0][order_s])
                np.testing.assert_array_equal(fast[name][1][order_f], slow[name][1][order_s])
        win = r.to_pandas(start=0.333, end=1.2345)
        np.testing.assert_array_equal(win.to_numpy(), df[(df.index >= 0.333) & (df.index < 1.2345)].to_numpy())


def test_corrupt_later_chunk_names_its_time_range(tmp_path, small_chunks):
    p = write_run(tmp_path / "r.mcap", frame(), META, Measurement.ideal())
    with open(p, "rb") as f:
        chunk = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)[10]
    data = bytearray(p.read_bytes())
    data[chunk.chunk_start_offset + chunk.chunk_length - 5] ^= 0x10
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    where = f"t={chunk.message_start_time / 1e9:.6f}..{chunk.message_end_time / 1e9:.6f} s"
    with open_run(bad) as r:
        with pytest.raises(InputError, match=re.escape(where)):
            r.to_pandas()
        early = r.to_pandas(end=chunk.message_start_time / 1e9 - 0.01)  # chunks before it still read
    assert len(early) > 0


def test_vectorized_frame_writer_matches_per_message_writer(tmp_path):
    df = frame(300)
    a = write_run(tmp_path / "a.mcap", df, META, Measurement.ideal())
    with RunWriter(tmp_path / "b.mcap", META, Measurement.ideal()) as w:
        topics = sorted({catalog.CHANNELS[c].topic for c in df.columns})
        for t, row in df.iterrows():
            for topic in topics:
                values = {c: v for c, v in row.items() if catalog.CHANNELS[c].topic == topic and not np.isnan(v)}
                if values:
                    w.add(t, topic, values)
    assert a.read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_a_numpy_float_in_the_metadata_reads_back():
    meta = RunMetadata("r", "simulation", amplitude_deg=np.float64(80.0), entry_speed_kmh=np.float32(79.5))
    record = meta.to_record()
    assert record["amplitude_deg"] == "80.0" and record["entry_speed_kmh"] == "79.5"   # not 'np.float64(80.0)'
    assert RunMetadata.from_record(record).amplitude_deg == 80.0
