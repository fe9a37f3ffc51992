"""``read_cloud``: one entry point for every supported point-cloud file, always returning metres.

Every bad input raises :class:`~manholescan.errors.InputError` naming the file; exceptions of the
underlying libraries are wrapped, never leaked.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np

from manholescan.errors import InputError
from manholescan.io.cloud import Cloud
from manholescan.io.depth import Intrinsics, depth_to_points, load_depth
from manholescan.io.las import read_las
from manholescan.io.ply import read_ply

SUPPORTED_SUFFIXES: tuple[str, ...] = (
    ".ply", ".pcd", ".las", ".laz", ".xyz", ".txt", ".csv", ".npy", ".png",
)
UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}  #: metres per unit
RECENTRE_ABOVE = 1e4  #: recentre when the mean of any coordinate exceeds this many metres

_T = TypeVar("_T")
Coords = tuple[np.ndarray, np.ndarray | None]  # (N, 3) float64 coordinates, preferred origin or None


def read_cloud(
    path: str | Path,
    *,
    units: str = "m",
    intrinsics: Intrinsics | str | Path | None = None,
) -> Cloud:
    """Read any supported point-cloud file into a :class:`Cloud` in metres.

    ``units`` ("m", "cm", "mm") is the unit of the file's coordinates. For a 16-bit depth PNG the
    intrinsics' ``depth_scale`` gives the metres per depth unit and ``units`` is ignored; the
    intrinsics are ``intrinsics`` (an ``Intrinsics`` or a JSON path), else ``X_intrinsics.json``
    beside ``X_depth.png``, else ``intrinsics.json`` in the same folder.
    """
    path = Path(path)
    scale = _unit_scale(units, path)
    suffix = _checked_file(path)
    if suffix == ".png":
        return _read_depth_cloud(path, intrinsics)
    fmt, reader = _READERS[suffix]
    coords, origin_hint = _guarded(fmt, path, reader)
    if origin_hint is not None:
        origin_hint = origin_hint * scale
    return _finish(coords * scale, path, fmt, z_up=fmt in ("las", "laz"), origin_hint=origin_hint)


def _unit_scale(units: str, path: Path) -> float:
    """Return metres per unit for ``units`` or raise InputError."""
    if not isinstance(units, str) or units not in UNITS:
        raise InputError(f"unknown units {units!r}; use one of {', '.join(UNITS)}", path=path)
    return UNITS[units]


def _checked_file(path: Path) -> str:
    """Check that ``path`` is a non-empty file of a supported type; return its lower-case suffix."""
    if not path.exists():
        raise InputError("file not found", path=path)
    if path.is_dir():
        raise InputError("is a directory, expected a point-cloud file", path=path)
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise InputError(f"unsupported file type {path.suffix or '(no suffix)'!r}; supported: "
                         f"{', '.join(SUPPORTED_SUFFIXES)}", path=path)
    if path.is_file() and path.stat().st_size == 0:  # a named pipe (FIFO) is read as data comes
        raise InputError("empty file", path=path)
    return suffix


def _guarded(fmt: str, path: Path, read: Callable[[Path], _T]) -> _T:
    """Run ``read(path)``, turning any non-InputError exception into an InputError."""
    try:
        return read(path)
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - every library failure is a bad input here
        raise InputError(f"cannot read {fmt} file: {exc.__class__.__name__}: {_short(exc)}",
                         path=path) from exc


def _short(exc: BaseException, limit: int = 200) -> str:
    """First line of an exception's message, cut to ``limit`` characters."""
    lines = str(exc).strip().splitlines()
    line = lines[0] if lines else "(no message)"
    return line if len(line) <= limit else line[: limit - 3] + "..."


def units_hint(points: np.ndarray, fmt: str | None = None) -> str | None:
    """A note when a cloud read as metres spans more than a depth camera sees (over 50 m): likely mm or cm.

    The spread is the largest 1st-99th percentile range of the coordinates (of at most 20,000 rows), so a
    few stray points do not count. None for a LAS/LAZ file (``fmt``), which states its own scale.
    """
    pts = np.asarray(points)
    if len(pts) == 0 or fmt in ("las", "laz"):
        return None
    sample = pts[:: max(1, len(pts) // 20_000)]
    spread = float(np.max(np.percentile(sample, 99, axis=0) - np.percentile(sample, 1, axis=0)))
    if spread <= 50.0:
        return None
    return (f"the cloud spans {spread:,.0f} m, more than a depth camera sees (0.3-10 m): if its coordinates "
            "are in millimetres or centimetres, give --units mm or --units cm")


def _finish(coords: np.ndarray, path: Path, fmt: str, *, z_up: bool,
            origin_hint: np.ndarray | None) -> Cloud:
    """Drop non-finite rows and rows at the origin, recentre large coordinates, and wrap the result in a Cloud."""
    coords, notes = _drop_invalid_rows(np.asarray(coords, dtype=np.float64), path)
    hint = units_hint(coords, fmt)
    if hint:
        notes.append(hint)
    origin = _origin(coords, origin_hint, path)
    recentred = bool(origin.any())
    points = coords - origin if recentred else coords
    return Cloud(points=points, origin=origin, source=path, format=fmt, z_up=z_up or recentred,
                 warnings=notes)


def _drop_invalid_rows(coords: np.ndarray, path: Path) -> tuple[np.ndarray, list[str]]:
    """Remove rows with NaN/Inf, and rows at exactly (0, 0, 0); raise if nothing is left; return the rows kept and warnings."""
    total = len(coords)
    if total == 0:
        raise InputError("no points", path=path)
    notes = []
    keep = np.isfinite(coords).all(axis=1)
    dropped = total - int(keep.sum())
    if dropped == total:
        raise InputError(f"all {total} rows have NaN or Inf coordinates", path=path)
    if dropped:
        coords = coords[keep]
        notes.append(f"dropped {dropped} of {total} rows with NaN or Inf coordinates")
    coords, origin_notes = drop_origin_rows(coords, total, path=path)
    return coords, notes + origin_notes


def drop_origin_rows(coords: np.ndarray, total: int, *, path: Path | None = None) -> tuple[np.ndarray, list[str]]:
    """The rows less those at exactly (0, 0, 0), and a warning naming how many of ``total`` went; raise if all.

    Depth cameras' exported clouds (an organised 640 x 480 PLY or PCD, a point-cloud image) often write
    a pixel without depth as the point (0, 0, 0), the sensor itself; no surface is measured there. Checked
    on the z column first, so a cloud without such rows costs one comparison per row.
    """
    candidates = np.flatnonzero(coords[:, 2] == 0)
    at_origin = candidates[(coords[candidates, 0] == 0) & (coords[candidates, 1] == 0)]
    if len(at_origin) == len(coords):
        raise InputError(f"all {len(coords)} points are at (0, 0, 0): no depth", path=path)
    if not len(at_origin):
        return coords, []
    return (np.delete(coords, at_origin, axis=0),
            [f"dropped {len(at_origin)} of {total} rows at (0, 0, 0), a depth camera's 'no depth'"])


def _origin(coords: np.ndarray, hint: np.ndarray | None, path: Path) -> np.ndarray:
    """Zero for local clouds; else ``hint`` (LAS offsets) if near the data, or the mean to the metre."""
    with np.errstate(over="ignore", invalid="ignore"):
        mean = coords.mean(axis=0)
    if not np.isfinite(mean).all():
        raise InputError("coordinates are too large to handle", path=path)
    if not (np.abs(mean) > RECENTRE_ABOVE).any():
        return np.zeros(3)
    if hint is not None and (np.abs(mean - hint) <= RECENTRE_ABOVE).all():
        return np.asarray(hint, dtype=np.float64).copy()
    return np.round(mean)


def _read_depth_cloud(path: Path, intrinsics: Intrinsics | str | Path | None) -> Cloud:
    """Back-project a 16-bit depth PNG to a camera-frame organised Cloud."""
    depth_m, intr = _guarded("depth_png", path, lambda p: load_depth(p, intrinsics))
    points, pixel_index = depth_to_points(depth_m, intr)
    if len(points) == 0:
        raise InputError("depth image has no valid (non-zero) pixels", path=path)
    return Cloud(points=points, origin=np.zeros(3), source=path, format="depth_png", z_up=False,
                 grid_shape=(int(depth_m.shape[0]), int(depth_m.shape[1])), pixel_index=pixel_index)


def _read_ply(path: Path) -> Coords:
    """PLY vertex x, y, z."""
    return read_ply(path), None


def _read_las(path: Path) -> Coords:
    """LAS/LAZ scaled x, y, z; the header offsets are the preferred origin."""
    try:
        return read_las(path)
    except InputError:
        raise
    except Exception:
        _check_las_size(path)  # a file cut short gets a clear message, not laspy's buffer error
        raise


def _check_las_size(path: Path) -> None:
    """Raise InputError if an uncompressed LAS file is shorter than its header says."""
    import laspy

    try:
        with laspy.open(str(path)) as reader:
            header = reader.header
    except Exception:  # noqa: BLE001 - the header itself is unreadable: keep the original error
        return
    if header.are_points_compressed:
        return
    expected = header.offset_to_point_data + header.point_count * header.point_format.size
    actual = path.stat().st_size
    if actual < expected:
        raise InputError(f"truncated LAS file: {actual} bytes, the header says {header.point_count} points "
                         f"({expected} bytes)", path=path)


def _read_pcd(path: Path) -> Coords:
    """PCD (ascii, binary, binary_compressed) x, y, z through pypcd4."""
    from pypcd4 import PointCloud

    pc = PointCloud.from_path(path)
    data = np.atleast_1d(pc.pc_data)
    missing = [axis for axis in ("x", "y", "z") if axis not in (data.dtype.names or ())]
    if missing:
        raise InputError(f"PCD file lacks field(s) {', '.join(missing)}", path=path)
    if len(data) != pc.metadata.points:
        raise InputError(f"truncated PCD file: header says {pc.metadata.points} points, "
                         f"found {len(data)}", path=path)
    return np.column_stack([data[axis].astype(np.float64) for axis in ("x", "y", "z")]), None


def _read_text(path: Path) -> Coords:
    """x y z in the first three columns of a whitespace- or comma-separated text file."""
    skip, delimiter = _sniff_text(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
        data = np.loadtxt(path, dtype=np.float64, delimiter=delimiter, skiprows=skip,
                          usecols=(0, 1, 2), ndmin=2, comments="#", encoding="utf-8-sig")
    return data, None


def _sniff_text(path: Path, max_lines: int = 1000) -> tuple[int, str | None]:
    """Return (lines to skip, delimiter): skip through one non-numeric header line; ',' or whitespace."""
    skip = 0
    with open(path, encoding="utf-8-sig", errors="replace") as stream:
        for number, line in enumerate(stream, start=1):
            text = line.split("#", 1)[0].strip()
            if text:
                delimiter = "," if "," in text else None
                if _numeric_row(text, delimiter, number, path):
                    return skip, delimiter
                if skip:
                    raise InputError(f"line {number}: expected numbers x y z, got {text[:40]!r}",
                                     path=path)
                skip = number  # header line: skip it and everything before it
            if number >= max_lines:
                break
    raise InputError("no points (only a header, blank or comment lines)", path=path)


def _numeric_row(text: str, delimiter: str | None, number: int, path: Path) -> bool:
    """True if the first three fields of ``text`` are numbers; raise if a numeric row is too short."""
    tokens = [t.strip() for t in text.split(delimiter)]
    try:
        [float(t) for t in tokens[:3]]
    except ValueError:
        return False
    if len(tokens) < 3:
        raise InputError(f"line {number}: expected at least 3 columns (x y z), got {len(tokens)}",
                         path=path)
    return True


def _read_npy(path: Path) -> Coords:
    """A numeric N x >=3 array (or structured with x, y, z fields); pickles are never loaded."""
    try:
        array = np.load(path, allow_pickle=False)
    except ValueError as exc:
        if "pickle" in str(exc):
            raise InputError("NPY file holds an object array or pickled data; only numeric "
                             "N x 3 arrays are accepted", path=path) from exc
        raise
    if not isinstance(array, np.ndarray):
        getattr(array, "close", lambda: None)()
        raise InputError("not a single NPY array (an .npz archive?)", path=path)
    return _npy_coords(array, path), None


def _npy_coords(array: np.ndarray, path: Path) -> np.ndarray:
    """Validate an NPY array and return its first three columns (or x, y, z fields) as float64."""
    names = array.dtype.names or ()
    if names and all(axis in names for axis in ("x", "y", "z")) and array.ndim == 1:
        columns = [array[axis] for axis in ("x", "y", "z")]
        if all(_is_real(c.dtype) for c in columns):
            return np.column_stack([c.astype(np.float64) for c in columns])
    elif _is_real(array.dtype) and array.ndim == 2 and array.shape[1] >= 3:
        return array[:, :3].astype(np.float64)
    raise InputError(f"NPY array must be numeric N x 3 (or N x >=3), got dtype {array.dtype} "
                     f"with shape {array.shape}", path=path)


def _is_real(dtype: np.dtype) -> bool:
    """True for integer and floating dtypes (not bool, complex, object, strings)."""
    return np.issubdtype(dtype, np.integer) or np.issubdtype(dtype, np.floating)


_READERS: dict[str, tuple[str, Callable[[Path], Coords]]] = {
    ".ply": ("ply", _read_ply),
    ".pcd": ("pcd", _read_pcd),
    ".las": ("las", _read_las),
    ".laz": ("laz", _read_las),
    ".xyz": ("xyz", _read_text),
    ".txt": ("txt", _read_text),
    ".csv": ("csv", _read_text),
    ".npy": ("npy", _read_npy),
}
