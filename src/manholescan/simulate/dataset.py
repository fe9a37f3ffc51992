"""Synthetic data sets: PLY point clouds, some depth PNGs with intrinsics, and ``truth.csv``.

``simulate_dataset(out_dir, n, seed)`` writes, for scene ``i``:

* ``scene_<i>.ply`` -- binary PLY of the valid pixels of the noisy depth image back-projected to
  camera coordinates (metres; x right, y down, z forward);
* every ``depth_png_every``-th scene (i % depth_png_every == 0) also ``scene_<i>_depth.png``
  (16-bit grey, depth in millimetres, 0 = no depth) and ``scene_<i>_intrinsics.json``
  (``{"width", "height", "fx", "fy", "cx", "cy", "depth_scale": 0.001}``);
* one row of ``truth.csv`` per scene (see ``TRUTH_COLUMNS`` and ``Scene.truth``): ``file`` is the
  PLY, ``depth_file`` the depth PNG or empty.

The kind of scene ``i`` comes from the mix (``DEFAULT_MIX`` unless given) through a golden-ratio
sequence ``u_i = frac(u_0 + i * 0.618...)`` with ``u_0`` drawn from the data-set seed: any prefix of
the data set follows the proportions closely and the kind of scene ``i`` does not depend on ``n``.
Scene ``i`` is then drawn from its own generator ``np.random.default_rng(s)`` where ``s`` (the
``seed`` column) is derived from ``(seed, i)``: first the camera (``jittered_camera``, unless a
fixed ``camera`` is given), then the scene (``make_scene(kind, rng, camera=..., seed=s)``), then
the noise. So scene ``i`` does not depend on ``n`` and the same seed gives byte-identical files.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from PIL import Image

from manholescan.io.ply import write_ply
from manholescan.simulate.camera import Camera, backproject, render_depth
from manholescan.simulate.catalogue import DEFAULT_MIX, canonical_kind, make_scene
from manholescan.simulate.scene import Scene

TRUTH_COLUMNS = ("scene", "file", "depth_file", "kind", "anomaly_type", "true_height_cm",
                 "abnormal", "cover_cx_m", "cover_cy_m", "cover_cz_m", "radius_m", "side_m",
                 "tilt_deg", "offset_m", "partial", "outside_fraction", "frame_width_m",
                 "gap_width_m", "gap_depth_m", "relief_m", "camera_height_m", "pitch_deg",
                 "roll_deg", "sigma_at_1m_m", "seed")
DEPTH_SCALE = 0.001  #: metres per PNG depth unit (millimetres)
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0

#: ranges of ``jittered_camera``: mount height (m), pitch (deg), roll (deg), sigma at 1 m (m)
JITTER_HEIGHT_M = (0.8, 1.3)
JITTER_PITCH_DEG = (55.0, 90.0)
JITTER_ROLL_DEG = (-3.0, 3.0)
JITTER_SIGMA_AT_1M_M = (0.0015, 0.003)


def simulate_points(scene: Scene, camera: Camera | None = None,
                    rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Render ``scene`` with noise and back-project: camera-frame points (N, 3), depth (H, W).

    ``camera`` defaults to ``scene.camera``; the points are the valid pixels in row-major order.
    """
    camera = scene.camera if camera is None else camera
    depth = render_depth(scene, camera, rng)
    return backproject(depth, camera), depth


def jittered_camera(rng: np.random.Generator, base: Camera | None = None) -> Camera:
    """The data set's camera: ``base`` with a drawn mount and depth noise.

    Mount height 0.8-1.3 m, pitch 55-90 deg (90 = straight down), roll -3 to +3 deg and
    ``sigma_at_1m_m`` 1.5-3 mm, each uniform (``JITTER_*``), drawn in that order. The noise
    model of ``base`` must be a ``DepthNoise`` (or have a ``sigma_at_1m_m`` field).
    """
    base = Camera() if base is None else base
    height = float(rng.uniform(*JITTER_HEIGHT_M))
    pitch = float(rng.uniform(*JITTER_PITCH_DEG))
    roll = float(rng.uniform(*JITTER_ROLL_DEG))
    sigma = float(rng.uniform(*JITTER_SIGMA_AT_1M_M))
    return replace(base, height_m=height, pitch_deg=pitch, roll_deg=roll,
                   noise=replace(base.noise, sigma_at_1m_m=sigma))


def depth_to_png_array(depth_m: np.ndarray, depth_scale: float = DEPTH_SCALE) -> np.ndarray:
    """Depth in metres (0 = invalid) to the uint16 PNG array (rounded, clipped to 1..65535)."""
    depth = np.nan_to_num(np.asarray(depth_m, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    raw = np.where(depth > 0, np.clip(np.round(depth / depth_scale), 1, 65535), 0).astype(np.uint16)
    assert raw.dtype == np.uint16
    return raw


def read_depth_png(path: str | Path) -> np.ndarray:
    """Read a 16-bit depth PNG as (H, W) uint16, failing loudly on anything else."""
    with Image.open(path) as image:
        if image.mode not in ("I;16", "I;16B", "I"):
            raise ValueError(f"{path}: not a 16-bit depth PNG (mode {image.mode})")
        raw = np.asarray(image)
    if raw.dtype != np.uint16:
        if raw.min(initial=0) < 0 or raw.max(initial=0) > 65535:
            raise ValueError(f"{path}: depth values outside the uint16 range")
        raw = raw.astype(np.uint16)
    return raw


def write_depth_png(path: str | Path, depth_m: np.ndarray,
                    depth_scale: float = DEPTH_SCALE) -> Path:
    """Write depth (metres) as a 16-bit grey PNG and verify the file by reading it back."""
    path = Path(path)
    raw = depth_to_png_array(depth_m, depth_scale)
    Image.fromarray(raw).save(path, format="PNG")
    header = path.read_bytes()[:26]
    assert header[24] == 16 and header[25] == 0, f"{path}: PNG is not 16-bit greyscale"
    back = read_depth_png(path)
    assert back.dtype == np.uint16 and np.array_equal(back, raw), f"{path}: PNG read-back differs"
    return path


def write_intrinsics(path: str | Path, camera: Camera, depth_scale: float = DEPTH_SCALE) -> Path:
    """Write ``{"width", "height", "fx", "fy", "cx", "cy", "depth_scale"}`` as JSON."""
    path = Path(path)
    path.write_text(json.dumps(camera.intrinsics_dict(depth_scale), indent=2) + "\n",
                    encoding="utf-8")
    return path


def scene_seed(seed: int, index: int) -> int:
    """The per-scene seed of scene ``index`` in a data set of ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


def _csv_value(value: object) -> str:
    if isinstance(value, bool):
        return "True" if value else "False"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6f}"
    return str(value)


def normalise_mix(mix: Mapping[str, float] | None) -> tuple[tuple[str, ...], np.ndarray]:
    """Kinds (catalogue names) and cumulative proportions of ``mix`` (default ``DEFAULT_MIX``)."""
    mix = DEFAULT_MIX if mix is None else mix
    kinds, weights = [], []
    for kind, weight in mix.items():
        if not (weight >= 0 and math.isfinite(weight)):
            raise ValueError(f"mix weight of {kind!r} must be a finite number >= 0, got {weight}")
        if weight > 0:
            kinds.append(canonical_kind(kind))
            weights.append(float(weight))
    if not kinds:
        raise ValueError("mix must give at least one kind a positive weight")
    cum = np.cumsum(weights) / sum(weights)
    cum[-1] = 1.0
    return tuple(kinds), cum


def kind_of_scene(index: int, seed: int, mix: Mapping[str, float] | None = None) -> str:
    """The kind of scene ``index`` of a data set of ``seed`` (a golden-ratio sequence on the mix)."""
    kinds, cum = normalise_mix(mix)
    u0 = float(np.random.default_rng([int(seed), 77]).random())
    u = (u0 + int(index) * _GOLDEN) % 1.0
    return kinds[min(int(np.searchsorted(cum, u, side="right")), len(kinds) - 1)]


def dataset_scene(index: int, seed: int, *, kind: str, camera: Camera | None = None
                  ) -> tuple[Scene, Camera, np.random.Generator]:
    """Scene ``index`` of a data set of ``seed``, not rendered: (scene, camera, the generator that renders it)."""
    s = scene_seed(seed, index)
    rng = np.random.default_rng(s)
    cam = jittered_camera(rng) if camera is None else camera
    return make_scene(kind, rng, camera=cam, seed=s, name=f"scene_{index:04d}"), cam, rng


def simulate_scene(index: int, seed: int, *, kind: str, camera: Camera | None = None
                   ) -> tuple[Scene, Camera, np.ndarray, np.ndarray]:
    """Scene ``index`` of a data set of ``seed``: (scene, camera, points, depth)."""
    scene, cam, rng = dataset_scene(index, seed, kind=kind, camera=camera)
    points, depth = simulate_points(scene, cam, rng)
    return scene, cam, points, depth


def simulate_dataset(out_dir: str | Path, n: int, seed: int, *,
                     mix: Mapping[str, float] | None = None,
                     kinds: Sequence[str] | None = None, depth_png_every: int | None = 3,
                     camera: Camera | None = None,
                     progress: Callable[[int, int], None] | None = None) -> Path:
    """Write ``n`` simulated scenes plus ``truth.csv`` into ``out_dir``; return ``out_dir``.

    ``mix`` maps kinds to proportions (default ``DEFAULT_MIX``); ``kinds`` instead cycles through
    a list of kinds (scene ``i`` gets ``kinds[i % len(kinds)]``); give at most one of them.
    ``depth_png_every`` of 0 or None writes no depth PNGs. Without ``camera`` each scene gets a
    jittered mount and noise (``jittered_camera``); with it every scene uses that camera.
    ``progress(done, n)`` is called after each scene.
    """
    if mix is not None and kinds is not None:
        raise ValueError("give either mix or kinds, not both")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if kinds is not None:
        kinds = tuple(canonical_kind(k) for k in kinds)
        if not kinds:
            raise ValueError("kinds must not be empty")
    else:
        normalise_mix(mix)  # validate before the first scene
    rows = []
    total = int(n)
    for i in range(total):
        kind = kinds[i % len(kinds)] if kinds is not None else kind_of_scene(i, seed, mix)
        scene, cam, points, depth = simulate_scene(i, seed, kind=kind, camera=camera)
        with_depth = bool(depth_png_every) and i % int(depth_png_every) == 0
        rows.append(write_scene_files(out, scene, cam, points, depth if with_depth else None))
        if progress is not None:
            progress(i + 1, total)
    write_truth_csv(out / "truth.csv", rows)
    return out


def write_scene_files(out: Path, scene: Scene, camera: Camera, points: np.ndarray,
                      depth: np.ndarray | None) -> list[str]:
    """Write one scene's PLY (and, given ``depth``, its depth PNG and intrinsics) into ``out``; its truth.csv row."""
    name = scene.name
    write_ply(out / f"{name}.ply", points, coordinate_dtype="f4")
    depth_file = ""
    if depth is not None:
        depth_file = f"{name}_depth.png"
        write_depth_png(out / depth_file, depth)
        write_intrinsics(out / f"{name}_intrinsics.json", camera)
    truth = scene.truth(camera)
    truth["file"] = f"{name}.ply"
    truth["depth_file"] = depth_file
    return [_csv_value(truth[c]) for c in TRUTH_COLUMNS]


def write_truth_csv(path: Path, rows: Sequence[Sequence[str]]) -> Path:
    """truth.csv: ``TRUTH_COLUMNS`` and the rows of ``write_scene_files``."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(TRUTH_COLUMNS)
        writer.writerows(rows)
    return path
