"""The diagnosis bench's cell store: a cell is reused only on the code it was measured on."""

import json
import math
import subprocess

import pytest

from trackreplay.bench.diagnosis import CODE_DIRS, CellStore, code_identity
from trackreplay.errors import TrackreplayError

CELL = {"mechanism": "body_mount_compliance", "key": "body_mount_compliance.roll_stiffness", "truth": 2.5e5,
        "noise": "x2", "seeds": [21, 22]}
RESULT = {"mechanism": "body_mount_compliance", "noise": "x2", "top1": 0.5, "median_error": math.nan,
          "false_discovery": 1.5, "seeds": [21, 22]}


def test_a_cell_is_reused_on_the_same_code_only(tmp_path):
    path = tmp_path / "bench.json"
    CellStore(path, "aaaa111 c0ffee1").put(CELL, RESULT)
    again = CellStore(path, "aaaa111 beef222").get(CELL)   # another commit, the same trees
    assert again["top1"] == 0.5 and again["false_discovery"] == 1.5 and math.isnan(again["median_error"])
    assert again["commit"] == "c0ffee1"
    assert CellStore(path, "bbbb222 beef222").get(CELL) is None        # other code
    assert CellStore(path, "aaaa111 beef222").get({**CELL, "seeds": [21]}) is None
    assert CellStore(path, "aaaa111 beef222").get({**CELL, "truth": 3e5}) is None
    assert json.loads(path.read_text())["cells"][0]["median_error"] is None   # NaN is not JSON


def test_a_newer_measurement_replaces_the_cell(tmp_path):
    path = tmp_path / "bench.json"
    CellStore(path, "aaaa111 c1").put(CELL, RESULT)
    CellStore(path, "bbbb222 c2").put(CELL, {**RESULT, "top1": 1.0})
    cells = json.loads(path.read_text())["cells"]
    assert [(c["code"], c["top1"]) for c in cells] == [("bbbb222", 1.0)]


def test_unknown_code_neither_reuses_nor_stores(tmp_path):
    path = tmp_path / "bench.json"
    row = CellStore(path, None).put(CELL, RESULT)
    assert row["top1"] == 0.5 and not path.exists()


@pytest.mark.parametrize("text", ["not json", '{"rows": []}', '{"cells": [{"mechanism": "x"}]}'])
def test_a_store_that_is_not_one_is_an_error_naming_it(tmp_path, text):
    path = tmp_path / "bench.json"
    path.write_text(text)
    with pytest.raises(TrackreplayError, match="bench.json"):
        CellStore(path, "aaaa111 c1")
    assert path.read_text() == text


def _git(root, *args):
    subprocess.run(["git", "-C", str(root), "-c", "user.name=t", "-c", "user.email=t@t", *args], check=True,
                   capture_output=True)


def test_code_identity_follows_the_committed_code_trees(tmp_path):
    _git(tmp_path, "init", "-q")
    for d in CODE_DIRS:
        if d.endswith(".toml"):
            (tmp_path / d).write_text("[project]\n")
        else:
            (tmp_path / d).mkdir()
            (tmp_path / d / "a.py").write_text("x = 1\n")
    (tmp_path / "README.md").write_text("notes\n")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "commit", "-qm", "one")
    first = code_identity(tmp_path)
    (tmp_path / "README.md").write_text("more notes\n")
    _git(tmp_path, "commit", "-qam", "docs")
    docs = code_identity(tmp_path)
    assert first.split()[0] == docs.split()[0] and first.split()[1] != docs.split()[1]
    (tmp_path / "plant" / "a.py").write_text("x = 2\n")
    assert code_identity(tmp_path) is None                 # uncommitted code: nothing reused
    _git(tmp_path, "commit", "-qam", "code")
    assert code_identity(tmp_path).split()[0] != first.split()[0]
