"""The ``manholescan`` command: a thin layer over the library (inspect, batch, evaluate, simulate, bench, demo)."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, get_args

from ._memory import keep_freed_memory
from .config import Config, field_types, load_config
from .errors import ConfigError, InputError

EXIT_INPUT, EXIT_INTERNAL = 2, 1


def _add_config_options(parser: argparse.ArgumentParser) -> None:
    """One option per configuration field (``voxel_size_m`` -> ``--voxel-size-m``), default: not given."""
    group = parser.add_argument_group("pipeline parameters (defaults: the paper's; see docs/method.md)")
    defaults = Config()
    for name, kind in field_types().items():
        flag = "--" + name.replace("_", "-")
        choices = get_args(kind) or None
        shown = getattr(defaults, name)
        group.add_argument(flag, dest=name, default=None, choices=choices, metavar=None if choices else "X",
                           help=f"default {shown}")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr (exit code 2)."""

    def error(self, message: str) -> Any:
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _config_from(args: argparse.Namespace) -> Config:
    """Defaults, then --config FILE, then each option given on the command line."""
    base = load_config(args.config)  # errors in the file name the file
    given = {name: getattr(args, name) for name in field_types() if getattr(args, name) is not None}
    try:
        return base.replace(**given)
    except ConfigError as exc:  # name the option, not the field
        text = str(exc)
        for name in given:
            if text.startswith(name + " "):
                text = "--" + name.replace("_", "-") + text[len(name):]
                break
        raise ConfigError(f"bad option value: {text}") from None


def _out_dir_for(base: Path, path: Path, many: bool, used: set[str]) -> Path:
    """The output folder of one file: ``base`` itself, or ``base/<stem>`` when several files are inspected
    (``<stem>_2``, ``<stem>_3``, ... for a stem already used, so no file's outputs overwrite another's)."""
    if not many:
        return base
    name, n = path.stem, 1
    while name in used:
        n += 1
        name = f"{path.stem}_{n}"
    used.add(name)
    return base / name


def cmd_inspect(args: argparse.Namespace) -> int:
    """Inspect each file; a bad file is reported and skipped, and the exit code says so."""
    from .pipeline import inspect
    from .report.write import report_json, summary_text, write_outputs

    cfg = _config_from(args)
    failed = 0
    many = len(args.files) > 1
    used: set[str] = set()
    for name in args.files:
        path = Path(name)
        try:
            inspection = inspect(path, cfg, units=args.units, intrinsics=args.intrinsics)
        except InputError as exc:  # a stage's error does not know the file: name it here
            print(f"manholescan: error: {exc if exc.path else f'{path}: {exc}'}", file=sys.stderr)
            failed += 1
            continue
        if args.out:
            out_dir = _out_dir_for(Path(args.out), path, many, used)
            try:
                paths = write_outputs(inspection, out_dir, cloud_format=args.cloud_format)
            except OSError as exc:  # e.g. --out names a file, or a folder we may not write to
                print(f"manholescan: error: {out_dir}: cannot write outputs: {exc.strerror or exc}", file=sys.stderr)
                failed += 1
                continue
        if args.json:
            print(report_json(inspection) if not many else json.dumps(inspection.report.to_dict()), end="\n" if many else "")
        else:
            print(summary_text(inspection))
            if args.out:
                print("  wrote: " + ", ".join(str(p) for p in paths.values()))
    return EXIT_INPUT if failed else 0


def cmd_simulate(args: argparse.Namespace) -> int:
    """Write simulated scenes and their truth.csv."""
    from .simulate import simulate_dataset

    if args.n < 1:
        raise InputError(f"--n must be at least 1, got {args.n}")
    truth = simulate_dataset(Path(args.out), args.n, args.seed)
    print(f"wrote {args.n} scenes and {truth}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """Simulate a few scenes, inspect them and say where the pictures are."""
    from .demo import run_demo

    run_demo(Path(args.out), seed=args.seed)
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Score results against a truth.csv, or batch a data set (or the standard benchmark) first."""
    from .benchmark import BENCHMARK_SCENES, ensure_dataset, run_on_dataset
    from .evaluate import evaluate, format_summary, load_csv, write_report

    out = Path(args.out)
    if args.truth or args.results:
        if not (args.truth and args.results) or args.dataset or args.benchmark:
            raise InputError("give --truth and --results together, or a DATASET_DIR, or --benchmark")
        evaluation = evaluate(load_csv(args.truth), load_csv(args.results))
        files = write_report(evaluation, out, title=Path(args.results).parent.name)
    else:
        if bool(args.dataset) == bool(args.benchmark):
            raise InputError("give a DATASET_DIR or --benchmark (or --truth and --results)")
        if args.benchmark:
            truth = ensure_dataset(out / "scenes", n=args.n or BENCHMARK_SCENES)
        else:
            truth = Path(args.dataset) / "truth.csv"
            if not truth.is_file():
                raise InputError("no truth.csv in the data set folder", path=args.dataset)
        cfg = _config_from(args)
        run = run_on_dataset(truth, out / cfg.method, cfg, workers=args.workers, progress=not args.no_progress)
        evaluation, files = run.evaluation, run.files
    print(format_summary(evaluation))
    print("wrote: " + ", ".join(str(p) for p in files.values()))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    from . import __version__

    parser = _Parser(prog="manholescan", description=__doc__)
    parser.add_argument("--version", action="version", version=f"manholescan {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("inspect", help="inspect point-cloud files and report each cover")
    p.add_argument("files", nargs="+", metavar="FILE", help="PLY, PCD, LAS/LAZ, XYZ/TXT/CSV, NPY or 16-bit depth PNG")
    p.add_argument("--config", metavar="FILE", help="TOML file with pipeline parameters")
    p.add_argument("--units", choices=("m", "cm", "mm"), default="m", help="units of the input coordinates")
    p.add_argument("--intrinsics", metavar="JSON", help="camera intrinsics for a depth PNG (default: X_intrinsics.json beside X_depth.png)")
    p.add_argument("--json", action="store_true", help="print the JSON report instead of the summary")
    p.add_argument("--out", metavar="DIR", help="also write report.json, the two PNG figures and the labelled cloud")
    p.add_argument("--cloud-format", choices=("ply", "las", "laz"), default="ply", help="format of the labelled cloud")
    _add_config_options(p)
    p.set_defaults(func=cmd_inspect)

    from .batch import add_arguments as add_batch_arguments

    add_batch_arguments(sub.add_parser("batch", help="inspect many scans: results.csv and one JSON report each"))

    p = sub.add_parser("evaluate", help="score results against truth (Table 1, accuracy by band, Fig. 9-11)")
    p.add_argument("dataset", nargs="?", metavar="DATASET_DIR", help="a simulated data set (with truth.csv) to batch and score")
    p.add_argument("--truth", metavar="CSV", help="truth.csv of a data set")
    p.add_argument("--results", metavar="CSV", help="results.csv of a batch run")
    p.add_argument("--benchmark", action="store_true", help="simulate (once) and score the standard benchmark set")
    p.add_argument("--n", type=int, default=None, help="benchmark size (default 300)")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--workers", "-j", type=int, default=1, metavar="N")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--config", metavar="FILE", help="TOML file with pipeline parameters")
    _add_config_options(p)
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("simulate", help="write simulated structured-light scenes with a truth.csv")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--n", type=int, default=10, help="number of scenes")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("bench", help="per-frame speed and memory of both methods (benchmarks/bench_frame.py)",
                       description="Runs benchmarks/bench_frame.py of this source checkout with the options given "
                                   "(e.g. --quick, --settings one, --output FILE); see its --help.")
    p.add_argument("bench_args", nargs=argparse.REMAINDER, metavar="OPTION", help="options of bench_frame.py")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("demo", help="simulate a few scenes, inspect them, write the pictures")
    p.add_argument("--out", default="manholescan-demo", metavar="DIR")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_demo)
    return parser


def bench_script() -> Path:
    """benchmarks/bench_frame.py of the source checkout this package runs from."""
    return Path(__file__).resolve().parents[2] / "benchmarks" / "bench_frame.py"


def cmd_bench(args: argparse.Namespace) -> int:
    """``manholescan bench``: run the frame benchmark script (it needs the repository's benchmarks/ folder)."""
    import subprocess

    script = bench_script()
    if not script.is_file():
        raise InputError(f"manholescan bench runs benchmarks/bench_frame.py of a source checkout, and there is "
                         f"none at {script} (clone the repository and install it with pip install -e .)")
    return subprocess.call([sys.executable, str(script), *args.bench_args])


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: one clear line and exit 2 for bad input, exit 1 for an internal error."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and args.command != "bench":
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    if args.command == "bench":  # every option is the benchmark script's
        args.bench_args = extra + list(args.bench_args)
    if not getattr(args, "max_memory_mb", None):  # a memory cap asks for memory back, not for speed
        keep_freed_memory()
    try:
        return int(args.func(args))
    except InputError as exc:
        print(f"manholescan: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("manholescan: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like: stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except Exception as exc:  # noqa: BLE001 - the last line of defence: no traceback for users
        if os.environ.get("MANHOLESCAN_DEBUG"):
            raise
        lines = str(exc).strip().splitlines() or [""]  # one line, whatever the message
        print(f"manholescan: internal error: {exc.__class__.__name__}: {lines[0]} "
              "(set MANHOLESCAN_DEBUG=1 for a traceback)", file=sys.stderr)
        return EXIT_INTERNAL


def _entry(argv: Any = None) -> None:
    """For ``python -m manholescan``."""
    sys.exit(main(argv))
