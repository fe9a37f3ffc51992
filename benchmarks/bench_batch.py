"""Batch throughput (local workers, a Dask LocalCluster) and the client's memory over many scans.

    python benchmarks/bench_batch.py [--scans 200] [--memory 500 2000] [--output benchmarks/BATCH.md]

* Throughput: ``--scans`` simulated scenes (``manholescan simulate``, seed 2024, simulated once into
  ``benchmarks/.work_batch/scenes``) are run by ``manholescan batch truth.csv`` -- the data set's
  ``truth.csv`` is the manifest, so the same PLY files every time -- with ``--workers 1``,
  ``--workers 2`` and ``--scheduler`` on a ``distributed.LocalCluster`` of 2 single-thread worker
  processes started by this script. Scans per second = scans / the run's own time (the summary line:
  planning, scanning, results.csv; not Python's start-up). The rows of the three runs are compared.
* Client memory: a manifest of ``--memory`` N scans (hard links to 4 small simulated scans, every 16th
  point of a frame, so each takes a few tens of ms) is run with ``--workers 2`` by a client process
  of its own, which then reports its peak RSS (``VmHWM`` of /proc/self/status: the client only, not
  its worker processes) and the journal's size.

* Where the client's memory goes: a process that only plans and records ``--journal-rows`` rows in a
  journal (no scans), its RSS at each tenth (Linux).

Writes ``--output`` and prints it. Needs manholescan[dask].
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
WORK = HERE / ".work_batch"
SEED = 2024
SMALL_STEP = 16
SUMMARY = re.compile(r"^(\d+) scan\(s\): (\d+) inspected .* (\d+) error\(s\).* in ([0-9.]+) s -> ", re.M)


def _log(message: str) -> None:
    print(f"[bench_batch {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def _batch(args: list[str], out: Path) -> tuple[float, str]:
    """Run ``manholescan batch`` in a fresh process; (the run's seconds, stdout)."""
    command = [sys.executable, "-m", "manholescan", "batch", *args, "--out", str(out), "--no-progress"]
    done = subprocess.run(command, capture_output=True, text=True)
    match = SUMMARY.search(done.stdout)
    if match is None or done.returncode not in (0, 2):
        raise SystemExit(f"batch failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    return float(match.group(4)), done.stdout.strip()


def _load() -> str:
    """The 1-minute load average (other work on the machine slows every run alike)."""
    try:
        return f"{os.getloadavg()[0]:.1f}"
    except OSError:
        return "?"


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv", newline="", encoding="utf-8") as stream:
        return [{k: v for k, v in row.items() if k != "seconds"} for row in csv.DictReader(stream)]


def scenes(n: int) -> Path:
    """The simulated data set (once); its truth.csv."""
    folder = WORK / f"scenes_{n}"
    truth = folder / "truth.csv"
    if not truth.exists():
        _log(f"simulating {n} scenes into {folder}")
        subprocess.run([sys.executable, "-m", "manholescan", "simulate", "--out", str(folder), "--n", str(n),
                        "--seed", str(SEED)], check=True, capture_output=True)
    return truth


def throughput(truth: Path, n: int) -> list[dict[str, object]]:
    """Scans/s of 1 and 2 local workers and of a 2-worker LocalCluster on the same scans."""
    from distributed import LocalCluster

    results = []
    runs = [("local, 1 worker (the client process)", ["--workers", "1"]),
            ("local, 2 worker processes", ["--workers", "2"])]
    for name, options in runs:
        out = WORK / f"out_{len(results)}"
        _log(f"{name} on {n} scans")
        load = _load()
        seconds, _ = _batch([str(truth), *options], out)
        results.append({"run": name, "seconds": seconds, "rows": _rows(out), "load": load})
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        out = WORK / "out_dask"
        _log(f"Dask LocalCluster (2 worker processes, 1 thread each) on {n} scans")
        load = _load()
        seconds, _ = _batch([str(truth), "--scheduler", cluster.scheduler_address], out)
        results.append({"run": "Dask LocalCluster, 2 workers x 1 thread", "seconds": seconds, "rows": _rows(out),
                        "load": load})
    for r in results:
        r["scans_per_s"] = n / r["seconds"]
        r["same_rows"] = r["rows"] == results[0]["rows"]
    return results


def small_scans(folder: Path) -> list[Path]:
    """Four small scans (every SMALL_STEP-th point of simulated frames)."""
    import numpy as np

    from manholescan.io.ply import write_ply
    from manholescan.simulate import make_scene, simulate_points

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, kind in enumerate(("cover", "road", "box", "cover")):
        path = folder / f"small_{i}.ply"
        if not path.exists():
            rng = np.random.default_rng([SEED, i])
            points, _ = simulate_points(make_scene(kind, rng), rng=rng)
            write_ply(path, points[::SMALL_STEP])
        paths.append(path)
    return paths


def manifest(n: int, sources: list[Path]) -> Path:
    """A list file of n distinct paths (hard links cycling over ``sources``)."""
    folder = WORK / "links"
    folder.mkdir(parents=True, exist_ok=True)
    listing = WORK / f"manifest_{n}.lst"
    lines = []
    for i in range(n):
        link = folder / f"scan_{i:05d}.ply"
        if not link.exists():
            os.link(sources[i % len(sources)], link)
        lines.append(f"{link}\n")
    listing.write_text("".join(lines), encoding="utf-8")
    return listing


def peak_rss_kb() -> int:
    """This process's peak RSS: VmHWM (Linux; unlike ru_maxrss it does not carry over the parent's peak
    through fork and exec), else ru_maxrss."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def client_main(listing: str, out: str) -> int:
    """(In a process of its own) the batch client over a manifest; prints 'rss_kb seconds errors'."""
    from manholescan.batch import iter_inputs, run_batch

    summary = run_batch(iter_inputs([listing]), out, workers=2, progress=False)
    print(peak_rss_kb(), f"{summary.seconds:.2f}", summary.errors)
    return 0


def journal_main(n: int, path: str) -> int:
    """(In a process of its own) plan and record n rows in a journal without scanning anything;
    prints the RSS in kB before and after, and after each tenth of the rows."""
    from manholescan.batch.inputs import Scan
    from manholescan.batch.journal import Journal

    def rss_kb() -> int:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
        return 0

    marks = [rss_kb()]
    with Journal(Path(path), resume=False, settings={}) as journal:
        journal.plan(Scan(f"/survey/route_{i // 1000:03d}/scan_{i:06d}.ply", f"/survey/route_{i // 1000:03d}/"
                          f"scan_{i:06d}.ply") for i in range(n))
        for count, planned in enumerate(journal.pending(), start=1):
            journal.record(planned.scan, {"file": planned.scan.file, "status": "normal", "anomaly_type": "none",
                                          "height_cm": "0.0000", "method": "robust", "seconds": "0.100",
                                          "report": f"reports/{planned.stem}.json"})
            if count % (n // 10) == 0:
                marks.append(rss_kb())
        sum(1 for _ in journal.ordered_rows())
        marks.append(rss_kb())
    print(" ".join(map(str, marks)))
    return 0


def journal_growth(n: int) -> list[int]:
    """RSS (kB) of a process writing an n-row journal: before, at each tenth, after reading it in order."""
    path = WORK / "journal_only.sqlite"
    _log(f"journal only: {n} rows")
    done = subprocess.run([sys.executable, __file__, "--_journal", str(n), str(path)], capture_output=True,
                          text=True, check=True)
    return [int(v) for v in done.stdout.split()]


def memory(counts: list[int]) -> list[dict[str, object]]:
    """Client peak RSS for each number of scans."""
    sources = small_scans(WORK / "small")
    results = []
    for n in counts:
        listing = manifest(n, sources)
        out = WORK / f"out_memory_{n}"
        _log(f"client memory: {n} scans, 2 workers")
        done = subprocess.run([sys.executable, __file__, "--_client", str(listing), str(out)], capture_output=True,
                              text=True, check=True)
        rss_kb, seconds, errors = done.stdout.split()
        journal = out / "journal.sqlite"
        results.append({"scans": n, "rss_mb": int(rss_kb) / 1024, "seconds": float(seconds), "errors": int(errors),
                        "journal_bytes_per_row": journal.stat().st_size / n})
    return results


def report(args: argparse.Namespace, speed: list[dict[str, object]], mem: list[dict[str, object]],
           journal: list[int], wall: float) -> str:
    import distributed

    import manholescan

    lines = [
        "# Batch throughput and client memory", "",
        f"Written by `python benchmarks/bench_batch.py --scans {args.scans} --memory {' '.join(map(str, args.memory))}` "
        f"on {time.strftime('%Y-%m-%d %H:%M')}, whole run {wall:.0f} s. Machine: {os.cpu_count()} logical cores, "
        f"Python {platform.python_version()}, manholescan {manholescan.__version__}, distributed {distributed.__version__}, "
        f"{platform.platform()}; other work may have been running on the machine at the same time.", "",
        f"## Throughput: the same {args.scans} simulated scans (640x480 frames, PLY, `--method robust`)", "",
        "`manholescan batch truth.csv` (the data set's manifest) in a fresh process per run; seconds are the run's own "
        "(its summary line), scans/s = scans / seconds.", "",
        "| run | seconds | scans/s | rows equal to the 1-worker run (minus `seconds`) | load average at the start |",
        "|---|---:|---:|---|---:|",
    ]
    lines += [f"| {r['run']} | {r['seconds']:.1f} | {r['scans_per_s']:.1f} | {'yes' if r['same_rows'] else 'NO'} "
              f"| {r['load']} |" for r in speed]
    lines += ["", f"The machine has {os.cpu_count()} cores; a load average near or above that at the start of a run "
                  "means other work was using them, and two workers then gain little over one."]
    lines += [
        "", "## Client memory over many scans", "",
        f"A manifest of N distinct scans (hard links to 4 small simulated scans: every {SMALL_STEP}th point of a frame), "
        "`--workers 2`, the client in a process of its own; its peak RSS is `VmHWM` of that process only "
        "(the worker processes are not counted). The client holds no rows or reports: the plan, the resume check and "
        "the ordered results.csv go through the SQLite journal.", "",
        "| scans | client peak RSS MB | seconds | error rows | journal bytes per scan |", "|---:|---:|---:|---:|---:|",
    ]
    lines += [f"| {m['scans']} | {m['rss_mb']:.1f} | {m['seconds']:.1f} | {m['errors']} | {m['journal_bytes_per_row']:.0f} |"
              for m in mem]
    if len(mem) > 1:
        growth = mem[-1]["rss_mb"] - mem[0]["rss_mb"]
        lines += ["", f"From {mem[0]['scans']} to {mem[-1]['scans']} scans the client's peak grows by {growth:+.1f} MB "
                      f"({growth * 1024 * 1024 / (mem[-1]['scans'] - mem[0]['scans']):+.0f} bytes per extra scan)."]
    if journal:
        steps = " · ".join(f"{(v - journal[0]) / 1024:+.1f}" for v in journal[1:-1])
        lines += ["", f"Where that comes from: a process that only plans and records {args.journal_rows:,} rows in a "
                      "journal (no scans) grows by, in MB over its RSS before planning them, at each tenth of the rows recorded: "
                      f"{steps}; after reading them back in order: {(journal[-1] - journal[0]) / 1024:+.1f}. "
                      "SQLite's page cache (2 MB by default) fills as the journal grows and then stays at its cap."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scans", type=int, default=200, help="scans for the throughput runs (default 200)")
    parser.add_argument("--memory", type=int, nargs="+", default=[500, 2000], help="scan counts for client memory")
    parser.add_argument("--output", type=Path, default=HERE / "BATCH.md")
    parser.add_argument("--journal-rows", type=int, default=40_000, help="rows of the journal-only measure")
    parser.add_argument("--_client", nargs=2, help=argparse.SUPPRESS)
    parser.add_argument("--_journal", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args._client:
        return client_main(*args._client)
    if args._journal:
        return journal_main(int(args._journal[0]), args._journal[1])
    start = time.perf_counter()
    WORK.mkdir(parents=True, exist_ok=True)
    speed = throughput(scenes(args.scans), args.scans)
    mem = memory(args.memory)
    journal = journal_growth(args.journal_rows) if sys.platform.startswith("linux") else []
    text = report(args, speed, mem, journal, time.perf_counter() - start)
    args.output.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
