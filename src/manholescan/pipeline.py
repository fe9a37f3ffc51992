"""The one obvious entry point: ``inspect(path)`` and ``inspect_cloud(cloud)`` return an Inspection."""

from __future__ import annotations

import time
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import numpy as np

from .config import Config
from .errors import InputError
from .io import Cloud, read_cloud
from .io.readers import units_hint
from .methods import run_method
from .methods.result import FoundObject, MethodResult
from .report.model import DetectedObject, Inspection, ProcessedCloud, Report

#: libraries whose versions can shift a result (RANSAC sampling, k-d tree ties, filters)
SHAPING_LIBRARIES = ("numpy", "scipy", "scikit-learn")


def _version(name: str) -> str:
    """Installed version of a distribution, or 'unknown'."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "unknown"


@lru_cache(maxsize=1)
def _versions() -> tuple[tuple[str, str], ...]:
    """Looked up once per process (importlib.metadata reads files: ~1 ms a name)."""
    return tuple((name, _version(name)) for name in ("manholescan", *SHAPING_LIBRARIES))


def library_versions() -> dict[str, str]:
    """manholescan's version and those of the libraries that shape the result."""
    return dict(_versions())


def _to_input(result: MethodResult, plane_point: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Plane-frame coordinates back to input coordinates (origin added back)."""
    return (plane_point - result.translation) @ result.rotation + origin


def _cm(value_m: float) -> float:
    """Metres to centimetres, rounded to 0.1 mm for the report."""
    return round(value_m * 100.0, 4)


def _round(value: float | None, digits: int) -> float | None:
    """Round a value that may be missing."""
    return None if value is None else round(float(value), digits)


def _detected(o: FoundObject, result: MethodResult, origin: np.ndarray) -> DetectedObject:
    """One found object as the report shows it (centre in input coordinates, heights in cm)."""
    fitted = o.mean_offset_m is not None  # the robust method's lid measures
    return DetectedObject(
        type=o.type, height_cm=_cm(o.height_m), highest_cm=_cm(o.highest_m), lowest_cm=_cm(o.lowest_m),
        points=len(o.index), centre_m=[round(float(v), 5) for v in _to_input(result, o.centre, origin)],
        radius_m=_round(o.radius_m, 5), sf_iterations=o.sf_iterations, sf_converged=o.sf_converged,
        shape=o.shape, diameter_m=_round(None if o.radius_m is None or o.shape != "circle" else 2 * o.radius_m, 5),
        side_m=_round(o.side_m, 5),
        mean_offset_cm=_cm(o.mean_offset_m) if fitted else None,
        max_raise_cm=_cm(max(0.0, o.highest_m)) if fitted else None,
        max_sink_cm=_cm(max(0.0, -o.lowest_m)) if fitted else None,
        tilt_deg=_round(o.tilt_deg, 3), tilt_azimuth_deg=_round(o.tilt_azimuth_deg, 2),
        height_uncertainty_cm=None if o.uncertainty_m is None else _cm(o.uncertainty_m), partial=o.partial,
        road_noise_cm=None if o.noise_m is None else _cm(o.noise_m),
        within_noise=None if o.noise_m is None else o.within_noise,
    )


def build_report(result: MethodResult, cloud: Cloud, cfg: Config, total_ms: float) -> Report:
    """The JSON-ready report of one method's run."""
    objects = [_detected(o, result, cloud.origin) for o in result.objects]
    offset = result.offset - float(result.normal @ cloud.origin)
    road = {
        "normal": [round(float(v), 8) for v in result.normal],
        "offset_m": round(offset, 6),
        "inlier_fraction": round(result.inlier_fraction, 5),
    }
    return Report(
        file=None if cloud.source is None else str(cloud.source), method=cfg.method, status=result.status,
        anomaly_type=result.anomaly_type, height_cm=_cm(result.height_m),
        structure_height_cm=_cm(result.structure_height_m), road_plane=road, objects=objects,
        points={**result.counts, "cloud": len(result.points)}, timings_ms={**result.timings_ms, "total": round(total_ms, 3)},
        warnings=list(cloud.warnings), parameters=cfg.as_dict(), seed=cfg.seed,
        versions=library_versions(), version=library_versions()["manholescan"],
    )


def _outline(o: FoundObject) -> dict:
    """The outline of a cover, or the step line of a kerb, for the elevation map (plane frame)."""
    if o.shape == "kerb":
        return {"kind": "polygon", "centre": o.centre[:2], "vertices": o.polygon,
                "label": f"kerb {_cm(o.height_m):.1f} cm (not counted)"}
    label = f"{(o.shape or 'cover')} cover {_cm(o.height_m):.2f} cm"
    if o.polygon is not None:
        return {"kind": "polygon", "centre": o.centre[:2], "vertices": o.polygon, "label": label}
    return {"kind": "circle", "centre": o.centre[:2], "radius": float(o.radius_m or 0.0), "label": label}


def _object_outline(o: FoundObject, plane_xyz: np.ndarray) -> dict:
    """An other object's outline for the elevation map (plane frame), dashed, with its height: a thousand of its
    points, whose convex hull ``ProcessedCloud.outlines`` draws when asked."""
    xy = plane_xyz[o.index[:: max(1, len(o.index) // 1000)], :2].astype(np.float64)
    return {"kind": "polygon", "centre": xy.mean(axis=0), "hull_of": xy, "label": f"other {_cm(o.height_m):.2f} cm",
            "style": "dashed"}


def _map_outlines(result: MethodResult, cfg: Config) -> list[dict]:
    """What the elevation map draws: each cover's outline and each kerb's step line; for the robust method also
    each other object that counts (``counts_as_object``, 1 cm or more), which may decide the frame."""
    outlines = [_outline(o) for o in result.objects if o.type == "manhole_cover" or o.shape == "kerb"]
    if cfg.method == "robust":
        # loaded by then: run_method ran it
        from .methods.robust import counts_as_object

        outlines += [_object_outline(o, result.plane_xyz) for o in result.objects
                     if o.type == "other" and counts_as_object(o) and len(o.index)
                     and o.height_m >= cfg.robust_other_min_height_m]
    return outlines


def inspect_cloud(cloud: Cloud, config: Config | None = None, *, runner=None) -> Inspection:
    """Inspect an already-read cloud (``runner(points, cfg, z_up=)`` replaces the configured method).

    Raises :class:`~manholescan.errors.InputError` for points that are not finite (``read_cloud`` and
    ``inspect_frame`` drop such rows; a ``Cloud`` built by hand keeps them, and a NaN fails the fits).
    """
    if not np.isfinite(cloud.points).all():  # 0.15 ms for a 640 x 480 frame; the row count only when it fails
        bad = int((~np.isfinite(cloud.points).all(axis=1)).sum())
        raise InputError(f"{bad} of {len(cloud.points)} points have NaN or Inf coordinates: drop them first "
                         "(read_cloud and inspect_frame do)", path=cloud.source)
    return inspect_finite_cloud(cloud, config, runner=runner)


def inspect_finite_cloud(cloud: Cloud, config: Config | None = None, *, runner=None) -> Inspection:
    """``inspect_cloud`` without its finite-points check, for a cloud known finite (``frame_cloud``'s, on the
    per-frame path)."""
    cfg = config or Config()
    start = time.perf_counter()
    result = (runner or run_method)(cloud.points, cfg, z_up=cloud.z_up)
    report = build_report(result, cloud, cfg, (time.perf_counter() - start) * 1000.0)
    outlines = _map_outlines(result, cfg)
    processed = ProcessedCloud(result.points, result.plane_xyz, result.label, outlines, cloud.origin)
    return Inspection(report, processed)


def inspect(
    path: str | Path, config: Config | None = None, *, units: str = "m", intrinsics: str | Path | None = None
) -> Inspection:
    """Read a cloud file (any supported format) and inspect it."""
    start = time.perf_counter()
    cloud = read_cloud(path, units=units, intrinsics=intrinsics)
    read_ms = (time.perf_counter() - start) * 1000.0
    try:
        inspection = inspect_cloud(cloud, config)
    except InputError as error:  # a cloud in the wrong units fails here: say so in the same line
        hint = units_hint(cloud.points, cloud.format)
        if hint is None:
            raise
        raise InputError(f"{error.message}; {hint}", path=error.path or path) from error
    inspection.report.timings_ms = {"read": round(read_ms, 3), **inspection.report.timings_ms}
    return inspection
