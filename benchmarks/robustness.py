"""How the robust method holds up when a scan is not what the simulator writes: the same scenes, perturbed.

    python benchmarks/robustness.py [--n 100] [--seed 2024] [--output benchmarks/ROBUSTNESS.md]

Scenes ``0..n-1`` of the standard benchmark's generator (seed 2024, its catalogue mix) are rendered in
memory and inspected as they are and after each perturbation a field scan brings (below). Each row
compares the perturbed run with the unperturbed one on the same scenes (same type, same status, height
change) and with the truth (type right, normal may be None; status right). Perturbations draw from
their own seeded generator, so a run is reproducible.

* ``shuffled``: the points in another order (an unorganised cloud: a LAS tile, a merged scan).
* ``voxel 1 cm``: voxel-centroid downsampled at 1 cm (a cloud already thinned by another tool).
* ``20 % of the points``: a random fifth kept (a sparser sensor, or a decimated export).
* ``lid unseen 30 %`` / ``50 %``: a disc of no depth over that share of a cover's lid, off its centre
  (a wet or specular lid returns nothing there); covers only.
* ``cropped to the cover``: only the points within the lid's radius + 32 cm of its centre (a region of
  interest cut out around the cover); covers only.
* ``no-depth rows at (0, 0, 0)``: a fifth more rows at the sensor's origin (an organised export).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from manholescan import Config
from manholescan.benchmark import BENCHMARK_SEED
from manholescan.evaluate import evaluate
from manholescan.filters.voxel import voxel_downsample
from manholescan.io import Cloud
from manholescan.pipeline import inspect_cloud
from manholescan.simulate.dataset import kind_of_scene, simulate_scene

HERE = Path(__file__).resolve().parent

COVERS = ("manhole_cover", "square_cover")


def lid_unseen(points: np.ndarray, truth: dict, share: float, rng: np.random.Generator) -> np.ndarray | None:
    """The points less a disc over ``share`` of the lid's area, centred 0.4 lid radii off the lid's centre."""
    if truth["anomaly_type"] not in COVERS:
        return None
    centre = np.array([truth["cover_cx_m"], truth["cover_cy_m"], truth["cover_cz_m"]])
    radius = float(truth["radius_m"])
    area = np.pi * radius**2 if truth["anomaly_type"] == "manhole_cover" else float(truth["side_m"]) ** 2
    angle = rng.uniform(0.0, 2 * np.pi)
    middle = centre + 0.4 * radius * np.array([np.cos(angle), np.sin(angle), 0.0])
    return points[np.linalg.norm(points - middle, axis=1) > np.sqrt(share * area / np.pi)]


def cropped(points: np.ndarray, truth: dict) -> np.ndarray | None:
    """The points within the lid's radius + 32 cm of its centre (camera x and y)."""
    if truth["anomaly_type"] not in COVERS:
        return None
    centre = np.array([truth["cover_cx_m"], truth["cover_cy_m"]])
    reach = float(truth["radius_m"]) * (np.sqrt(2.0) if truth["anomaly_type"] == "square_cover" else 1.0) + 0.32
    return points[(np.abs(points[:, :2] - centre) <= reach).all(axis=1)]


PERTURBATIONS = {
    "shuffled": lambda p, t, rng: p[rng.permutation(len(p))],
    "voxel 1 cm": lambda p, t, rng: voxel_downsample(p, 0.01)[0],
    "20 % of the points": lambda p, t, rng: p[rng.random(len(p)) < 0.2],
    "lid unseen 30 %": lambda p, t, rng: lid_unseen(p, t, 0.3, rng),
    "lid unseen 50 %": lambda p, t, rng: lid_unseen(p, t, 0.5, rng),
    "cropped to the cover": lambda p, t, rng: cropped(p, t),
    "no-depth rows at (0, 0, 0)": lambda p, t, rng: np.vstack([p, np.zeros((len(p) // 5, 3))]),
}


def right(truth: dict, report) -> tuple[bool, bool]:
    """(type right, status right) as the benchmark scores them (``evaluate``: square covers count as covers,
    ``none`` is accepted for a normal scene)."""
    name = "scan.ply"
    score = evaluate([{"file": name, "anomaly_type": truth["anomaly_type"],
                       "true_height_cm": str(truth["true_height_cm"]), "abnormal": str(truth["abnormal"])}],
                     [{"file": name, "status": report.status, "anomaly_type": report.anomaly_type,
                       "height_cm": str(report.height_cm)}]).scores[0]
    return score.type_correct_paper, score.status_correct


def run(n: int, seed: int) -> tuple[dict, list[str], float]:
    """Per perturbation, one row per scene it applies to: (same type, same status, |dh| m, type right, status right);
    and a line per scan whose type or status changed, or whose height moved by over 2 mm."""
    cfg = Config()
    rows: dict[str, list[tuple[bool, bool, float, bool, bool]]] = {"as simulated": []}
    changes: list[str] = []
    rng = np.random.default_rng([seed, 77])
    start = time.perf_counter()
    for index in range(n):
        kind = kind_of_scene(index, seed)
        scene, camera, points, _ = simulate_scene(index, seed, kind=kind)
        truth = scene.truth(camera)
        base = inspect_cloud(Cloud(points), cfg).report
        rows["as simulated"].append((True, True, 0.0, *right(truth, base)))
        for name, perturb in PERTURBATIONS.items():
            changed = perturb(points, truth, rng)
            if changed is None:
                continue
            report = inspect_cloud(Cloud(changed), cfg).report
            if (report.anomaly_type, report.status) != (base.anomaly_type, base.status) or \
                    abs(report.height_cm - base.height_cm) > 0.2:
                changes.append(f"{scene.name} ({kind}, {truth['true_height_cm']:.2f} cm), {name}: "
                               f"{base.anomaly_type} {base.status} {base.height_cm:.2f} cm -> "
                               f"{report.anomaly_type} {report.status} {report.height_cm:.2f} cm")
            rows.setdefault(name, []).append((
                report.anomaly_type == base.anomaly_type, report.status == base.status,
                abs(report.height_cm - base.height_cm) / 100.0, *right(truth, report),
            ))
    return rows, changes, time.perf_counter() - start


def markdown(rows: dict, changes: list[str], n: int, seed: int, seconds: float) -> str:
    lines = [
        "# Robustness: the same scenes, perturbed as field scans are",
        "",
        (f"Written by `python benchmarks/robustness.py --n {n} --seed {seed}` ({seconds:.0f} s, one process): scenes "
         f"0-{n - 1} of the standard benchmark's generator (seed {seed}), `--method robust`. \"Same\" compares "
         "each perturbed scan with the unperturbed one; \"right\" compares it with the truth (type: square covers "
         "count as covers, `none` accepted for a normal scene). Perturbations are described in the script's "
         "docstring."),
        "",
        "| scan | scenes | same type | same status | height change, median / max (mm) | type right | status right |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, values in rows.items():
        same_type, same_status, dh, right_type, right_status = (np.array(v) for v in zip(*values))
        lines.append(f"| {name} | {len(values)} | {same_type.mean():.0%} | {same_status.mean():.0%} | "
                     f"{1000 * np.median(dh):.2f} / {1000 * dh.max():.2f} | {right_type.mean():.0%} | "
                     f"{right_status.mean():.0%} |")
    lines += ["", "Scans whose type or status changed, or whose height moved by over 2 mm:", ""]
    lines += [f"* {line}" for line in changes] or ["none"]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=100, help="scenes (default 100)")
    parser.add_argument("--seed", type=int, default=BENCHMARK_SEED)
    parser.add_argument("--output", type=Path, default=HERE / "ROBUSTNESS.md")
    args = parser.parse_args(argv)
    if args.n < 1:
        print("robustness: --n must be at least 1", file=sys.stderr)
        return 2
    rows, changes, seconds = run(args.n, args.seed)
    text = markdown(rows, changes, args.n, args.seed, seconds)
    args.output.write_text(text, encoding="utf-8")
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
