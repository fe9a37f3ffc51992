"""Batch inspection: input expansion, results.csv, per-scan reports, bad files, worker processes."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from manholescan import Config
from manholescan.batch import (
    JOURNAL_NAME,
    RESULT_COLUMNS,
    BatchInterrupted,
    BatchSummary,
    Progress,
    add_arguments,
    expand_inputs,
    is_list_file,
    journal_rows,
    read_results,
    run_batch,
    unique_stems,
)
from manholescan.errors import InputError

@pytest.fixture(scope="module")
def data(small) -> dict[str, Path]:
    """Three small simulated frames (sunk cover, road, box), a truncated binary PLY and an empty PLY."""
    return small


def touch(path: Path, text: str = "x") -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def order(data) -> list[Path]:
    return [data["sunk"], data["truncated"], data["road"], data["empty"], data["box"]]


@pytest.fixture(scope="module")
def serial(order, tmp_path_factory) -> tuple[BatchSummary, Path]:
    out = tmp_path_factory.mktemp("batch_out1")
    return run_batch(order, out, Config(), workers=1, progress=False), out


@pytest.fixture(scope="module")
def parallel(order, tmp_path_factory) -> tuple[BatchSummary, Path]:
    out = tmp_path_factory.mktemp("batch_out2")
    return run_batch(order, out, Config(), workers=2, progress=False), out


# ----------------------------------------------------------------------------- expansion (no inspection)


@pytest.fixture
def tree(tmp_path) -> Path:
    root = tmp_path / "data"
    touch(root / "b.ply")
    touch(root / "a.ply")
    touch(root / "sub" / "c.las")
    touch(root / "sub" / "deep" / "d.pcd")
    touch(root / "f_depth.png")
    touch(root / "f_intrinsics.json", "{}")
    touch(root / "photo.png")
    touch(root / "truth.csv", "scene,file,anomaly_type\n0,a.ply,none\n")
    touch(root / "cloud.xyz", "x y z\n0 0 1\n1 0 1\n")
    touch(root / "notes.txt", "nothing to see\nhere\n")
    touch(root / "readme.md")
    touch(root / ".hidden.ply")
    touch(root / ".git" / "e.ply")
    return root


def names(paths: list[Path], root: Path) -> list[str]:
    return [p.relative_to(root).as_posix() for p in paths]


def test_a_folder_expands_recursively_to_supported_scans_sorted(tree):
    found = expand_inputs([str(tree)])
    assert names(found, tree) == ["a.ply", "b.ply", "cloud.xyz", "f_depth.png", "sub/c.las", "sub/deep/d.pcd"]
    assert expand_inputs([str(tree)]) == found  # deterministic


def test_a_glob_pattern_with_and_without_double_star(tree):
    assert names(expand_inputs([str(tree / "*.ply")]), tree) == ["a.ply", "b.ply"]
    assert names(expand_inputs([str(tree / "**" / "*.p*")]), tree) == [
        "a.ply", "b.ply", "f_depth.png", "sub/deep/d.pcd"]


def test_inputs_keep_their_order_and_duplicates_are_dropped(tree):
    found = expand_inputs([str(tree / "sub" / "c.las"), str(tree / "*.ply"), str(tree / "a.ply"), str(tree)])
    assert names(found, tree) == ["sub/c.las", "a.ply", "b.ply", "cloud.xyz", "f_depth.png", "sub/deep/d.pcd"]


def test_a_list_file_resolves_relative_entries_and_skips_comments(tree, tmp_path):
    lists = tmp_path / "lists"
    absolute = tree / "b.ply"
    lst = touch(lists / "scans.lst", f"# my scans\n\n../data/sub/c.las\n  {absolute}  \n../data/*.ply\n"
                                     "../data/missing.ply\n")
    found = expand_inputs([str(lst)])
    assert [p.name for p in found] == ["c.las", "b.ply", "a.ply", "missing.ply"]
    assert found[0].resolve() == (tree / "sub" / "c.las").resolve()
    txt = touch(lists / "scans.txt", "# listed\n../data/a.ply\n")
    assert is_list_file(txt) and [p.name for p in expand_inputs([str(txt)])] == ["a.ply"]


def test_an_xyz_txt_cloud_is_not_taken_for_a_list_file(tmp_path):
    plain = touch(tmp_path / "cloud.txt", "# x y z\n0.1 0.2 1.0\n0.2 0.2 1.0\n")
    header = touch(tmp_path / "header.txt", "x,y,z\n0.1,0.2,1.0\n")
    assert not is_list_file(plain) and not is_list_file(header)
    assert expand_inputs([str(plain), str(header)]) == [plain, header]


@pytest.mark.parametrize("make", [
    lambda root: str(root / "nothing_here.ply"),
    lambda root: str(root / "*.las"),
    lambda root: str(touch(root / "only_photos" / "a.png").parent),
    lambda root: str(touch(root / "empty.lst", "# nothing\n")),
])
def test_an_input_that_matches_nothing_is_an_input_error_naming_it(tmp_path, make):
    bad = make(tmp_path)
    with pytest.raises(InputError) as info:
        expand_inputs([bad])
    assert bad in str(info.value)


def test_shared_stems_get_a_short_hash(tmp_path):
    paths = [tmp_path / "a" / "scan.ply", tmp_path / "b" / "scan.ply", tmp_path / "other.ply", tmp_path / "b" / "Scan.las"]
    stems = unique_stems(paths)
    assert stems[2] == "other"
    assert len(set(stems)) == 4 and all(s.lower().startswith("scan-") and len(s) == 13 for s in (stems[0], stems[1], stems[3]))
    assert unique_stems(paths) == stems


# ----------------------------------------------------------------------------- running a batch


def test_results_csv_has_a_row_per_file_in_input_order(serial, order):
    summary, out = serial
    assert summary.results_csv == out / "results.csv"
    with open(out / "results.csv", newline="", encoding="utf-8") as fh:
        header = next(csv.reader(fh))
    assert tuple(header) == RESULT_COLUMNS
    rows = read_results(out / "results.csv")
    assert [r["file"] for r in rows] == [str(p) for p in order]
    assert rows == summary.rows
    assert sorted(r["file"] for r in journal_rows(out / JOURNAL_NAME)) == sorted(str(p) for p in order)


def test_decisions_and_times_are_filled_for_good_scans(serial):
    rows = {Path(r["file"]).stem: r for r in serial[0].rows}
    assert (rows["sunk"]["status"], rows["sunk"]["anomaly_type"]) == ("abnormal", "manhole_cover")
    assert abs(float(rows["sunk"]["height_cm"])) > 3.0
    assert (rows["road"]["status"], rows["road"]["anomaly_type"]) == ("normal", "none")
    assert rows["box"]["status"] == "abnormal" and rows["box"]["anomaly_type"] != "manhole_cover"
    for name in ("sunk", "road", "box"):
        assert rows[name]["error"] == "" and rows[name]["method"] == Config().method and float(rows[name]["seconds"]) > 0


def test_corrupt_files_are_error_rows_and_the_run_goes_on(serial):
    summary, out = serial
    rows = {Path(r["file"]).stem: r for r in summary.rows}
    for name in ("truncated", "empty"):
        row = rows[name]
        assert row["error"].startswith("InputError: ") and name in row["error"]
        assert row["status"] == row["anomaly_type"] == row["height_cm"] == row["report"] == ""
        assert not (out / "reports" / f"{name}.json").exists()
    assert "empty file" in rows["empty"]["error"]
    assert (summary.total, summary.done, summary.errors, summary.abnormal) == (5, 3, 2, 2)
    line = summary.summary_line()
    assert "5 scan(s)" in line and "2 error(s)" in line and "results.csv" in line


def test_a_json_report_per_scan_exists_and_parses(serial):
    summary, out = serial
    for row in summary.rows:
        if row["error"]:
            continue
        report = json.loads((out / row["report"]).read_text(encoding="utf-8"))
        assert report["file"] == row["file"] and report["status"] == row["status"]
        assert f"{report['height_cm']:.4f}" == row["height_cm"]
    assert sorted(p.name for p in (out / "reports").iterdir()) == ["box.json", "road.json", "sunk.json"]


def test_two_workers_give_the_same_rows_as_one(serial, parallel):
    def strip(rows):
        return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]

    assert strip(read_results(parallel[1] / "results.csv")) == strip(serial[0].rows)
    for name in ("sunk", "road", "box"):
        one = json.loads((serial[1] / "reports" / f"{name}.json").read_text())
        two = json.loads((parallel[1] / "reports" / f"{name}.json").read_text())
        one.pop("timings_ms"), two.pop("timings_ms")
        assert one == two


def test_progress_lines_go_to_stderr_when_it_is_not_a_terminal(data, tmp_path, capsys):
    summary = run_batch([data["empty"]], tmp_path / "out", workers=1, progress=True)
    err = capsys.readouterr().err
    assert "1/1 (100%)" in err and "1 error(s)" in err
    assert summary.errors == 1 and read_results(summary.results_csv)[0]["error"].startswith("InputError")


def test_a_terminal_gets_a_tqdm_bar_with_rate_and_eta():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    stream = Terminal()
    bar = Progress(2, True, stream)
    bar.update({"status": "abnormal", "error": ""})
    bar.update({"status": "", "error": "InputError: x"})
    bar.close()
    text = stream.getvalue()
    assert "2/2" in text and "scan/s" in text and "errors=1" in text and "abnormal=1" in text
    quiet = Terminal()
    Progress(1, False, quiet).update({"status": "normal", "error": ""})
    assert quiet.getvalue() == ""


def test_the_command_line_function_runs_a_batch(data, tmp_path, capsys):
    import argparse

    args = add_arguments(argparse.ArgumentParser()).parse_args(
        [str(data["empty"]), "--out", str(tmp_path / "cli"), "--no-progress"])
    assert args.func(args) == 2
    assert "1 error(s)" in capsys.readouterr().out
    assert len(read_results(tmp_path / "cli" / "results.csv")) == 1


def test_no_scans_or_bad_workers_are_input_errors(data, tmp_path):
    with pytest.raises(InputError):
        run_batch([], tmp_path / "out")
    with pytest.raises(InputError):
        run_batch([data["empty"]], tmp_path / "out", workers=-1)
    with pytest.raises(InputError):
        read_results(tmp_path / "absent.csv")


def test_an_interrupted_run_keeps_the_finished_rows_in_the_journal(data, tmp_path, monkeypatch):
    import manholescan.batch.runners as runners

    real = runners.run_scan

    def stop_at_second(task):
        if task.index == 2:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(runners, "run_scan", stop_at_second)
    out = tmp_path / "out"
    with pytest.raises(BatchInterrupted) as info:
        run_batch([data["empty"], data["truncated"]], out, progress=False)
    assert (info.value.finished, info.value.total) == (1, 2)
    assert str(info.value) == "interrupted: 1 of 2 done, rerun with --resume"
    rows = journal_rows(out / JOURNAL_NAME)
    assert [r["file"] for r in rows] == [str(data["empty"])] and rows[0]["error"].startswith("InputError")
    assert not (out / "results.csv").exists()
