"""read_cloud: round trips of every format, units, georeferenced precision, NaN rows, bad inputs."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import imageio.v3 as iio
import laspy
import numpy as np
import pytest
from plyfile import PlyData, PlyElement
from pypcd4 import Encoding, PointCloud

from manholescan.errors import InputError
from manholescan.io import (
    SUPPORTED_SUFFIXES,
    Cloud,
    Intrinsics,
    depth_to_points,
    load_intrinsics,
    read_cloud,
    write_las,
    write_ply,
)

INTR = Intrinsics(width=6, height=4, fx=50.0, fy=52.0, cx=2.5, cy=1.5, depth_scale=0.001)


@pytest.fixture
def pts() -> np.ndarray:
    """A small local cloud in metres (millimetre resolution)."""
    rng = np.random.default_rng(0)
    return np.round(rng.uniform(-2.0, 2.0, size=(50, 3)), 3)


def _utm(n: int = 40) -> np.ndarray:
    """UTM-sized coordinates with sub-millimetre digits."""
    rng = np.random.default_rng(1)
    base = np.array([500_123.0, 4_600_321.0, 251.0])
    return base + np.round(rng.uniform(0.0, 5.0, size=(n, 3)), 4)


def _write_pcd(path: Path, points: np.ndarray, encoding: Encoding) -> Path:
    """Write x, y, z (float64) plus a float32 intensity as PCD with the given encoding."""
    intensity = np.arange(len(points), dtype=np.float32)
    pc = PointCloud.from_points([points[:, 0], points[:, 1], points[:, 2], intensity],
                                ("x", "y", "z", "intensity"),
                                (np.float64, np.float64, np.float64, np.float32))
    pc.save(path, encoding=encoding)
    return path


def _depth_image() -> np.ndarray:
    """A 4 x 6 millimetre depth image with a few invalid (zero) pixels."""
    depth = (1000 + 10 * np.arange(24, dtype=np.uint16)).reshape(4, 6)
    depth[0, 0] = depth[2, 3] = depth[3, 5] = 0
    return depth.astype(np.uint16)


def _assert_named(info: pytest.ExceptionInfo[InputError], path: Path) -> None:
    """The error message names the offending file."""
    assert path.name in str(info.value)


# --- round trips -------------------------------------------------------------------------------


@pytest.mark.parametrize("binary", [False, True])
def test_ply_round_trip(tmp_path: Path, pts: np.ndarray, binary: bool) -> None:
    path = write_ply(tmp_path / "c.ply", pts, {"h": np.zeros(len(pts), np.float32)}, binary=binary)
    cloud = read_cloud(path)
    assert isinstance(cloud, Cloud) and cloud.format == "ply" and not cloud.z_up
    assert cloud.points.dtype == np.float64 and cloud.points.shape == pts.shape
    np.testing.assert_allclose(cloud.points, pts, atol=1e-12)
    assert cloud.origin.tolist() == [0.0, 0.0, 0.0] and cloud.warnings == []
    assert cloud.grid_shape is None and cloud.pixel_index is None and cloud.source == path


def test_ply_float32_upper_case_suffix(tmp_path: Path, pts: np.ndarray) -> None:
    vertex = np.array([tuple(p) for p in pts], dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    path = tmp_path / "C.PLY"
    PlyData([PlyElement.describe(vertex, "vertex")]).write(str(path))
    np.testing.assert_allclose(read_cloud(path).points, pts, atol=1e-6)


@pytest.mark.parametrize("encoding", [Encoding.ASCII, Encoding.BINARY, Encoding.BINARY_COMPRESSED])
def test_pcd_round_trip(tmp_path: Path, pts: np.ndarray, encoding: Encoding) -> None:
    cloud = read_cloud(_write_pcd(tmp_path / "c.pcd", pts, encoding))
    assert cloud.format == "pcd" and not cloud.z_up
    np.testing.assert_allclose(cloud.points, pts, atol=1e-9)


def test_pcd_single_point_ascii(tmp_path: Path) -> None:
    cloud = read_cloud(_write_pcd(tmp_path / "one.pcd", np.array([[1.0, 2.0, 3.0]]), Encoding.ASCII))
    np.testing.assert_allclose(cloud.points, [[1.0, 2.0, 3.0]])


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_las_laz_round_trip(tmp_path: Path, pts: np.ndarray, suffix: str) -> None:
    path = write_las(tmp_path / f"c{suffix}", pts, {"classification": np.full(len(pts), 11, np.uint8)})
    cloud = read_cloud(path)
    assert cloud.format == suffix[1:] and cloud.z_up
    np.testing.assert_allclose(cloud.points, pts, atol=1e-4)


def test_las_written_by_laspy_defaults(tmp_path: Path, pts: np.ndarray) -> None:
    las = laspy.LasData(laspy.LasHeader(point_format=3, version="1.2"))
    las.header.scales = [0.001] * 3
    las.x, las.y, las.z = pts[:, 0], pts[:, 1], pts[:, 2]
    path = tmp_path / "plain.las"
    las.write(str(path))
    np.testing.assert_allclose(read_cloud(path).points, pts, atol=1e-9)


@pytest.mark.parametrize("suffix", [".xyz", ".txt", ".csv"])
@pytest.mark.parametrize("header", [None, "x y z", "x,y,z,intensity"])
@pytest.mark.parametrize("comma", [False, True])
def test_text_round_trip(tmp_path: Path, pts: np.ndarray, suffix: str, header: str | None,
                         comma: bool) -> None:
    sep = ", " if comma else " \t"
    rows = [sep.join(f"{v:.3f}" for v in (*p, 7.0)) for p in pts]
    lines = ["# exported by a scanner", *([header] if header else []), *rows, ""]
    path = tmp_path / f"c{suffix}"
    path.write_text("\n".join(lines))
    cloud = read_cloud(path)
    assert cloud.format == suffix[1:]
    np.testing.assert_allclose(cloud.points, pts, atol=1e-12)


def test_text_single_row_and_bom(tmp_path: Path) -> None:
    path = tmp_path / "one.csv"
    path.write_text("\ufeff1,2,3\n", encoding="utf-8")
    np.testing.assert_allclose(read_cloud(path).points, [[1.0, 2.0, 3.0]])


@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.int32])
def test_npy_round_trip(tmp_path: Path, pts: np.ndarray, dtype: type) -> None:
    data = np.column_stack([pts * (1000 if dtype is np.int32 else 1), np.ones(len(pts))]).astype(dtype)
    np.save(tmp_path / "c.npy", data)
    cloud = read_cloud(tmp_path / "c.npy", units="mm" if dtype is np.int32 else "m")
    assert cloud.format == "npy"
    np.testing.assert_allclose(cloud.points, pts, atol=1e-6)


def test_npy_structured_xyz(tmp_path: Path, pts: np.ndarray) -> None:
    data = np.zeros(len(pts), dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("i", "u2")])
    data["x"], data["y"], data["z"] = pts.T
    np.save(tmp_path / "s.npy", data)
    np.testing.assert_allclose(read_cloud(tmp_path / "s.npy").points, pts)


# --- depth PNG ---------------------------------------------------------------------------------


def _expected_depth_points() -> tuple[np.ndarray, np.ndarray]:
    """Hand-computed back-projection of ``_depth_image`` with ``INTR``."""
    depth = _depth_image().astype(np.float64) * 0.001
    v, u = np.nonzero(depth > 0)
    z = depth[v, u]
    pts = np.column_stack([(u - INTR.cx) * z / INTR.fx, (v - INTR.cy) * z / INTR.fy, z])
    return pts, (v * INTR.width + u).astype(np.int64)


def _open3d_json(intr: Intrinsics, **extra: float) -> dict:
    """Open3D's PinholeCameraIntrinsic JSON (column-major intrinsic_matrix)."""
    matrix = [intr.fx, 0, 0, 0, intr.fy, 0, intr.cx, intr.cy, 1]
    return {"width": intr.width, "height": intr.height, "intrinsic_matrix": matrix, **extra}


@pytest.mark.parametrize("form", ["plain", "open3d"])
def test_depth_png_with_explicit_intrinsics(tmp_path: Path, form: str) -> None:
    png = tmp_path / "frame.png"
    iio.imwrite(png, _depth_image())
    data = INTR.to_json_dict() if form == "plain" else _open3d_json(INTR)
    (tmp_path / "cam.json").write_text(json.dumps(data))
    cloud = read_cloud(png, intrinsics=tmp_path / "cam.json", units="cm")  # units ignored
    expected, index = _expected_depth_points()
    assert cloud.format == "depth_png" and not cloud.z_up and cloud.grid_shape == (4, 6)
    np.testing.assert_allclose(cloud.points, expected, atol=1e-12)
    np.testing.assert_array_equal(cloud.pixel_index, index)
    assert cloud.pixel_index.dtype == np.int64 and cloud.warnings == []


def test_depth_png_implicit_lookup_and_fallback(tmp_path: Path) -> None:
    png = tmp_path / "scan01_depth.png"
    iio.imwrite(png, _depth_image())
    (tmp_path / "intrinsics.json").write_text(json.dumps(_open3d_json(INTR, depth_scale=0.002)))
    fallback = read_cloud(png)
    (tmp_path / "scan01_intrinsics.json").write_text(json.dumps(INTR.to_json_dict()))
    cloud = read_cloud(png)
    expected, _ = _expected_depth_points()
    np.testing.assert_allclose(cloud.points, expected, atol=1e-12)
    np.testing.assert_allclose(fallback.points, 2 * expected, atol=1e-12)


def test_depth_png_intrinsics_object(tmp_path: Path) -> None:
    png = tmp_path / "d.png"
    iio.imwrite(png, _depth_image())
    assert len(read_cloud(png, intrinsics=INTR)) == 21


def test_load_intrinsics_forms(tmp_path: Path) -> None:
    (tmp_path / "a.json").write_text(json.dumps(INTR.to_json_dict()))
    (tmp_path / "b.json").write_text(json.dumps(_open3d_json(INTR)))
    plain = {k: v for k, v in INTR.to_json_dict().items() if k != "depth_scale"}
    (tmp_path / "c.json").write_text(json.dumps(plain))
    for name in ("a.json", "b.json", "c.json"):
        assert load_intrinsics(tmp_path / name) == INTR


def test_depth_to_points_skips_nan_and_zero() -> None:
    depth = np.array([[1.0, 0.0], [np.nan, 2.0]])
    intr = Intrinsics(width=2, height=2, fx=1.0, fy=1.0, cx=0.0, cy=0.0)
    points, index = depth_to_points(depth, intr)
    np.testing.assert_array_equal(index, [0, 3])
    np.testing.assert_allclose(points, [[0.0, 0.0, 1.0], [2.0, 2.0, 2.0]])


# --- units, georeferenced, NaN -----------------------------------------------------------------


@pytest.mark.parametrize(("units", "factor"), [("m", 1.0), ("cm", 100.0), ("mm", 1000.0)])
def test_units(tmp_path: Path, pts: np.ndarray, units: str, factor: float) -> None:
    np.savetxt(tmp_path / "u.xyz", pts * factor, fmt="%.6f")
    np.testing.assert_allclose(read_cloud(tmp_path / "u.xyz", units=units).points, pts, atol=1e-9)


def test_unknown_units(tmp_path: Path, pts: np.ndarray) -> None:
    np.save(tmp_path / "u.npy", pts)
    with pytest.raises(InputError, match="unknown units") as info:
        read_cloud(tmp_path / "u.npy", units="ft")
    _assert_named(info, tmp_path / "u.npy")


@pytest.mark.parametrize("fmt", ["ply", "pcd", "las", "laz", "xyz", "npy"])
def test_utm_coordinates_keep_millimetres(tmp_path: Path, fmt: str) -> None:
    utm = _utm()
    path = tmp_path / f"utm.{fmt}"
    if fmt == "ply":
        write_ply(path, utm)
    elif fmt == "pcd":
        _write_pcd(path, utm, Encoding.BINARY)
    elif fmt in ("las", "laz"):
        write_las(path, utm)
    elif fmt == "xyz":
        np.savetxt(path, utm, fmt="%.4f")
    else:
        np.save(path, utm)
    cloud = read_cloud(path)
    assert cloud.z_up and np.abs(cloud.origin).max() > 1e4
    assert np.abs(cloud.points).max() < 1e3  # recentred
    np.testing.assert_allclose(cloud.points + cloud.origin, utm, rtol=0, atol=1e-3)
    if fmt in ("las", "laz"):
        np.testing.assert_array_equal(cloud.origin, np.floor(utm.min(axis=0)))  # the header offset
    else:
        np.testing.assert_array_equal(cloud.origin, np.round(utm.mean(axis=0)))


def test_nan_rows_dropped_with_warning(tmp_path: Path, pts: np.ndarray) -> None:
    data = pts.copy()
    data[[3, 7], 1] = np.nan
    data[11, 2] = np.inf
    np.save(tmp_path / "n.npy", data)
    cloud = read_cloud(tmp_path / "n.npy")
    assert len(cloud) == len(pts) - 3
    assert cloud.warnings == [f"dropped 3 of {len(pts)} rows with NaN or Inf coordinates"]
    np.testing.assert_allclose(cloud.points, np.delete(pts, [3, 7, 11], axis=0))


def test_rows_at_the_sensor_origin_dropped_with_warning(tmp_path: Path, pts: np.ndarray) -> None:
    """An organised depth-camera export writes each pixel without depth as (0, 0, 0)."""
    data = np.insert(pts, [2, 2, 5], 0.0, axis=0)
    data[0, :2] = 0.0  # z and one more coordinate of a real point may be 0: only the full origin is dropped
    write_ply(tmp_path / "z.ply", data)
    cloud = read_cloud(tmp_path / "z.ply")
    assert cloud.warnings == [f"dropped 3 of {len(data)} rows at (0, 0, 0), a depth camera's 'no depth'"]
    np.testing.assert_allclose(cloud.points, np.delete(data, [2, 3, 7], axis=0), atol=1e-6)
    write_ply(tmp_path / "all.ply", np.zeros((7, 3)))
    with pytest.raises(InputError, match=r"all 7 points are at \(0, 0, 0\): no depth"):
        read_cloud(tmp_path / "all.ply")


def test_nan_rows_in_text(tmp_path: Path) -> None:
    (tmp_path / "n.txt").write_text("1 2 3\nnan 1 1\n4 5 6\n")
    cloud = read_cloud(tmp_path / "n.txt")
    assert len(cloud) == 2 and "dropped 1 of 3" in cloud.warnings[0]


# --- bad inputs --------------------------------------------------------------------------------


def _bad_files(tmp_path: Path, pts: np.ndarray) -> dict[str, tuple[Path, dict]]:
    """Every kind of bad input: name -> (path, read_cloud keyword arguments)."""
    out: dict[str, tuple[Path, dict]] = {}

    def add(name: str, path: Path, **kwargs: object) -> None:
        out[name] = (path, kwargs)

    add("missing", tmp_path / "missing.ply")
    (tmp_path / "folder.ply").mkdir()
    add("directory", tmp_path / "folder.ply")
    (tmp_path / "empty.las").write_bytes(b"")
    add("empty", tmp_path / "empty.las")
    (tmp_path / "cloud.e57").write_bytes(b"x")
    add("unknown suffix", tmp_path / "cloud.e57")
    write_ply(tmp_path / "zero.ply", np.empty((0, 3)))
    add("zero points ply", tmp_path / "zero.ply")
    (tmp_path / "header_only.csv").write_text("x,y,z\n")
    add("zero points csv", tmp_path / "header_only.csv")
    (tmp_path / "comments.txt").write_text("# nothing\n\n")
    add("comments only", tmp_path / "comments.txt")
    (tmp_path / "two_cols.xyz").write_text("1 2\n3 4\n")
    add("two columns", tmp_path / "two_cols.xyz")
    (tmp_path / "ragged.xyz").write_text("1 2 3\n4 5\n")
    add("ragged text", tmp_path / "ragged.xyz")
    np.save(tmp_path / "allnan.npy", np.full((5, 3), np.nan))
    add("all nan", tmp_path / "allnan.npy")
    full = write_ply(tmp_path / "full.ply", pts).read_bytes()
    (tmp_path / "truncated.ply").write_bytes(full[: len(full) - 100])
    add("truncated ply", tmp_path / "truncated.ply")
    pcd = _write_pcd(tmp_path / "full.pcd", pts, Encoding.BINARY).read_bytes()
    (tmp_path / "truncated.pcd").write_bytes(pcd[: len(pcd) - 28 * 5])
    add("truncated pcd", tmp_path / "truncated.pcd")
    (tmp_path / "odd.pcd").write_bytes(pcd[: len(pcd) - 7])
    add("partial record pcd", tmp_path / "odd.pcd")
    pcdz = _write_pcd(tmp_path / "fullz.pcd", pts, Encoding.BINARY_COMPRESSED).read_bytes()
    (tmp_path / "truncated_z.pcd").write_bytes(pcdz[: len(pcdz) - 50])
    add("truncated compressed pcd", tmp_path / "truncated_z.pcd")
    (tmp_path / "garbage.pcd").write_bytes(b"not a pcd header\n" * 3)
    add("corrupt pcd", tmp_path / "garbage.pcd")
    las = write_las(tmp_path / "full.las", pts).read_bytes()
    (tmp_path / "truncated.las").write_bytes(las[: len(las) - 40])
    add("truncated las", tmp_path / "truncated.las")
    (tmp_path / "short.las").write_bytes(las[: len(las) - 2 * 30])  # two whole format-6 records
    add("short las", tmp_path / "short.las")
    (tmp_path / "garbage.laz").write_bytes(np.random.default_rng(2).bytes(500))
    add("corrupt laz", tmp_path / "garbage.laz")
    np.save(tmp_path / "object.npy", np.array([[1, "a", None]], dtype=object), allow_pickle=True)
    add("object npy", tmp_path / "object.npy")
    np.save(tmp_path / "flat.npy", np.arange(9.0))
    add("1-d npy", tmp_path / "flat.npy")
    np.save(tmp_path / "narrow.npy", np.ones((4, 2)))
    add("N x 2 npy", tmp_path / "narrow.npy")
    np.save(tmp_path / "strings.npy", np.array([["1", "2", "3"]]))
    add("string npy", tmp_path / "strings.npy")
    (tmp_path / "junk.npy").write_bytes(b"\x93NUMPY garbage")
    add("corrupt npy", tmp_path / "junk.npy")
    (tmp_path / "pickled.npy").write_bytes(pickle.dumps([[1.0, 2.0, 3.0]]))
    add("pickle npy", tmp_path / "pickled.npy")
    no_xyz = np.zeros(3, dtype=[("a", "f4"), ("b", "f4"), ("c", "f4")])
    PlyData([PlyElement.describe(no_xyz, "vertex")]).write(str(tmp_path / "noxyz.ply"))
    add("ply without xyz", tmp_path / "noxyz.ply")
    iio.imwrite(tmp_path / "lonely_depth.png", _depth_image())
    add("png without intrinsics", tmp_path / "lonely_depth.png")
    iio.imwrite(tmp_path / "eight.png", _depth_image().astype(np.uint8))
    add("8-bit png", tmp_path / "eight.png", intrinsics=INTR)
    iio.imwrite(tmp_path / "small.png", _depth_image()[:3])
    add("size mismatch", tmp_path / "small.png", intrinsics=INTR)
    iio.imwrite(tmp_path / "black.png", np.zeros((4, 6), np.uint16))
    add("no valid pixels", tmp_path / "black.png", intrinsics=INTR)
    png = (tmp_path / "small.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(png[:40])
    add("truncated png", tmp_path / "cut.png", intrinsics=INTR)
    return out


BAD_NAMES = [
    "missing", "directory", "empty", "unknown suffix", "zero points ply", "zero points csv",
    "comments only", "two columns", "ragged text", "all nan", "truncated ply", "truncated pcd",
    "partial record pcd", "truncated compressed pcd", "corrupt pcd", "truncated las", "short las",
    "corrupt laz", "object npy", "1-d npy", "N x 2 npy", "string npy", "corrupt npy", "pickle npy",
    "ply without xyz", "png without intrinsics", "8-bit png", "size mismatch", "no valid pixels",
    "truncated png",
]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_bad_input_raises_input_error(tmp_path: Path, pts: np.ndarray, name: str) -> None:
    path, kwargs = _bad_files(tmp_path, pts)[name]
    with pytest.raises(InputError) as info:
        read_cloud(path, **kwargs)
    assert type(info.value) is InputError
    _assert_named(info, path)
    assert info.value.path == str(path)


@pytest.mark.parametrize(
    ("name", "match"),
    [("missing", "not found"), ("directory", "directory"), ("empty", "empty file"),
     ("zero points ply", "no points"), ("all nan", "all 5 rows have NaN"),
     ("object npy", "object array"), ("1-d npy", "N x 3"), ("ply without xyz", "x, y, z"),
     ("png without intrinsics", "lonely_intrinsics.json or intrinsics.json"),
     ("8-bit png", "not a 16-bit depth image"), ("size mismatch", "6x3"),
     ("truncated ply", "cannot read ply file"), ("truncated pcd", "truncated PCD"),
     ("short las", "truncated LAS")],
)
def test_bad_input_messages(tmp_path: Path, pts: np.ndarray, name: str, match: str) -> None:
    path, kwargs = _bad_files(tmp_path, pts)[name]
    with pytest.raises(InputError, match=match):
        read_cloud(path, **kwargs)


def test_unknown_suffix_lists_supported(tmp_path: Path) -> None:
    (tmp_path / "a.e57").write_bytes(b"x")
    with pytest.raises(InputError) as info:
        read_cloud(tmp_path / "a.e57")
    assert all(s in str(info.value) for s in SUPPORTED_SUFFIXES)


@pytest.mark.parametrize(
    ("content", "match"),
    [("{not json", "not valid JSON"), ('{"width": 6, "height": 4, "fx": 50}', "cx, cy"),
     ('{"width": 6, "height": 4}', "fx, fy, cx, cy"), ("[1, 2]", "must be an object"),
     ('{"width": 6, "height": 4, "intrinsic_matrix": [1, 2]}', "9 numbers"),
     ('{"width": 6, "height": 4, "fx": 0, "fy": 1, "cx": 1, "cy": 1}', "positive"),
     ('{"width": "six", "height": 4, "fx": 1, "fy": 1, "cx": 1, "cy": 1}', "numbers")],
)
def test_bad_intrinsics_json(tmp_path: Path, content: str, match: str) -> None:
    png = tmp_path / "f_depth.png"
    iio.imwrite(png, _depth_image())
    (tmp_path / "f_intrinsics.json").write_text(content)
    with pytest.raises(InputError, match=match) as info:
        read_cloud(png)
    _assert_named(info, tmp_path / "f_intrinsics.json")


def test_missing_explicit_intrinsics_file(tmp_path: Path) -> None:
    png = tmp_path / "d.png"
    iio.imwrite(png, _depth_image())
    with pytest.raises(InputError, match="intrinsics file not found") as info:
        read_cloud(png, intrinsics=tmp_path / "nope.json")
    _assert_named(info, tmp_path / "nope.json")


def test_units_hint_only_for_a_cloud_wider_than_a_depth_camera_sees():
    from manholescan.io.readers import units_hint

    rng = np.random.default_rng(4)
    metres = rng.uniform(-0.8, 0.8, (5000, 3)) + [0.0, 0.0, 1.2]
    assert units_hint(metres) is None
    assert units_hint(metres + [512_000.0, 5_400_000.0, 300.0]) is None  # UTM offsets: the spread counts
    assert "--units mm" in units_hint(metres * 1000.0)
    stray = metres.copy()
    stray[:10] *= 1000.0  # a few stray points are not the cloud's scale
    assert units_hint(stray) is None
    assert units_hint(np.zeros((0, 3))) is None
