"""Inspect one frame straight from memory: a depth image (plus intrinsics) or an (N, 3) point array.

For robotics users who already hold the camera's frame as a NumPy array (a ROS callback, a driver's
frame queue) and want the report without writing a file::

    import numpy as np
    from manholescan.frame import inspect_frame

    intrinsics = {"fx": 570.0, "fy": 570.0, "cx": 319.5, "cy": 239.5, "depth_scale": 0.001}
    depth = np.load("frame_depth.npy")            # (480, 640) uint16 millimetres, 0 = no depth
    report = inspect_frame(depth, intrinsics)     # or inspect_frame(depth_m_float, intrinsics)
    print(report.status, report.anomaly_type, report.height_cm)

    points = np.load("frame_points.npy")          # (N, 3) float, metres, camera frame
    report = inspect_frame(points)                # no intrinsics for points

The result is the same :class:`~manholescan.report.model.Report` that ``manholescan.inspect(path)``
gives in ``.report`` (``report.to_dict()`` is the JSON). Back-projection uses a per-pixel ray table,
``(u - cx, v - cy, 1)``, cached per (image size, principal point) in a small LRU, so each frame costs
one gather, one multiply by the depth and one divide by (fx, fy, 1) -- about half the time of
``depth_to_points`` and bit-identical to it, so a depth image gives exactly the report its PNG file
gives. The cached tables are read-only and shared between threads; nothing else is kept between calls.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Mapping
from typing import Any

import numpy as np

from .config import Config
from .errors import InputError
from .io.cloud import Cloud
from .io.depth import Intrinsics, intrinsics_from_dict
from .io.readers import drop_origin_rows

__all__ = ["RAY_CACHE_SIZE", "clear_ray_cache", "frame_cloud", "inspect_frame", "pixel_offsets"]

RAY_CACHE_SIZE = 4  #: how many (image size, principal point) ray tables are kept
RECENTRE_ABOVE = 1e4  #: recentre points whose mean coordinate exceeds this many metres (as read_cloud does)

_rays: OrderedDict[tuple[int, int, float, float], np.ndarray] = OrderedDict()
_lock = threading.Lock()


def pixel_offsets(intrinsics: Intrinsics, shape: tuple[int, int] | None = None) -> np.ndarray:
    """Read-only (H*W, 3) table of ``(u - cx, v - cy, 1)`` per pixel, row-major pixels, cached (LRU).

    Divided by ``(fx, fy, 1)`` a row is the pixel's ray direction ``(x/z, y/z, 1)``; the division is
    left to back-projection so that its points are bit-identical to ``depth_to_points`` (and
    ``inspect_frame(depth)`` gives exactly the report of ``inspect(depth_png)``). ``shape`` is (H, W),
    default the intrinsics' height and width. The table is column-major (the transpose of a (3, H*W)
    array). The same (H, W, cx, cy) give the same array object until
    it falls out of the cache (``RAY_CACHE_SIZE`` entries).
    """
    h, w = (intrinsics.height, intrinsics.width) if shape is None else (int(shape[0]), int(shape[1]))
    key = (h, w, float(intrinsics.cx), float(intrinsics.cy))
    with _lock:
        table = _rays.get(key)
        if table is not None:
            _rays.move_to_end(key)
            return table
    rows = np.empty((3, h, w), dtype=np.float64)  # stored per coordinate: back-projection reads it by row
    rows[0] = (np.arange(w, dtype=np.float64) - intrinsics.cx)[None, :]
    rows[1] = (np.arange(h, dtype=np.float64) - intrinsics.cy)[:, None]
    rows[2] = 1.0
    rows.flags.writeable = False
    table = rows.reshape(3, h * w).T
    with _lock:
        table = _rays.setdefault(key, table)  # another thread may have built it meanwhile
        _rays.move_to_end(key)
        while len(_rays) > RAY_CACHE_SIZE:
            _rays.popitem(last=False)
    return table


def clear_ray_cache() -> None:
    """Forget every cached ray table."""
    with _lock:
        _rays.clear()


def _intrinsics(value: Intrinsics | Mapping[str, Any], shape: tuple[int, int]) -> Intrinsics:
    """Validated Intrinsics from an Intrinsics or a dict; width/height default to the image's."""
    if isinstance(value, Intrinsics):
        return value
    if not isinstance(value, Mapping):
        raise InputError(f"intrinsics must be a manholescan.io.Intrinsics or a dict with fx, fy, cx, cy, "
                         f"got {type(value).__name__}")
    data = dict(value)
    if "intrinsic_matrix" not in data:
        missing = [k for k in ("fx", "fy", "cx", "cy") if k not in data]
        if missing:
            raise InputError(f"intrinsics dict is missing key(s): {', '.join(missing)}")
    data.setdefault("height", shape[0])
    data.setdefault("width", shape[1])
    return intrinsics_from_dict(data)


def _depth_points(depth: np.ndarray, intrinsics: Intrinsics | Mapping[str, Any]) -> Cloud:
    """Back-project the valid pixels (finite, > 0) of a depth image with cached rays."""
    intr = _intrinsics(intrinsics, depth.shape)
    if depth.shape != (intr.height, intr.width):
        raise InputError(f"depth image is {depth.shape[1]}x{depth.shape[0]} (W x H) but the intrinsics say "
                         f"{intr.width}x{intr.height}")
    flat = depth.reshape(-1)
    if depth.dtype.kind == "f":
        with np.errstate(invalid="ignore"):
            index = np.flatnonzero(flat > 0)  # NaN compares False; +inf is dropped below
        z = flat[index].astype(np.float64, copy=False)
        if not np.isfinite(z).all():
            keep = np.isfinite(z)
            index, z = index[keep], z[keep]
    else:
        index = np.flatnonzero(flat > 0)
        z = np.take(flat, index) * float(intr.depth_scale)
    if len(index) == 0:
        raise InputError("depth image has no valid (non-zero, finite) pixels")
    rays = pixel_offsets(intr, depth.shape).T  # (3, H*W), each row contiguous
    columns = np.empty((3, len(index)))  # the points, column-major: what the methods read
    for axis, focal in ((0, intr.fx), (1, intr.fy)):
        np.take(rays[axis], index, out=columns[axis], mode="clip")  # indices are valid: no bounds pass
        columns[axis] *= z
        columns[axis] /= focal  # ((u - cx) * z / fx, ...): the same bits as depth_to_points
    columns[2] = z
    return Cloud(points=columns.T, format="depth_array", z_up=False, grid_shape=depth.shape, pixel_index=index)


def _point_cloud(points: np.ndarray, z_up: bool) -> Cloud:
    """Checked (N, 3) float points: non-finite rows and rows at (0, 0, 0) dropped, far-away coordinates recentred."""
    if points.dtype.kind != "f":
        raise InputError(f"points must be a float array in metres, got dtype {points.dtype}")
    if len(points) == 0:
        raise InputError("no points")
    pts = np.asarray(points, dtype=np.float64)
    warnings = []
    if not np.isfinite(pts).all():  # (the row-wise mask is 10x slower: only when needed)
        keep = np.isfinite(pts).all(axis=1)
        dropped = len(pts) - int(keep.sum())
        if dropped == len(pts):
            raise InputError(f"all {len(pts)} points have NaN or Inf coordinates")
        pts = pts[keep]
        warnings.append(f"dropped {dropped} of {len(points)} rows with NaN or Inf coordinates")
    pts, origin_notes = drop_origin_rows(pts, len(points))
    warnings += origin_notes
    origin = np.zeros(3)
    mean = np.ones(len(pts)) @ pts / len(pts)  # a matrix-vector product: ~7x faster than mean(axis=0) here
    if (np.abs(mean) > RECENTRE_ABOVE).any():
        origin = np.round(mean)
        pts = pts - origin
    return Cloud(points=pts, origin=origin, format="points_array", z_up=z_up or bool(origin.any()),
                 warnings=warnings)


def frame_cloud(depth_or_points: Any, intrinsics: Intrinsics | Mapping[str, Any] | None = None, *,
                z_up: bool = False) -> Cloud:
    """The :class:`Cloud` that ``inspect_frame`` inspects (validation and back-projection only)."""
    if isinstance(depth_or_points, Cloud):
        raise InputError("got a Cloud: use manholescan.pipeline.inspect_cloud for it")
    try:
        array = np.asarray(depth_or_points)
    except (TypeError, ValueError) as exc:
        raise InputError(f"expected a NumPy array (depth image or points), got {type(depth_or_points).__name__}: "
                         f"{exc}") from exc
    if array.dtype.kind not in "uif":
        raise InputError(f"expected a numeric depth image or float points, got dtype {array.dtype}")
    if array.ndim != 2:
        raise InputError(f"expected an (H, W) depth image or (N, 3) points, got a {array.ndim}-D array "
                         f"of shape {array.shape}")
    if intrinsics is None:
        if array.shape[1] != 3:
            raise InputError(f"a {array.shape[0]}x{array.shape[1]} array is a depth image (points are "
                             f"(N, 3)): pass its intrinsics (an Intrinsics or a dict with fx, fy, cx, cy)")
        return _point_cloud(array, z_up)
    if z_up:
        raise InputError("z_up applies to points; a depth image is in the camera frame")
    return _depth_points(array, intrinsics)


def inspect_frame(depth_or_points: Any, intrinsics: Intrinsics | Mapping[str, Any] | None = None,
                  config: Config | None = None, *, z_up: bool = False):
    """Inspect one in-memory frame and return its :class:`~manholescan.report.model.Report`.

    ``depth_or_points`` is either an (H, W) depth image -- integer raw units (uint16 typically), scaled by
    ``intrinsics.depth_scale`` (default 0.001, millimetres), or float metres (the scale is ignored);
    0, negative and non-finite pixels are "no depth" -- with ``intrinsics`` (an
    :class:`~manholescan.io.depth.Intrinsics`, or a dict with fx, fy, cx, cy and optionally width, height,
    depth_scale), or an (N, 3) float array of points in metres without intrinsics (camera frame: x
    right, y down, z forward; ``z_up=True`` for z-up points). Raises
    :class:`~manholescan.errors.InputError` for input it cannot use.
    """
    from .pipeline import inspect_finite_cloud

    cloud = frame_cloud(depth_or_points, intrinsics, z_up=z_up)  # non-finite rows dropped
    return inspect_finite_cloud(cloud, config).report
