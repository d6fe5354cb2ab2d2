"""Run many simulations over the machine's cores, with progress on stderr.

Jobs are plain data (a maneuver, a setup, an output path), so they cross
process boundaries without pickling code from input files. Results come back
in job order whatever the completion order, so a batch gives the same
numbers serially and in parallel.
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from replay.simulate import SimulationSetup, simulate
from trackreplay.errors import TrackreplayError


@dataclass(frozen=True)
class SimulationJob:
    """One run of a batch: what to simulate and where to write it.

    ``extra_metadata`` is ``(key, value)`` string pairs for the run record's
    ``extra`` map (a study's name and arm, for example).
    """

    maneuver: object
    setup: SimulationSetup
    output: str
    run_id: str | None = None
    extra_metadata: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class JobSummary:
    """What a finished job reports back (the run itself is on disk)."""

    output: str
    run_id: str
    simulated_s: float
    wall_time_s: float


class JobError(TrackreplayError):
    """A job's error from a worker process, as its one-line message.

    :class:`trackreplay.errors.InputError` takes (path, message, where) and
    cannot be rebuilt from its pickled args in the parent process; this one
    can, so the CLI still prints one line and exits 2.
    """

    def __init__(self, message: str):
        super().__init__(message)


def run_job(job: SimulationJob) -> JobSummary:
    try:
        result = simulate(job.maneuver, job.setup, run_id=job.run_id, extra_metadata=dict(job.extra_metadata))
        result.write(job.output)
    except TrackreplayError as exc:
        raise JobError(str(exc)) from None
    return JobSummary(job.output, result.metadata.run_id, result.simulated_s, result.wall_time_s)


def default_jobs() -> int:
    """Worker count: the machine's cores (``TRACKREPLAY_JOBS`` overrides)."""
    env = os.environ.get("TRACKREPLAY_JOBS")
    return max(1, int(env)) if env else max(1, os.cpu_count() or 1)


def run_batch(jobs: list[SimulationJob], *, workers: int | None = None, label: str = "runs",
              progress=sys.stderr) -> list[JobSummary]:
    """Run ``jobs`` (in parallel when ``workers`` > 1); return summaries in job order."""
    for job in jobs:
        Path(job.output).parent.mkdir(parents=True, exist_ok=True)
    return run_ordered(run_job, jobs, workers=workers, label=label, progress=progress)


def run_ordered(func, items: list, *, workers: int | None = None, label: str = "runs", progress=sys.stderr) -> list:
    """``[func(item) for item in items]`` over a process pool, results in item order, with progress.

    ``func`` must be a module-level function (it crosses process boundaries by name).
    """
    workers = default_jobs() if workers is None else workers
    bar = Progress(len(items), label, progress)
    if workers <= 1 or len(items) <= 1:
        out = []
        for item in items:
            out.append(func(item))
            bar.advance()
        return out
    results: list = [None] * len(items)
    with ProcessPoolExecutor(max_workers=min(workers, len(items))) as pool:
        futures = {pool.submit(func, item): i for i, item in enumerate(items)}
        for fut in as_completed(futures):
            try:
                results[futures[fut]] = fut.result()
            except BaseException:
                # The first error stops the batch: the jobs not started yet write nothing.
                pool.shutdown(wait=True, cancel_futures=True)
                raise
            bar.advance()
    return results


class Progress:
    """A one-line progress bar (plain lines when the stream is not a terminal)."""

    def __init__(self, total: int, label: str, stream):
        self.total, self.label, self.stream = total, label, stream
        self.done = 0
        self.started = time.perf_counter()
        self.tty = bool(stream) and hasattr(stream, "isatty") and stream.isatty()

    def advance(self) -> None:
        self.done += 1
        if not self.stream:
            return
        elapsed = time.perf_counter() - self.started
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        line = f"{self.label}: [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} {elapsed:.1f} s"
        if self.tty:
            end = "\n" if self.done == self.total else ""
            print("\r" + line, end=end, file=self.stream, flush=True)
        elif self.done == self.total or self.done % max(1, self.total // 10) == 0:
            print(line, file=self.stream, flush=True)
