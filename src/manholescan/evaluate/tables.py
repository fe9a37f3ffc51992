"""Text outputs of an evaluation: the paper's Table 1 layout, the markdown report, the terminal summary
and a side-by-side comparison of methods (with the paper's own numbers)."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from typing import Any

from .metrics import (ABNORMAL_HEIGHT_CM, BANDS, BUDGET_PCT, ERROR, FIG_GROUPS, MISSING, PAPER, ROAD_ONLY,
                      Accuracy, Evaluation, HeightError, SceneScore, Timing)

__all__ = ["TABLE1_COLUMNS", "compare_markdown", "format_summary", "markdown_report", "table1_csv", "table1_rows"]

#: The paper's Table 1 columns, then ours (what the truth says and whether the run got it right).
TABLE1_COLUMNS = ("ID", "Validation Value (cm)", "Calculated Value (cm)", "Relative Error (%)",
                  "Abnormality Status", "Abnormality Type",
                  "file", "true type", "true status", "band", "type correct", "status correct")
_TYPE_NAMES = {"manhole_cover": "Manhole Cover", "square_cover": "Manhole Cover (square)", "other": "Others",
               "none": "None", ERROR: "Error", MISSING: "Missing"}
_DASH = "—"


def _type_name(kind: str) -> str:
    return _TYPE_NAMES.get(kind, kind.replace("_", " ").title())


def _pct(x: float | None, digits: int = 1) -> str:
    return _DASH if x is None else f"{100.0 * x:.{digits}f} %"


def _num(x: float | None, digits: int = 2, unit: str = "") -> str:
    return _DASH if x is None else f"{x:.{digits}f}{unit}"


def _n(k: int, word: str) -> str:
    return f"{k} {word}{'' if k == 1 else 's'}"


def _frac(k: int, n: int) -> str:
    return f"{k}/{n}"


# --------------------------------------------------------------------------------------------------
# Table 1


def table1_rows(evaluation: Evaluation) -> list[dict[str, str]]:
    """One row per cover (truth manhole_cover or square_cover) in the layout of the paper's Table 1.

    Heights with 4 decimals (as the paper), relative error with 3 (``—`` below 1 cm true height or
    without a measured height); status Yes/No and type Manhole Cover / Others / None are the run's
    output (``n/a`` / Error / Missing for a failed or missing result).
    """
    rows = []
    for s in evaluation.covers:
        status = "n/a" if s.pred_abnormal is None else ("Yes" if s.pred_abnormal else "No")
        rows.append({
            "ID": s.id,
            "Validation Value (cm)": f"{s.true_height_cm:.4f}",
            "Calculated Value (cm)": _num(s.height_cm, 4),
            "Relative Error (%)": _num(s.rel_error_pct, 3),
            "Abnormality Status": status,
            "Abnormality Type": _type_name(_pred_kind(s)),
            "file": s.file,
            "true type": _type_name(s.truth_type),
            "true status": "Yes" if s.true_abnormal else "No",
            "band": s.band,
            "type correct": "yes" if s.type_correct_paper else "no",
            "status correct": "yes" if s.status_correct else "no",
        })
    return rows


def _pred_kind(s: SceneScore) -> str:
    return "manhole_cover" if s.pred_type == "square_cover" else s.pred_type


def table1_csv(evaluation: Evaluation) -> str:
    """:func:`table1_rows` as CSV text (``—`` written as empty)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=TABLE1_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in table1_rows(evaluation):
        writer.writerow({k: ("" if v == _DASH else v) for k, v in row.items()})
    return buf.getvalue()


# --------------------------------------------------------------------------------------------------
# markdown


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]], align: str = "") -> list[str]:
    align = align or "l" + "r" * (len(header) - 1)
    marks = {"l": "---", "r": "---:", "c": ":---:"}
    lines = ["| " + " | ".join(str(h) for h in header) + " |", "|" + "|".join(marks[a] for a in align) + "|"]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return lines


def _acc_cells(a: Accuracy) -> list[str]:
    return [str(a.n), _pct(a.type_accuracy), _pct(a.type_accuracy_paper), _pct(a.status_accuracy),
            _pct(a.both_accuracy)]


def _other_fraction(e: Evaluation) -> float | None:
    """Share of the other objects' heights within the budget (None without any)."""
    n = e.other_height_pct.n
    return e.other_within_budget / n if n else None


def _height_cells(h: HeightError) -> list[str]:
    return [_frac(h.measured, h.covers), _num(h.absolute_cm.mean), _num(h.absolute_cm.median), _num(h.absolute_cm.max),
            _num(h.relative_pct.mean, 1), _num(h.relative_pct.median, 1), _num(h.relative_pct.max, 1),
            _pct(h.within_budget_fraction, 0)]


def _capped(lines: list[str], what: str, limit: int = 25) -> list[str]:
    if len(lines) <= limit:
        return lines
    return lines[:limit] + [f"- ... and {len(lines) - limit} more {what} (all in evaluation.json)"]


def _timing_text(t: Timing) -> str:
    if not t.n:
        return "no timings"
    return f"mean {t.mean:.2f} s, median {t.median:.2f} s, p90 {t.p90:.2f} s per scan ({t.n} scans, {t.total:.0f} s in all)"


def markdown_report(evaluation: Evaluation, *, title: str = "", paper_reference: bool = True,
                    figures: Mapping[str, str] | None = None) -> str:
    """The markdown report (``evaluation.md``); ``figures`` maps a caption to a relative image path."""
    e = evaluation
    c = e.counts
    h = e.height
    out = [f"# {title or 'Evaluation'}", ""]
    out += [f"Method: **{e.method}**. {c['scenes']} scenes in the truth ({c['covers']} covers, "
            f"{c['square_covers']} of them square; {c.get('truth_other', 0)} other objects; "
            f"{c.get('truth_none', 0)} road only); {c['results_rows']} result rows, {c['matched']} matched, "
            f"{_n(c['errors'], 'error')}, {c['missing']} missing, {_n(c['unmatched_results'], 'unknown file')} ignored"
            + (f", {_n(c['duplicate_results'], 'duplicate')} ignored" if c["duplicate_results"] else "") + ".", ""]

    out += ["## Summary", ""]
    paper = paper_reference
    rows = [
        ["anomaly-type accuracy", _pct(e.overall.type_accuracy), f"{PAPER['accuracy'] * 100:.1f} % ¹" if paper else ""],
        ["abnormality-type accuracy (normal may be None)", _pct(e.overall.type_accuracy_paper), ""],
        ["abnormal-status accuracy (> 3 cm)", _pct(e.overall.status_accuracy), ""],
        ["fully right (type, normal may be None, and status)", _pct(e.overall.both_accuracy), ""],
        ["covers ≤ 5 cm, abnormality-type accuracy", _pct(e.fig_groups[FIG_GROUPS[0]].type_accuracy_paper),
         f"{PAPER['under_5cm_accuracy'] * 100:.0f} % ({PAPER['under_5cm_covers']} covers, Fig. 10)" if paper else ""],
        ["covers > 5 cm, abnormality-type accuracy", _pct(e.fig_groups[FIG_GROUPS[1]].type_accuracy_paper),
         f"breaks down ({PAPER['over_5cm_covers']} covers, Fig. 11)" if paper else ""],
        ["cover height error, mean / median / max (cm)",
         f"{_num(h.absolute_cm.mean)} / {_num(h.absolute_cm.median)} / {_num(h.absolute_cm.max)}", ""],
        ["cover height error, mean / median / max (%)",
         f"{_num(h.relative_pct.mean, 1)} / {_num(h.relative_pct.median, 1)} / {_num(h.relative_pct.max, 1)}",
         "{:.1f}-{:.1f} % (12 covers, Table 1)".format(*PAPER["relative_error_pct"]) if paper else ""],
        [f"cover heights within the {BUDGET_PCT:g} % budget", f"{_pct(h.within_budget_fraction, 0)} "
         f"({_frac(h.within_budget, h.relative_pct.n)})", "12/12" if paper else ""],
        ["mean height bias, measured − true (cm)", _num(h.bias_cm, 2), ""],
        ["other objects' height error, median / max (%) (reported as other, 1 cm and more)",
         f"{_num(e.other_height_pct.median, 1)} / {_num(e.other_height_pct.max, 1)}", ""],
        [f"other objects' heights within {BUDGET_PCT:g} %",
         f"{_pct(_other_fraction(e), 0)} ({_frac(e.other_within_budget, e.other_height_pct.n)})", ""],
        ["seconds per scan, mean / median / p90",
         f"{_num(e.timing.mean)} / {_num(e.timing.median)} / {_num(e.timing.p90)}",
         f"{PAPER['seconds_per_cloud']['DBSCAN+SF']:.2f} (mean, Table 2)" if paper else ""],
    ]
    header = ["metric", "this run"] + (["paper (Lin et al. 2024)"] if paper else [])
    out += _table(header, [r if paper else r[:2] for r in rows])
    if paper:
        out += ["", "¹ Table 2, DBSCAN+SF on 297 clouds; the paper does not define its \"accuracy\"."]
    out += [""]

    out += ["## By true height", "",
            f"Bands by the true height of the object (scenes with a cover or another object); scenes without one "
            f"form *{ROAD_ONLY}*. Abnormal means higher than {ABNORMAL_HEIGHT_CM:g} cm.", ""]
    band_rows = []
    for b in (*BANDS, ROAD_ONLY):
        hb = e.height_by_band.get(b, HeightError())
        band_rows.append([b, *_acc_cells(e.by_band[b]), *(_height_cells(hb) if b != ROAD_ONLY else [_DASH] * 8)])
    band_rows.append(["all", *_acc_cells(e.overall), *_height_cells(h)])
    out += _table(["group", "scenes", "type acc.", "type acc. (normal may be None)", "status acc.", "fully right",
                   "covers measured", "abs. err. mean (cm)", "median", "max", "rel. err. mean (%)", "median", "max",
                   f"≤ {BUDGET_PCT:g} %"], band_rows)
    out += ["", "By true type:", ""]
    out += _table(["true type", "scenes", "type acc.", "type acc. (normal may be None)", "status acc.", "fully right"],
                  [[_type_name(t), *_acc_cells(a)] for t, a in e.by_type.items()])
    out += [""]

    out += ["## Confusion matrix of types", "", "Rows: true type; columns: reported type.", ""]
    out += _table(["true \\ reported", *(_type_name(col) for col in e.confusion.columns), "total"],
                  [[_type_name(r), *counts, sum(counts)] for r, counts in zip(e.confusion.rows, e.confusion.counts)])
    out += [""]

    sq = e.square_covers
    out += ["## Square covers", ""]
    if sq.n:
        out += [f"{sq.n} square covers: recognised as a manhole cover {_frac(sq.type_correct, sq.n)} "
                f"({_pct(sq.type_accuracy)}), status right {_frac(sq.status_correct, sq.n)} ({_pct(sq.status_accuracy)})."
                " They count as manhole covers in every other table.", ""]
    else:
        out += ["No square covers in the truth.", ""]

    out += ["## Timing", "", _timing_text(e.timing) + "."]
    if len(e.timing_by_method) > 1:
        out += [""] + [f"- {m}: {_timing_text(t)}" for m, t in e.timing_by_method.items()]
    if paper:
        out += ["", "The paper (Table 2, 297 clouds, its own hardware): DBSCAN+SF 5.15 s, PointNet++ 3.91 s, "
                "PointNet 7.42 s per cloud."]
    out += [""]

    if figures:
        out += ["## Figures", ""]
        for caption, path in figures.items():
            out += [f"![{caption}]({path})", "", f"*{caption}*", ""]

    out += ["## Covers in the layout of the paper's Table 1", "",
            "Validation value = true height, calculated value = the run's height; status and type are the run's "
            "output. Relative error only from 1 cm true height. *ok* = type (a normal cover may be None) and status right.",
            ""]
    t1 = table1_rows(e)
    if t1:
        out += _table(["ID", "Validation Value (cm)", "Calculated Value (cm)", "Relative Error (%)",
                       "Abnormality Status", "Abnormality Type", "true status", "ok"],
                      [[r["ID"], r["Validation Value (cm)"], r["Calculated Value (cm)"], r["Relative Error (%)"],
                        r["Abnormality Status"], r["Abnormality Type"], r["true status"],
                        "yes" if r["type correct"] == "yes" and r["status correct"] == "yes" else "**no**"]
                       for r in t1], align="lrrrcccc")
    else:
        out += ["No covers in the truth."]
    out += [""]

    out += ["## Errors and missing results", ""]
    if not (e.errors or e.missing or e.unmatched_results or e.duplicate_results):
        out += ["None: every scene has a result."]
    for s in e.errors:
        out += [f"- error: {s.id} ({s.result_file or s.file}): {s.error}"]
    for s in e.missing:
        out += [f"- missing: {s.id} ({s.file}): no result row"]
    out += _capped([f"- ignored: {f}: not in the truth" for f in e.unmatched_results], "unknown files")
    out += _capped([f"- ignored: {f}: a second result for the same scene (e.g. its depth image)"
                    for f in e.duplicate_results], "duplicates")
    out += [""]
    return "\n".join(out)


# --------------------------------------------------------------------------------------------------
# terminal


def format_summary(evaluation: Evaluation) -> str:
    """A few lines for the terminal."""
    e = evaluation
    c = e.counts
    h = e.height
    lines = [f"evaluated {c['scenes']} scenes (method {e.method}): {c['ok']} results, {_n(c['errors'], 'error')}, "
             f"{c['missing']} missing" + (f", {_n(c['unmatched_results'], 'unknown result file')} ignored"
                                          if c["unmatched_results"] else ""),
             f"  type accuracy {_pct(e.overall.type_accuracy)} (normal may be None: {_pct(e.overall.type_accuracy_paper)}),"
             f" status accuracy {_pct(e.overall.status_accuracy)}"]
    parts = []
    for b in (*BANDS, ROAD_ONLY):
        a = e.by_band[b]
        parts.append(f"{b}: type {_pct(a.type_accuracy, 0)} status {_pct(a.status_accuracy, 0)} (n={a.n})")
    lines.append("  " + " | ".join(parts))
    if e.square_covers.n:
        sq = e.square_covers
        lines.append(f"  square covers: {_frac(sq.type_correct, sq.n)} recognised as manhole covers")
    if h.measured:
        lines.append(f"  cover height error: mean {_num(h.absolute_cm.mean)} cm / {_num(h.relative_pct.mean, 1)} %, "
                     f"median {_num(h.absolute_cm.median)} cm / {_num(h.relative_pct.median, 1)} %, "
                     f"max {_num(h.absolute_cm.max)} cm / {_num(h.relative_pct.max, 1)} %; "
                     f"{_pct(h.within_budget_fraction, 0)} within {BUDGET_PCT:g} %")
    else:
        lines.append("  cover height error: no measured covers")
    lines.append("  time per scan: " + _timing_text(e.timing))
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------------
# methods side by side


def compare_markdown(evaluations: Mapping[str, Evaluation], *, paper: bool = True) -> str:
    """A markdown table with one column per method (name -> evaluation) and the paper's numbers last."""
    names = list(evaluations)
    evs = [evaluations[n] for n in names]

    def row(label: str, fn, paper_value: str = "") -> list[str]:
        return [label, *(fn(e) for e in evs)] + ([paper_value] if paper else [])

    under, over = FIG_GROUPS
    rows = [
        row("scenes (covers)", lambda e: f"{len(e.scores)} ({len(e.covers)})",
            f"{PAPER['clouds']} clouds (Table 2)"),
        row("errors + missing", lambda e: str(len(e.errors) + len(e.missing)), ""),
        row("anomaly-type accuracy", lambda e: _pct(e.overall.type_accuracy), f"{PAPER['accuracy'] * 100:.1f} % ¹"),
        row("abnormality-type accuracy (normal may be None)", lambda e: _pct(e.overall.type_accuracy_paper), ""),
        row("abnormal-status accuracy", lambda e: _pct(e.overall.status_accuracy), ""),
        row("fully right (type, normal may be None, and status)", lambda e: _pct(e.overall.both_accuracy), ""),
        *(row(f"status accuracy, {b}", lambda e, b=b: _pct(e.by_band[b].status_accuracy), "") for b in (*BANDS, ROAD_ONLY)),
        *(row(f"type accuracy, {b}", lambda e, b=b: _pct(e.by_band[b].type_accuracy), "") for b in (*BANDS, ROAD_ONLY)),
        row("covers ≤ 5 cm, abnormality-type accuracy", lambda e: _pct(e.fig_groups[under].type_accuracy_paper),
            f"{PAPER['under_5cm_accuracy'] * 100:.0f} % ({PAPER['under_5cm_covers']} covers)"),
        row("covers > 5 cm, abnormality-type accuracy", lambda e: _pct(e.fig_groups[over].type_accuracy_paper),
            f"fails ({PAPER['over_5cm_covers']} covers)"),
        row("square covers recognised", lambda e: _frac(e.square_covers.type_correct, e.square_covers.n)
            if e.square_covers.n else _DASH, "out of scope"),
        row("cover height error, mean / max (cm)",
            lambda e: f"{_num(e.height.absolute_cm.mean)} / {_num(e.height.absolute_cm.max)}", ""),
        row("cover height error, mean / median / max (%)",
            lambda e: f"{_num(e.height.relative_pct.mean, 1)} / {_num(e.height.relative_pct.median, 1)} / "
                      f"{_num(e.height.relative_pct.max, 1)}",
            "{:.1f}-{:.1f} % (12 covers)".format(*PAPER["relative_error_pct"])),
        row(f"cover heights within {BUDGET_PCT:g} %", lambda e: _pct(e.height.within_budget_fraction, 0), "all (12/12)"),
        row("other objects' height error, median / max (%)",
            lambda e: f"{_num(e.other_height_pct.median, 1)} / {_num(e.other_height_pct.max, 1)}", ""),
        row(f"other objects' heights within {BUDGET_PCT:g} %", lambda e: _pct(_other_fraction(e), 0), ""),
        row("seconds per scan, mean", lambda e: _num(e.timing.mean), f"{PAPER['seconds_per_cloud']['DBSCAN+SF']:.2f}"),
        row("seconds per scan, median / p90", lambda e: f"{_num(e.timing.median)} / {_num(e.timing.p90)}", ""),
    ]
    header = ["metric", *names] + (["paper (Lin et al. 2024)"] if paper else [])
    lines = _table(header, rows)
    if paper:
        lines += ["", "¹ Table 2 (DBSCAN+SF, 297 clouds); the paper does not define its \"accuracy\". Heights: "
                  "Table 1 and Fig. 10/11; times on the paper's own hardware."]
    return "\n".join(lines) + "\n"
