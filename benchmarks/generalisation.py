"""Generalisation check: the methods on scenes from *another* sensor model and *another* scene mix.

    PYTHONPATH=src python benchmarks/generalisation.py [--n 150] [--seed 7] [--paper-every 3]
        [--work benchmarks/.work/generalisation] [--out benchmarks/GENERALISATION.md]
        [--ablate scene_0003 scene_0010 ...] [--without radial ...] [--reuse]

The standard benchmark (``paper_benchmark.py``) scores the methods on the project's own simulator, on
which ``robust`` was developed. This script simulates a seeded set (default 150 scenes, seed 7) that
differs in both of the ways unseen data will:

* **another noise model** (``OtherSensorNoise`` below; nothing in ``manholescan.simulate`` changed):
  the effects our ``DepthNoise`` does not model (docs/simulator.md, "Not modelled"), parameters drawn
  per scene (``draw_noise``);
* **another scene mix and camera** (``draw_camera``, ``draw_scene``): other resolutions, mount heights
  and pitches, cover radii 0.22-0.45 m, covers without a gap, wide frames, frame offsets to +-6 mm,
  another proportion of kinds (``GEN_MIX``).

The truth is the simulator's own (``Scene.truth``), written with ``simulate.dataset``'s columns, so
``manholescan.evaluate`` scores it. ``robust`` runs on every scene, ``paper`` on every
``--paper-every``-th (it takes 1-5 s per scan), both with the project's batch runner and one worker.
``--ablate`` re-renders the named scenes once per noise effect with that effect switched off (same
scene, same seeds otherwise) and runs ``robust`` on each, to tell which effect causes which failure;
``--without EFFECT ...`` does so for the whole set, one effect at a time, and prints the side-by-side
figures and the cover geometry beside the set as it is (how much of the error each effect makes; about
1.5 min per effect).

Run time on the project's 2-core machine with one worker: simulating 150 scenes about 1.5 min,
robust about 15 s, paper on 50 scenes about 3-4 min, an ablation of 10 scenes about 1 min. The
scenes stay in ``--work`` (git-ignored); ``--reuse`` keeps existing ones and existing results.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import platform
import sys
import time
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
from scipy import ndimage

HERE = Path(__file__).resolve().parent
DATASET_VERSION = "gen-1"  #: bump when the generator changes, so a stale set is simulated again

#: the kinds in another proportion than the simulator's DEFAULT_MIX (more flush covers, partial covers
#: and other objects, fewer sunk covers and bare roads)
GEN_MIX: dict[str, float] = {
    "cover_sunk": 0.14, "cover_raised": 0.10, "cover_tilted": 0.10, "cover_flush": 0.16,
    "cover_partial": 0.08, "square_cover": 0.08, "pothole": 0.08, "box": 0.06, "debris": 0.07,
    "speed_bump": 0.05, "road": 0.08,
}

#: (width, height, fx, probability): a Kinect/Astra-class VGA camera, a QVGA mode, a RealSense-class
#: wide 848 x 480 mode
RESOLUTIONS = ((640, 480, 570.0, 0.35), (320, 240, 285.0, 0.30), (848, 480, 600.0, 0.35))
HEIGHT_M = (0.6, 1.8)
PITCH_DEG = (50.0, 90.0)
ROLL_DEG = (-5.0, 5.0)


# -- the noise model ------------------------------------------------------------------------------
@dataclass(frozen=True)
class OtherSensorNoise:
    """A depth-noise model unlike ``DepthNoise``; each effect is off at 0 / False.

    Applied to the exact ray-cast depth in this order (sources after each):

    1. **Lateral noise** (``lateral_sigma_px``, 0.2-0.6 px): the depth of pixel (u, v) is the exact
       depth sampled at (u + du, v + dv), du, dv ~ N(0, sigma) (bilinear on a smooth surface, nearest
       across a depth step, so an edge is ragged rather than blended). Nguyen, Izadi & Lovell (2012)
       measured a lateral sigma of about 0.8-1 px on a Kinect v1, almost constant with depth; we stay
       below it because part of theirs is the edge smoothing of item 2.
    2. **Edge smoothing** (``edge_smooth_px``, 0.7-1.5 px): instead of flying pixels, the pixels within
       a few px of a depth step (> 1 cm) take a Gaussian-weighted mean of their valid neighbours, so a
       wall becomes a ramp 2-5 px wide (the correlation window of structured-light matching and the
       mixed pixels of ToF sensors: Mallick, Das & Majumdar 2014; Fankhauser et al. 2015, "jump edges").
    3. **Radial depth distortion** (``radial_k``, |k| <= 0.003): depth *= 1 + k r^2, r the distance from
       the principal point over the half-diagonal (1 at the corners): up to 3 mm at 1 m in the corners,
       a bowl or a dome. Khoshelham & Oude Elberink (2012) report systematic depth errors of a few mm
       growing towards the image edges of a Kinect v1; Fankhauser et al. (2015) a radial depth bias of
       a few mm on a Kinect v2.
    4. **Projector shadow** (``shadow_baseline_m``, 0 for a time-of-flight camera): the project's own
       ``shadow_mask`` (a structured-light or active-stereo camera only).
    5. **Correlated axial noise** (``sigma_a_m`` + ``sigma_b_m`` z^2, 0.5-1.2 mm + 0.8-2.0 mm/m^2):
       white noise smoothed by a Gaussian of ``corr_px`` (1-3 px sigma, i.e. over 2-6 px), rescaled to
       unit variance: neighbouring pixels err together, so averaging a cell of points reduces it far
       less than white noise. The constant-plus-quadratic law is Nguyen et al. (2012)
       (1.2 mm + 1.9 mm (z - 0.4)^2 on a Kinect v1); the spatial correlation comes from the matching
       window (Mallick et al. 2014) or the ToF's pixel binning / filtering.
    6. **Incidence angle** (``incidence``): sigma / cos(theta), capped at ``incidence_cap`` (3x), theta
       the angle between the ray and the surface normal from the exact depth image's local gradient
       (Nguyen et al. 2012: axial noise grows steeply beyond 60 deg; Fankhauser et al. 2015 for ToF).
    7. **Disparity quantisation** (``disparity_step_px``, 0 = none, or 1/16 or 1/8 px with
       ``quant_baseline_m`` 0.05 m, a RealSense-class stereo baseline): a ToF camera has none; an
       active-stereo camera quantises finer or coarser than the Kinect's 1/8 px with its 7.5 cm.
    8. **Dropout** (``dropout_fraction``, 0.3-1.5 %) and **large dropout patches** (``patches`` 2-6,
       radius ``patch_radius_px`` 10-40 px at 640 px width, scaled to the image width): dark, wet or
       specular patches where no depth returns (Mallick et al. 2014), larger than our 4-15 px blobs.
    9. **Sparse outliers** (``outlier_fraction``, 0.02-0.1 %), uniform in 0.3-3 m.

    ``sigma_at_1m_m`` (a + b, the axial sigma at 1 m, normal incidence) is what truth.csv records.
    """

    lateral_sigma_px: float = 0.4
    edge_smooth_px: float = 1.0
    edge_jump_m: float = 0.01
    radial_k: float = 0.0
    shadow_baseline_m: float = 0.05
    sigma_a_m: float = 0.0008
    sigma_b_m: float = 0.0015
    corr_px: float = 2.0
    incidence: bool = True
    incidence_cap: float = 3.0
    disparity_step_px: float = 0.0
    quant_baseline_m: float = 0.05
    dropout_fraction: float = 0.01
    patches: int = 3
    patch_radius_px: tuple[float, float] = (10.0, 40.0)
    outlier_fraction: float = 0.0005

    @property
    def sigma_at_1m_m(self) -> float:
        return float(self.sigma_a_m + self.sigma_b_m)

    def apply(self, depth_m: np.ndarray, camera, rng: np.random.Generator) -> np.ndarray:
        """Return the measured depth image (metres, 0 = no depth); every draw comes from ``rng``."""
        from manholescan.simulate.camera import shadow_mask

        exact = np.array(depth_m, dtype=np.float64, copy=True)
        exact[~np.isfinite(exact) | (exact < 0)] = 0.0
        h, w = exact.shape
        # the draws always happen, in this order, so switching one effect off leaves the others as they were
        d_lat = rng.standard_normal((2, h, w))
        white = rng.standard_normal((h, w))
        drop = rng.random((h, w))
        scale = w / 640.0
        pu, pv = rng.uniform(0, w, self.patches), rng.uniform(0, h, self.patches)
        pr = rng.uniform(*self.patch_radius_px, self.patches) * scale
        out_pick = rng.random((h, w))
        out_depth = rng.uniform(0.3, 3.0, (h, w))

        z = exact
        if self.lateral_sigma_px > 0:
            z = _lateral(exact, self.lateral_sigma_px * d_lat, self.edge_jump_m)
        if self.edge_smooth_px > 0:
            z = _smooth_edges(z, self.edge_smooth_px, self.edge_jump_m)
        valid = z > 0
        if self.radial_k != 0:
            v, u = np.mgrid[0:h, 0:w]
            r2 = (((u - camera.cx) ** 2 + (v - camera.cy) ** 2)
                  / ((w / 2.0) ** 2 + (h / 2.0) ** 2))
            z = np.where(valid, z * (1.0 + self.radial_k * r2), 0.0)
        if self.shadow_baseline_m > 0:
            z[shadow_mask(z, camera.fx * self.shadow_baseline_m)] = 0.0
            valid = z > 0
        sigma = self.sigma_a_m + self.sigma_b_m * z * z
        if self.incidence:
            sigma = sigma * _incidence_factor(exact, camera, self.incidence_cap)
        if self.corr_px > 0:
            field_ = ndimage.gaussian_filter(white, self.corr_px, mode="reflect")
            field_ /= max(float(field_.std()), 1e-12)
        else:
            field_ = white
        if self.sigma_a_m > 0 or self.sigma_b_m > 0:
            z = np.where(valid, z + sigma * field_, 0.0)
            valid &= z > 0
            z[~valid] = 0.0
        if self.disparity_step_px > 0:
            fb = camera.fx * self.quant_baseline_m
            step = self.disparity_step_px
            z[valid] = fb / np.maximum(np.round(fb / z[valid] / step) * step, step)
        if self.dropout_fraction > 0:
            z[drop < self.dropout_fraction] = 0.0
        if self.patches > 0:
            vv, uu = np.mgrid[0:h, 0:w]
            for u0, v0, r in zip(pu, pv, pr):
                z[(uu - u0) ** 2 + (vv - v0) ** 2 <= r * r] = 0.0
        if self.outlier_fraction > 0:
            pick = (out_pick < self.outlier_fraction) & (z > 0)
            z[pick] = out_depth[pick]
        return z


def _lateral(z: np.ndarray, duv: np.ndarray, jump_m: float) -> np.ndarray:
    """``z`` sampled at (u + du, v + dv): bilinear where the four corners agree within ``jump_m``, else nearest."""
    h, w = z.shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    us = np.clip(u + duv[0], 0, w - 1)
    vs = np.clip(v + duv[1], 0, h - 1)
    u0 = np.clip(np.floor(us).astype(int), 0, w - 2)
    v0 = np.clip(np.floor(vs).astype(int), 0, h - 2)
    fu, fv = us - u0, vs - v0
    c00, c01 = z[v0, u0], z[v0, u0 + 1]
    c10, c11 = z[v0 + 1, u0], z[v0 + 1, u0 + 1]
    corners = np.stack([c00, c01, c10, c11])
    smooth = (corners.min(axis=0) > 0) & (corners.max(axis=0) - corners.min(axis=0) <= jump_m)
    bilinear = (c00 * (1 - fu) * (1 - fv) + c01 * fu * (1 - fv) + c10 * (1 - fu) * fv + c11 * fu * fv)
    nearest = z[np.clip(np.rint(vs).astype(int), 0, h - 1), np.clip(np.rint(us).astype(int), 0, w - 1)]
    return np.where(smooth, bilinear, nearest)


def _smooth_edges(z: np.ndarray, sigma_px: float, jump_m: float) -> np.ndarray:
    """Pixels within ~2 sigma of a depth step take the Gaussian-weighted mean of their valid neighbours."""
    valid = z > 0
    zmax = ndimage.maximum_filter(np.where(valid, z, 0.0), size=3)
    zmin = ndimage.minimum_filter(np.where(valid, z, np.inf), size=3)
    step = valid & (zmax - zmin > jump_m)
    near = ndimage.binary_dilation(step, iterations=max(1, round(2 * sigma_px) - 1)) & valid
    num = ndimage.gaussian_filter(np.where(valid, z, 0.0), sigma_px)
    den = ndimage.gaussian_filter(valid.astype(np.float64), sigma_px)
    out = z.copy()
    ok = near & (den > 1e-6)
    out[ok] = num[ok] / den[ok]
    return out


def _incidence_factor(z: np.ndarray, camera, cap: float) -> np.ndarray:
    """1 / cos(incidence), capped, from the exact depth image's local gradient (1 where it is unknown)."""
    h, w = z.shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    x = (u - camera.cx) / camera.fx * z
    y = (v - camera.cy) / camera.fy * z
    p = np.stack([x, y, z], axis=-1)
    du = np.gradient(p, axis=1)
    dv = np.gradient(p, axis=0)
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=-1)
    ray = p / np.maximum(np.linalg.norm(p, axis=-1, keepdims=True), 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.abs(np.sum(n * ray, axis=-1)) / norm
        factor = np.where((z > 0) & (norm > 0), 1.0 / np.maximum(cos, 1.0 / cap), 1.0)
    return np.minimum(np.nan_to_num(factor, nan=1.0), cap)


# -- the scenes -----------------------------------------------------------------------------------
def draw_noise(rng: np.random.Generator, fx: float) -> OtherSensorNoise:
    """This scene's sensor: ToF-like (no shadow, no quantisation) or active stereo, parameters uniform."""
    tof = rng.random() < 0.4
    step = 0.0 if tof else float(rng.choice([1.0 / 16.0, 1.0 / 8.0] if fx >= 500 else [1.0 / 16.0]))
    return OtherSensorNoise(
        lateral_sigma_px=float(rng.uniform(0.2, 0.6)),
        edge_smooth_px=float(rng.uniform(0.7, 1.5)),
        radial_k=float(rng.uniform(-0.003, 0.003)),
        shadow_baseline_m=0.0 if tof else 0.05,
        sigma_a_m=float(rng.uniform(0.0005, 0.0012)),
        sigma_b_m=float(rng.uniform(0.0008, 0.0020)),
        corr_px=float(rng.uniform(1.0, 3.0)),
        disparity_step_px=step,
        dropout_fraction=float(rng.uniform(0.003, 0.015)),
        patches=int(rng.integers(2, 7)),
        outlier_fraction=float(rng.uniform(0.0002, 0.001)),
    )


def draw_camera(rng: np.random.Generator):
    """This scene's camera: resolution, mount and noise (all drawn from ``rng``)."""
    from manholescan.simulate import Camera

    probs = np.array([r[3] for r in RESOLUTIONS])
    w, h, fx, _ = RESOLUTIONS[int(rng.choice(len(RESOLUTIONS), p=probs / probs.sum()))]
    height = float(rng.uniform(*HEIGHT_M))
    pitch = float(rng.uniform(*PITCH_DEG))
    roll = float(rng.uniform(*ROLL_DEG))
    noise = draw_noise(rng, fx)
    return Camera(width=w, height=h, fx=fx, fy=fx, cx=(w - 1) / 2.0, cy=(h - 1) / 2.0, height_m=height,
                  pitch_deg=pitch, roll_deg=roll, noise=noise)


def cover_overrides(kind: str, rng: np.random.Generator) -> dict:
    """Cover parts outside the simulator's ranges: radius 0.22-0.45 m, no gap in a quarter, frames to 12 cm."""
    radius = float(rng.uniform(0.22, 0.45))
    side = float(rng.uniform(0.45, 0.80))
    no_gap = rng.random() < 0.25
    gap = 0.0 if no_gap else float(rng.uniform(0.003, 0.020))
    frame = float(rng.uniform(0.02, 0.12))
    frame_offset = float(rng.uniform(-0.006, 0.006))
    gap_depth = float(rng.uniform(0.01, 0.06))
    relief = float(rng.uniform(0.0, 0.004))
    over = {"frame_width_m": frame, "frame_offset_m": frame_offset, "gap_width_m": gap,
            "gap_depth_m": gap_depth, "relief_m": relief}
    if kind == "square_cover":
        over["side_m"] = side
    else:
        over["radius_m"] = radius
    return over


def draw_scene(kind: str, rng: np.random.Generator, camera, seed: int, name: str):
    """The scene: ``make_scene`` with this set's cover parts; a non-partial lid that does not fit the
    view is made smaller (by 7 % at a time) until it does, as the simulator's placement does."""
    from manholescan.simulate import make_scene

    over = cover_overrides(kind, rng) if kind.startswith("cover") or kind == "square_cover" else {}
    scene = make_scene(kind, np.random.default_rng(seed), camera=camera, seed=seed, name=name, **over)
    key = "side_m" if "side_m" in over else "radius_m"
    for _ in range(20):
        if kind == "cover_partial" or key not in over or not scene.truth(camera)["partial"]:
            break
        over[key] *= 0.93
        scene = make_scene(kind, np.random.default_rng(seed), camera=camera, seed=seed, name=name, **over)
    return scene


def scene_setup(index: int, seed: int):
    """(kind, camera, scene, noise rng seed) of scene ``index``: every draw from the data-set seed."""
    from manholescan.simulate.dataset import kind_of_scene, scene_seed

    s = scene_seed(seed, index)
    rng = np.random.default_rng(s)
    kind = kind_of_scene(index, seed, GEN_MIX)
    camera = draw_camera(rng)
    scene = draw_scene(kind, rng, camera, s, f"scene_{index:04d}")
    return kind, camera, scene, s


def render(scene, camera, s: int) -> tuple[np.ndarray, np.ndarray]:
    from manholescan.simulate.camera import backproject, render_depth

    depth = render_depth(scene, camera, np.random.default_rng([s, 3]))
    return backproject(depth, camera), depth


def write_scenes(out: Path, items, progress=None) -> Path:
    """Write each (index, scene, camera, s) as PLY (+ a depth PNG every 3rd) and truth.csv; return truth.csv."""
    from manholescan.simulate.dataset import write_scene_files, write_truth_csv

    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for done, (i, scene, camera, s) in enumerate(items, 1):
        points, depth = render(scene, camera, s)
        rows.append(write_scene_files(out, scene, camera, points, depth if i % 3 == 0 else None))
        if progress:
            progress(done)
    return write_truth_csv(out / "truth.csv", rows)


def ensure_set(folder: Path, n: int, seed: int) -> tuple[Path, dict]:
    """Simulate the set unless a complete one of (n, seed, version) is there; truth.csv and per-scene extras."""
    stamp = folder / ".complete"
    key = f"{n} {seed} {DATASET_VERSION}"
    extras_file = folder / "extras.json"
    if stamp.exists() and stamp.read_text().strip() == key and extras_file.exists():
        return folder / "truth.csv", json.loads(extras_file.read_text())
    start = time.perf_counter()
    print(f"simulating {n} scenes (seed {seed}) into {folder} ...", file=sys.stderr)
    items, extras = [], {}
    for i in range(n):
        _kind, camera, scene, s = scene_setup(i, seed)
        items.append((i, scene, camera, s))
        nz = camera.noise
        extras[f"{scene.name}.ply"] = {"resolution": f"{camera.width}x{camera.height}",
                                       **{f.name: getattr(nz, f.name) for f in fields(nz)}}
    truth = write_scenes(folder, items, progress=lambda d: print(f"  {d}/{n}", file=sys.stderr)
                         if d % 25 == 0 else None)
    extras_file.write_text(json.dumps(extras, indent=1))
    stamp.write_text(key + "\n")
    print(f"simulated in {time.perf_counter() - start:.0f} s", file=sys.stderr)
    return truth, extras


def subset_truth(truth: Path, every: int, name: str) -> Path:
    """A truth.csv beside ``truth`` with every ``every``-th row (scene index % every == 0)."""
    from manholescan.simulate.dataset import write_truth_csv

    with open(truth, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return write_truth_csv(truth.parent / name, [r for r in rows[1:] if int(r[0].split("_")[-1]) % every == 0])


# -- scoring --------------------------------------------------------------------------------------
def centre_errors(run, truth_csv: Path) -> dict[str, tuple[float, float]]:
    """file -> (centre error mm, radius error %) of the first circle found, circular covers fully in view."""
    from manholescan.benchmark import circle_errors

    return {f: (c, abs(d)) for f, (c, d) in circle_errors(run.results_csv, truth_csv).items()}


def failures(run, truth_csv: Path) -> list[dict]:
    """Scenes the method got wrong: type (normal may be None), status, height > 8 % (covers >= 1 cm), centre > 1 cm."""
    from manholescan.evaluate import load_csv

    truth = {row["file"]: row for row in load_csv(truth_csv)}
    geo = centre_errors(run, truth_csv)
    out = []
    for s in run.evaluation.scores:
        why = []
        if not s.type_correct_paper:
            why.append("type")
        if not s.status_correct:
            why.append("status")
        if s.rel_error_pct is not None and s.rel_error_pct > 8.0:
            why.append("height")
        name = Path(s.file).name
        centre = geo.get(name)
        if centre is not None and centre[0] > 10.0:
            why.append("centre")
        if why:
            out.append({"score": s, "why": why, "truth": truth.get(name, {}), "centre": centre})
    return out


def failure_table(fails: list[dict], extras: dict) -> list[str]:
    if not fails:
        return ["none"]
    lines = [("| scene | kind | true cm | predicted | measured cm | err % | centre mm | failed on | radius m | gap m |"
             " frame m | camera | pitch | sensor |"),
             "|---|---|---:|---|---:|---:|---:|---|---:|---:|---:|---|---:|---|"]
    for f in fails:
        s, t = f["score"], f["truth"]
        e = extras.get(Path(s.file).name, {})
        sensor = "ToF" if e.get("shadow_baseline_m", 1) == 0 else f"stereo q={e.get('disparity_step_px', 0):.3g}"
        measured = "-" if s.height_cm is None else f"{s.height_cm:.2f}"
        err = "" if s.rel_error_pct is None else f"{s.rel_error_pct:.1f}"
        centre = "" if f["centre"] is None else f"{f['centre'][0]:.1f}"
        lines.append(
            f"| {Path(s.file).stem} | {t.get('kind', '')} | {s.true_height_cm:.2f} | {s.pred_type or s.outcome} "
            f"({'abn' if s.pred_abnormal else 'ok'}) | {measured} | {err} | {centre} | {', '.join(f['why'])} | "
            f"{_num(t.get('radius_m'))} | {_num(t.get('gap_width_m'))} | {_num(t.get('frame_width_m'))} | "
            f"{e.get('resolution', '')} {float(t.get('camera_height_m', 'nan')):.2f} m | "
            f"{float(t.get('pitch_deg', 'nan')):.0f} | {sensor} |")
    return lines


def _num(text) -> str:
    try:
        v = float(text)
    except (TypeError, ValueError):
        return ""
    return "" if math.isnan(v) else f"{v:.3f}"


def geometry_table(run, truth_csv: Path) -> list[str]:
    from manholescan.benchmark import circle_errors, geometry_markdown, square_errors

    return geometry_markdown(circle_errors(run.results_csv, truth_csv),
                             squares=square_errors(run.results_csv, truth_csv))


def geometry_by_sensor(run, truth_csv: Path, extras: dict) -> list[str]:
    """Centre and diameter within target by the scene's resolution and the lid's range (the sampling)."""
    from manholescan.benchmark import circle_errors
    from manholescan.evaluate import load_csv

    errors = circle_errors(run.results_csv, truth_csv)
    if not errors:
        return []
    depth = {row["file"]: float(row["cover_cz_m"]) for row in load_csv(truth_csv)}
    groups: dict[str, list[tuple[float, float]]] = {}
    for name, (centre_mm, diameter_pct) in errors.items():
        resolution = extras.get(name, {}).get("resolution", "?")
        near = "lid under 1.3 m away" if depth.get(name, math.inf) < 1.3 else "lid 1.3 m away or more"
        for key in (resolution, near):
            groups.setdefault(key, []).append((centre_mm, abs(diameter_pct)))
    rows = ["| group | circles | centre within 10 mm | diameter within 1 % | median diameter error (%) |",
            "|---|---:|---:|---:|---:|"]
    for key in sorted(groups, key=lambda k: (not k[0].isdigit(), k)):
        c, d = np.array(groups[key]).T
        rows.append(f"| {key} | {len(c)} | {(c <= 10).mean():.0%} | {(d <= 1).mean():.0%} | {np.median(d):.2f} |")
    return ["By resolution and range (the lid's depth from the camera; the rim is sampled every 2-5 mm):", "",
            *rows]


def standard_figures(results: Path = HERE / "RESULTS.md") -> str:
    """Robust's figures on the standard benchmark, read from benchmarks/RESULTS.md's side-by-side table."""
    wanted = {"anomaly-type accuracy": "type accuracy {} strict",
              "abnormality-type accuracy (normal may be None)": "{} normal-may-be-None",
              "abnormal-status accuracy": "status {}",
              "cover height error, mean / median / max (%)": "height error mean / median / max {} %",
              "cover heights within 8 %": "{} of heights within 8 %"}
    found = {}
    if results.exists():
        for line in results.read_text(encoding="utf-8").splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) >= 2 and cells[0] in wanted and cells[0] not in found:
                found[cells[0]] = wanted[cells[0]].format(cells[1])
    if len(found) < len(wanted):
        return "(Run benchmarks/paper_benchmark.py for robust's figures on the standard benchmark.)"
    return ("Robust on the standard benchmark (benchmarks/RESULTS.md, 300 scenes of our own simulator): "
            + ", ".join(found[k] for k in wanted) + ".")


def run_method(truth: Path, out_dir: Path, method: str, reuse: bool):
    from manholescan import Config
    from manholescan.benchmark import BenchmarkRun, run_on_dataset
    from manholescan.evaluate import evaluate, load_csv, write_report

    existing = out_dir / "results.csv"
    if reuse and existing.exists():
        evaluation = evaluate(load_csv(truth), load_csv(existing))
        files = write_report(evaluation, out_dir, title=f"--method {method}")
        return BenchmarkRun(method, existing, evaluation, files)
    return run_on_dataset(truth, out_dir, Config(method=method), workers=1, progress=False)


# -- ablation -------------------------------------------------------------------------------------
#: one noise effect off at a time (the field changes that switch it off)
EFFECTS: dict[str, dict] = {
    "lateral": {"lateral_sigma_px": 0.0},
    "edge_smoothing": {"edge_smooth_px": 0.0},
    "radial": {"radial_k": 0.0},
    "shadow": {"shadow_baseline_m": 0.0},
    "correlation": {"corr_px": 0.0},
    "incidence": {"incidence": False},
    "quantisation": {"disparity_step_px": 0.0},
    "dropout_patches": {"patches": 0, "dropout_fraction": 0.0},
    "outliers": {"outlier_fraction": 0.0},
    "all_noise": {"lateral_sigma_px": 0.0, "edge_smooth_px": 0.0, "radial_k": 0.0, "shadow_baseline_m": 0.0,
                  "sigma_a_m": 0.0, "sigma_b_m": 0.0, "incidence": False, "disparity_step_px": 0.0,
                  "patches": 0, "dropout_fraction": 0.0, "outlier_fraction": 0.0},
}


def rendered_and_run(setups: dict, change: dict, folder: Path):
    """The scenes ``setups`` ({index: (camera, scene, noise seed)}) rendered with the noise fields ``change``
    into ``folder``/scenes and run with robust into ``folder``/robust: (truth.csv, the run)."""
    items = [(i, sc, replace(cam, noise=replace(cam.noise, **change)), s) for i, (cam, sc, s) in setups.items()]
    truth = write_scenes(folder / "scenes", items)
    return truth, run_method(truth, folder / "robust", "robust", reuse=False)


def ablate(names: list[str], seed: int, work: Path) -> list[str]:
    """Re-render ``names`` once per effect switched off and run robust; a markdown table of the outcomes."""
    from manholescan.evaluate import load_csv

    indices = [int(n.split("_")[-1]) for n in names]
    setups = {i: scene_setup(i, seed)[1:] for i in indices}
    variants = {"as set": {}, **{f"no {k}": v for k, v in EFFECTS.items()}}
    cells: dict[str, dict[str, str]] = {n: {} for n in names}
    for label, change in variants.items():
        truth, run = rendered_and_run(setups, change, work / "ablation" / label.replace(" ", "_"))
        geo = centre_errors(run, truth)
        t = {row["file"]: row for row in load_csv(truth)}
        for s in run.evaluation.scores:
            name = Path(s.file).stem
            ok = s.type_correct_paper and s.status_correct and not (s.rel_error_pct is not None and s.rel_error_pct > 8)
            c = geo.get(Path(s.file).name)
            ok = ok and not (c is not None and c[0] > 10)
            h = "-" if s.height_cm is None else f"{s.height_cm:.2f}"
            cells[name][label] = f"{'**' if not ok else ''}{(s.pred_type or s.outcome)[:5]} {h}{'**' if not ok else ''}"
            cells[name]["truth"] = f"{t[Path(s.file).name]['kind']} {s.true_height_cm:.2f}"
        print(f"ablation {label}: done", file=sys.stderr)
    head = ["scene", "truth"] + list(variants)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for n in names:
        lines.append("| " + " | ".join([n] + [cells[n].get(k, "") for k in head[1:]]) + " |")
    return lines


def without(effects: list[str], n: int, seed: int, work: Path) -> list[str]:
    """The whole set re-rendered once per named effect switched off, run with robust: the side-by-side
    table and the cover geometry beside the set as it is (how much of the error each effect makes)."""
    from manholescan.evaluate import compare_markdown

    unknown = [e for e in effects if e not in EFFECTS]
    if unknown:
        raise SystemExit(f"generalisation.py: error: unknown effect(s) {', '.join(unknown)}; "
                         f"choose from {', '.join(EFFECTS)}")
    truth, _ = ensure_set(work / "scenes", n, seed)
    # the set as it is, run again with this code (work/robust may hold an earlier code's results)
    runs = {"as set": run_method(truth, work / "without_none" / "robust", "robust", reuse=False)}
    truths = {"as set": truth}
    setups = {i: scene_setup(i, seed)[1:] for i in range(n)}
    for effect in effects:
        truths[f"no {effect}"], runs[f"no {effect}"] = rendered_and_run(setups, EFFECTS[effect],
                                                                          work / f"without_{effect}")
        print(f"without {effect}: done", file=sys.stderr)
    lines = [compare_markdown({k: r.evaluation for k, r in runs.items()}, paper=False), ""]
    for label, run in runs.items():
        lines += [f"Cover geometry, {label}:", "", *geometry_table(run, truths[label]), ""]
    return lines


def _nth(k: int) -> str:
    return f"{k}{'st' if k % 10 == 1 and k != 11 else 'nd' if k % 10 == 2 and k != 12 else 'rd' if k % 10 == 3 and k != 13 else 'th'}"


# -- main -----------------------------------------------------------------------------------------
def describe(n: int, seed: int, extras: dict, truth: Path) -> list[str]:
    from manholescan.evaluate import load_csv

    rows = load_csv(truth)
    kinds: dict[str, int] = {}
    for r in rows:
        kinds[r["kind"]] = kinds.get(r["kind"], 0) + 1
    res: dict[str, int] = {}
    tof = 0
    for e in extras.values():
        res[e["resolution"]] = res.get(e["resolution"], 0) + 1
        tof += e["shadow_baseline_m"] == 0
    covers = [r for r in rows if r["anomaly_type"] in ("manhole_cover", "square_cover")]
    no_gap = sum(float(r["gap_width_m"]) == 0 for r in covers)
    small = sum(r["anomaly_type"] == "manhole_cover" and float(r["radius_m"]) < 0.25 for r in covers)
    return [
        (f"{n} scenes, seed {seed}, simulated by `benchmarks/generalisation.py` (generator {DATASET_VERSION}) with the "
        "project's ray caster and scene catalogue but another noise model and another scene mix and camera."),
        "",
        "**Noise model** (`OtherSensorNoise` in the script, parameters drawn per scene; sources in its docstring):",
        "",
        "| effect | this set (uniform per scene) | our simulator |",
        "|---|---|---|",
        ("| axial noise | sigma = a + b z², a 0.5-1.2 mm, b 0.8-2.0 mm/m² (1.3-3.2 mm at 1 m), **spatially correlated** "
        "(white noise smoothed by a Gaussian of 1-3 px) | white, 1.5-3 mm · z² |"),
        "| incidence angle | sigma / cos(theta), capped at 3x, theta from the exact depth's local gradient | none |",
        "| lateral noise | depth sampled at (u, v) + N(0, 0.2-0.6 px) | none |",
        "| radial depth distortion | depth · (1 + k r²), k in ±0.3 %, r = 1 at the corners | none |",
        "| edges | Gaussian edge smoothing (0.7-1.5 px) of pixels near steps > 1 cm | 30 % flying pixels |",
        (f"| sensor type | {tof}/{n} ToF-like (no shadow, no quantisation); the rest active stereo (shadow, "
        "baseline 5 cm, disparity step 1/16 or 1/8 px; 1/16 only at 320 px) | structured light, 7.5 cm, 1/8 px |"),
        "| dropout | 0.3-1.5 % pixels + 2-6 discs of 10-40 px radius (at 640 px width) | 1 % + 3 discs of 4-15 px |",
        "| outliers | 0.02-0.1 % | 0.05 % |",
        "",
        "**Camera**: " + ", ".join(f"{k}: {v}" for k, v in sorted(res.items())) + " scenes (fx 285 / 570 / 600 px); "
        f"mount {HEIGHT_M[0]}-{HEIGHT_M[1]} m high (ours 0.8-1.3), pitch {PITCH_DEG[0]:.0f}-{PITCH_DEG[1]:.0f} deg "
        f"(ours 55-90), roll ±5 deg (ours ±3).",
        "",
        "**Scenes**: kinds " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items(), key=lambda kv: -kv[1])) + ". "
        "Covers: lid radius drawn 0.22-0.45 m (ours 0.29-0.36; shrunk by 7 % steps if a non-partial lid does not "
        f"fit the view; {small} circular lids under 0.25 m, `--method paper`'s `cover_radius_min_m`; robust's "
        "`robust_cover_radius_min_m` is 0.20 m), square side 0.45-0.80 m, "
        f"gap 3-20 mm or none ({no_gap}/{len(covers)} covers without a gap), gap depth 1-6 cm, frame ring 2-12 cm "
        "wide at ±6 mm, relief 0-4 mm. The truth is the simulator's (`Scene.truth`), written with "
        "`simulate.dataset`'s columns.",
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=150)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--paper-every", type=int, default=3, help="run paper on every k-th scene (0: not at all)")
    parser.add_argument("--work", type=Path, default=HERE / ".work" / "generalisation")
    parser.add_argument("--out", type=Path, default=HERE / "GENERALISATION.md")
    parser.add_argument("--reuse", action="store_true", help="score existing results.csv files again")
    parser.add_argument("--ablate", nargs="*", default=None, metavar="SCENE",
                        help="only re-render these scenes with one effect off at a time; print the table")
    parser.add_argument("--without", nargs="+", default=None, metavar="EFFECT",
                        help=f"re-render the whole set with each effect off ({', '.join(EFFECTS)}), run robust, "
                             "and print the figures beside the set as it is")
    args = parser.parse_args(argv)

    if args.ablate:
        print("\n".join(ablate(args.ablate, args.seed, args.work)))
        return 0
    if args.without:
        print("\n".join(without(args.without, args.n, args.seed, args.work)))
        return 0

    from manholescan import __version__
    from manholescan.evaluate import compare_markdown, evaluate, load_csv
    from manholescan.evaluate.tables import markdown_report

    t0 = time.perf_counter()
    truth, extras = ensure_set(args.work / "scenes", args.n, args.seed)
    runs, seconds = {}, {}
    start = time.perf_counter()
    runs["robust"] = run_method(truth, args.work / "robust", "robust", args.reuse)
    seconds["robust"] = time.perf_counter() - start
    if args.paper_every:
        sub = subset_truth(truth, args.paper_every, f"truth_every{args.paper_every}.csv")
        start = time.perf_counter()
        runs["paper"] = run_method(sub, args.work / "paper", "paper", args.reuse)
        seconds["paper"] = time.perf_counter() - start
        # robust on the same subset, for a like-for-like column (result rows outside the truth are ignored)
        robust_sub = evaluate(load_csv(sub), load_csv(runs["robust"].results_csv))
    for m, s in seconds.items():
        print(f"{m}: {s:.0f} s", file=sys.stderr)

    fails = failures(runs["robust"], truth)
    side = {"robust (all)": runs["robust"].evaluation}
    if "paper" in runs:
        side[f"robust (every {_nth(args.paper_every)})"] = robust_sub
        side[f"paper (every {_nth(args.paper_every)})"] = runs["paper"].evaluation
    out = [
        "# Generalisation check: another sensor model and another scene mix",
        "",
        (f"Written by `PYTHONPATH=src python benchmarks/generalisation.py --n {args.n} --seed {args.seed} "
        f"--paper-every {args.paper_every}` (manholescan {__version__}, Python {platform.python_version()}, one "
        f"worker process on the project's 2-core machine; {time.perf_counter() - t0:.0f} s for this run"
        f"{' (--reuse: scoring only)' if args.reuse else ''}; from scratch it takes about 2 min 45 s: 77 s to "
        "simulate, 18 s robust, 67 s paper). The diagnosis at the end is written by hand from "
        "`manholescan inspect` pictures and `--ablate` runs."),
        "",
        "## The set",
        "",
        *describe(args.n, args.seed, extras, truth),
        "",
        "## Side by side",
        "",
        (f"paper runs on every {_nth(args.paper_every)} scene only; the middle column is robust on the same scenes. "
         + standard_figures()),
        "",
        compare_markdown(side, paper=False),
        "",
        "## `--method robust`, full evaluation",
        "",
        markdown_report(runs["robust"].evaluation, title="--method robust on the generalisation set",
                        paper_reference=False),
        "",
        "### Cover geometry of `--method robust`",
        "",
        *geometry_table(runs["robust"], truth),
        "",
        *geometry_by_sensor(runs["robust"], truth, extras),
        "",
    ]
    if "paper" in runs:
        out += [f"### Cover geometry of `--method paper` (every {_nth(args.paper_every)} scene)", "",
                *geometry_table(runs["paper"], sub), ""]
    from manholescan.benchmark import seen_reference_markdown, seen_references, uncertainty_markdown

    seen = seen_references(truth, lambda i, row: scene_setup(i, args.seed)[2:0:-1])
    out += ["### Cover heights against the reference in view, `--method robust`", "",
            *seen_reference_markdown(runs["robust"].evaluation, seen), "",
            "### Cover heights against their reported uncertainty, `--method robust`", "",
            *uncertainty_markdown(runs["robust"].results_csv, truth), ""]
    out += [
        "### Failure cases of `--method robust`",
        "",
        (f"{len(fails)} of {args.n} scenes: wrong type (a normal cover may be None), wrong status, height error "
        "over 8 % (covers of 1 cm and more), or centre more than 10 mm off (circular covers fully in view)."),
        "",
        *failure_table(fails, extras),
        "",
    ]
    diagnosis = HERE / "generalisation_diagnosis.md"
    if diagnosis.exists():
        out += [diagnosis.read_text(encoding="utf-8").rstrip(), ""]
    args.out.write_text("\n".join(out) + "\n", encoding="utf-8")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
