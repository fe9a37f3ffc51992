"""Per-frame speed and memory of one inspection on simulated 640x480 frames (the camera-rate issue).

    python benchmarks/bench_frame.py [--frames 10] [--repeats 5] [--paper-repeats 2] [--reference-frames 3]
                                     [--settings one all] [--output benchmarks/PERFORMANCE.md] [--quick] [--profile]

Simulates frames with and without a cover (sunk cover, flush cover, bare road, box, raised cover, ...;
the default camera of the simulator, 1 m high, pitch 75 deg, structured-light noise on) and, for each
setting -- "one core" (OMP/OPENBLAS/MKL_NUM_THREADS=1 set before numpy is imported: the script
re-executes itself in a subprocess with them) and "all cores" (no limits) -- times:

* the whole inspection (``inspect_cloud`` on the in-memory points, file reading excluded) for
  ``--method robust``, ``--method paper`` and ``benchmarks/reference_paper.py`` (the paper's pipeline
  with scikit-learn's DBSCAN on the full off-plane set, "as first written": seconds and gigabytes per
  frame, so it runs on at most 3 frames, once each), plus robust through ``manholescan.frame.inspect_frame``
  on the uint16 depth image (back-projection included);
* each stage (the report's ``timings_ms``);
* the peak memory of one inspection, in a fresh subprocess per method: tracemalloc's peak and the
  growth of the process's max RSS (``resource.getrusage``) over the baseline after imports;
* reading a 307,200-point binary PLY and a 16-bit depth PNG with ``manholescan.io.read_cloud``;
* cold start (subprocess wall time) of ``manholescan --version``, ``manholescan inspect --help`` and
  ``python -c "import manholescan.pipeline"``.

It checks that ``--method paper`` and the reference give the same decisions (status, type) and heights
within 1 mm on the frames both run, writes ``benchmarks/PERFORMANCE.md`` and prints it. ``--quick`` (for
the test suite) runs 2 frames once in the one-core setting only; its numbers mean nothing.
``--profile`` instead prints cProfile's top entries (cumulative) of robust and paper on one frame.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
               "NUMEXPR_NUM_THREADS")
SETTINGS = {"one": "one core", "all": "all cores"}
KINDS = ("cover_sunk", "cover_flush", "road", "box", "cover_raised", "cover_tilted", "square_cover",
         "pothole", "debris", "speed_bump")
QUICK_KINDS = ("cover_flush", "road")
SEED = 2024
TARGETS = {"robust_ms": 33.0, "paper_ms": 1000.0, "peak_mb": 300.0, "ply_read_ms": 20.0, "cold_s": 1.5}


# ------------------------------------------------------------------------------------------- helpers
def _stats(values: list[float]) -> dict[str, float]:
    import numpy as np

    a = np.asarray(values, dtype=float)
    return {"median": float(np.median(a)), "p90": float(np.percentile(a, 90)), "min": float(a.min()),
            "max": float(a.max()), "n": int(len(a))}


def _loadavg() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "unknown"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _progress(message: str) -> None:
    print(f"[bench_frame {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def _env(setting: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARS}
    if setting == "one":
        env.update({k: "1" for k in THREAD_VARS})
    return env


# ---------------------------------------------------------------------------------------- the frames
def trees_ok(prog: str, trees) -> bool:
    """Whether every one of ``trees`` is a src folder holding manholescan (the A/B scripts); else a one-line error."""
    bad = next((Path(t) for t in trees if not (Path(t) / "manholescan" / "__init__.py").is_file()), None)
    if bad is not None:
        print(f"{prog}: {bad} is not a src folder holding manholescan", file=sys.stderr)
    return bad is None


def tree_env(src: Path) -> dict[str, str]:
    """The one-core environment with ``src`` first on the path (a subprocess running one source tree)."""
    return {**_env("one"), "PYTHONPATH": str(src)}


def ab_frames(data: Path, count: int) -> tuple[dict, Path]:
    """The first ``count`` frame kinds simulated into ``data``: their description and the frames' npz file."""
    return make_frames(data, KINDS[:count]), data / "frames.npz"


def make_frames(data: Path, kinds: tuple[str, ...]) -> dict:
    """Simulate the frames into ``data`` (npz + PLY + PNG); return their description."""
    import numpy as np

    from manholescan.io.ply import write_ply
    from manholescan.simulate import Camera, backproject, render_depth
    from manholescan.simulate.dataset import depth_to_png_array, simulate_scene, write_depth_png, write_intrinsics

    camera = Camera()
    arrays, frames = {}, []
    for i, kind in enumerate(kinds):
        scene, cam, points, depth = simulate_scene(i, SEED, kind=kind, camera=camera)
        arrays[f"points_{i}"] = points
        arrays[f"raw_{i}"] = depth_to_png_array(depth)
        frames.append({"index": i, "kind": kind, "points": int(len(points)), "truth": scene.truth(cam)})
        if i == 0:
            write_depth_png(data / "frame_depth.png", depth)
            write_intrinsics(data / "frame_intrinsics.json", cam)
            exact = backproject(render_depth(scene, cam, noise=False), cam)
            if len(exact) < cam.width * cam.height:  # pad to a full frame if some rays missed the road
                exact = np.resize(exact, (cam.width * cam.height, 3))
            write_ply(data / "frame.ply", exact[: cam.width * cam.height], coordinate_dtype="f4")
    np.savez(data / "frames.npz", **arrays)
    info = {"frames": frames, "intrinsics": camera.intrinsics_dict(), "width": camera.width, "height": camera.height}
    (data / "frames.json").write_text(json.dumps(info, default=str), encoding="utf-8")
    return info


def load_frames(data: Path) -> tuple[dict, list, list]:
    import numpy as np

    info = json.loads((data / "frames.json").read_text(encoding="utf-8"))
    with np.load(data / "frames.npz") as z:
        points = [z[f"points_{f['index']}"] for f in info["frames"]]
        raws = [z[f"raw_{f['index']}"] for f in info["frames"]]
    return info, points, raws


# -------------------------------------------------------------------------------- one inspection
def _runner(method: str, intrinsics):
    """A function frame index -> (report, wall ms) for a method name."""
    from manholescan.config import Config
    from manholescan.frame import frame_cloud
    from manholescan.io import Cloud
    from manholescan.pipeline import inspect_cloud
    from reference_paper import inspect_cloud_reference

    robust, paper = Config(method="robust"), Config(method="paper")

    def run(points, raw):
        """(report, wall ms, extra stages): the whole inspection; for "frame" inspect_frame's two steps."""
        start = time.perf_counter()
        extra = {}
        if method == "robust":
            report = inspect_cloud(Cloud(points), robust).report
        elif method == "paper":
            report = inspect_cloud(Cloud(points), paper).report
        elif method == "reference":
            report = inspect_cloud_reference(Cloud(points), paper).report
        elif method == "frame":  # exactly inspect_frame(raw, intrinsics, robust), its two steps timed apart
            cloud = frame_cloud(raw, intrinsics)
            extra["back-projection"] = round((time.perf_counter() - start) * 1000.0, 3)
            report = inspect_cloud(cloud, robust).report
        else:
            raise ValueError(method)
        wall = (time.perf_counter() - start) * 1000.0
        extra["outside run_method"] = round(wall - extra.get("back-projection", 0.0) - report.timings_ms["total"], 3)
        return report, wall, extra

    return run


def _decision(report) -> dict:
    return {"status": report.status, "type": report.anomaly_type, "height_cm": report.height_cm,
            "objects": len(report.objects), "object_types": [o.type for o in report.objects],
            "object_points": [o.points for o in report.objects]}


# ------------------------------------------------------------------------------------ the memory run
def _proc_status_mb() -> dict[str, float]:
    """VmRSS and VmHWM (high-water mark of this process image) in MiB, from /proc/self/status."""
    out = {}
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                out[key] = int(value.split()[0]) / 1024.0
    except OSError:
        pass
    return out


def _reset_hwm() -> bool:
    """Reset VmHWM to the current RSS (Linux: write 5 to /proc/self/clear_refs); False if impossible."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def memory_main(args: argparse.Namespace) -> int:
    """``--_memory METHOD``: peak memory of one inspection per frame, in this fresh process.

    Per frame: growth of the process's max RSS over the RSS before the call, twice -- from
    ``resource.getrusage`` (ru_maxrss; a high-water mark over the process's life, so it only shows growth
    beyond every earlier peak, and after fork+exec it can start at the parent's value) and from
    /proc/self/status VmHWM reset before each call -- then, in a second pass, tracemalloc's peak.
    """
    import gc
    import resource
    import tracemalloc

    import numpy as np  # noqa: F401 - imported before the baseline on purpose
    import sklearn.cluster  # noqa: F401
    import manholescan.methods.paper  # noqa: F401
    import manholescan.methods.robust  # noqa: F401

    info, points, raws = load_frames(args.data)
    run = _runner(args._memory, info["intrinsics"])
    picks = [int(i) for i in args.mem_frames.split(",")]
    out = {"frames": picks, "tracemalloc_mb": [], "getrusage_delta_mb": [], "hwm_delta_mb": [],
           "rss_before_mb": []}
    for i in picks:  # first pass: max RSS only (no tracemalloc overhead)
        gc.collect()
        before = _proc_status_mb()
        reset = _reset_hwm()
        maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
        run(points[i], raws[i])
        out["getrusage_delta_mb"].append((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - maxrss) / 1024.0)
        after = _proc_status_mb()
        out["rss_before_mb"].append(before.get("VmRSS"))
        out["hwm_delta_mb"].append(after["VmHWM"] - before["VmRSS"] if reset and "VmHWM" in after else None)
    for i in picks:  # second pass: tracemalloc peak per frame
        gc.collect()
        tracemalloc.start()
        run(points[i], raws[i])
        out["tracemalloc_mb"].append(tracemalloc.get_traced_memory()[1] / 2**20)
        tracemalloc.stop()
    args.out.write_text(json.dumps(out), encoding="utf-8")
    return 0


# ----------------------------------------------------------------------------------- the worker run
def _cold_starts(repeats: int) -> dict:
    exe = Path(sys.executable)
    script = exe.parent / "manholescan"
    cli = [str(script)] if script.exists() else [str(exe), "-m", "manholescan"]
    commands = {
        "manholescan --version": cli + ["--version"],
        "manholescan inspect --help": cli + ["inspect", "--help"],
        'python -c "import manholescan.pipeline"': [str(exe), "-c", "import manholescan.pipeline"],
    }
    out = {}
    for name, cmd in commands.items():
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            times.append(time.perf_counter() - start)
        out[name] = {"first_s": times[0], **{k: v for k, v in _stats(times).items()}}
    return out


def _read_timings(data: Path, repeats: int) -> dict:
    from manholescan.io import read_cloud
    from manholescan.io.depth import read_depth_png

    ply, png, intr = data / "frame.ply", data / "frame_depth.png", data / "frame_intrinsics.json"
    out = {}
    for name, call in (("binary PLY (read_cloud)", lambda: read_cloud(ply)),
                       ("depth PNG + back-projection (read_cloud)", lambda: read_cloud(png, intrinsics=intr)),
                       ("depth PNG decode only (read_depth_png)", lambda: read_depth_png(png))):
        result = call()  # warm-up
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            call()
            times.append((time.perf_counter() - start) * 1000.0)
        n = len(result.points) if hasattr(result, "points") else int(result.size)
        out[name] = {"points": n, **_stats(times)}
    out["_sizes"] = {"ply_bytes": ply.stat().st_size, "png_bytes": png.stat().st_size}
    return out


def _threadpools() -> list[dict]:
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return []
    return [{"api": p.get("internal_api"), "threads": p.get("num_threads"), "version": p.get("version"),
             "arch": p.get("architecture")} for p in threadpool_info()]


def worker_main(args: argparse.Namespace) -> int:
    """``--_worker SETTING``: every timing of one setting, written as JSON to ``args.out``."""
    import gc

    import numpy as np
    import manholescan.methods.paper  # noqa: F401 - no import inside the timed calls
    import manholescan.methods.robust  # noqa: F401
    import sklearn.cluster  # noqa: F401

    from manholescan import keep_freed_memory

    setting = args._worker
    out: dict = {"setting": setting, "load_start": _loadavg(), "env": {k: os.environ.get(k) for k in THREAD_VARS},
                 "threadpools": _threadpools(), "numpy": np.__version__,
                 # as the command line and the batch workers run: freed memory kept for the next frame
                 "keep_freed_memory": keep_freed_memory()}
    info, points, raws = load_frames(args.data)
    n = len(points)
    _progress(f"{SETTINGS[setting]}: cold starts")
    out["cold"] = _cold_starts(args.cold_repeats)
    _progress(f"{SETTINGS[setting]}: file reads")
    out["reads"] = _read_timings(args.data, args.read_repeats)
    ref_frames = [i for i, f in enumerate(info["frames"]) if f["kind"] != "road"][: args.reference_frames]
    plan = {"robust": (list(range(n)), args.repeats), "frame": (list(range(n)), args.repeats),
            "paper": (list(range(n)), args.paper_repeats), "reference": (ref_frames, 1)}
    runners = {m: _runner(m, info["intrinsics"]) for m in plan}
    # memory first, while this process is small (a child may start from its parent's max RSS)
    mem_plan = {"robust": list(range(n)), "paper": (ref_frames or [0])[:1], "reference": ref_frames[:1]}
    out["memory"] = {}
    for method, picks in mem_plan.items():
        if not picks:
            continue
        _progress(f"{SETTINGS[setting]}: memory of {method} on frame(s) {picks}")
        target = args.out.with_name(args.out.stem + f"_mem_{method}.json")
        cmd = [sys.executable, str(Path(__file__).resolve()), "--_memory", method, "--data", str(args.data),
               "--mem-frames", ",".join(map(str, picks)), "--out", str(target)]
        subprocess.run(cmd, check=True)
        out["memory"][method] = json.loads(target.read_text(encoding="utf-8"))
    _progress(f"{SETTINGS[setting]}: warm-up")
    for m in ("robust", "frame"):
        runners[m](points[0], raws[0])
    if not args.quick:
        road = next((i for i, f in enumerate(info["frames"]) if f["kind"] == "road"), 0)
        runners["paper"](points[road], raws[road])
    runs: dict[str, list] = {}
    for method, (picks, repeats) in plan.items():
        _progress(f"{SETTINGS[setting]}: {method}, {len(picks)} frame(s) x {repeats}")
        rows = []
        for r in range(repeats):
            for i in picks:
                gc.collect()
                report, wall, extra = runners[method](points[i], raws[i])
                stages = {k: v for k, v in report.timings_ms.items() if k != "total"}
                stages = {**({"back-projection": extra["back-projection"]} if "back-projection" in extra else {}),
                          **stages, "outside run_method": extra["outside run_method"]}
                rows.append({"frame": i, "repeat": r, "wall_ms": wall, "stages": stages, **_decision(report)})
        runs[method] = rows
    out["runs"] = runs
    out["load_end"] = _loadavg()
    args.out.write_text(json.dumps(out), encoding="utf-8")
    return 0


# ------------------------------------------------------------------------------------------ the report
LABELS = {"robust": "robust (default)", "frame": "robust via inspect_frame(uint16 depth)",
          "paper": "paper", "reference": "reference (paper + sklearn DBSCAN)"}


def _stage_medians(rows: list[dict]) -> str:
    import numpy as np

    names: list[str] = []
    for row in rows:
        names += [k for k in row["stages"] if k not in names]
    parts = []
    for name in names:
        values = [row["stages"][name] for row in rows if name in row["stages"]]
        note = "" if len(values) == len(rows) else f" ({len(values)}/{len(rows)} runs)"
        parts.append(f"{name} {np.median(values):.1f}{note}")
    return " · ".join(parts)


def _mb(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}"


def _method_table(result: dict, info: dict) -> list[str]:
    lines = ["| method | frames x repeats | median ms | p90 ms | peak MB (tracemalloc) | max RSS growth MB "
             "(VmHWM) | max RSS growth MB (getrusage) | per-stage medians (ms) |", "|---|---|---:|---:|---:|---:|---:|---|"]
    for method, rows in result["runs"].items():
        if not rows:
            continue
        s = _stats([r["wall_ms"] for r in rows])
        frames = sorted({r["frame"] for r in rows})
        repeats = len(rows) // len(frames)
        mem = result["memory"].get("robust" if method == "frame" else method)
        trace = None if mem is None else max(mem["tracemalloc_mb"])
        hwm = None if mem is None or None in mem["hwm_delta_mb"] else max(mem["hwm_delta_mb"])
        rus = None if mem is None else max(mem["getrusage_delta_mb"])
        mem_note = "" if mem is None or method == "frame" else f" (frames {','.join(map(str, mem['frames']))})"
        lines.append(f"| {LABELS[method]} | {len(frames)} x {repeats} | {s['median']:.1f} | {s['p90']:.1f} | "
                     f"{'-' if method == 'frame' else _mb(trace)}{mem_note} | {'-' if method == 'frame' else _mb(hwm)} | "
                     f"{'-' if method == 'frame' else _mb(rus)} "
                     f"| {_stage_medians(rows)} |")
    return lines


def _per_frame(result: dict, info: dict) -> list[str]:
    import numpy as np

    head = ["| frame | kind | points | truth | robust | paper | reference | robust ms (median / max) | "
            "paper ms (median) | reference ms | speed-up |", "|---|---|---:|---|---|---|---|---:|---:|---:|---:|"]
    lines = []
    for f in info["frames"]:
        i = f["index"]
        cells = []
        for method in ("robust", "paper", "reference"):
            rows = [r for r in result["runs"][method] if r["frame"] == i]
            cells.append("-" if not rows else f"{rows[0]['status']} / {rows[0]['type']} / {rows[0]['height_cm']:.2f} cm")
        robust = [r["wall_ms"] for r in result["runs"]["robust"] if r["frame"] == i]
        paper = [r["wall_ms"] for r in result["runs"]["paper"] if r["frame"] == i]
        ref = [r["wall_ms"] for r in result["runs"]["reference"] if r["frame"] == i]
        pm = float(np.median(paper)) if paper else None
        rm = float(np.median(ref)) if ref else None
        truth = f["truth"]
        tcell = f"{truth.get('anomaly_type', '?')} {float(truth.get('true_height_cm', 0.0)):.2f} cm"
        robust_ms = f"{np.median(robust):.1f} / {max(robust):.1f}" if robust else "-"
        lines.append(f"| {i} | {f['kind']} | {f['points']} | {tcell} | {cells[0]} | {cells[1]} | {cells[2]} | "
                     f"{robust_ms} | {'-' if pm is None else f'{pm:.0f}'} | {'-' if rm is None else f'{rm:.0f}'} | "
                     f"{'-' if pm is None or rm is None else f'{rm / pm:.1f}x'} |")
    return head + lines


def decision_check(result: dict) -> tuple[bool, list[str]]:
    """Paper vs reference on the frames both ran: same status and type, heights within 1 mm."""
    ok, lines = True, []
    for ref in result["runs"]["reference"]:
        paper = next(r for r in result["runs"]["paper"] if r["frame"] == ref["frame"])
        dh = abs(paper["height_cm"] - ref["height_cm"])
        same = paper["status"] == ref["status"] and paper["type"] == ref["type"] and dh <= 0.1
        ok &= same
        lines.append(f"frame {ref['frame']}: paper {paper['status']}/{paper['type']}/{paper['height_cm']:.4f} cm "
                     f"({paper['objects']} clusters {paper['object_points']}), reference {ref['status']}/{ref['type']}/"
                     f"{ref['height_cm']:.4f} cm ({ref['objects']} clusters {ref['object_points']}), "
                     f"|dh| = {dh * 10:.3f} mm -> {'same' if same else 'DIFFERENT'}")
    return ok, lines


def _speedup(result: dict) -> str:
    import numpy as np

    refs = result["runs"]["reference"]
    if not refs:
        return "no reference runs"
    paper_ms = sum(float(np.median([r["wall_ms"] for r in result["runs"]["paper"] if r["frame"] == x["frame"]]))
                   for x in refs)
    ref_ms = sum(x["wall_ms"] for x in refs)
    db_p = sum(float(np.median([r["stages"].get("dbscan", 0.0) for r in result["runs"]["paper"]
                                if r["frame"] == x["frame"]])) for x in refs)
    db_r = sum(x["stages"].get("dbscan", 0.0) for x in refs)
    return (f"on the {len(refs)} reference frame(s): whole inspection {ref_ms:.0f} ms vs {paper_ms:.0f} ms -> "
            f"**{ref_ms / paper_ms:.1f}x**; DBSCAN stage {db_r:.0f} ms vs {db_p:.0f} ms -> "
            f"{(db_r / db_p if db_p else float('nan')):.0f}x")


def _met(value: float, target: float) -> str:
    return "yes" if value < target else "**no**"


def _targets(results: dict) -> list[str]:
    settings = [s for s in ("one", "all") if s in results]
    head = "| target (issue) | " + " | ".join(SETTINGS[s] for s in settings) + " |"
    lines = [head, "|---|" + "---|" * len(settings)]

    def row(name, target, getter, unit, fmt="{:.1f}"):
        cells = []
        for s in settings:
            value = getter(results[s])
            cells.append("-" if value is None else f"{fmt.format(value)} {unit} ({_met(value, target)})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")

    def med(method):
        return lambda r: _stats([x["wall_ms"] for x in r["runs"][method]])["median"] if r["runs"][method] else None

    def peak(method, key):
        def get(r):
            m = r["memory"].get(method)
            if m is None:
                return None
            if key == "trace":
                return max(m["tracemalloc_mb"])
            values = m["hwm_delta_mb"] if key == "hwm" else m["getrusage_delta_mb"]
            return None if None in values else max(values)
        return get

    row("default method (robust) median < 33 ms (one core)", TARGETS["robust_ms"], med("robust"), "ms")
    row("--method paper median < 1 s", TARGETS["paper_ms"], med("paper"), "ms", "{:.0f}")
    for method in ("robust", "paper"):
        row(f"peak memory < 300 MB per frame, {method}: tracemalloc", TARGETS["peak_mb"], peak(method, "trace"), "MB", "{:.0f}")
        row(f"peak memory < 300 MB per frame, {method}: max RSS growth (VmHWM)", TARGETS["peak_mb"], peak(method, "hwm"), "MB", "{:.0f}")
        row(f"peak memory < 300 MB per frame, {method}: max RSS growth (getrusage)", TARGETS["peak_mb"], peak(method, "rus"), "MB", "{:.0f}")
    row("binary PLY read (307,200 points) < 20 ms", TARGETS["ply_read_ms"],
        lambda r: r["reads"]["binary PLY (read_cloud)"]["median"], "ms")
    for name in ("manholescan --version", "manholescan inspect --help", 'python -c "import manholescan.pipeline"'):
        row(f"cold start `{name}` < 1.5 s (median)", TARGETS["cold_s"], lambda r, n=name: r["cold"][n]["median"], "s", "{:.2f}")
    return lines


def write_report(results: dict, info: dict, args: argparse.Namespace, meta: dict) -> str:
    import numpy as np
    import scipy
    import sklearn

    lines = ["# Per-frame performance", "",
             f"Written by `python benchmarks/bench_frame.py{' --quick' if args.quick else ''}` "
             f"({args.frames} frame(s), {args.repeats} repeat(s) for robust, {args.paper_repeats} for paper, "
             f"reference on at most {args.reference_frames} frame(s) once) on {time.strftime('%Y-%m-%d %H:%M')}, "
             f"whole run {meta['wall_s']:.0f} s." + (" **Quick run: the numbers mean nothing.**" if args.quick else ""),
             "",
             f"Frames: {len(info['frames'])} simulated {info['width']}x{info['height']} structured-light frames "
             f"(seed {SEED}, the simulator's default camera: 1 m high, pitch 75 deg, noise on, so each frame has "
             f"fewer than {info['width'] * info['height']:,} valid points: dropout, shadow). Times are wall time "
             "of `inspect_cloud(Cloud(points), config)` on points already in memory (file reading excluded, "
             "timed apart below); the report's stage timings beside them. Median and p90 are over all runs "
             "(frames x repeats). Memory: one fresh process per method (imports done, frames loaded), the highest "
             "over the frames listed of: the peak of `tracemalloc` (NumPy and Python allocations; scipy's k-d "
             "trees allocate outside it), and the growth of the max RSS over the RSS before the call, read "
             "from /proc/self/status VmHWM (reset before each call through /proc/self/clear_refs) and from "
             "`resource.getrusage` ru_maxrss (a lifetime high-water mark: it only shows growth beyond every "
             "earlier peak, including the imports', so it reads low or 0 for small inspections). tracemalloc does "
             "not see memory that compiled code allocates itself (scipy's k-d trees, scikit-learn's neighbour "
             "lists), so for the reference only the RSS figures are right. Stage \"outside run_method\" is "
             "`inspect_cloud`'s own work around the method (building the report and the output cloud). Each "
             "timing process first calls `manholescan.keep_freed_memory()`, as the command line and the batch "
             "workers do (glibc keeps freed memory for the next frame instead of faulting in new pages: "
             f"{'done' if all(r.get('keep_freed_memory') for r in results.values() if isinstance(r, dict)) else 'not available here'}).",
             "",
             "The reference is `benchmarks/reference_paper.py`: the same stage functions as `--method paper` "
             f"but scikit-learn's `DBSCAN(eps=cover_diameter/3, min_samples=dbscan_min_points)` on the full "
             f"off-plane set. It needs seconds and gigabytes on a frame with a big off-plane set, so it runs "
             f"on at most {args.reference_frames} frame(s) (those with an object), once each, and its memory is "
             "measured on the first of them only.",
             "",
             "## Machine", "",
             f"- CPU: {_cpu_model()}; {os.cpu_count()} logical cores "
             f"(affinity {len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else '?'})",
             f"- Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
             f"scikit-learn {sklearn.__version__}, {platform.platform()}",
             f"- OPENBLAS_CORETYPE: {os.environ.get('OPENBLAS_CORETYPE', 'not set')}",
             f"- load average (1, 5, 15 min) at the start {meta['load_start']}, at the end {meta['load_end']} "
             f"(`uptime`: {meta['uptime']}); other benchmarks may have been running on this 2-core machine "
             "at the same time, so the medians can be pessimistic",
             ""]
    for setting, result in results.items():
        pools = ", ".join(f"{p['api']} {p['version']} {p['threads']} thread(s)" for p in result["threadpools"]) or "?"
        lines += [f"## {SETTINGS[setting]}", "",
                  f"Thread variables: {', '.join(f'{k}={v}' for k, v in result['env'].items() if v) or 'none set'}; "
                  f"thread pools seen: {pools}. Load average {result['load_start']} -> {result['load_end']}.", ""]
        lines += _method_table(result, info) + [""]
        lines += ["Per frame (decision of the first run: status / type / height; speed-up = reference / paper):", ""]
        lines += _per_frame(result, info) + [""]
        lines += [f"Speed-up of `--method paper` over the reference, {_speedup(result)}.", ""]
        ok, check = decision_check(result)
        lines += [f"Decision check paper vs reference: **{'all the same' if ok else 'DIFFERENCES'}**", ""]
        lines += [f"- {c}" for c in check] + [""]
        lines += ["| file read | points | median ms | p90 ms |", "|---|---:|---:|---:|"]
        for name, r in result["reads"].items():
            if not name.startswith("_"):
                lines.append(f"| {name} | {r['points']} | {r['median']:.1f} | {r['p90']:.1f} |")
        sizes = result["reads"]["_sizes"]
        lines += ["", f"(PLY {sizes['ply_bytes'] / 2**20:.1f} MiB, float32 coordinates like the data set's; "
                      f"PNG {sizes['png_bytes'] / 2**20:.2f} MiB; {args.read_repeats} reads each after a warm-up.)", ""]
        lines += ["| cold start (subprocess wall time) | first s | median s | max s |", "|---|---:|---:|---:|"]
        for name, r in result["cold"].items():
            lines.append(f"| `{name}` | {r['first_s']:.2f} | {r['median']:.2f} | {r['max']:.2f} |")
        lines += ["", "(The file cache is warm: these are interpreter + import times, not a first boot.)", ""]
    lines += ["## Targets from the issue", ""] + _targets(results) + [""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------- profile
def profile_main(args: argparse.Namespace) -> int:
    import cProfile
    import pstats

    data = Path(tempfile.mkdtemp(prefix="bench_frame_"))
    info = make_frames(data, ("cover_sunk",))
    _, points, raws = load_frames(data)
    for method in ("robust", "paper"):
        run = _runner(method, info["intrinsics"])
        run(points[0], raws[0])  # warm-up
        prof = cProfile.Profile()
        prof.enable()
        run(points[0], raws[0])
        prof.disable()
        print(f"\n==== {method}: cover_sunk frame, top {args.profile_top} cumulative ====")
        pstats.Stats(prof).sort_stats("cumulative").print_stats(args.profile_top)
    return 0


# ------------------------------------------------------------------------------------------- main
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=10,
                        help="frames (kinds cycle: sunk, flush, road, box, raised, tilted, square, pothole, debris, bump)")
    parser.add_argument("--repeats", type=int, default=5, help="runs per frame of robust")
    parser.add_argument("--paper-repeats", type=int, default=2, help="runs per frame of --method paper")
    parser.add_argument("--reference-frames", type=int, default=3, help="frames of the reference (at most 3)")
    parser.add_argument("--read-repeats", type=int, default=10)
    parser.add_argument("--cold-repeats", type=int, default=3)
    parser.add_argument("--settings", nargs="+", choices=tuple(SETTINGS), default=None)
    parser.add_argument("--output", type=Path, default=HERE / "PERFORMANCE.md")
    parser.add_argument("--quick", action="store_true", help="2 frames once, one-core setting only (for a test)")
    parser.add_argument("--profile", action="store_true", help="print cProfile top entries of robust and paper")
    parser.add_argument("--profile-top", type=int, default=10)
    parser.add_argument("--_worker", choices=tuple(SETTINGS), help=argparse.SUPPRESS)
    parser.add_argument("--_memory", help=argparse.SUPPRESS)
    parser.add_argument("--data", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--mem-frames", default="0", help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.quick:
        args.frames, args.repeats, args.paper_repeats, args.reference_frames = len(QUICK_KINDS), 1, 1, 1
        args.read_repeats, args.cold_repeats = 3, 1
        args.settings = args.settings or ["one"]
    args.settings = args.settings or ["one", "all"]
    args.reference_frames = max(0, min(3, args.reference_frames))
    if args.frames < 1 or args.repeats < 1 or args.paper_repeats < 1:
        parser.error("--frames, --repeats and --paper-repeats must be at least 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args._memory:
        return memory_main(args)
    if args._worker:
        return worker_main(args)
    if args.profile:
        return profile_main(args)
    start = time.perf_counter()
    meta = {"load_start": _loadavg()}
    kinds = QUICK_KINDS if args.quick else tuple(KINDS[i % len(KINDS)] for i in range(args.frames))
    with tempfile.TemporaryDirectory(prefix="bench_frame_") as tmp:
        data = Path(tmp)
        _progress(f"simulating {len(kinds)} frame(s): {', '.join(kinds)}")
        info = make_frames(data, kinds)
        results = {}
        for setting in args.settings:
            out = data / f"result_{setting}.json"
            cmd = [sys.executable, str(Path(__file__).resolve()), "--_worker", setting, "--data", str(data),
                   "--out", str(out), "--repeats", str(args.repeats), "--paper-repeats", str(args.paper_repeats),
                   "--reference-frames", str(args.reference_frames), "--read-repeats", str(args.read_repeats),
                   "--cold-repeats", str(args.cold_repeats)] + (["--quick"] if args.quick else [])
            _progress(f"setting {SETTINGS[setting]}: worker subprocess")
            subprocess.run(cmd, check=True, env=_env(setting))
            results[setting] = json.loads(out.read_text(encoding="utf-8"))
    meta["load_end"] = _loadavg()
    meta["uptime"] = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip() or "?"
    meta["wall_s"] = time.perf_counter() - start
    text = write_report(results, info, args, meta)
    args.output.write_text(text, encoding="utf-8")
    print(text)
    print(f"\nwrote {args.output}", file=sys.stderr)
    ok = all(decision_check(r)[0] for r in results.values())
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
