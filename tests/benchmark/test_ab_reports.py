"""benchmarks/ab_reports.py: two batch runs compared report by report, timings and versions left out."""

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "ab_reports.py"


def _module():
    spec = importlib.util.spec_from_file_location("ab_reports_for_tests", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(folder, reports):
    (folder / "reports").mkdir(parents=True)
    for name, report in reports.items():
        (folder / "reports" / f"{name}.json").write_text(json.dumps(report))
    return folder


REPORT = {"file": "/a/x.ply", "status": "normal", "height_cm": 1.23456789012, "timings_ms": {"ransac": 2.0},
          "objects": [{"type": "manhole_cover", "diameter_m": 0.6}], "versions": {"numpy": "2"}}


def test_runs_that_differ_only_in_timings_and_paths_are_the_same(tmp_path, capsys):
    ab = _module()
    old = _run(tmp_path / "old", {"x": REPORT})
    new = _run(tmp_path / "new", {"x": {**REPORT, "file": "/b/x.ply", "timings_ms": {"ransac": 9.0},
                                        "height_cm": 1.23456789013, "versions": {"numpy": "3"}}})
    assert ab.main([str(old), str(new)]) == 0
    assert "1 reports, 0 differ" in capsys.readouterr().out


def test_a_changed_measurement_and_a_missing_report_are_listed(tmp_path, capsys):
    ab = _module()
    old = _run(tmp_path / "old", {"x": REPORT, "y": REPORT})
    new = _run(tmp_path / "new", {"x": {**REPORT, "objects": [{"type": "manhole_cover", "diameter_m": 0.61}]}})
    assert ab.main([str(old), str(new)]) == 1
    out = capsys.readouterr().out
    assert "x.json: objects[0].diameter_m" in out and "y.json: missing" in out and "2 reports, 2 differ" in out


def test_a_folder_without_reports_is_a_one_line_error(tmp_path, capsys):
    ab = _module()
    assert ab.main([str(tmp_path / "nothing"), str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no reports/ folder" in err[0]
