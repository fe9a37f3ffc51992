"""``manholescan batch`` on the command line: manifests, exit codes, bad options as one line."""

from __future__ import annotations

from pathlib import Path

import pytest

from manholescan.batch import expand_inputs, is_manifest_csv, read_results
from manholescan.cli import main
from manholescan.errors import InputError


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def test_a_csv_manifest_names_scans_by_its_file_column_relative_to_itself(small, tmp_path):
    manifest = _write(tmp_path / "lists" / "survey.csv",
                      f"route,file,note\nA,{small['road']},absolute\nB,../gone.ply,missing\nC,,blank\n"
                      f"D,{small['box']},\n")
    assert is_manifest_csv(manifest)
    found = expand_inputs([str(manifest)])
    assert found == [small["road"], tmp_path / "lists" / ".." / "gone.ply", small["box"]]


def test_a_csv_cloud_is_not_taken_for_a_manifest(tmp_path):
    cloud = _write(tmp_path / "cloud.csv", "x,y,z\n0,0,1\n1,0,1\n")
    assert not is_manifest_csv(cloud) and expand_inputs([str(cloud)]) == [cloud]


def test_a_simulated_data_sets_truth_csv_is_a_manifest(tmp_path):
    from manholescan.simulate import simulate_dataset

    truth = Path(simulate_dataset(tmp_path / "set", 2, 5)) / "truth.csv"
    assert [p.name for p in expand_inputs([str(truth)])] == ["scene_0000.ply", "scene_0001.ply"]


def test_a_manifest_with_no_scans_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="manifest names no scans"):
        expand_inputs([str(_write(tmp_path / "none.csv", "file,note\n,empty\n"))])


def test_exit_code_is_0_when_every_scan_was_inspected_and_2_when_one_failed(small, tmp_path, capsys):
    assert main(["batch", str(small["road"]), "--out", str(tmp_path / "ok"), "--no-progress"]) == 0
    assert main(["batch", str(small["road"]), str(small["empty"]), "--out", str(tmp_path / "bad"), "--no-progress"]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("1 scan(s): 1 inspected (0 abnormal, 1 normal), 0 error(s) in ")
    assert out[1].startswith("2 scan(s): 1 inspected (0 abnormal, 1 normal), 1 error(s) in ")
    assert len(read_results(tmp_path / "bad" / "results.csv")) == 2


@pytest.mark.parametrize("option, message", [
    (["--timeout", "0"], "argument --timeout: must be a number of seconds > 0, got 0"),
    (["--timeout", "-3"], "argument --timeout: must be a number of seconds > 0, got -3"),
    (["--timeout", "soon"], "argument --timeout: expected a number of seconds, got 'soon'"),
    (["--max-memory-mb", "0"], "argument --max-memory-mb: must be > 0, got 0"),
    (["--workers", "-1"], "workers must be a whole number >= 0, got -1"),
])
def test_bad_options_are_one_line_and_exit_2(small, tmp_path, capsys, option, message):
    with pytest.raises(SystemExit) as info:
        code = main(["batch", str(small["road"]), "--out", str(tmp_path / "out"), "--no-progress", *option])
        raise SystemExit(code)
    err = capsys.readouterr().err
    assert info.value.code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err and not (tmp_path / "out" / "results.csv").exists()
