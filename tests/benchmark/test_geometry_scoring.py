"""The benchmark's cover scoring: centre, diameter and side errors against the truth, and heights against their uncertainty."""

import json

import pytest

from manholescan.benchmark import circle_errors, geometry_markdown

TRUTH = ("scene,file,anomaly_type,partial,cover_cx_m,cover_cy_m,cover_cz_m,radius_m\n"
         "a,a.ply,manhole_cover,False,0.0,0.0,1.0,0.300000\n"
         "b,b.ply,manhole_cover,False,0.0,0.0,1.0,0.300000\n"
         "c,c.ply,manhole_cover,True,0.0,0.0,1.0,0.300000\n"
         "d,d.ply,other,False,nan,nan,nan,nan\n")


def _write_results(folder, objects):
    """One JSON report per scene, holding one manhole_cover object each, and the results.csv naming them."""
    rows = ["file,report"]
    for name, obj in objects.items():
        (folder / f"{name}.json").write_text(json.dumps({"objects": [{"type": "manhole_cover", **obj}]}))
        rows.append(f"/data/{name}.ply,{name}.json")
    (folder / "results.csv").write_text("\n".join(rows) + "\n")


def test_circle_errors_and_the_covers_outside_a_target(tmp_path):
    (tmp_path / "truth.csv").write_text(TRUTH)
    rows = ["file,report"]
    found = {"a": ([0.003, 0.004, 1.0], 0.3027), "b": ([0.0, 0.02, 1.0], 0.2946), "c": ([0.0, 0.0, 1.0], 0.2),
             "d": ([0.0, 0.0, 1.0], 0.3)}
    for name, (centre, radius) in found.items():
        report = {"objects": [{"type": "manhole_cover" if name != "d" else "other", "shape": "circle",
                               "centre_m": centre, "radius_m": radius}]}
        (tmp_path / f"{name}.json").write_text(json.dumps(report))
        rows.append(f"/data/{name}.ply,{name}.json")
    (tmp_path / "results.csv").write_text("\n".join(rows) + "\n")
    errors = circle_errors(tmp_path / "results.csv", tmp_path / "truth.csv")
    assert set(errors) == {"a.ply", "b.ply"}  # c is partly out of view, d is not a cover
    assert abs(errors["a.ply"][0] - 5.0) < 1e-9 and abs(errors["a.ply"][1] - 0.9) < 1e-9
    assert abs(errors["b.ply"][0] - 20.0) < 1e-9 and abs(errors["b.ply"][1] + 1.8) < 1e-9
    lines = geometry_markdown(errors)
    assert "50% within 10 mm" in lines[2] and "50% within 1 %" in lines[3]
    assert lines[-1] == "Outside a target (centre error, signed diameter or side error): b (circle, 20.0 mm, -1.80 %)."


def test_square_errors_score_the_side_of_squares_fully_in_view(tmp_path):
    from manholescan.benchmark import square_errors

    (tmp_path / "truth.csv").write_text(
        "scene,file,anomaly_type,partial,cover_cx_m,cover_cy_m,cover_cz_m,radius_m,side_m\n"
        "s,s.ply,square_cover,False,0.0,0.0,1.0,0.300000,0.600000\n"
        "t,t.ply,square_cover,True,0.0,0.0,1.0,0.300000,0.600000\n"
        "u,u.ply,square_cover,False,0.0,0.0,1.0,0.300000,0.600000\n"
        "a,a.ply,manhole_cover,False,0.0,0.0,1.0,0.300000,nan\n")
    objects = {"s": {"shape": "square", "side_m": 0.618, "centre_m": [0.0, 0.003, 1.004]},
               "t": {"shape": "square", "side_m": 0.6, "centre_m": [0.0, 0.0, 1.0]},
               "u": {"shape": "circle", "radius_m": 0.3, "side_m": None, "centre_m": [0.0, 0.0, 1.0]},
               "a": {"shape": "circle", "radius_m": 0.3, "side_m": None, "centre_m": [0.0, 0.0, 1.0]}}
    _write_results(tmp_path, objects)
    squares = square_errors(tmp_path / "results.csv", tmp_path / "truth.csv")
    assert set(squares) == {"s.ply"}  # t is partly out of view, u was found as a circle, a is circular
    assert abs(squares["s.ply"][0] - 5.0) < 1e-9 and abs(squares["s.ply"][1] - 3.0) < 1e-9
    lines = geometry_markdown(circle_errors(tmp_path / "results.csv", tmp_path / "truth.csv"), squares=squares)
    assert lines[4].startswith("| square: centre error (mm, 3-D) | 1 | 5.0 |")
    assert lines[5].startswith("| square: side error (%) | 1 | 3.00 |") and lines[5].endswith("| 0% within 1 % |")
    assert lines[-1].endswith(": s (square, 5.0 mm, +3.00 %).")


def test_heights_against_the_reference_in_view():
    from manholescan.benchmark import seen_reference_markdown
    from manholescan.evaluate import evaluate

    truth = [{"file": f"{n}.ply", "anomaly_type": "manhole_cover", "true_height_cm": h}
             for n, h in (("a", "2.0"), ("b", "1.0"), ("c", "4.0"))]
    results = [{"file": f"/data/{n}.ply", "status": "normal", "anomaly_type": "manhole_cover", "height_cm": h}
               for n, h in (("a", "2.02"), ("b", "0.9"), ("c", "4.0"))]
    seen = {"a.ply": (1.0, 2.0), "b.ply": (0.2, 0.92), "c.ply": (0.02, float("nan"))}
    lines = seen_reference_markdown(evaluate(truth, results), seen)
    assert "2 have under half of that ring" in lines[0]
    assert lines[4] == "| the truth's ring (the score above) | 3 | 1.0 % | 10.0 % | 67% |"
    assert lines[5] == "| its part in view | 2 | 1.6 % | 2.2 % | 100% |"  # c's ring is under 3 % seen
    assert lines[-1].endswith(": b (20 % of the ring seen: 10.0 % / 2.2 %).")


def test_generalisation_geometry_by_resolution_and_range(tmp_path, generalisation):
    """benchmarks/generalisation.py splits the circles by the scene's resolution and the lid's range."""
    from types import SimpleNamespace

    (tmp_path / "truth.csv").write_text(TRUTH.replace("b,b.ply,manhole_cover,False,0.0,0.0,1.0",
                                                      "b,b.ply,manhole_cover,False,0.0,0.0,1.5"))
    rows = ["file,report"]
    for name, centre, radius in (("a", [0.003, 0.004, 1.0], 0.3027), ("b", [0.0, 0.02, 1.5], 0.2946)):
        report = {"objects": [{"type": "manhole_cover", "shape": "circle", "centre_m": centre, "radius_m": radius}]}
        (tmp_path / f"{name}.json").write_text(json.dumps(report))
        rows.append(f"/data/{name}.ply,{name}.json")
    (tmp_path / "results.csv").write_text("\n".join(rows) + "\n")
    extras = {"a.ply": {"resolution": "640x480"}, "b.ply": {"resolution": "320x240"}}
    lines = generalisation.geometry_by_sensor(SimpleNamespace(results_csv=tmp_path / "results.csv"),
                                              tmp_path / "truth.csv", extras)
    table = [line for line in lines if line.startswith("| ") and "group" not in line]
    assert table == ["| 320x240 | 1 | 0% | 0% | 1.80 |", "| 640x480 | 1 | 100% | 100% | 0.90 |",
                     "| lid 1.3 m away or more | 1 | 0% | 0% | 1.80 |",
                     "| lid under 1.3 m away | 1 | 100% | 100% | 0.90 |"]


def test_uncertainty_coverage_splits_full_and_partial_covers(tmp_path):
    from manholescan.benchmark import uncertainty_markdown

    (tmp_path / "truth.csv").write_text("scene,file,anomaly_type,true_height_cm\n"
                                        "a,a.ply,manhole_cover,2.0\nb,b.ply,square_cover,4.0\n"
                                        "c,c.ply,manhole_cover,3.0\nd,d.ply,other,5.0\n")
    objects = {"a": {"height_cm": 2.05, "height_uncertainty_cm": 0.1, "partial": False},   # within
               "b": {"height_cm": 4.3, "height_uncertainty_cm": 0.1, "partial": False},    # 3 x off
               "c": {"height_cm": 3.15, "height_uncertainty_cm": 0.1, "partial": True},    # within twice
               "d": {"height_cm": 5.0, "height_uncertainty_cm": 0.1, "partial": False}}    # not a cover
    _write_results(tmp_path, objects)
    lines = uncertainty_markdown(tmp_path / "results.csv", tmp_path / "truth.csv")
    assert lines[2] == "| fully in view | 2 | 50% | 50% | 0.100 | 0.175 |"
    assert lines[3] == "| partly out of view | 1 | 0% | 100% | 0.100 | 0.150 |"
    (tmp_path / "a.json").write_text(json.dumps({"objects": [{"type": "manhole_cover", "height_cm": 2.0,
                                                               "height_uncertainty_cm": None}]}))
    for name in "bc":
        (tmp_path / f"{name}.json").write_text((tmp_path / "a.json").read_text())
    assert uncertainty_markdown(tmp_path / "results.csv", tmp_path / "truth.csv") == []  # the paper's reports


def test_generalisation_without_an_effect_renders_the_whole_set_again(tmp_path, generalisation):
    """--without re-renders every scene with the effect off and prints its figures beside the set as it is."""
    lines = generalisation.without(["radial"], 3, 7, tmp_path)
    table = "\n".join(lines)
    assert "| metric | as set | no radial |" in table
    assert "Cover geometry, no radial:" in table
    truth = (tmp_path / "without_radial" / "scenes" / "truth.csv").read_text().splitlines()
    assert len(truth) == 1 + 3 and truth[1:] == (tmp_path / "scenes" / "truth.csv").read_text().splitlines()[1:]
    with pytest.raises(SystemExit, match="unknown effect"):
        generalisation.without(["blur"], 3, 7, tmp_path)
