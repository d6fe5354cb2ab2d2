"""Outputs land whole or not at all (trackreplay.errors.staged_outputs, atomic_directory)."""

import os

import pytest

from trackreplay.errors import InputError, atomic_directory, staged_outputs


def test_outputs_land_together_and_a_failure_leaves_nothing_not_even_new_parents(tmp_path):
    report, table = tmp_path / "new" / "deep" / "r.html", tmp_path / "t.json"
    with pytest.raises(RuntimeError):
        with staged_outputs() as stage:
            stage(table).write_text("{}")
            stage(report).write_text("<html>")
            raise RuntimeError("the third output failed")
    assert list(tmp_path.iterdir()) == []
    with staged_outputs() as stage:
        stage(table).write_text("{}")
        stage(report).write_text("<html>")
        assert not table.exists() and not report.exists()   # nothing lands before the block completes
    assert table.read_text() == "{}" and report.read_text() == "<html>"
    assert sorted(p.name for p in report.parent.iterdir()) == ["r.html"]


def test_a_directory_output_with_a_file_output_inside_it(tmp_path):
    # fmvss126 --simulate -o DIR --json DIR/x.json, DIR new: a failure leaves no DIR; success merges
    out = tmp_path / "procedure"
    with pytest.raises(RuntimeError):
        with staged_outputs() as stage:
            folder = stage(out, directory=True)
            (folder / "run.mcap").write_bytes(b"x")
            stage(out / "x.json").write_text("{}")
            raise RuntimeError("a run failed")
    assert list(tmp_path.iterdir()) == []
    with staged_outputs() as stage:
        folder = stage(out, directory=True)
        (folder / "sub").mkdir()
        (folder / "sub" / "run.mcap").write_bytes(b"x")
        (folder / "fmvss126.json").write_text("{}")
        stage(out / "x.json").write_text("[]")
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == ["fmvss126.json", "sub", "sub/run.mcap",
                                                                        "x.json"]


def test_an_existing_directory_is_filled_in_place_and_a_file_is_refused(tmp_path):
    out = tmp_path / "ds"
    out.mkdir()
    (out / "notes.txt").write_text("kept")
    os.chmod(out, 0o750)
    before = out.stat()
    with atomic_directory(out) as stage:
        assert stage.parent == out   # staged inside: the same filesystem, even for a mount point
        (stage / "manifest.toml").write_text("name = 'ds'")
    after = out.stat()
    assert (after.st_ino, after.st_mode) == (before.st_ino, before.st_mode)
    assert sorted(p.name for p in out.iterdir()) == ["manifest.toml", "notes.txt"]
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    with pytest.raises(InputError, match="must be a directory"):
        with atomic_directory(blocker):
            pass
    with pytest.raises(InputError, match="cannot write"):
        with staged_outputs() as stage:
            stage(blocker / "r.html")
    assert blocker.read_text() == "x"
