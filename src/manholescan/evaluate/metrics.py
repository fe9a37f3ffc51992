"""Score a batch run (``results.csv``) against the simulator's ground truth (``truth.csv``).

Everything here is pure: :func:`evaluate` takes the rows as lists of ``dict[str, str]`` (what
:func:`load_csv` returns) and gives back an :class:`Evaluation`. Definitions:

* **Matching.** A result row is matched to a truth row by file *name* (basename of ``file``; the truth
  row's ``depth_file``, or ``<stem>_depth.png`` without that column, is accepted as a second name for
  the same scene, and when both have a result the point-cloud file's counts). A truth row without a result
  is *missing*; a result row with a non-empty ``error`` or without a valid status is an *error*. Both
  are scored as wrong for every accuracy and give no height. A result whose file name is not in the
  truth is ignored and listed in ``unmatched_results``; a second result for the same scene is ignored
  and listed in ``duplicate_results`` (the first one counts).
* **Types.** Truth ``square_cover`` counts as ``manhole_cover`` (so does a predicted
  ``square_cover``); square covers are also scored on their own (``square_covers``).
* **Accuracies** (fractions of the scenes in a group):
  ``type``: predicted anomaly type == true type (strict: a 1 cm cover reported as ``none`` is wrong);
  ``type_paper``: the same, except that a scene whose truth is *normal* (height <= 3 cm) may also be
  reported as ``none``, the paper's convention (its Table 1 lists normal covers with type "None",
  since the 3 cm gate skips clustering); ``status``: predicted normal/abnormal == truth ``abnormal``
  (height > 3 cm); ``both``: type (paper convention) and status right, i.e. the scene is fully right.
* **Groups.** Bands by *true* height for scenes with an object (type != none): ``under 3 cm``
  (h < 3), ``3-5 cm`` (3 <= h <= 5), ``over 5 cm`` (h > 5); scenes without an object form ``road only``.
  ``fig_groups`` are the covers of the paper's Fig. 10 (h <= 5 cm) and Fig. 11 (h > 5 cm).
* **Height error** for covers (truth manhole_cover or square_cover) with a measured height:
  absolute error ``|measured - true|`` in cm, relative error ``100 * |measured - true| / true`` in %
  only where the true height is >= 1 cm; mean, median and max; ``bias_cm`` is the mean signed error
  (measured - true); ``within_budget`` counts relative errors <= 8 % (CH/T 8023-2011, the paper's budget).
* **Timing**: the ``seconds`` column of the matched result rows (mean, median, 90th percentile).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath, PureWindowsPath
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = [
    "ABNORMAL_HEIGHT_CM", "BANDS", "BUDGET_PCT", "FIG_GROUPS", "PAPER", "ROAD_ONLY", "Accuracy", "Confusion",
    "Evaluation", "HeightError", "SceneScore", "Stats", "Timing", "evaluate", "load_csv",
]

ABNORMAL_HEIGHT_CM = 3.0  #: a cover is abnormal above this height (GB 55011-2021, the paper's gate)
BAND_UPPER_CM = 5.0  #: the paper's Fig. 10 / 11 split
MIN_RELATIVE_CM = 1.0  #: relative errors only from this true height on (no division by ~0)
BUDGET_PCT = 8.0  #: the paper's height error budget (CH/T 8023-2011)
BANDS = ("under 3 cm", "3-5 cm", "over 5 cm")
ROAD_ONLY = "road only"
FIG_GROUPS = ("under 5 cm", "over 5 cm")  #: covers of the paper's Fig. 10 (h <= 5 cm) and Fig. 11 (h > 5 cm)
TYPES = ("none", "manhole_cover", "square_cover", "other")
COVER_TYPES = ("manhole_cover", "square_cover")
ERROR, MISSING = "error", "missing"
DEPTH_SUFFIX = "_depth.png"  #: without a ``depth_file`` column, ``<stem>_depth.png`` names the same scene

#: What the paper reports (Lin et al. 2024, Table 1, Table 2, Fig. 10 / 11), for side-by-side tables.
PAPER: Mapping[str, Any] = MappingProxyType({
    "accuracy": 0.832,  # Table 2, DBSCAN+SF, 297 clouds (the paper does not define "accuracy")
    "seconds_per_cloud": {"DBSCAN+SF": 5.15, "PointNet++": 3.91, "PointNet": 7.42},  # Table 2
    "accuracy_table2": {"DBSCAN+SF": 0.832, "PointNet++": 0.687, "PointNet": 0.592},
    "clouds": 297,
    "relative_error_pct": (2.262, 6.608),  # Table 1 range over 12 covers
    "table1_covers": 12,
    "under_5cm_accuracy": 0.85,  # Fig. 10, 20 covers
    "under_5cm_covers": 20,
    "over_5cm_covers": 10,  # Fig. 11: classification breaks down, height error still < 8 %
    "budget_pct": BUDGET_PCT,
})


# --------------------------------------------------------------------------------------------------
# input


def load_csv(path: str | Path) -> list[dict[str, str]]:
    """The rows of a CSV file as dicts of stripped strings (header = keys); InputError if unreadable."""
    p = Path(path)
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh)
            if reader.fieldnames is None:
                raise InputError("empty CSV file (no header)", path=p)
            keys = [k.strip() for k in reader.fieldnames]
            rows = []
            for raw in reader:
                values = [raw.get(k) for k in reader.fieldnames]
                rows.append({k: ("" if v is None else str(v).strip()) for k, v in zip(keys, values)})
            return rows
    except OSError as exc:
        raise InputError(f"cannot read CSV: {exc.strerror or exc}", path=p) from None
    except (csv.Error, UnicodeDecodeError) as exc:
        raise InputError(f"not a readable CSV file: {exc}", path=p) from None


def _name(path: str) -> str:
    """Basename of a POSIX or Windows path."""
    text = (path or "").strip()
    return PureWindowsPath(PurePosixPath(text).name).name if text else ""


def _float(text: Any) -> float | None:
    """A finite float, or None for empty / nan / unparseable."""
    if text is None:
        return None
    try:
        value = float(str(text).strip())
    except ValueError:
        return None
    return value if math.isfinite(value) else None


_TRUE, _FALSE = {"true", "1", "yes", "y", "t"}, {"false", "0", "no", "n", "f"}


def _bool(text: Any) -> bool | None:
    t = str(text if text is not None else "").strip().lower()
    if t in _TRUE:
        return True
    if t in _FALSE:
        return False
    try:
        return float(t) != 0.0
    except ValueError:
        return None


def _canonical(kind: str | None) -> str | None:
    """square_cover counts as manhole_cover."""
    return "manhole_cover" if kind == "square_cover" else kind


def _check_columns(rows: Sequence[Mapping[str, str]], required: Iterable[str], what: str) -> None:
    if not rows:
        return
    columns = set().union(*(r.keys() for r in rows))
    missing = [c for c in required if c not in columns]
    if missing:
        raise InputError(f"{what} has no column{'s' if len(missing) > 1 else ''} {', '.join(missing)}")


def band_of(truth_type: str, true_height_cm: float) -> str:
    """The group of a scene: a height band for an object, ``road only`` without one."""
    if truth_type == "none":
        return ROAD_ONLY
    if true_height_cm < ABNORMAL_HEIGHT_CM:
        return BANDS[0]
    return BANDS[1] if true_height_cm <= BAND_UPPER_CM else BANDS[2]


# --------------------------------------------------------------------------------------------------
# per scene


@dataclass(frozen=True)
class SceneScore:
    """One truth row and what the run said about it.

    ``outcome`` is ``ok``, ``error`` or ``missing``; ``pred_type`` is then the reported type (lower
    case) or ``error`` / ``missing``; ``pred_abnormal`` and ``height_cm`` are None without a valid result.
    """

    id: str
    file: str
    truth_type: str
    true_height_cm: float
    true_abnormal: bool
    band: str
    outcome: str
    pred_type: str
    pred_abnormal: bool | None
    height_cm: float | None
    error: str = ""
    method: str = ""
    seconds: float | None = None
    result_file: str = ""

    @property
    def is_cover(self) -> bool:
        return self.truth_type in COVER_TYPES

    @property
    def is_square(self) -> bool:
        return self.truth_type == "square_cover"

    @property
    def ok(self) -> bool:
        return self.outcome == "ok"

    @property
    def type_correct(self) -> bool:
        return self.ok and _canonical(self.pred_type) == _canonical(self.truth_type)

    @property
    def type_correct_paper(self) -> bool:
        """Type right, or a normal scene reported as ``none`` (the paper's Table 1 convention)."""
        return self.type_correct or (self.ok and not self.true_abnormal and self.pred_type == "none")

    @property
    def status_correct(self) -> bool:
        return self.ok and self.pred_abnormal is not None and self.pred_abnormal == self.true_abnormal

    @property
    def fig_group(self) -> str | None:
        """``under 5 cm`` / ``over 5 cm`` for a cover (the paper's Fig. 10 / 11), else None."""
        if not self.is_cover:
            return None
        return FIG_GROUPS[0] if self.true_height_cm <= BAND_UPPER_CM else FIG_GROUPS[1]

    @property
    def signed_error_cm(self) -> float | None:
        if not self.is_cover or self.height_cm is None:
            return None
        return self.height_cm - self.true_height_cm

    @property
    def abs_error_cm(self) -> float | None:
        e = self.signed_error_cm
        return None if e is None else abs(e)

    @property
    def rel_error_pct(self) -> float | None:
        e = self.abs_error_cm
        if e is None or self.true_height_cm < MIN_RELATIVE_CM:
            return None
        return 100.0 * e / self.true_height_cm

    @property
    def other_rel_error_pct(self) -> float | None:
        """Relative height error (%) of an other object reported as other (true height 1 cm and more)."""
        if (self.truth_type != "other" or not self.ok or self.pred_type != "other" or self.height_cm is None
                or self.true_height_cm < MIN_RELATIVE_CM):
            return None
        return 100.0 * abs(self.height_cm - self.true_height_cm) / self.true_height_cm

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id, "file": self.file, "truth_type": self.truth_type,
            "true_height_cm": self.true_height_cm, "true_abnormal": self.true_abnormal, "band": self.band,
            "outcome": self.outcome, "pred_type": self.pred_type, "pred_abnormal": self.pred_abnormal,
            "height_cm": self.height_cm, "abs_error_cm": self.abs_error_cm, "rel_error_pct": self.rel_error_pct,
            "type_correct": self.type_correct, "type_correct_paper": self.type_correct_paper,
            "status_correct": self.status_correct, "error": self.error, "method": self.method,
            "seconds": self.seconds, "result_file": self.result_file,
        }


# --------------------------------------------------------------------------------------------------
# aggregates


def _fraction(k: int, n: int) -> float | None:
    return k / n if n else None


@dataclass(frozen=True)
class Accuracy:
    """Counts of right answers in a group of ``n`` scenes; the ``*_accuracy`` are None when n == 0."""

    n: int = 0
    type_correct: int = 0
    type_correct_paper: int = 0
    status_correct: int = 0
    both_correct: int = 0
    errors: int = 0
    missing: int = 0

    @classmethod
    def of(cls, scores: Iterable[SceneScore]) -> Accuracy:
        s = list(scores)
        return cls(
            n=len(s), type_correct=sum(x.type_correct for x in s),
            type_correct_paper=sum(x.type_correct_paper for x in s),
            status_correct=sum(x.status_correct for x in s),
            both_correct=sum(x.type_correct_paper and x.status_correct for x in s),
            errors=sum(x.outcome == ERROR for x in s), missing=sum(x.outcome == MISSING for x in s),
        )

    @property
    def type_accuracy(self) -> float | None:
        return _fraction(self.type_correct, self.n)

    @property
    def type_accuracy_paper(self) -> float | None:
        return _fraction(self.type_correct_paper, self.n)

    @property
    def status_accuracy(self) -> float | None:
        return _fraction(self.status_correct, self.n)

    @property
    def both_accuracy(self) -> float | None:
        return _fraction(self.both_correct, self.n)

    def to_dict(self) -> dict[str, Any]:
        return {
            "n": self.n, "type_correct": self.type_correct, "type_correct_paper": self.type_correct_paper,
            "status_correct": self.status_correct, "both_correct": self.both_correct,
            "errors": self.errors, "missing": self.missing,
            "type_accuracy": self.type_accuracy, "type_accuracy_paper": self.type_accuracy_paper,
            "status_accuracy": self.status_accuracy, "both_accuracy": self.both_accuracy,
        }


@dataclass(frozen=True)
class Stats:
    """Mean, median and max of some values (None when there are none)."""

    n: int = 0
    mean: float | None = None
    median: float | None = None
    max: float | None = None

    @classmethod
    def of(cls, values: Iterable[float]) -> Stats:
        v = np.asarray([x for x in values if x is not None], dtype=float)
        if v.size == 0:
            return cls()
        return cls(n=int(v.size), mean=float(v.mean()), median=float(np.median(v)), max=float(v.max()))

    def to_dict(self) -> dict[str, Any]:
        return {"n": self.n, "mean": self.mean, "median": self.median, "max": self.max}


@dataclass(frozen=True)
class HeightError:
    """Height error of the covers of a group (see the module docstring)."""

    covers: int = 0  #: covers in the group
    measured: int = 0  #: ... of which have a measured height
    absolute_cm: Stats = field(default_factory=Stats)
    relative_pct: Stats = field(default_factory=Stats)
    bias_cm: float | None = None
    within_budget: int = 0  #: relative errors <= BUDGET_PCT

    @classmethod
    def of(cls, scores: Iterable[SceneScore]) -> HeightError:
        covers = [s for s in scores if s.is_cover]
        measured = [s for s in covers if s.abs_error_cm is not None]
        rel = [s.rel_error_pct for s in measured if s.rel_error_pct is not None]
        signed = [s.signed_error_cm for s in measured]
        return cls(
            covers=len(covers), measured=len(measured), absolute_cm=Stats.of(s.abs_error_cm for s in measured),
            relative_pct=Stats.of(rel), bias_cm=float(np.mean(signed)) if signed else None,
            within_budget=sum(r <= BUDGET_PCT for r in rel),
        )

    @property
    def within_budget_fraction(self) -> float | None:
        return _fraction(self.within_budget, self.relative_pct.n)

    def to_dict(self) -> dict[str, Any]:
        return {
            "covers": self.covers, "measured": self.measured, "absolute_cm": self.absolute_cm.to_dict(),
            "relative_pct": self.relative_pct.to_dict(), "bias_cm": self.bias_cm,
            "budget_pct": BUDGET_PCT, "within_budget": self.within_budget,
            "within_budget_fraction": self.within_budget_fraction,
        }


@dataclass(frozen=True)
class Timing:
    """Seconds per scan: mean, median, 90th percentile (linear interpolation) and total."""

    n: int = 0
    mean: float | None = None
    median: float | None = None
    p90: float | None = None
    total: float = 0.0

    @classmethod
    def of(cls, seconds: Iterable[float | None]) -> Timing:
        v = np.asarray([x for x in seconds if x is not None], dtype=float)
        if v.size == 0:
            return cls()
        return cls(n=int(v.size), mean=float(v.mean()), median=float(np.median(v)),
                   p90=float(np.percentile(v, 90)), total=float(v.sum()))

    def to_dict(self) -> dict[str, Any]:
        return {"n": self.n, "mean": self.mean, "median": self.median, "p90": self.p90, "total": self.total}


@dataclass(frozen=True)
class Confusion:
    """Scenes per (true type, predicted type); columns end with ``error`` and ``missing``."""

    rows: tuple[str, ...]
    columns: tuple[str, ...]
    counts: tuple[tuple[int, ...], ...]

    @classmethod
    def of(cls, scores: Sequence[SceneScore]) -> Confusion:
        truths = {s.truth_type for s in scores}
        preds = {s.pred_type for s in scores}
        rows = [t for t in TYPES if t in truths or t != "square_cover"]
        rows += sorted(truths - set(rows))
        columns = [t for t in TYPES if t != "square_cover" or t in preds]
        columns += sorted(preds - set(columns) - {ERROR, MISSING}) + [ERROR, MISSING]
        grid = [[0] * len(columns) for _ in rows]
        for s in scores:
            grid[rows.index(s.truth_type)][columns.index(s.pred_type)] += 1
        return cls(tuple(rows), tuple(columns), tuple(tuple(r) for r in grid))

    def get(self, truth: str, predicted: str) -> int:
        if truth not in self.rows or predicted not in self.columns:
            return 0
        return self.counts[self.rows.index(truth)][self.columns.index(predicted)]

    def to_dict(self) -> dict[str, Any]:
        return {"rows": list(self.rows), "columns": list(self.columns),
                "counts": {r: dict(zip(self.columns, c)) for r, c in zip(self.rows, self.counts)}}


@dataclass(frozen=True)
class Evaluation:
    """All metrics of one run; ``scores`` keeps one :class:`SceneScore` per truth row, in truth order."""

    scores: tuple[SceneScore, ...]
    overall: Accuracy
    by_band: Mapping[str, Accuracy]  #: BANDS + ROAD_ONLY
    by_type: Mapping[str, Accuracy]  #: per true type (square_cover on its own)
    fig_groups: Mapping[str, Accuracy]  #: covers <= 5 cm (Fig. 10) and > 5 cm (Fig. 11)
    square_covers: Accuracy
    confusion: Confusion
    height: HeightError
    height_by_band: Mapping[str, HeightError]  #: BANDS
    timing: Timing
    timing_by_method: Mapping[str, Timing]
    methods: tuple[str, ...]
    unmatched_results: tuple[str, ...] = ()  #: result files not in the truth (ignored)
    duplicate_results: tuple[str, ...] = ()  #: second results for one scene (ignored)
    results_rows: int = 0

    @property
    def covers(self) -> tuple[SceneScore, ...]:
        return tuple(s for s in self.scores if s.is_cover)

    @property
    def _other_errors(self) -> list[float]:
        return [e for e in (s.other_rel_error_pct for s in self.scores) if e is not None]

    @property
    def other_height_pct(self) -> Stats:
        """Relative height errors (%) of the other objects reported as other (true height 1 cm and more)."""
        return Stats.of(self._other_errors)

    @property
    def other_within_budget(self) -> int:
        """How many of those are within BUDGET_PCT."""
        return sum(e <= BUDGET_PCT for e in self._other_errors)

    @property
    def errors(self) -> tuple[SceneScore, ...]:
        return tuple(s for s in self.scores if s.outcome == ERROR)

    @property
    def missing(self) -> tuple[SceneScore, ...]:
        return tuple(s for s in self.scores if s.outcome == MISSING)

    @property
    def method(self) -> str:
        """The run's method name(s), ``+``-joined, or ``?`` when the results do not say."""
        return "+".join(self.methods) if self.methods else "?"

    @property
    def counts(self) -> dict[str, int]:
        by_truth = {t: a.n for t, a in self.by_type.items()}
        return {
            "scenes": len(self.scores), "results_rows": self.results_rows,
            "matched": sum(s.outcome != MISSING for s in self.scores), "ok": sum(s.ok for s in self.scores),
            "errors": len(self.errors), "missing": len(self.missing),
            "unmatched_results": len(self.unmatched_results), "duplicate_results": len(self.duplicate_results),
            "covers": len(self.covers), "square_covers": self.square_covers.n,
            "abnormal": sum(s.true_abnormal for s in self.scores),
            **{f"truth_{t}": n for t, n in by_truth.items()},
            **{f"band_{b}": self.by_band[b].n for b in (*BANDS, ROAD_ONLY)},
        }

    def to_dict(self, *, scenes: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {
            "methods": list(self.methods), "counts": self.counts,
            "definitions": {
                "abnormal_height_cm": ABNORMAL_HEIGHT_CM, "bands": {
                    BANDS[0]: f"h < {ABNORMAL_HEIGHT_CM:g}", BANDS[1]: f"{ABNORMAL_HEIGHT_CM:g} <= h <= {BAND_UPPER_CM:g}",
                    BANDS[2]: f"h > {BAND_UPPER_CM:g}", ROAD_ONLY: "no object"},
                "relative_error_from_cm": MIN_RELATIVE_CM, "budget_pct": BUDGET_PCT,
                "type_accuracy": "predicted type == true type (square_cover counts as manhole_cover)",
                "type_accuracy_paper": "as type_accuracy, but a normal scene (h <= 3 cm) may be reported as none",
                "status_accuracy": "predicted abnormal == true height > 3 cm",
                "both_accuracy": "type_accuracy_paper and status_accuracy right (the scene is fully right)",
                "errors_and_missing": "scored as wrong, no height",
            },
            "overall": self.overall.to_dict(),
            "by_band": {k: v.to_dict() for k, v in self.by_band.items()},
            "by_type": {k: v.to_dict() for k, v in self.by_type.items()},
            "fig_groups": {k: v.to_dict() for k, v in self.fig_groups.items()},
            "square_covers": self.square_covers.to_dict(),
            "confusion": self.confusion.to_dict(),
            "height_error": self.height.to_dict(),
            "height_error_by_band": {k: v.to_dict() for k, v in self.height_by_band.items()},
            "other_height_error": {"relative_pct": self.other_height_pct.to_dict(), "budget_pct": BUDGET_PCT,
                                   "within_budget": self.other_within_budget},
            "timing_s": self.timing.to_dict(),
            "timing_s_by_method": {k: v.to_dict() for k, v in self.timing_by_method.items()},
            "errors": [{"id": s.id, "file": s.file, "error": s.error} for s in self.errors],
            "missing": [{"id": s.id, "file": s.file} for s in self.missing],
            "unmatched_results": list(self.unmatched_results),
            "duplicate_results": list(self.duplicate_results),
        }
        if scenes:
            out["scenes"] = [s.to_dict() for s in self.scores]
        return out


# --------------------------------------------------------------------------------------------------
# evaluate


def _truth_fields(row: Mapping[str, str], index: int) -> tuple[str, str, float, bool]:
    file = _name(row.get("file", ""))
    if not file:
        raise InputError(f"truth row {index + 1} has no file name")
    kind = (row.get("anomaly_type") or "none").strip().lower()
    height = _float(row.get("true_height_cm"))
    if height is None:
        if kind != "none":
            raise InputError(f"truth row {index + 1} ({file}): no true_height_cm for a {kind}")
        height = 0.0
    abnormal = _bool(row.get("abnormal"))
    if abnormal is None:
        abnormal = height > ABNORMAL_HEIGHT_CM
    return file, kind, height, abnormal


def _score(row: Mapping[str, str], result: Mapping[str, str] | None, index: int) -> SceneScore:
    file, kind, height, abnormal = _truth_fields(row, index)
    scene_id = (row.get("scene") or "").strip() or PurePosixPath(file).stem
    common = dict(id=scene_id, file=file, truth_type=kind, true_height_cm=height, true_abnormal=abnormal,
                  band=band_of(kind, height))
    if result is None:
        return SceneScore(**common, outcome=MISSING, pred_type=MISSING, pred_abnormal=None, height_cm=None)
    method = (result.get("method") or "").strip()
    seconds = _float(result.get("seconds"))
    rfile = (result.get("file") or "").strip()
    message = (result.get("error") or "").strip()
    status = (result.get("status") or "").strip().lower()
    pred_type = (result.get("anomaly_type") or "").strip().lower()
    if not message and status not in ("normal", "abnormal"):
        message = f"no valid status ({status!r})" if status else "no status"
    if not message and not pred_type:
        message = "no anomaly type"
    if message:
        return SceneScore(**common, outcome=ERROR, pred_type=ERROR, pred_abnormal=None, height_cm=None,
                          error=message, method=method, seconds=seconds, result_file=rfile)
    return SceneScore(**common, outcome="ok", pred_type=pred_type, pred_abnormal=status == "abnormal",
                      height_cm=_float(result.get("height_cm")), method=method, seconds=seconds, result_file=rfile)


def evaluate(truth_rows: Sequence[Mapping[str, str]], result_rows: Sequence[Mapping[str, str]]) -> Evaluation:
    """Score ``result_rows`` (results.csv) against ``truth_rows`` (truth.csv); see the module docstring."""
    _check_columns(truth_rows, ("file", "anomaly_type", "true_height_cm"), "truth")
    _check_columns(result_rows, ("file", "status", "anomaly_type", "height_cm"), "results")
    # names of each truth row: its file, then its depth_file
    primary: dict[str, int] = {}
    alias: dict[str, int] = {}
    for i, row in enumerate(truth_rows):
        name = _name(row.get("file", ""))
        if not name:
            raise InputError(f"truth row {i + 1} has no file name")
        if name in primary:
            raise InputError(f"truth lists the file name {name} twice (rows {primary[name] + 1} and {i + 1})")
        primary[name] = i
        # the simulator writes <stem>_depth.png beside some clouds: the same scene, another input
        depth = _name(row.get("depth_file", "")) or f"{PurePosixPath(name).stem}{DEPTH_SUFFIX}"
        alias.setdefault(depth, i)
    matched: dict[int, Mapping[str, str]] = {}
    via_primary: set[int] = set()
    unmatched: list[str] = []
    duplicates: list[str] = []
    for result in result_rows:
        name = _name(result.get("file", ""))
        i = primary.get(name)
        is_primary = i is not None
        if i is None:
            i = alias.get(name)
        if i is None:
            unmatched.append(result.get("file", "") or "(no file name)")
            continue
        if i not in matched:
            matched[i] = result
            if is_primary:
                via_primary.add(i)
        elif is_primary and i not in via_primary:  # the point-cloud file wins over its depth PNG
            duplicates.append(matched[i].get("file", ""))
            matched[i] = result
            via_primary.add(i)
        else:
            duplicates.append(result.get("file", ""))
    scores = tuple(_score(row, matched.get(i), i) for i, row in enumerate(truth_rows))
    types = [t for t in TYPES if any(s.truth_type == t for s in scores)]
    types += sorted({s.truth_type for s in scores} - set(types))
    methods = sorted({s.method for s in scores if s.method})
    return Evaluation(
        scores=scores,
        overall=Accuracy.of(scores),
        by_band=MappingProxyType({b: Accuracy.of(s for s in scores if s.band == b) for b in (*BANDS, ROAD_ONLY)}),
        by_type=MappingProxyType({t: Accuracy.of(s for s in scores if s.truth_type == t) for t in types}),
        fig_groups=MappingProxyType({g: Accuracy.of(s for s in scores if s.fig_group == g) for g in FIG_GROUPS}),
        square_covers=Accuracy.of(s for s in scores if s.is_square),
        confusion=Confusion.of(scores),
        height=HeightError.of(scores),
        height_by_band=MappingProxyType({b: HeightError.of(s for s in scores if s.band == b) for b in BANDS}),
        timing=Timing.of(s.seconds for s in scores),
        timing_by_method=MappingProxyType({m: Timing.of(s.seconds for s in scores if s.method == m) for m in methods}),
        methods=tuple(methods),
        unmatched_results=tuple(unmatched),
        duplicate_results=tuple(duplicates),
        results_rows=len(result_rows),
    )
