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
    import json

    import numpy as np

    truth = {row["file"]: row for row in load_csv(truth_csv)}
    out = {}
    for row in load_csv(results_csv):
        t = truth.get(Path(row["file"]).name)
        if not t or not row.get("report") or t["anomaly_type"] != "manhole_cover" or t["partial"] == "True":
            continue
        report = json.loads((results_csv.parent / row["report"]).read_text(encoding="utf-8"))
        circles = [o for o in report["objects"] if o["type"] == "manhole_cover" and o.get("shape") == "circle"]
        if circles:
            c, radius = circles[0], float(t["radius_m"])
            centre = np.array([float(t["cover_cx_m"]), float(t["cover_cy_m"]), float(t["cover_cz_m"])])
            out[t["file"]] = (1000 * float(np.linalg.norm(np.array(c["centre_m"]) - centre)),
                              100 * (c["radius_m"] - radius) / radius)
    return out


def geometry_markdown(errors: dict[str, tuple[float, float]], *, listed: int = 20) -> list[str]:
    """The centre/diameter table of ``circle_errors`` (targets 10 mm and 1 %), and the covers outside them."""
    import numpy as np

    if not errors:
        return ["no circular cover fully in view was found"]
    c = np.array([e[0] for e in errors.values()])
    d = np.abs([e[1] for e in errors.values()])
    misses = [f"{Path(name).stem} ({cm:.1f} mm, {sd:+.2f} %)" for name, (cm, sd) in errors.items()
              if cm > 10 or abs(sd) > 1]
    more = f" and {len(misses) - listed} more" if len(misses) > listed else ""
    return [
        "| measure (circular covers fully in view, found as circles) | n | median | 95th pct | max | within target |",
        "|---|---:|---:|---:|---:|---:|",
        f"| centre error (mm, 3-D) | {len(c)} | {np.median(c):.1f} | {np.percentile(c, 95):.1f} | {c.max():.1f} | "
        f"{(c <= 10).mean():.0%} within 10 mm |",
        f"| diameter error (%) | {len(d)} | {np.median(d):.2f} | {np.percentile(d, 95):.2f} | {d.max():.2f} | "
        f"{(d <= 1).mean():.0%} within 1 % |",
        "",
        "Outside a target (centre error, signed diameter error): "
        + (", ".join(misses[:listed]) + more if misses else "none") + ".",
    ]
