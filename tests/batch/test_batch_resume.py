"""Nothing lost, nothing done twice: SIGKILL half-way then --resume, Ctrl-C, settings, --retry-errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from manholescan import Config
from manholescan.batch import JOURNAL_NAME, journal_rows, read_results, run_batch
from manholescan.batch.journal import row_count
from manholescan.errors import InputError

N_SCANS = 24
POLL_S = 0.02


@pytest.fixture(scope="module")
def many(small, hard_links, tmp_path_factory) -> Path:
    """A list file naming N_SCANS distinct scans (hard links to the small scans, two bad files among them)."""
    root = tmp_path_factory.mktemp("many")
    sources = [small["sunk"], small["road"], small["box"], small["truncated"], small["road"], small["empty"]]
    paths = hard_links(sources, root / "scans", N_SCANS)
    listing = root / "scans.lst"
    listing.write_text("".join(f"{p}\n" for p in paths), encoding="utf-8")
    return listing


@pytest.fixture(scope="module")
def reference(many, tmp_path_factory) -> Path:
    """An uninterrupted run (in-process) over the same scans."""
    out = tmp_path_factory.mktemp("reference")
    run_batch([Path(line) for line in many.read_text().split()], out, progress=False)
    return out


def _batch_command(inputs: list[str], out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "manholescan", "batch", *inputs, "--out", str(out), "--no-progress", *extra]


def _start_and_wait(command: list[str], journal: Path, rows: int, limit_s: float = 60.0) -> subprocess.Popen:
    """Start a batch in its own process group and wait until its journal has ``rows`` rows."""
    # as a terminal's foreground job: Ctrl-C at its default even if this test runs where SIGINT is ignored
    # (a job started in the background by a non-interactive shell, as CI may be, inherits SIG_IGN)
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + limit_s
    while row_count(journal) < rows:
        if process.poll() is not None:
            pytest.fail(f"the batch ended before {rows} rows: {process.communicate()}")
        if time.monotonic() > deadline:
            os.killpg(process.pid, signal.SIGKILL)
            pytest.fail("the batch did not write rows in time")
        time.sleep(POLL_S)
    return process


def _group_gone(pgid: int, limit_s: float = 10.0) -> bool:
    """True once no process of the group is left (the workers died with the client)."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX process groups and signals")
def test_sigkill_half_way_then_resume_equals_an_uninterrupted_run(many, reference, tmp_path, without_seconds):
    out = tmp_path / "out"
    journal = out / JOURNAL_NAME
    process = _start_and_wait(_batch_command([str(many)], out, "--workers", "2"), journal, rows=4)
    os.killpg(process.pid, signal.SIGKILL)  # the client and its workers, at once
    process.wait()
    assert _group_gone(process.pid)
    kept = journal_rows(journal)
    assert 4 <= len(kept) < N_SCANS, "the run was not killed half-way"
    assert not (out / "results.csv").exists()
    assert len({r["file"] for r in kept}) == len(kept)

    resumed = subprocess.run(_batch_command([str(many)], out, "--workers", "2", "--resume"), capture_output=True,
                             text=True, timeout=120)
    assert resumed.returncode == 2, resumed.stderr  # two kinds of bad file among the scans
    assert f"{len(kept)} of them from an earlier run" in resumed.stdout
    final = read_results(out / "results.csv")
    expected = read_results(reference / "results.csv")
    assert without_seconds(final) == without_seconds(expected)
    assert [r["file"] for r in final] == many.read_text().split()  # none missing, none twice, input order
    assert len(journal_rows(journal)) == N_SCANS
    for row in kept:  # the rows finished before the kill were not redone
        assert next(r for r in final if r["file"] == row["file"])["seconds"] == row["seconds"]
    for row in final:
        if row["report"]:
            report = json.loads((out / row["report"]).read_text(encoding="utf-8"))
            assert report["file"] == row["file"]


@pytest.fixture
def unfinished(many, tmp_path) -> Path:
    """``many`` and then a FIFO nobody writes to: the batch cannot end before the test signals it."""
    fifo = tmp_path / "never.ply"
    os.mkfifo(fifo)
    listing = tmp_path / "unfinished.lst"
    listing.write_text(many.read_text(encoding="utf-8") + f"{fifo}\n", encoding="utf-8")
    return listing


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX process groups and signals")
def test_ctrl_c_stops_cleanly_with_one_line_and_exit_130(unfinished, tmp_path):
    out = tmp_path / "out"
    process = _start_and_wait(_batch_command([str(unfinished)], out, "--workers", "2"), out / JOURNAL_NAME, rows=2)
    os.killpg(process.pid, signal.SIGINT)  # what a terminal sends to the whole foreground group
    stdout, stderr = process.communicate(timeout=60)
    finished = len(journal_rows(out / JOURNAL_NAME))
    assert process.returncode == 130, stderr
    assert stderr.strip().splitlines()[-1] == (f"manholescan batch: interrupted: {finished} of {N_SCANS + 1} done, "
                                               "rerun with --resume")
    assert "Traceback" not in stderr and stdout == ""
    assert _group_gone(process.pid)
    assert 2 <= finished <= N_SCANS and not (out / "results.csv").exists()


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals and FIFOs")
def test_sigterm_is_taken_as_ctrl_c(unfinished, tmp_path):
    out = tmp_path / "out"
    process = _start_and_wait(_batch_command([str(unfinished)], out), out / JOURNAL_NAME, rows=1)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130 and "rerun with --resume" in stderr and "Traceback" not in stderr, stderr


def test_resume_skips_what_is_done_and_redoes_nothing(small, tmp_path):
    out = tmp_path / "out"
    first = run_batch([small["road"], small["empty"]], out, progress=False)
    before = read_results(first.results_csv)
    second = run_batch([small["road"], small["empty"], small["box"]], out, progress=False, resume=True)
    after = read_results(second.results_csv)
    assert after[:2] == before  # the same rows, seconds included: not redone
    assert [Path(r["file"]).name for r in after] == ["road.ply", "empty.ply", "box.ply"]
    assert (second.total, second.earlier, second.errors) == (3, 2, 1)


def test_retry_errors_redoes_only_the_error_rows(small, tmp_path):
    out = tmp_path / "out"
    missing = tmp_path / "later.ply"
    run_batch([small["road"], missing], out, progress=False)
    road_row, missing_row = read_results(out / "results.csv")
    assert "file not found" in missing_row["error"]
    missing.write_bytes(small["box"].read_bytes())  # the file has arrived
    again = run_batch([small["road"], missing], out, progress=False, resume=True)
    assert again.errors == 1  # --resume alone keeps the error row
    retried = run_batch([small["road"], missing], out, progress=False, retry_errors=True)
    rows = read_results(retried.results_csv)
    assert rows[0] == road_row and rows[1]["error"] == "" and rows[1]["status"] == "abnormal"
    assert retried.errors == 0 and len(journal_rows(out / JOURNAL_NAME)) == 2


def test_a_run_without_resume_starts_afresh_and_says_so(small, tmp_path, capsys):
    out = tmp_path / "out"
    run_batch([small["road"], small["empty"]], out, progress=False)
    summary = run_batch([small["empty"]], out, progress=False)
    assert "dropped the 2 row(s) of an earlier run" in capsys.readouterr().err
    assert [Path(r["file"]).name for r in summary.rows] == ["empty.ply"]
    assert len(journal_rows(out / JOURNAL_NAME)) == 1


def test_resume_refuses_a_journal_made_with_other_settings(small, tmp_path):
    out = tmp_path / "out"
    run_batch([small["empty"]], out, progress=False)
    with pytest.raises(InputError, match="other settings.*config"):
        run_batch([small["empty"]], out, Config(method="paper"), progress=False, resume=True)


def test_a_journal_that_is_not_sqlite_is_an_input_error(small, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / JOURNAL_NAME).write_bytes(b"not a database at all, " * 100)
    with pytest.raises(InputError, match="journal"):
        run_batch([small["empty"]], out, progress=False, resume=True)


def test_two_runs_cannot_write_to_one_folder(small, tmp_path):
    import fcntl

    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".batch.lock", "a+b") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(InputError, match="another batch run"):
            run_batch([small["empty"]], out, progress=False)
