"""`--method paper` against the straightforward reference on every scene of the standard benchmark set.

    python benchmarks/reference_check.py [--workers 2] [--work benchmarks/.work] [--n 300]
                                         [--output benchmarks/REFERENCE_CHECK.md]

The camera-rate issue asks that the fast `--method paper` gives the same decisions as the reference
(benchmarks/reference_paper.py: the median and radius filters as first written, scikit-learn's DBSCAN on
the full off-plane set) on the benchmark set: the same status and type on every scene and heights within
1 mm. This script runs both on each scene (the set is simulated once into the work folder, as
paper_benchmark.py does), in the same worker process one after the other, and writes the comparison and
the time of each. The reference needs seconds and up to ~3 GB per frame: with 2 workers the whole set
takes ~15 minutes on this 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
TOLERANCE_MM = 1.0


def _limit_threads() -> None:
    """One BLAS/OpenMP thread per worker (set before numpy is first imported; workers are forked)."""
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))


def compare_one(path: str) -> dict:
    """Both pipelines on one scene: decisions, heights (cm) and wall times (s)."""
    from manholescan.config import Config
    from manholescan.errors import InputError
    from manholescan.io import read_cloud
    from manholescan.pipeline import inspect_cloud
    from reference_paper import inspect_cloud_reference

    cfg = Config(method="paper")
    row = {"file": Path(path).name}
    try:
        cloud = read_cloud(path)
    except InputError as exc:
        return {**row, "error": str(exc)}
    for name, run in (("paper", lambda: inspect_cloud(cloud, cfg)), ("reference", lambda: inspect_cloud_reference(cloud, cfg))):
        start = time.perf_counter()
        try:
            report = run().report
            row[name] = (report.status, report.anomaly_type, report.height_cm)
        except InputError as exc:
            row[name] = ("error", str(exc), float("nan"))
        row[f"{name}_s"] = time.perf_counter() - start
    return row


def same(row: dict) -> bool:
    """Same status and type, and heights within TOLERANCE_MM (or the same error)."""
    p, r = row["paper"], row["reference"]
    if p[0] == "error" or r[0] == "error":
        return p[:2] == r[:2]
    return p[:2] == r[:2] and abs(p[2] - r[2]) * 10.0 <= TOLERANCE_MM


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--work", type=Path, default=HERE / ".work")
    parser.add_argument("--n", type=int, default=None, help="the first N scenes only (default: all)")
    parser.add_argument("--every", type=int, default=1, help="every K-th scene only (default: all)")
    parser.add_argument("--output", type=Path, default=HERE / "REFERENCE_CHECK.md")
    args = parser.parse_args(argv)
    _limit_threads()

    import numpy as np

    from manholescan.benchmark import BENCHMARK_SCENES, BENCHMARK_SEED, ensure_dataset, scene_files

    truth = ensure_dataset(args.work / "scenes", n=BENCHMARK_SCENES, seed=BENCHMARK_SEED)
    files = [str(f) for f in scene_files(truth)][: args.n][:: args.every]
    start = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for i, row in enumerate(pool.map(compare_one, files, chunksize=1), 1):
            rows.append(row)
            if i % 20 == 0 or i == len(files):
                print(f"[reference_check] {i}/{len(files)} scenes, {time.perf_counter() - start:.0f} s",
                      file=sys.stderr, flush=True)
    compared = [r for r in rows if "error" not in r]
    agree = [r for r in compared if same(r)]
    dh = np.array([abs(r["paper"][2] - r["reference"][2]) * 10.0 for r in compared
                   if r["paper"][0] != "error" and r["reference"][0] != "error"])
    paper_s = np.array([r["paper_s"] for r in compared])
    ref_s = np.array([r["reference_s"] for r in compared])
    lines = [
        "# `--method paper` vs the reference on the benchmark set",
        "",
        f"Written by `python benchmarks/reference_check.py --workers {args.workers}"
        f"{'' if args.every == 1 else f' --every {args.every}'}` on "
        f"{time.strftime('%Y-%m-%d %H:%M')} (Python {platform.python_version()}, {args.workers} worker processes "
        f"on this 2-core machine, one BLAS thread each), {time.perf_counter() - start:.0f} s. The reference is "
        "benchmarks/reference_paper.py: the median and radius filters as first written and scikit-learn's "
        "DBSCAN on the full off-plane set; everything else is the same code. Both run on each scene in the "
        "same process, one after the other.",
        "",
        "| | value |",
        "|---|---:|",
        f"| scenes compared | {len(compared)} of {len(files)} |",
        f"| same status, type and height within {TOLERANCE_MM:g} mm | **{len(agree)} of {len(compared)}** |",
        f"| largest height difference | {dh.max() if len(dh) else 0.0:.4f} mm |",
        f"| paper, seconds per scene: median / p90 | {np.median(paper_s):.2f} / {np.percentile(paper_s, 90):.2f} |",
        f"| reference, seconds per scene: median / p90 | {np.median(ref_s):.2f} / {np.percentile(ref_s, 90):.2f} |",
        f"| whole set, reference / paper time | {ref_s.sum() / paper_s.sum():.1f}x |",
        "",
    ]
    different = [r for r in compared if not same(r)]
    if different:
        lines += ["Scenes that differ:", "", "| scene | paper | reference |", "|---|---|---|"]
        lines += [f"| {r['file']} | {r['paper']} | {r['reference']} |" for r in different]
    unread = [r for r in rows if "error" in r]
    if unread:
        lines += ["", "Scenes not read: " + ", ".join(f"{r['file']} ({r['error']})" for r in unread)]
    text = "\n".join(lines) + "\n"
    args.output.write_text(text, encoding="utf-8")
    print(text)
    return 0 if not different else 1


if __name__ == "__main__":
    raise SystemExit(main())
