"""A batch stops at its first failed job: the jobs not started yet write nothing."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from replay.batch import run_ordered


def write_marker_or_fail(item: tuple[str, int]) -> int:
    """Job ``0`` fails at once; the others take a while and leave a file (module level: it crosses processes)."""
    folder, k = item
    if k == 0:
        raise ValueError("job 0 failed")
    time.sleep(0.3)
    (Path(folder) / f"{k}.done").write_text("x")
    return k


def test_the_first_error_cancels_the_jobs_not_started(tmp_path):
    items = [(str(tmp_path), k) for k in range(20)]
    with pytest.raises(ValueError, match="job 0 failed"):
        run_ordered(write_marker_or_fail, items, workers=2, progress=None)
    # Those running, and those already in the pool's call queue (workers + 1), cannot be cancelled: measured
    # 5 of the 19 here (all 19 before).
    assert len(list(tmp_path.glob("*.done"))) <= 6


def test_results_come_in_item_order(tmp_path):
    items = [(str(tmp_path), k) for k in range(1, 5)]
    assert run_ordered(write_marker_or_fail, items, workers=2, progress=None) == [1, 2, 3, 4]
