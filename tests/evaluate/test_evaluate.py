"""Evaluation of a batch run against truth: metrics checked by hand, report files, odd inputs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from PIL import Image

from manholescan.errors import InputError
from manholescan.evaluate import (FILES, compare_markdown, evaluate, format_summary, load_csv, table1_rows,
                                  write_report)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TRUTH_HEADER = "scene,file,anomaly_type,true_height_cm,abnormal,cover_cx_m,cover_cy_m,cover_cz_m,radius_m,tilt_deg,partial,kind"
RESULTS_HEADER = "file,status,anomaly_type,height_cm,error,method,seconds,report"

# scene: (type, true height, abnormal as written)     result: (status, type, height, error, seconds)
TRUTH = [
    ("a", "manhole_cover", 4.0, "True"),    # right type, right status; |e| 0.2, 5 %
    ("b", "manhole_cover", 2.0, "False"),   # reported none (paper convention ok, strict wrong); 0.1, 5 %
    ("c", "manhole_cover", 6.0, "1"),       # reported other: type wrong; 0.6, 10 %
    ("d", "square_cover", 3.5, "true"),     # recognised as manhole cover; 0.5, 14.2857 %
    ("e", "other", 5.0, "True"),            # 5.0 belongs to the 3-5 cm band
    ("f", "none", 0.0, "False"),            # road, right
    ("g", "none", 0.0, "0"),                # error row
    ("h", "manhole_cover", 0.5, "False"),   # missing result
    ("i", "square_cover", 2.5, "False"),    # reported other + abnormal: both wrong; 0.8, 32 %
    ("j", "manhole_cover", 0.8, "false"),   # reported none; 0.2 cm, no relative error (< 1 cm)
]
RESULTS = [
    ("/run/a.ply", "abnormal", "manhole_cover", "4.2", "", "1"),
    ("b.ply", "normal", "none", "1.9", "", "2"),
    ("C:\\scans\\c.ply", "abnormal", "other", "6.6", "", "3"),
    ("/run/d.ply", "abnormal", "manhole_cover", "3.0", "", "4"),
    ("e.ply", "abnormal", "other", "5.1", "", "5"),
    ("f.ply", "normal", "none", "0.4", "", "6"),
    ("g.ply", "", "", "", "InputError: no road plane", "7"),
    ("i.ply", "abnormal", "other", "3.3", "", "8"),
    ("j.ply", "normal", "none", "1.0", "", "9"),
    ("zzz.ply", "normal", "none", "0.1", "", "100"),  # not in the truth: ignored
]


def _truth_rows():
    return [{"scene": f"M_{s}", "file": f"{s}.ply", "anomaly_type": t, "true_height_cm": f"{h:.6f}",
             "abnormal": ab, "cover_cx_m": "nan", "radius_m": "0.35", "partial": "False", "kind": "x"}
            for s, t, h, ab in TRUTH]


def _result_rows():
    return [{"file": f, "status": st, "anomaly_type": t, "height_cm": h, "error": err, "method": "paper",
             "seconds": sec, "report": ""} for f, st, t, h, err, sec in RESULTS]


@pytest.fixture(scope="module")
def ev():
    return evaluate(_truth_rows(), _result_rows())


def test_accuracy_overall_and_by_band(ev):
    o = ev.overall
    assert o.n == 10
    assert o.type_correct == 4 and o.type_accuracy == pytest.approx(0.4)  # a d e f
    assert o.type_correct_paper == 6  # + b j (normal, reported none)
    assert o.status_correct == 7 and o.status_accuracy == pytest.approx(0.7)  # all but g h i
    assert o.both_correct == 6
    under, mid, over, road = (ev.by_band[b] for b in ("under 3 cm", "3-5 cm", "over 5 cm", "road only"))
    assert (under.n, under.type_correct, under.type_correct_paper, under.status_correct) == (4, 0, 2, 2)  # b h i j
    assert (mid.n, mid.type_correct, mid.status_correct) == (3, 3, 3)  # a d e (5.0 is in 3-5 cm)
    assert (over.n, over.type_correct, over.status_correct) == (1, 0, 1)  # c
    assert (road.n, road.type_correct, road.status_correct, road.errors) == (2, 1, 1, 1)  # f g
    assert under.missing == 1
    assert ev.fig_groups["under 5 cm"].n == 6 and ev.fig_groups["under 5 cm"].type_correct_paper == 4
    assert ev.fig_groups["over 5 cm"].n == 1 and ev.fig_groups["over 5 cm"].type_accuracy_paper == 0.0


def test_square_covers_count_as_manhole_covers_and_on_their_own(ev):
    sq = ev.square_covers
    assert (sq.n, sq.type_correct, sq.status_correct) == (2, 1, 1)
    assert ev.by_type["square_cover"].n == 2 and ev.by_type["manhole_cover"].n == 5
    d = next(s for s in ev.scores if s.file == "d.ply")
    assert d.type_correct and d.is_cover and d.band == "3-5 cm"


def test_confusion_matrix(ev):
    c = ev.confusion
    assert c.rows == ("none", "manhole_cover", "square_cover", "other")
    assert c.columns == ("none", "manhole_cover", "other", "error", "missing")
    assert c.get("none", "none") == 1 and c.get("none", "error") == 1
    assert c.get("manhole_cover", "manhole_cover") == 1
    assert c.get("manhole_cover", "none") == 2  # b j
    assert c.get("manhole_cover", "other") == 1 and c.get("manhole_cover", "missing") == 1
    assert c.get("square_cover", "manhole_cover") == 1 and c.get("square_cover", "other") == 1
    assert c.get("other", "other") == 1
    assert sum(map(sum, c.counts)) == 10


def test_height_errors(ev):
    h = ev.height
    assert (h.covers, h.measured) == (7, 6)  # h is missing
    abs_errors = [0.2, 0.1, 0.6, 0.5, 0.8, 0.2]  # a b c d i j
    assert h.absolute_cm.mean == pytest.approx(sum(abs_errors) / 6)
    assert h.absolute_cm.median == pytest.approx((0.2 + 0.5) / 2)
    assert h.absolute_cm.max == pytest.approx(0.8)
    rel = [5.0, 5.0, 10.0, 0.5 / 3.5 * 100, 32.0]  # j (0.8 cm) has none
    assert h.relative_pct.n == 5
    assert h.relative_pct.mean == pytest.approx(sum(rel) / 5)
    assert h.relative_pct.median == pytest.approx(10.0)
    assert h.relative_pct.max == pytest.approx(32.0)
    assert h.within_budget == 2 and h.within_budget_fraction == pytest.approx(0.4)
    assert h.bias_cm == pytest.approx((0.2 - 0.1 + 0.6 - 0.5 + 0.8 + 0.2) / 6)
    u = ev.height_by_band["under 3 cm"]
    assert (u.covers, u.measured) == (4, 3)
    assert u.absolute_cm.mean == pytest.approx((0.1 + 0.8 + 0.2) / 3) and u.absolute_cm.median == pytest.approx(0.2)
    assert u.relative_pct.n == 2 and u.relative_pct.mean == pytest.approx((5 + 32) / 2)
    m = ev.height_by_band["3-5 cm"]  # e is not a cover
    assert (m.covers, m.measured) == (2, 2) and m.absolute_cm.max == pytest.approx(0.5)
    assert ev.height_by_band["over 5 cm"].relative_pct.mean == pytest.approx(10.0)


def test_other_objects_heights_only_where_reported_as_other(ev):
    # e: other 5.0 read as other 5.1 (2 %); c (a cover read as other) is not an other object
    assert ev.other_height_pct.n == 1 and ev.other_height_pct.median == pytest.approx(2.0)
    assert ev.other_within_budget == 1
    assert ev.to_dict()["other_height_error"]["within_budget"] == 1


def test_timing(ev):
    t = ev.timing  # 1..9 (the error row counts, the unknown file does not)
    assert t.n == 9 and t.mean == pytest.approx(5.0) and t.median == pytest.approx(5.0)
    assert t.p90 == pytest.approx(8.2) and t.total == pytest.approx(45.0)
    assert ev.methods == ("paper",) and ev.timing_by_method["paper"].n == 9


def test_missing_errors_and_unknown_files(ev):
    assert [s.file for s in ev.missing] == ["h.ply"]
    assert [(s.file, s.error) for s in ev.errors] == [("g.ply", "InputError: no road plane")]
    assert ev.unmatched_results == ("zzz.ply",)
    counts = ev.counts
    assert (counts["scenes"], counts["results_rows"], counts["matched"], counts["ok"]) == (10, 10, 9, 8)
    assert counts["unmatched_results"] == 1 and counts["covers"] == 7


def test_table1_layout(ev):
    rows = table1_rows(ev)
    assert [r["ID"] for r in rows] == ["M_a", "M_b", "M_c", "M_d", "M_h", "M_i", "M_j"]
    a, b, c = rows[:3]
    assert list(a)[:6] == ["ID", "Validation Value (cm)", "Calculated Value (cm)", "Relative Error (%)",
                           "Abnormality Status", "Abnormality Type"]
    assert (a["Validation Value (cm)"], a["Calculated Value (cm)"], a["Relative Error (%)"]) == ("4.0000", "4.2000", "5.000")
    assert (a["Abnormality Status"], a["Abnormality Type"]) == ("Yes", "Manhole Cover")
    assert (b["Abnormality Status"], b["Abnormality Type"]) == ("No", "None")
    assert c["Abnormality Type"] == "Others"
    h = rows[4]
    assert (h["Calculated Value (cm)"], h["Abnormality Status"], h["Abnormality Type"]) == ("—", "n/a", "Missing")
    assert rows[6]["Relative Error (%)"] == "—"  # 0.8 cm true height


def test_status_and_type_oddities():
    truth = [{"file": "x.ply", "anomaly_type": "manhole_cover", "true_height_cm": "4", "abnormal": ""},
             {"file": "y.ply", "anomaly_type": "none", "true_height_cm": "", "abnormal": "False"},
             {"file": "z.ply", "anomaly_type": "other", "true_height_cm": "6", "abnormal": "True"}]
    results = [{"file": "x.ply", "status": "ABNORMAL", "anomaly_type": "Square_Cover", "height_cm": "nan"},
               {"file": "y.ply", "status": "weird", "anomaly_type": "none", "height_cm": "0"},
               {"file": "z.ply", "status": "abnormal", "anomaly_type": "", "height_cm": "6"}]
    e = evaluate(truth, results)
    x, y, z = e.scores
    assert x.true_abnormal and x.type_correct and x.status_correct and x.height_cm is None  # abnormal from height
    assert e.height.measured == 0 and e.height.absolute_cm.mean is None
    assert y.outcome == "error" and "weird" in y.error
    assert z.outcome == "error" and z.error == "no anomaly type"
    assert "square_cover" in e.confusion.columns


def test_load_csv_and_evaluate_files(tmp_path):
    truth = tmp_path / "truth.csv"
    truth.write_text("\ufeff" + TRUTH_HEADER + "\n" + "\n".join(
        f"M_{s},{s}.ply,{t},{h:.6f},{ab},nan,nan,nan,0.35,0,False,k" for s, t, h, ab in TRUTH) + "\n", encoding="utf-8")
    results = tmp_path / "results.csv"
    results.write_text(RESULTS_HEADER + "\n" + "\n".join(
        f'"{f}",{st},{t},{h},{err},paper,{sec},' for f, st, t, h, err, sec in RESULTS) + "\n", encoding="utf-8")
    rows = load_csv(truth)
    assert rows[0]["scene"] == "M_a" and rows[0]["kind"] == "k"
    e = evaluate(rows, load_csv(results))
    assert e.overall.type_correct == 4 and e.overall.status_correct == 7
    with pytest.raises(InputError, match="cannot read"):
        load_csv(tmp_path / "nope.csv")


def test_bad_input_is_an_input_error():
    with pytest.raises(InputError, match="true_height_cm"):
        evaluate([{"file": "a.ply", "anomaly_type": "none"}], [])
    with pytest.raises(InputError, match="status"):
        evaluate(_truth_rows(), [{"file": "a.ply", "anomaly_type": "none", "height_cm": "1"}])
    with pytest.raises(InputError, match="twice"):
        evaluate(_truth_rows() + _truth_rows()[:1], [])


def test_depth_file_alias_and_duplicates():
    truth = [{"file": "s.ply", "depth_file": "s_depth.png", "anomaly_type": "none", "true_height_cm": "0",
              "abnormal": "False"}]
    png = {"file": "s_depth.png", "status": "abnormal", "anomaly_type": "other", "height_cm": "4"}
    ply = {"file": "/x/s.ply", "status": "normal", "anomaly_type": "none", "height_cm": "0.2"}
    e = evaluate(truth, [png, ply])  # the point cloud wins over its depth image
    assert e.overall.type_correct == 1 and e.duplicate_results == ("s_depth.png",)
    e = evaluate(truth, [png])
    assert e.overall.type_correct == 0 and e.scores[0].outcome == "ok"
    e = evaluate(truth, [ply, dict(ply)])
    assert e.duplicate_results == ("/x/s.ply",) and e.unmatched_results == ()
    del truth[0]["depth_file"]  # the simulator's naming: <stem>_depth.png
    e = evaluate(truth, [png, ply])
    assert e.overall.type_correct == 1 and e.duplicate_results == ("s_depth.png",) and e.unmatched_results == ()


def _check_png(path, min_w=500):
    assert path.read_bytes()[:8] == PNG_MAGIC
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.width >= min_w and im.height >= 200
        return im.size


def test_write_report_files(ev, tmp_path):
    paths = write_report(ev, tmp_path / "out", title="hand-made")
    assert set(paths) == set(FILES) and all(p.is_file() for p in paths.values())
    for key in ("fig10", "fig11", "fig9"):
        _check_png(paths[key])
    md = paths["markdown"].read_text(encoding="utf-8")
    assert md.startswith("# hand-made")
    for part in ("## Summary", "## By true height", "## Confusion matrix", "## Square covers", "## Timing",
                 "Table 1", "missing: M_h", "error: M_g", "zzz.ply", "83.2 %", "fig10_under_5cm.png"):
        assert part in md, part
    data = json.loads(paths["json"].read_text(encoding="utf-8"))
    assert data["overall"]["type_correct"] == 4 and data["counts"]["missing"] == 1
    assert data["height_error"]["absolute_cm"]["max"] == pytest.approx(0.8)
    assert data["confusion"]["counts"]["manhole_cover"]["none"] == 2
    assert len(data["scenes"]) == 10
    assert data["scenes"][7]["rel_error_pct"] is None  # null, not NaN
    csv_rows = load_csv(paths["table1"])
    assert len(csv_rows) == 7 and csv_rows[4]["Calculated Value (cm)"] == ""
    no_paper = write_report(ev, tmp_path / "np", paper_reference=False)
    assert "83.2" not in no_paper["markdown"].read_text(encoding="utf-8")


def test_empty_bands_and_empty_runs(tmp_path):
    truth = [{"file": "a.ply", "anomaly_type": "manhole_cover", "true_height_cm": "2", "abnormal": "False"},
             {"file": "b.ply", "anomaly_type": "none", "true_height_cm": "0", "abnormal": "False"}]
    e = evaluate(truth, [{"file": "a.ply", "status": "normal", "anomaly_type": "none", "height_cm": "2.1",
                          "seconds": ""}])
    assert e.by_band["over 5 cm"].n == 0 and e.by_band["over 5 cm"].type_accuracy is None
    assert e.height_by_band["over 5 cm"].absolute_cm.mean is None and e.timing.n == 0
    paths = write_report(e, tmp_path / "one")
    _check_png(paths["fig11"])
    _check_png(paths["fig9"])
    assert "—" in format_summary(e) or "no timings" in format_summary(e)
    nothing = evaluate(truth, [])  # no results at all
    assert nothing.overall.type_correct == 0 and len(nothing.missing) == 2
    write_report(nothing, tmp_path / "none")
    empty = evaluate([], [])
    assert empty.overall.n == 0 and empty.overall.type_accuracy is None
    paths = write_report(empty, tmp_path / "empty")
    _check_png(paths["fig10"])
    assert "No covers" in paths["markdown"].read_text(encoding="utf-8")


def test_many_covers_stay_readable(tmp_path):
    truth, results = [], []
    for i in range(200):
        h = 0.3 + 9.0 * i / 199
        truth.append({"scene": f"scene_{i:04d}", "file": f"scene_{i:04d}.ply", "anomaly_type": "manhole_cover",
                      "true_height_cm": str(h), "abnormal": str(h > 3)})
        results.append({"file": f"scene_{i:04d}.ply", "status": "abnormal" if h > 3 else "normal",
                        "anomaly_type": "manhole_cover" if i % 7 else "other",
                        "height_cm": str(h * (3.0 if i == 50 else 1.04)), "seconds": "0.5", "method": "ours"})
    e = evaluate(truth, results)
    paths = write_report(e, tmp_path)
    w10, _ = _check_png(paths["fig10"], min_w=1000)
    w11, _ = _check_png(paths["fig11"], min_w=1000)
    assert w10 <= 2700 and w11 <= 2700


def test_summary_and_compare(ev):
    text = format_summary(ev)
    assert "10 scenes" in text and "1 error," in text and "1 missing" in text and "40.0 %" in text
    other = evaluate(_truth_rows(), _result_rows()[:3])
    md = compare_markdown({"paper": ev, "ours": other})
    header = md.splitlines()[0]
    assert "paper" in header and "ours" in header and "Lin et al. 2024" in header
    assert "83.2 %" in md and "5.15" in md and "85 %" in md
    assert "Lin et al." not in compare_markdown({"paper": ev}, paper=False).splitlines()[0]


def test_import_does_not_load_matplotlib():
    code = "import sys, manholescan.evaluate; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
