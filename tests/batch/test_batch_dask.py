"""The same batch on a Dask cluster (distributed.LocalCluster): the same rows as the local run."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from manholescan.batch import run_batch  # noqa: E402
from manholescan.cli import main  # noqa: E402
from manholescan.errors import InputError  # noqa: E402


@pytest.fixture(scope="module")
def threads_cluster():
    """Two single-thread workers in this process: quick to start, the same task function."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        yield cluster


@pytest.fixture(scope="module")
def inputs(small) -> list[Path]:
    return [small["sunk"], small["truncated"], small["road"], small["empty"], small["box"]]


def test_a_dask_run_gives_the_rows_and_reports_of_a_local_run(inputs, threads_cluster, tmp_path, without_seconds):
    local = run_batch(inputs, tmp_path / "local", workers=2, progress=False)
    dask = run_batch(inputs, tmp_path / "dask", scheduler=threads_cluster.scheduler_address, progress=False)
    assert without_seconds(dask.rows) == without_seconds(local.rows)
    assert [r["file"] for r in dask.rows] == [str(p) for p in inputs]
    assert (dask.done, dask.errors, dask.abnormal) == (local.done, local.errors, local.abnormal) == (3, 2, 2)
    for row in local.rows:
        if row["report"]:
            one, two = (json.loads((tmp_path / d / row["report"]).read_text()) for d in ("local", "dask"))
            one.pop("timings_ms"), two.pop("timings_ms")
            assert one == two
    assert len(os.listdir(tmp_path / "dask" / "reports")) == 3  # written by the client


def test_resume_on_dask_skips_what_a_local_run_did(inputs, threads_cluster, tmp_path, without_seconds):
    out = tmp_path / "out"
    first = run_batch(inputs[:2], out, progress=False).rows
    again = run_batch(inputs, out, scheduler=threads_cluster.scheduler_address, resume=True, progress=False)
    assert again.earlier == 2 and again.rows[:2] == first  # untouched, seconds included
    assert [r["file"] for r in again.rows] == [str(p) for p in inputs]


@pytest.mark.skipif(sys.platform == "win32", reason="FIFOs are POSIX")
@pytest.mark.filterwarnings("ignore:Port .* is already in use")  # the scheduler's HTTP port, with the dashboard off
def test_a_hanging_scan_on_dask_times_out_and_its_worker_is_restarted(small, tmp_path):
    hang = tmp_path / "hangs.ply"
    os.mkfifo(hang)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        summary = run_batch([small["road"], hang, small["box"], small["sunk"]], tmp_path / "out",
                            scheduler=cluster.scheduler_address, timeout_s=3, progress=False)
        with distributed.Client(cluster) as client:
            client.wait_for_workers(2, timeout=60)  # the restarted worker is back
    rows = summary.rows
    assert rows[1]["error"] == "timeout after 3 s"
    assert [r["status"] for r in (rows[0], rows[2], rows[3])] == ["normal", "abnormal", "abnormal"]


def test_an_unreachable_scheduler_is_one_line_and_exit_2(small, tmp_path, monkeypatch, capsys):
    import manholescan.batch.runners as runners

    monkeypatch.setattr(runners, "CONNECT_TIMEOUT_S", 1.0)
    code = main(["batch", str(small["road"]), "--out", str(tmp_path / "out"), "--no-progress",
                 "--scheduler", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("manholescan: error: cannot reach the Dask scheduler at tcp://127.0.0.1:9: ")
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "out" / "results.csv").exists()


def test_a_malformed_scheduler_address_is_one_line_and_exit_2(small, tmp_path, capsys):
    code = main(["batch", str(small["road"]), "--out", str(tmp_path / "out"), "--no-progress", "--scheduler", "nowhere://x"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("manholescan: error: cannot reach the Dask scheduler at nowhere://x")


def test_without_distributed_scheduler_is_one_line_saying_what_to_install(small, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)
    code = main(["batch", str(small["road"]), "--out", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:8786"])
    assert code == 2
    assert capsys.readouterr().err == "manholescan: error: --scheduler needs the distributed library: install manholescan[dask]\n"


@pytest.mark.parametrize("options, message", [
    ({"workers": 2}, "--workers applies to local workers"),
    ({"max_memory_mb": 2000}, "--max-memory-mb applies to local workers"),
])
def test_local_only_options_with_a_scheduler_are_input_errors(small, tmp_path, options, message):
    with pytest.raises(InputError, match=message):
        run_batch([small["road"]], tmp_path / "out", scheduler="tcp://127.0.0.1:8786", progress=False, **options)
