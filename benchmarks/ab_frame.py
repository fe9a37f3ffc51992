"""Two versions of the code on the same frames, in one run: per-frame time of ``inspect_cloud``, one core.

    git worktree add /tmp/old <commit>
    python benchmarks/ab_frame.py /tmp/old/src src [--repeats 15] [--rounds 2] [--method robust] [--frames 10]

Timings on a shared machine drift between runs; a change is measured as old against new on the same
frames (``bench_frame.make_frames``: its ten kinds, or the first ``--frames``), the two alternating in fresh
one-core subprocesses (OMP/OPENBLAS/MKL_NUM_THREADS=1), ``--rounds`` times each. Each frame's figure
is the minimum over ``--repeats`` runs (the least disturbed one); the table gives every round's.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_frame import ab_frames, tree_env, trees_ok

CHILD = """
import json, sys, time
import numpy as np
from manholescan import Config
from manholescan.io import Cloud
from manholescan.pipeline import inspect_cloud
frames, repeats, method = np.load(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
cfg, out, i = Config(method=method), [], 0
while f"points_{i}" in frames:
    cloud = Cloud(frames[f"points_{i}"])
    inspect_cloud(cloud, cfg)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        report = inspect_cloud(cloud, cfg).report
        times.append(time.perf_counter() - t)
    out.append([round(min(times) * 1000, 1), report.anomaly_type, round(report.height_cm, 2)])
    i += 1
print(json.dumps(out))
"""


def run_tree(src: Path, frames: Path, repeats: int, method: str) -> list:
    """One subprocess on one source tree: [ms, type, height_cm] per frame."""
    done = subprocess.run([sys.executable, "-c", CHILD, str(frames), str(repeats), method], env=tree_env(src),
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("old", type=Path, help="the old tree's src folder")
    parser.add_argument("new", type=Path, help="the new tree's src folder")
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--method", default="robust")
    parser.add_argument("--frames", type=int, default=10, help="how many of bench_frame's frame kinds (10: all)")
    args = parser.parse_args(argv)
    if not trees_ok("ab_frame", (args.old, args.new)):
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        info, frames = ab_frames(Path(tmp), args.frames)
        rows = {"old": [], "new": []}
        for _ in range(args.rounds):
            for name, src in (("old", args.old), ("new", args.new)):
                rows[name].append(run_tree(src, frames, args.repeats, args.method))
    kinds = [f["kind"] for f in info["frames"]]
    print(f"| frame | {' | '.join(f'old #{r + 1}' for r in range(args.rounds))} | "
          f"{' | '.join(f'new #{r + 1}' for r in range(args.rounds))} | result old -> new |")
    print("|---|" + "---:|" * (2 * args.rounds) + "---|")
    for i, kind in enumerate(kinds):
        old = [f"{r[i][0]:.1f}" for r in rows["old"]]
        new = [f"{r[i][0]:.1f}" for r in rows["new"]]
        a, b = rows["old"][0][i], rows["new"][0][i]
        print(f"| {kind} | {' | '.join(old)} | {' | '.join(new)} | {a[1]} {a[2]} -> {b[1]} {b[2]} |")
    print(f"\nms per inspection, minimum of {args.repeats} runs, one core, --method {args.method}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
