"""Inspect many scans in one run: fault-tolerant, resumable, on one machine or a Dask cluster.

``iter_inputs`` streams folders, glob patterns, manifests, plain files and ROS bags; ``run_batch``
inspects them (in the calling process, in worker processes or on a Dask cluster) and writes::

    OUT/journal.sqlite         one row per finished scan, committed as it finishes (SQLite, WAL)
    OUT/results.csv            one row per scan, in input order (see RESULT_COLUMNS), written at the end
    OUT/reports/<stem>.json    the full report of each scan that could be inspected
    OUT/scans/<stem>/...       figures and labelled cloud, only with write_figures=True

A scan that fails, hangs past the timeout or loses its worker is an error row (``ExceptionClass:
message``) and the run goes on. A run killed at any point keeps every finished row in the journal;
``resume=True`` skips them. Every file is written atomically (temporary file and rename).

The modules: ``inputs`` (what to inspect), ``journal`` (the rows), ``tasks`` (one scan, wherever it
runs), ``runners`` (serial, local processes, Dask), ``progress``, ``run`` (``run_batch``) and
``command`` (the CLI). None imports NumPy at import time: spawned workers limit the BLAS/OpenMP
thread pools before the numeric libraries are loaded.
"""

from __future__ import annotations

from .command import add_arguments, cmd_batch
from .inputs import Scan, expand_inputs, is_list_file, is_manifest_csv, iter_inputs, iter_scans, unique_stems
from .journal import RESULT_COLUMNS, journal_rows
from .progress import Progress
from .run import (
    JOURNAL_NAME,
    REPORTS_DIR,
    RESULTS_NAME,
    SCANS_DIR,
    BatchInterrupted,
    BatchSummary,
    read_results,
    run_batch,
)
from .runners import timeout_text

__all__ = [
    "JOURNAL_NAME", "REPORTS_DIR", "RESULTS_NAME", "RESULT_COLUMNS", "SCANS_DIR", "BatchInterrupted",
    "BatchSummary", "Progress", "Scan", "add_arguments", "cmd_batch", "expand_inputs", "is_list_file",
    "is_manifest_csv", "iter_inputs", "iter_scans", "journal_rows", "read_results", "run_batch", "timeout_text",
    "unique_stems",
]
