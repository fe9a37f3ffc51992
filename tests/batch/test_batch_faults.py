"""A scan that raises, hangs, runs out of memory or loses its worker is one error row; the run goes on."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from manholescan.batch import JOURNAL_NAME, expand_inputs, journal_rows, read_results, run_batch, timeout_text
from manholescan.errors import InputError

posix_only = pytest.mark.skipif(sys.platform == "win32", reason="FIFOs, signals and resource limits are POSIX")


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def _by_name(rows: list[dict[str, str]]) -> dict[str, dict[str, str]]:
    return {Path(r["file"]).name: r for r in rows}


@posix_only
def test_truncated_empty_and_hanging_files_are_one_error_row_each(small, tmp_path):
    hang = _fifo(tmp_path / "hangs.ply")  # opened for reading, it waits for a writer that never comes
    order = [small["sunk"], small["truncated"], hang, small["empty"], small["road"]]
    summary = run_batch(order, tmp_path / "out", workers=2, timeout_s=2, progress=False)
    rows = read_results(summary.results_csv)
    assert [r["file"] for r in rows] == [str(p) for p in order]
    named = _by_name(rows)
    assert named["hangs.ply"]["error"] == timeout_text(2) == "timeout after 2 s"
    assert named["hangs.ply"]["seconds"] == "2.000" and named["hangs.ply"]["status"] == ""
    assert named["truncated.ply"]["error"].startswith("InputError: ")
    assert "empty file" in named["empty.ply"]["error"]
    assert named["sunk.ply"]["status"] == "abnormal" and named["road.ply"]["status"] == "normal"
    assert (summary.total, summary.done, summary.errors) == (5, 2, 3)
    assert len(journal_rows(tmp_path / "out" / JOURNAL_NAME)) == 5


@posix_only
def test_a_hanging_scan_times_out_with_one_worker_and_the_next_scan_runs(small, tmp_path):
    hang = _fifo(tmp_path / "stuck.ply")
    summary = run_batch([hang, small["road"]], tmp_path / "out", workers=1, timeout_s=1.5, progress=False)
    rows = summary.rows
    assert rows[0]["error"] == "timeout after 1.5 s" and rows[1]["status"] == "normal"


def _writer_end(fifo: Path, limit_s: float = 30.0) -> int:
    """Open a FIFO for writing once a reader has it open (so the reader is known to be blocked on it)."""
    deadline = time.monotonic() + limit_s
    while True:
        try:
            return os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        except OSError as exc:
            if exc.errno != errno.ENXIO or time.monotonic() > deadline:
                raise
            time.sleep(0.02)


def _reader_pid(fifo: Path, limit_s: float = 10.0) -> int:
    """The other process that has ``fifo`` open (Linux /proc; it may take a moment to appear there)."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        for pid in (p for p in os.listdir("/proc") if p.isdigit() and int(p) != os.getpid()):
            try:
                if any(os.readlink(f"/proc/{pid}/fd/{fd}") == str(fifo) for fd in os.listdir(f"/proc/{pid}/fd")):
                    return int(pid)
            except OSError:
                continue
        time.sleep(0.02)
    raise AssertionError(f"no process reads {fifo}")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds the worker through /proc")
def test_a_worker_killed_by_the_os_is_an_error_row_and_the_other_scans_are_kept(small, tmp_path):
    killed = _fifo(tmp_path / "killed.ply")
    others = [small["road"], small["box"], small["sunk"], small["empty"]]
    result: dict[str, object] = {}

    def run() -> None:
        result["summary"] = run_batch([killed, *others], tmp_path / "out", workers=2, progress=False)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    end = _writer_end(killed)  # a worker is now blocked reading the FIFO
    try:
        os.kill(_reader_pid(killed), signal.SIGKILL)  # as the kernel's OOM killer would
    finally:
        os.close(end)
    thread.join(120)
    assert not thread.is_alive()
    rows = result["summary"].rows
    assert [r["file"] for r in rows] == [str(p) for p in (killed, *others)]
    assert rows[0]["error"] == "WorkerDied: the worker process was killed by SIGKILL (out of memory?)"
    assert [r["status"] for r in rows[1:4]] == ["normal", "abnormal", "abnormal"]  # none lost with the worker
    assert "empty file" in rows[4]["error"]


def _worker_size_mb() -> int:
    """The address space of a worker before its first scan (set up as a worker with a memory limit is)."""
    code = ("from manholescan.batch.tasks import init_worker, warm_up, prime;"
            "from manholescan.batch.runners import address_space_mb;"
            "init_worker(); warm_up(); prime(); print(address_space_mb())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(out.stdout.strip())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="measures the worker through /proc")
def test_max_memory_turns_a_scan_too_big_for_it_into_an_error_row(small, tmp_path):
    import numpy as np

    from manholescan.io.ply import write_ply

    big = write_ply(tmp_path / "big.ply", np.random.default_rng(0).normal(size=(4_000_000, 3)))  # 96 MB of float64
    limit = _worker_size_mb() + 150  # the big scan needs ~200 MB more, the small one far less
    summary = run_batch([big, small["road"]], tmp_path / "out", workers=1, max_memory_mb=limit, timeout_s=60,
                        progress=False)
    rows = _by_name(summary.rows)
    assert "MemoryError" in rows["big.ply"]["error"]
    assert rows["road.ply"]["status"] == "normal" and rows["road.ply"]["error"] == ""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="measures the worker through /proc")
def test_a_memory_limit_too_small_for_a_worker_is_an_input_error(small, tmp_path):
    with pytest.raises(InputError, match="--max-memory-mb 100 is too small: a worker takes"):
        run_batch([small["road"]], tmp_path / "out", workers=1, max_memory_mb=100, progress=False)


def test_a_fifo_named_on_the_command_line_is_an_input(tmp_path):
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    fifo = _fifo(tmp_path / "pipe.ply")
    assert expand_inputs([str(fifo)]) == [fifo]
