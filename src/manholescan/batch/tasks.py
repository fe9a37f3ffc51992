"""The work of one scan, the same wherever it runs: in the client, a local worker process or a Dask worker.

``run_scan(task)`` reads and inspects one scan and returns its result row and its JSON report as text;
it never raises for a bad scan (the error is the row's ``error``). The client writes the report and
the journal row, so a worker needs to reach the inputs only (and, with figures, the output folder).
This module imports no NumPy at import time: a worker limits its thread pools first.
"""

from __future__ import annotations

import json
import os
import time
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from pathlib import Path

from ..config import Config
from .journal import RESULT_COLUMNS

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS")


@dataclass(frozen=True)
class Task:
    """One scan to inspect: all a worker needs, small and picklable."""

    index: int
    file: str
    key: str  #: the resolved file (the row's identity, with topic and timestamp_ns)
    report_rel: str  #: the report's path under the output folder
    config: Config
    units: str = "m"
    intrinsics: str | None = None
    figures_dir: str | None = None  #: write figures and the labelled cloud here (a worker writes them)
    topic: str = ""  #: a bag frame: its topic, timestamp and camera info
    timestamp_ns: str = ""
    info_topic: str = ""
    info_timestamp_ns: str = ""


@dataclass(frozen=True)
class Outcome:
    """What a scan gave: its row (strings, RESULT_COLUMNS) and its report as JSON text (None if it failed)."""

    row: dict[str, str]
    report_json: str | None = None


def init_worker() -> None:
    """Worker set-up: one BLAS/OpenMP thread each (the workers are the parallelism)."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"
    one_thread()  # in case the numeric libraries are already loaded


def one_thread() -> AbstractContextManager[object]:
    """Limit the loaded BLAS/OpenMP libraries to one thread (until the returned context exits, if used as one)."""
    try:
        from threadpoolctl import threadpool_limits

        return threadpool_limits(1)
    except Exception:  # noqa: BLE001 - a nicety only (threadpoolctl comes with scikit-learn)
        return nullcontext()


def warm_up() -> None:
    """Import what a scan needs, so that a worker's first scan is timed like the others."""
    from .. import pipeline  # noqa: F401
    from ..report import write  # noqa: F401


def prime() -> None:
    """Inspect a tiny synthetic frame with each method: every module a scan imports lazily is loaded and
    the BLAS buffers are allocated before a worker's memory limit is set or its first scan is timed.

    (OpenBLAS retries a buffer it cannot allocate forever rather than failing, so it must have its
    buffers before an address-space limit.) Failures here are ignored: the scans report their own.
    """
    import numpy as np

    from ..config import Config
    from ..frame import inspect_frame

    rng = np.random.default_rng(0)
    u, v = np.meshgrid(np.linspace(-0.3, 0.3, 100), np.linspace(-0.3, 0.3, 100))  # a 6 mm grid, 1 m away
    xy = np.column_stack([u.ravel(), v.ravel()])
    z = 1.0 + rng.normal(0.0, 0.0005, len(xy)) + np.where(np.hypot(xy[:, 0], xy[:, 1]) < 0.12, 0.03, 0.0)
    for method in ("robust", "paper"):
        try:
            inspect_frame(np.column_stack([xy, z]), config=Config(method=method))
        except Exception:  # noqa: BLE001 - warming only
            pass


def error_text(exc: BaseException, limit: int = 500) -> str:
    """``ExceptionClass: first line of the message``."""
    lines = str(exc).strip().splitlines()
    message = lines[0] if lines else ""
    if len(message) > limit:
        message = message[: limit - 3] + "..."
    return f"{exc.__class__.__name__}: {message}" if message else exc.__class__.__name__


def blank_row(task: Task, error: str = "", seconds: float | None = None) -> dict[str, str]:
    """The row of a task with no result yet: file, method, bag/topic/timestamp and an optional error."""
    row = {c: "" for c in RESULT_COLUMNS}
    row.update(file=task.file, method=str(task.config.method), error=error,
               seconds="" if seconds is None else f"{seconds:.3f}")
    if task.topic:
        row.update(bag=task.file, topic=task.topic, timestamp_ns=task.timestamp_ns)
    return row


def _inspection(task: Task):
    """Read and inspect the task's scan (a file, or a frame of a bag)."""
    from ..pipeline import inspect, inspect_cloud

    if not task.topic:
        return inspect(task.file, task.config, units=task.units, intrinsics=task.intrinsics)
    from ..io.rosbag import BagFrame, read_frame

    start = time.perf_counter()
    frame = BagFrame(task.topic, int(task.timestamp_ns), task.info_topic,
                     int(task.info_timestamp_ns) if task.info_timestamp_ns else None)
    cloud = read_frame(task.file, frame)
    read_ms = (time.perf_counter() - start) * 1000.0
    inspection = inspect_cloud(cloud, task.config)
    inspection.report.timings_ms = {"read": round(read_ms, 3), **inspection.report.timings_ms}
    return inspection


def _report_text(inspection, task: Task) -> str:
    """The JSON report; a bag frame's also names its bag, topic and timestamp."""
    data = inspection.report.to_dict()
    if task.topic:
        data.update(bag=task.file, topic=task.topic, timestamp_ns=int(task.timestamp_ns))
    return json.dumps(data, indent=2, allow_nan=False) + "\n"


def run_scan(task: Task) -> Outcome:
    """Inspect one scan; every failure becomes an error row (never raises an Exception)."""
    row = blank_row(task)
    start = time.perf_counter()
    try:
        warm_up()
        start = time.perf_counter()  # the scan's own time, not the first import of the numeric libraries
        inspection = _inspection(task)
        row["seconds"] = f"{time.perf_counter() - start:.3f}"
        if task.figures_dir is not None:
            from ..report.write import write_outputs

            write_outputs(inspection, task.figures_dir)
        text = _report_text(inspection, task)
        r = inspection.report
        row.update(status=r.status, anomaly_type=r.anomaly_type, height_cm=f"{r.height_cm:.4f}",
                   method=r.method, report=task.report_rel)
        return Outcome(row, text)
    except Exception as exc:  # noqa: BLE001 - one bad scan must not stop the batch
        return Outcome(blank_row(task, error_text(exc), time.perf_counter() - start))


def report_path(out_dir: str | Path, task: Task) -> Path:
    """Where the client writes a task's report."""
    return Path(out_dir) / task.report_rel
