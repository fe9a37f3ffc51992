"""Two versions of the code on the same frames, counted in instructions: repeatable where wall time is not.

    git worktree add /tmp/old <commit>
    python benchmarks/ab_instructions.py /tmp/old/src src [--frames 10] [--method robust] [--jobs 2]

Wall time on a shared machine drifts by 10-30 % between runs (``benchmarks/ab_frame.py`` alternates the
two trees to compare them at all). Instructions do not: each frame's inspection is run under valgrind's
cachegrind (``--cache-sim=no``: it counts instructions, 30-50x slower than native), once with one
inspection and once with two after the same imports and loading, and the difference is one inspection's
instructions, whatever else the machine is doing. Needs ``valgrind`` on the PATH (a system package; not
a dependency of manholescan). Instructions are not seconds: memory-bound steps (the per-point passes)
cost more time per instruction than the per-cell ones, so a change's time is confirmed with ab_frame.py.
Frames: ``bench_frame.make_frames``, its ten kinds or the first ``--frames``.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_frame import ab_frames, tree_env, trees_ok

CHILD = """
import sys
import numpy as np
from manholescan import Config
from manholescan.io import Cloud
from manholescan.pipeline import inspect_cloud
frames, index, runs, method = np.load(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
cloud, cfg = Cloud(frames[f"points_{index}"]), Config(method=method)
for _ in range(runs):
    inspect_cloud(cloud, cfg)
"""


def instructions(src: Path, frames: Path, index: int, runs: int, method: str) -> int:
    """Instructions of one process that loads the frames and inspects frame ``index`` ``runs`` times."""
    done = subprocess.run(["valgrind", "--tool=cachegrind", "--cache-sim=no", "--cachegrind-out-file=/dev/null",
                           sys.executable, "-c", CHILD, str(frames), str(index), str(runs), method],
                          env=tree_env(src), capture_output=True, text=True, check=True)
    found = re.search(r"I\s+refs:\s+([\d,]+)", done.stderr)
    if found is None:
        raise RuntimeError(f"no instruction count in valgrind's output: {done.stderr[-300:]}")
    return int(found.group(1).replace(",", ""))


def per_inspection(src: Path, frames: Path, index: int, method: str) -> int:
    """One inspection's instructions: two inspections less one (the imports, the loading and the first run's
    one-off work cancel out)."""
    return instructions(src, frames, index, 2, method) - instructions(src, frames, index, 1, method)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("old", type=Path, help="the old tree's src folder")
    parser.add_argument("new", type=Path, help="the new tree's src folder")
    parser.add_argument("--frames", type=int, default=10, help="how many of bench_frame's frame kinds (10: all)")
    parser.add_argument("--method", default="robust")
    parser.add_argument("--jobs", type=int, default=2, help="valgrind processes at once")
    args = parser.parse_args(argv)
    if shutil.which("valgrind") is None:
        print("ab_instructions: valgrind is not on the PATH (install it, e.g. apt-get install valgrind)",
              file=sys.stderr)
        return 2
    if not trees_ok("ab_instructions", (args.old, args.new)):
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        info, frames = ab_frames(Path(tmp), args.frames)
        jobs = [(tree, f["index"]) for f in info["frames"] for tree in (args.old, args.new)]
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            counts = list(pool.map(lambda job: per_inspection(job[0], frames, job[1], args.method), jobs))
    print("| frame | old (M instructions) | new (M instructions) | change |")
    print("|---|---:|---:|---:|")
    for f, old, new in zip(info["frames"], counts[0::2], counts[1::2]):
        print(f"| {f['kind']} | {old / 1e6:.0f} | {new / 1e6:.0f} | {100.0 * (new - old) / old:+.1f} % |")
    print(f"\ninstructions per inspection (valgrind cachegrind), one core, --method {args.method}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
