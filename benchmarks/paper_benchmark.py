"""The standard benchmark: the paper's experiments on a fixed, seeded set of 300 simulated scenes.

    python benchmarks/paper_benchmark.py [--workers 2] [--work DIR] [--methods robust paper]

Simulates the set once (seed 2024, the simulator's catalogue mix; about 2 minutes), runs each method
with ``batch``, scores it with ``evaluate`` and writes ``benchmarks/RESULTS.md``: the side-by-side table
with the paper's own numbers, each method's full evaluation (bands, confusion matrix, timing) and its
failure cases. The scenes stay in the work folder (default ``benchmarks/.work``, not committed).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

from manholescan import Config, __version__
from manholescan.benchmark import (BENCHMARK_SCENES, BENCHMARK_SEED, BenchmarkRun, circle_errors,
                                   ensure_dataset, geometry_markdown, run_on_dataset, seen_reference_markdown,
                                   seen_references, square_errors, uncertainty_markdown)
from manholescan.evaluate import compare_markdown, evaluate, load_csv, write_report
from manholescan.evaluate.tables import markdown_report

HERE = Path(__file__).resolve().parent


def failure_lines(run, limit: int = 40) -> list[str]:
    """One line per scene the method got wrong (type, status, or height error over 8 %)."""
    lines = []
    for s in run.evaluation.scores:
        wrong_height = s.rel_error_pct is not None and s.rel_error_pct > 8.0
        if s.type_correct_paper and s.status_correct and not wrong_height:
            continue
        measured = "-" if s.height_cm is None else f"{s.height_cm:.2f}"
        lines.append(f"| {s.file} | {s.truth_type} | {s.true_height_cm:.2f} | {s.pred_type or s.outcome} | "
                     f"{measured} | {'' if s.rel_error_pct is None else f'{s.rel_error_pct:.1f}'} |")
    head = ["| scene | truth | true cm | predicted | measured cm | error % |", "|---|---|---|---|---|---|"]
    more = [f"\n({len(lines) - limit} more in the evaluation files)"] if len(lines) > limit else []
    return head + lines[:limit] + more if lines else ["none"]


def geometry_lines(run, truth_csv: Path) -> list[str]:
    """Cover centre and diameter (circles) or side (squares) against the truth, for covers fully in view that were found."""
    return geometry_markdown(circle_errors(run.results_csv, truth_csv),
                             squares=square_errors(run.results_csv, truth_csv))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--work", type=Path, default=HERE / ".work")
    parser.add_argument("--n", type=int, default=BENCHMARK_SCENES)
    parser.add_argument("--methods", nargs="+", default=["robust", "paper"])
    parser.add_argument("--results", type=Path, default=HERE / "RESULTS.md")
    parser.add_argument("--reuse", action="store_true",
                        help="score a method's existing results.csv in the work folder instead of running it again")
    args = parser.parse_args(argv)

    truth = ensure_dataset(args.work / "scenes", n=args.n, seed=BENCHMARK_SEED)
    runs = {}
    ran = set(args.methods)
    for method in args.methods:
        start = time.perf_counter()
        existing = args.work / method / "results.csv"
        if args.reuse and existing.exists():
            ran.discard(method)
            evaluation = evaluate(load_csv(truth), load_csv(existing))
            files = write_report(evaluation, args.work / method, title=f"--method {method}")
            runs[method] = BenchmarkRun(method, existing, evaluation, files)
        else:
            runs[method] = run_on_dataset(truth, args.work / method, Config(method=method), workers=args.workers)
        print(f"{method}: {time.perf_counter() - start:.0f} s", file=sys.stderr)

    from manholescan.simulate.dataset import dataset_scene

    seen = seen_references(truth, lambda i, row: dataset_scene(i, BENCHMARK_SEED, kind=row["kind"])[:2])
    reused = [m for m in args.methods if args.reuse and m not in ran]
    reuse_note = " --reuse" if args.reuse else ""
    out = [
        "# Benchmark results",
        "",
        f"Written by `python benchmarks/paper_benchmark.py --workers {args.workers}{reuse_note}` (manholescan {__version__}, "
        f"Python {platform.python_version()}, {platform.machine()}, {args.workers} worker processes on this "
        "2-core machine). The set: "
        f"{args.n} simulated scenes, seed {BENCHMARK_SEED}, the simulator's catalogue mix (docs/simulator.md): "
        "circular covers sunk, raised, tilted, near-flush and partly out of view, square covers, potholes, "
        "boxes, debris, speed bumps and bare road, each cover with a frame ring, a gap ring and lid relief, "
        "seen by a jittered structured-light camera (0.8-1.3 m high, pitched 55-90 deg)."
        + (f" The results of {', '.join(reused)} are an earlier run's (`results.csv` in the work folder), "
           "scored again; their seconds per scan are that run's, which shared the machine with other "
           "benchmarks." if reused else ""),
        "",
        "Scoring (docs/method.md, \"Scoring\"): a scene's type is right when it matches the truth, square covers "
        "counting as covers; \"normal may be None\" also accepts `none` for a scene that is not abnormal, as the "
        "paper's Table 1 does (its normal covers are type None). Relative height errors are over covers of "
        "1 cm and more. Seconds per scan are wall time per inspection with two scans at a time.",
        "",
        "## Side by side",
        "",
        compare_markdown({m: r.evaluation for m, r in runs.items()}),
        "",
    ]
    for method, run in runs.items():
        out += [f"## `--method {method}`", "", markdown_report(run.evaluation, title=f"--method {method}",
                                                                 paper_reference=False), "",
                f"### Cover geometry of `--method {method}`", "", *geometry_lines(run, truth), "",
                f"### Cover heights against the reference in view, `--method {method}`", "",
                *seen_reference_markdown(run.evaluation, seen), ""]
        spread = uncertainty_markdown(run.results_csv, truth)
        if spread:
            out += [f"### Cover heights against their reported uncertainty, `--method {method}`", "", *spread, ""]
        out += [f"### Failure cases of `--method {method}`", "", *failure_lines(run), ""]
        diagnosis = HERE / f"{method}_failures.md"  # why each one fails, written by hand from its elevation map
        if diagnosis.exists():
            out += [diagnosis.read_text(encoding="utf-8").rstrip(), ""]
    args.results.write_text("\n".join(out) + "\n", encoding="utf-8")
    print(f"wrote {args.results}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
