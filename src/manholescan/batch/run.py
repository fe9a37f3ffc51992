"""``run_batch``: plan the scans into the journal, run what is not done, write results.csv in input order."""

from __future__ import annotations

import csv
import os
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..config import Config
from ..errors import InputError
from .inputs import Scan, iter_scans
from .journal import RESULT_COLUMNS, Journal
from .progress import Progress
from .runners import DaskRunner, ProcessRunner, SerialRunner, spawn_can_import_main
from .tasks import Outcome, Task, error_text

RESULTS_NAME = "results.csv"
JOURNAL_NAME = "journal.sqlite"
LOCK_NAME = ".batch.lock"
REPORTS_DIR = "reports"
SCANS_DIR = "scans"


@dataclass
class BatchSummary:
    """What a batch run did, over all the scans of its inputs (those done by an earlier run included)."""

    total: int  #: scans given
    done: int  #: scans inspected (a report was written)
    abnormal: int  #: of those, abnormal
    errors: int  #: scans that failed (error rows)
    seconds: float  #: wall time of this run
    results_csv: Path
    earlier: int = 0  #: scans whose row came from an earlier run (--resume)

    @property
    def normal(self) -> int:
        return self.done - self.abnormal

    @property
    def rows(self) -> list[dict[str, str]]:
        """The rows of results.csv, in input order (read from the file: the summary holds none)."""
        return read_results(self.results_csv)

    def summary_line(self) -> str:
        """One line for the terminal."""
        earlier = f", {self.earlier} of them from an earlier run" if self.earlier else ""
        return (f"{self.total} scan(s): {self.done} inspected ({self.abnormal} abnormal, {self.normal} normal), "
                f"{self.errors} error(s){earlier} in {self.seconds:.1f} s -> {self.results_csv}")


class BatchInterrupted(Exception):
    """Ctrl-C (or SIGTERM) stopped a run; the finished rows are in the journal."""

    def __init__(self, finished: int, total: int) -> None:
        self.finished, self.total = finished, total
        super().__init__(f"interrupted: {finished} of {total} done, rerun with --resume")


def read_results(path: str | Path) -> list[dict[str, str]]:
    """The rows of a ``results.csv`` as dicts of strings."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as stream:
            return [dict(row) for row in csv.DictReader(stream)]
    except FileNotFoundError:
        raise InputError("results file not found", path=path) from None
    except IsADirectoryError:
        raise InputError("is a directory, expected a results.csv", path=path) from None


def _check_options(workers: object, timeout_s: float | None, max_memory_mb: int | None,
                   scheduler: str | None) -> None:
    """InputError for option values that cannot work."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise InputError(f"workers must be a whole number >= 0, got {workers!r}")
    if timeout_s is not None and not (isinstance(timeout_s, (int, float)) and timeout_s > 0):
        raise InputError(f"--timeout must be a number of seconds > 0, got {timeout_s!r}")
    if max_memory_mb is not None and not (isinstance(max_memory_mb, int) and max_memory_mb > 0):
        raise InputError(f"--max-memory-mb must be a whole number > 0, got {max_memory_mb!r}")
    if max_memory_mb is not None and sys.platform == "win32":
        raise InputError("--max-memory-mb needs a POSIX system (resource limits)")
    if scheduler is not None:
        if max_memory_mb is not None:
            raise InputError("--max-memory-mb applies to local workers: give a Dask worker --memory-limit instead")
        if workers != 1:
            raise InputError("--workers applies to local workers: with --scheduler the cluster's workers run the scans")


@contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on the output folder for the run (no other batch run may write to it)."""
    try:
        import fcntl
    except ImportError:  # Windows: no advisory locks here
        yield
        return
    with open(out / LOCK_NAME, "a+b") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise InputError("another batch run is writing to this folder", path=out) from None
        yield


def _prepare_out(out: Path) -> None:
    try:
        (out / REPORTS_DIR).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder: {exc.strerror or exc}", path=out) from None


def _runner(workers: int, pending: int, timeout_s: float | None, max_memory_mb: int | None,
            scheduler: str | None):
    """The runner for the options: Dask, local processes, or the calling process."""
    if scheduler is not None:
        return DaskRunner(scheduler, timeout_s=timeout_s)
    workers = max(1, min(workers or os.cpu_count() or 1, pending))
    isolated = timeout_s is not None or max_memory_mb is not None
    if workers == 1 and not isolated:
        return SerialRunner()
    if not spawn_can_import_main():
        if isolated:
            raise InputError("--timeout and --max-memory-mb need worker processes, which cannot start when the "
                             "main program is not a file (stdin?)")
        print("manholescan batch: the main program is not a file that worker processes can import "
              "(stdin?); running with one worker", file=sys.stderr, flush=True)
        return SerialRunner()
    return ProcessRunner(workers, timeout_s=timeout_s, max_memory_mb=max_memory_mb)


def _tasks(journal: Journal, out: Path, cfg: Config, units: str, intrinsics: str | None, figures: bool,
           retry_errors: bool) -> Iterator[Task]:
    """The pending scans as tasks, streamed from the journal."""
    for planned in journal.pending(retry_errors):
        scan = planned.scan
        yield Task(index=planned.index, file=scan.file, key=scan.key, report_rel=f"{REPORTS_DIR}/{planned.stem}.json",
                   config=cfg, units=units, intrinsics=intrinsics,
                   figures_dir=str(out / SCANS_DIR / planned.stem) if figures else None, topic=scan.topic,
                   timestamp_ns=scan.timestamp_ns, info_topic=scan.info_topic,
                   info_timestamp_ns=scan.info_timestamp_ns)


def _finish(out: Path, task: Task, outcome: Outcome) -> dict[str, str]:
    """Write the report of a finished scan (atomically); the row to record."""
    from ..report.write import write_atomic_text

    row = outcome.row
    if outcome.report_json is not None:
        try:
            write_atomic_text(out / task.report_rel, outcome.report_json)
        except OSError as exc:
            row = {**row, "status": "", "anomaly_type": "", "height_cm": "", "report": "",
                   "error": f"cannot write the report: {error_text(exc)}"}
    return row


def _write_results(path: Path, rows: Iterable[dict[str, str]]) -> None:
    """results.csv, streamed from the journal, appearing whole or not at all."""
    from ..report.write import atomic_text_file

    with atomic_text_file(path, newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=RESULT_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)


def run_batch(
    paths: Sequence[str | Path] | Iterable[Path],
    out_dir: str | Path,
    config: Config | None = None,
    *,
    workers: int = 1,
    units: str = "m",
    progress: bool = True,
    write_figures: bool = False,
    intrinsics: str | Path | None = None,
    resume: bool = False,
    retry_errors: bool = False,
    timeout_s: float | None = None,
    max_memory_mb: int | None = None,
    scheduler: str | None = None,
    topics: Sequence[str] = (),
) -> BatchSummary:
    """Inspect every scan of ``paths`` (in that order) and write the reports and ``results.csv``.

    ``paths`` are scan files and ROS bags (each bag gives a row per frame of its ``topics``, chosen
    automatically if none); they may be a generator (``iter_inputs``): nothing is held per scan.
    Every finished scan's row is committed to ``out_dir/journal.sqlite`` at once; ``resume=True``
    skips the scans with a row there (``retry_errors`` also redoes the error rows) and refuses a
    journal made with other settings. At the end ``results.csv`` holds the inputs' rows in input
    order, written atomically; a Ctrl-C raises :class:`BatchInterrupted` with the journal intact.

    ``workers`` > 1 runs that many worker processes (0: one per CPU); ``scheduler`` (``tcp://HOST:PORT``)
    runs the scans on a Dask cluster instead. The rows are the same in every case except ``seconds``.
    ``timeout_s`` kills a scan that runs longer (its row: ``timeout after N s``); ``max_memory_mb``
    caps each local worker's memory. ``progress``: a tqdm bar on stderr when it is a terminal, else
    plain lines every ~10 % or 10 s; False: silent. ``write_figures`` also writes the elevation map,
    histogram and labelled cloud of each scan into ``out_dir/scans/<stem>/``. ``intrinsics`` is one
    intrinsics JSON for every depth PNG (default: each PNG's own ``X_intrinsics.json``).
    """
    cfg = Config() if config is None else config
    _check_options(workers, timeout_s, max_memory_mb, scheduler)
    out = Path(out_dir)
    _prepare_out(out)
    intrinsics_text = None if intrinsics is None else str(intrinsics)
    settings = {"config": cfg.as_dict(), "units": units, "intrinsics": intrinsics_text}
    resume = resume or retry_errors
    start = time.perf_counter()
    with _locked(out), Journal(out / JOURNAL_NAME, resume=resume, settings=settings) as journal:
        if journal.replaced_rows:
            print(f"manholescan batch: started afresh: dropped the {journal.replaced_rows} row(s) of an earlier run "
                  f"in {out / JOURNAL_NAME} (--resume continues a run)", file=sys.stderr, flush=True)
        if not resume:
            (out / RESULTS_NAME).unlink(missing_ok=True)
        total = journal.plan(iter_scans(paths, topics))
        if not total:
            raise InputError("no scans to inspect")
        pending = journal.count_pending(retry_errors)
        if pending:
            _run(journal, out, cfg, units, intrinsics_text, write_figures, retry_errors, progress,
                 _runner(workers, pending, timeout_s, max_memory_mb, scheduler), total, pending)
        _write_results(out / RESULTS_NAME, journal.ordered_rows())
        counts = journal.counts()
    done = counts.finished - counts.errors
    return BatchSummary(total=counts.total, done=done, abnormal=counts.abnormal, errors=counts.errors,
                        seconds=time.perf_counter() - start, results_csv=out / RESULTS_NAME, earlier=total - pending)


def _run(journal: Journal, out: Path, cfg: Config, units: str, intrinsics: str | None, figures: bool,
         retry_errors: bool, progress: bool, runner, total: int, pending: int) -> None:
    """Run the pending scans, recording each row as it finishes; BatchInterrupted on Ctrl-C."""
    bar = Progress(pending, progress, earlier=total - pending)
    results = runner.results(_tasks(journal, out, cfg, units, intrinsics, figures, retry_errors))
    try:
        for task, outcome in results:
            row = _finish(out, task, outcome)
            journal.record(Scan(task.file, task.key, task.topic, task.timestamp_ns), row)
            bar.update(row)
    except KeyboardInterrupt:
        results.close()  # stop the workers before anything else
        bar.close()
        raise BatchInterrupted(journal.counts().finished, total) from None
    finally:
        results.close()
        bar.close()
        getattr(runner, "close", lambda: None)()
