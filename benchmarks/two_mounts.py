"""One cover seen from two camera mounts: how far apart the two heights are (the issue's 2 mm target).

    python benchmarks/two_mounts.py [--draws 10] [--output benchmarks/TWO_MOUNTS.md]

For each case (a circular or square lid, sunk or raised, on a flat road or one undulating by 4 mm) and
each draw (the scene generator's seed 0..draws-1), the same scene is rendered from a low mount (0.9 m,
pitch 65 deg, roll 1 deg) and a high one (1.25 m, pitch 85 deg, roll -2 deg), the cover and the road's
undulation moved together under the second camera's aim (as
``tests/robust/test_robust_geometry.py::test_one_cover_seen_from_two_mounts_gives_heights_within_2_mm``
does for draw 5), and inspected with ``--method robust``. Per case: the largest difference between the
two heights, the draws over 2 mm, the largest error against the truth, and how often the error lies
within the height uncertainty the report gives. Depth noise is seeded (1), so a run is reproducible.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from manholescan import Config
from manholescan.methods.robust import run_robust
from manholescan.simulate import Camera, simulate_points
from manholescan.simulate.catalogue import make_scene
from manholescan.simulate.scene import aim_point

LOW = Camera(height_m=0.9, pitch_deg=65.0, roll_deg=1.0)
HIGH = Camera(height_m=1.25, pitch_deg=85.0, roll_deg=-2.0)
#: (kind, lid offset m, undulation amplitude m): the test's six cases
CASES = (("cover", -0.035, 0.0), ("cover", 0.02, 0.0), ("cover", -0.035, 0.004), ("cover", 0.02, 0.004),
         ("square_cover", -0.035, 0.004), ("square_cover", 0.02, 0.004), ("square_cover", 0.02, 0.0))


def two_views(kind: str, offset_m: float, undulation_m: float, seed: int):
    """The scene as the low mount sees it and the same cover and road under the high mount's aim."""
    size = {"radius_m": 0.31} if kind == "cover" else {"side_m": 0.62}
    low = make_scene(kind, np.random.default_rng(seed), camera=LOW, offset_m=offset_m,
                     undulation_amplitude_m=undulation_m, **size)
    (ax, ay), (bx, by) = aim_point(LOW, low), aim_point(HIGH, low)
    ox, oy = low.undulation_origin_xy
    high = replace(low, obj=low.obj.moved(bx - ax, by - ay), camera=HIGH,
                   undulation_origin_xy=(ox + bx - ax, oy + by - ay))
    return low, high


def measure(scene, cfg: Config) -> tuple[float, float] | None:
    """(height m, uncertainty m) of the first cover found, None when none is."""
    result = run_robust(simulate_points(scene, rng=np.random.default_rng(1))[0], cfg)
    cover = next((o for o in result.objects if o.type == "manhole_cover"), None)
    return None if cover is None else (cover.height_m, cover.uncertainty_m or 0.0)


def table(draws: int) -> str:
    cfg = Config(method="robust")
    head = ("| lid | offset | road undulation | draws | max difference (mm) | draws over 2 mm | max error (mm) | "
            "errors within the uncertainty |")
    lines = [head, "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for kind, offset, undulation in CASES:
        differences, errors, covered, missed = [], [], 0, 0
        for seed in range(draws):
            views = two_views(kind, offset, undulation, seed)
            truth = views[0].truth()["true_height_cm"] / 100
            found = [measure(v, cfg) for v in views]
            if any(f is None for f in found):
                missed += 1
                continue
            differences.append(abs(found[0][0] - found[1][0]))
            for height, uncertainty in found:
                errors.append(abs(height - truth))
                covered += errors[-1] <= uncertainty
        name = "circle" if kind == "cover" else "square"
        if not differences:
            lines.append(f"| {name} | {100 * offset:+.1f} cm | {1000 * undulation:.0f} mm | {draws} | - | - | - | "
                         f"no cover found ({missed}) |")
            continue
        d, e = 1000 * np.array(differences), 1000 * np.array(errors)
        found_note = f" ({missed} without a cover)" if missed else ""
        lines.append(f"| {name} | {100 * offset:+.1f} cm | {1000 * undulation:.0f} mm | {len(d)}{found_note} | "
                     f"{d.max():.2f} | {(d > 2).sum()} | {e.max():.2f} | {covered}/{len(e)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=10)
    parser.add_argument("--output", type=Path, default=None, help="also write the table to this file")
    args = parser.parse_args(argv)
    if args.draws < 1:
        print("two_mounts: --draws must be at least 1", file=sys.stderr)
        return 2
    text = (f"Written by `python benchmarks/two_mounts.py --draws {args.draws}`: one cover from a low mount "
            f"(0.9 m, pitch 65) and a high one (1.25 m, pitch 85), `--method robust`.\n\n{table(args.draws)}\n")
    print(text, end="")
    if args.output is not None:
        args.output.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
