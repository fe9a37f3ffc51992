"""``manholescan batch``: the command line over ``run_batch``."""

from __future__ import annotations

import argparse
import signal
import sys
from typing import Any

from .inputs import iter_inputs
from .run import BatchInterrupted, run_batch

EXIT_INTERRUPTED = 130


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a number of seconds > 0, got {text}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``manholescan batch`` to ``parser`` (and ``cmd_batch`` as its ``func``)."""
    from ..cli import _add_config_options

    parser.add_argument("inputs", nargs="+", metavar="INPUT",
                        help="folders (searched recursively), glob patterns, manifests (.lst/.txt one path a line, "
                             "or .csv with a 'file' column), ROS bags (.bag, .db3, .mcap, ROS2 bag folders) or "
                             "scan files")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output folder: results.csv, reports/<scan>.json and the journal")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run whose journal is in DIR: skip every scan with a row")
    parser.add_argument("--retry-errors", action="store_true",
                        help="with --resume (implied): also redo the scans whose row is an error")
    parser.add_argument("--workers", "-j", type=int, default=1, metavar="N",
                        help="local worker processes (0: one per CPU; default 1)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run the scans on this Dask scheduler's workers (needs manholescan[dask])")
    parser.add_argument("--timeout", type=_positive_seconds, metavar="SECONDS",
                        help="a scan running longer is stopped (its worker killed) and is an error row")
    parser.add_argument("--max-memory-mb", type=_positive_int, metavar="MB",
                        help="address-space limit of each local worker: a scan needing more is an error row")
    parser.add_argument("--topic", action="append", default=[], metavar="TOPIC",
                        help="ROS bag topic to inspect (repeatable; default: every PointCloud2 topic and every "
                             "depth Image topic with a camera_info beside it)")
    parser.add_argument("--config", metavar="FILE", help="TOML file with pipeline parameters")
    parser.add_argument("--units", choices=("m", "cm", "mm"), default="m", help="units of the input coordinates")
    parser.add_argument("--intrinsics", metavar="JSON",
                        help="camera intrinsics for every depth PNG (default: X_intrinsics.json beside X_depth.png)")
    parser.add_argument("--figures", action="store_true",
                        help="also write each scan's figures and labelled cloud into DIR/scans/<scan>/")
    parser.add_argument("--no-progress", dest="progress", action="store_false",
                        help="no progress bar or progress lines on stderr")
    _add_config_options(parser)
    parser.set_defaults(func=cmd_batch)
    return parser


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def cmd_batch(args: argparse.Namespace) -> int:
    """``manholescan batch``: exit 0 if every scan was inspected, 2 if any failed, 130 if interrupted."""
    from ..cli import EXIT_INPUT, _config_from

    cfg = _config_from(args)
    previous = signal.signal(signal.SIGTERM, _interrupt)  # a job scheduler's stop: as Ctrl-C
    try:
        summary = run_batch(iter_inputs(args.inputs), args.out, cfg, workers=args.workers, units=args.units,
                            progress=args.progress, write_figures=args.figures, intrinsics=args.intrinsics,
                            resume=args.resume, retry_errors=args.retry_errors, timeout_s=args.timeout,
                            max_memory_mb=args.max_memory_mb, scheduler=args.scheduler, topics=args.topic)
    except BatchInterrupted as exc:
        print(f"manholescan batch: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(summary.summary_line())
    return EXIT_INPUT if summary.errors else 0
