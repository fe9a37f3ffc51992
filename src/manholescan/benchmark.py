"""The standard benchmark: a fixed, seeded set of simulated scenes, run through a method and scored."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from .batch import run_batch
from .config import Config
from .errors import InputError
from .evaluate import Evaluation, evaluate, load_csv, write_report

BENCHMARK_SCENES = 300  #: the paper scored 297 clouds
BENCHMARK_SEED = 2024  #: fixed: the benchmark set is the same on every machine and every run


@dataclass(frozen=True)
class BenchmarkRun:
    """One method's run over a data set: its results file, scores and report files."""

    method: str
    results_csv: Path
    evaluation: Evaluation
    files: dict[str, Path]


def ensure_dataset(folder: Path, *, n: int = BENCHMARK_SCENES, seed: int = BENCHMARK_SEED) -> Path:
    """Simulate the benchmark set into ``folder`` unless a complete one is there; returns truth.csv."""
    from .simulate import simulate_dataset

    truth = folder / "truth.csv"
    stamp = folder / ".complete"
    if truth.exists() and stamp.exists() and stamp.read_text().strip() == f"{n} {seed}":
        return truth
    print(f"simulating {n} benchmark scenes (seed {seed}) into {folder} ...", file=sys.stderr)
    simulate_dataset(folder, n, seed)
    stamp.write_text(f"{n} {seed}\n")
    return truth


def scene_files(truth_csv: Path) -> list[Path]:
    """The scan of every scene listed in a truth.csv (its ``file`` column, beside the CSV)."""
    rows = load_csv(truth_csv)
    if not rows or "file" not in rows[0]:
        raise InputError("truth file has no 'file' column", path=truth_csv)
    return [truth_csv.parent / row["file"] for row in rows]


def run_on_dataset(truth_csv: Path, out_dir: Path, config: Config, *, workers: int = 1,
                   progress: bool = True) -> BenchmarkRun:
    """Batch every scene of a data set with ``config``, score it against the truth, write the report."""
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = run_batch(scene_files(truth_csv), out_dir, config, workers=workers, progress=progress)
    evaluation = evaluate(load_csv(truth_csv), load_csv(summary.results_csv))
    files = write_report(evaluation, out_dir, title=f"--method {config.method} on {truth_csv.parent.name}")
    return BenchmarkRun(config.method, summary.results_csv, evaluation, files)


def circle_errors(results_csv: Path, truth_csv: Path) -> dict[str, tuple[float, float]]:
    """Scan file name -> (centre error mm, signed radius error %) of the first circle found.

    Circular covers fully in view only (the truth's ``partial`` False), read from each row's JSON report.
    """
    return _outline_errors(results_csv, truth_csv, "circle")


def square_errors(results_csv: Path, truth_csv: Path) -> dict[str, tuple[float, float]]:
    """Scan file name -> (centre error mm, signed side error %) of the first square found, square covers fully in view."""
    return _outline_errors(results_csv, truth_csv, "square")


def _truth_and_reports(results_csv: Path, truth_csv: Path, kinds: tuple[str, ...]):
    """(truth row, JSON report) of each result row with a report whose scene's truth type is one of ``kinds``."""
    import json

    truth = {row["file"]: row for row in load_csv(truth_csv)}
    for row in load_csv(results_csv):
        t = truth.get(Path(row["file"]).name)
        if t and row.get("report") and t["anomaly_type"] in kinds:
            yield t, json.loads((results_csv.parent / row["report"]).read_text(encoding="utf-8"))


def _outline_errors(results_csv: Path, truth_csv: Path, shape: str) -> dict[str, tuple[float, float]]:
    """Centre and size errors of the first cover of ``shape`` ("circle": radius, "square": side) found."""
    import numpy as np

    kind, size = {"circle": ("manhole_cover", "radius_m"), "square": ("square_cover", "side_m")}[shape]
    out = {}
    for t, report in _truth_and_reports(results_csv, truth_csv, (kind,)):
        if t["partial"] == "True":
            continue
        found = [o for o in report["objects"] if o["type"] == "manhole_cover" and o.get("shape") == shape]
        if found:
            c, true_size = found[0], float(t[size])
            centre = np.array([float(t["cover_cx_m"]), float(t["cover_cy_m"]), float(t["cover_cz_m"])])
            out[t["file"]] = (1000 * float(np.linalg.norm(np.array(c["centre_m"]) - centre)),
                              100 * (float(c[size]) - true_size) / true_size)
    return out


def geometry_markdown(errors: dict[str, tuple[float, float]], *, listed: int = 20,
                      squares: dict[str, tuple[float, float]] | None = None) -> list[str]:
    """The centre/diameter table of ``circle_errors`` (targets 10 mm and 1 %), and the covers outside them.

    With ``squares`` (``square_errors``), the square lids' centre and side follow, against the same targets.
    """
    import numpy as np

    if not errors and not squares:
        return ["no cover fully in view was found"]
    head = ["| measure (covers fully in view, found with their shape) | n | median | 95th pct | max | within target |",
            "|---|---:|---:|---:|---:|---:|"]
    rows, misses = [], []
    for shape, found, size in (("circle", errors, "diameter"), ("square", squares or {}, "side")):
        if not found:
            continue
        c = np.array([e[0] for e in found.values()])
        d = np.abs([e[1] for e in found.values()])
        rows.append(f"| {shape}: centre error (mm, 3-D) | {len(c)} | {np.median(c):.1f} | {np.percentile(c, 95):.1f} | "
                    f"{c.max():.1f} | {(c <= 10).mean():.0%} within 10 mm |")
        rows.append(f"| {shape}: {size} error (%) | {len(d)} | {np.median(d):.2f} | {np.percentile(d, 95):.2f} | "
                    f"{d.max():.2f} | {(d <= 1).mean():.0%} within 1 % |")
        misses += [f"{Path(name).stem} ({shape}, {cm:.1f} mm, {sd:+.2f} %)" for name, (cm, sd) in found.items()
                   if cm > 10 or abs(sd) > 1]
    more = f" and {len(misses) - listed} more" if len(misses) > listed else ""
    return [*head, *rows, "",
            "Outside a target (centre error, signed diameter or side error): "
            + (", ".join(misses[:listed]) + more if misses else "none") + "."]


def uncertainty_markdown(results_csv: Path, truth_csv: Path) -> list[str]:
    """How often a cover's height error is within its reported ``height_uncertainty_cm``, full and partial apart.

    Covers found as covers (any height), split by the report's own ``partial`` flag; [] when no report gives
    an uncertainty (``--method paper`` does not).
    """
    import numpy as np

    groups: dict[str, list[tuple[float, float]]] = {}
    for t, report in _truth_and_reports(results_csv, truth_csv, ("manhole_cover", "square_cover")):
        covers = [o for o in report["objects"] if o["type"] == "manhole_cover"
                  and o.get("height_uncertainty_cm") is not None]
        if covers:
            c = covers[0]
            groups.setdefault("partly out of view" if c.get("partial") else "fully in view", []).append(
                (abs(float(c["height_cm"]) - float(t["true_height_cm"])), float(c["height_uncertainty_cm"])))
    if not groups:
        return []
    lines = ["| covers (the report's partial flag) | n | error within the uncertainty | within twice it | "
             "median uncertainty (cm) | median error (cm) |", "|---|---:|---:|---:|---:|---:|"]
    for name in ("fully in view", "partly out of view"):
        if name in groups:
            e, u = np.array(groups[name]).T
            lines.append(f"| {name} | {len(e)} | {(e <= u).mean():.0%} | {(e <= 2 * u).mean():.0%} | "
                         f"{np.median(u):.3f} | {np.median(e):.3f} |")
    return lines


def seen_references(truth_csv: Path, build) -> dict[str, tuple[float, float]]:
    """Scan file name -> (share of the truth's reference ring in view, true height in cm against that seen part).

    Covers of 1 cm and more. ``build(index, row)`` gives the (scene, camera) of truth row ``index`` (the
    data set's own generator); the height is nan where under 3 % of the ring is seen (``Scene.seen_reference``).
    """
    out = {}
    for index, row in enumerate(load_csv(truth_csv)):
        if row["anomaly_type"] not in ("manhole_cover", "square_cover") or float(row["true_height_cm"]) < 1.0:
            continue
        scene, camera = build(index, row)
        share, height_m = scene.seen_reference(camera)
        out[row["file"]] = (share, 100.0 * height_m)
    return out


def seen_reference_markdown(evaluation: Evaluation, seen: dict[str, tuple[float, float]], *,
                            limit: float = 8.0) -> list[str]:
    """Cover height errors against the truth and against the part of its reference ring in view; those over ``limit`` %."""
    import math

    import numpy as np

    rows = []
    for s in evaluation.scores:
        if s.rel_error_pct is None or Path(s.file).name not in seen:
            continue
        share, seen_cm = seen[Path(s.file).name]
        seen_pct = 100.0 * abs(s.height_cm - seen_cm) / seen_cm if math.isfinite(seen_cm) else math.nan
        rows.append((Path(s.file).stem, share, s.rel_error_pct, seen_pct))
    if not rows:
        return ["no cover of 1 cm or more was measured"]
    share = np.array([r[1] for r in rows])
    truth_err = np.array([r[2] for r in rows])
    seen_err = np.array([r[3] for r in rows])
    finite = np.isfinite(seen_err)
    over = [f"{name} ({100 * sh:.0f} % of the ring seen: {te:.1f} % / "
            + ("under 3 % seen" if not math.isfinite(se) else f"{se:.1f} %") + ")"
            for name, sh, te, se in rows if te > limit]
    return [
        f"The truth's height is measured from a ring of road 5-30 cm beyond the frame (docs/simulator.md); of "
        f"the {len(rows)} covers of 1 cm and more measured here, {(share < 0.5).sum()} have under half of that "
        f"ring in the image (median share {np.median(share):.0%}). On an undulating road the unseen part is "
        "not in the cloud, so the height is also scored against the plane of the part of the ring the camera "
        "sees (`Scene.seen_reference`: the same definition over the ring points in the image and not hidden).",
        "",
        "| reference | covers | median error | max error | within 8 % |",
        "|---|---:|---:|---:|---:|",
        f"| the truth's ring (the score above) | {len(rows)} | {np.median(truth_err):.1f} % | "
        f"{truth_err.max():.1f} % | {(truth_err <= limit).mean():.0%} |",
        f"| its part in view | {int(finite.sum())} | {np.median(seen_err[finite]):.1f} % | "
        f"{seen_err[finite].max():.1f} % | {(seen_err[finite] <= limit).mean():.0%} |",
        "",
        f"Over {limit:.0f} % against the truth (share of its ring seen: error against the truth / against the "
        "part in view): " + (", ".join(over) if over else "none") + ".",
    ]
