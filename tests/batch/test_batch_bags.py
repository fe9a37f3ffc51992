"""ROS bags as batch inputs: tiny ROS 2 (sqlite3, mcap) and ROS 1 bags written with rosbags in the test."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

rosbags = pytest.importorskip("rosbags")

from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from manholescan import Config, inspect_frame  # noqa: E402
from manholescan.batch import expand_inputs, iter_scans, read_results, run_batch  # noqa: E402
from manholescan.cli import main  # noqa: E402
from manholescan.errors import InputError  # noqa: E402
from manholescan.io.rosbag import pointcloud2_xyz  # noqa: E402
from manholescan.simulate import Camera, make_scene, render_depth  # noqa: E402

SMALL_CAMERA = Camera(width=320, height=240, fx=285.0, fy=285.0, cx=159.5, cy=119.5)  #: half the simulator's
T0 = 1_700_000_000_000_000_000
ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = get_typestore(Stores.ROS1_NOETIC)
PC2, IMAGE, INFO, STRING = ("sensor_msgs/msg/PointCloud2", "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo",
                            "std_msgs/msg/String")


# ----------------------------------------------------------------------------- messages


def _header(store, stamp_ns: int):
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    if store is ROS1:
        return t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id="camera_depth_optical_frame")
    return t["std_msgs/msg/Header"](stamp=stamp, frame_id="camera_depth_optical_frame")


def _cloud_msg(store, points: np.ndarray, stamp_ns: int, *, big_endian: bool = False, rows: int = 1):
    """A PointCloud2 of float32 x, y, z plus an intensity field and 4 bytes of padding per point."""
    t = store.types
    order = ">" if big_endian else "<"
    dtype = np.dtype({"names": ["x", "y", "z", "intensity"], "formats": [order + "f4"] * 4,
                      "offsets": [0, 4, 8, 12], "itemsize": 20})
    n = len(points) - len(points) % rows
    packed = np.zeros(n, dtype=dtype)
    packed["x"], packed["y"], packed["z"] = points[:n, 0], points[:n, 1], points[:n, 2]
    width = n // rows
    padded = np.zeros((rows, width * 20 + 8), dtype=np.uint8)  # 8 bytes of padding at the end of each row
    padded[:, : width * 20] = packed.view(np.uint8).reshape(rows, width * 20)
    fields = [t["sensor_msgs/msg/PointField"](name=name, offset=4 * i, datatype=7, count=1)
              for i, name in enumerate(["x", "y", "z", "intensity"])]
    return t[PC2](header=_header(store, stamp_ns), height=rows, width=width, fields=fields, is_bigendian=big_endian,
                  point_step=20, row_step=width * 20 + 8, data=padded.ravel(), is_dense=False)


def _image_msg(store, depth: np.ndarray, stamp_ns: int):
    encoding = "16UC1" if depth.dtype == np.uint16 else "32FC1"
    data = np.ascontiguousarray(depth).view(np.uint8).ravel()
    return store.types[IMAGE](header=_header(store, stamp_ns), height=depth.shape[0], width=depth.shape[1],
                              encoding=encoding, is_bigendian=0, step=depth.shape[1] * depth.itemsize, data=data)


def _info_msg(store, camera: Camera, stamp_ns: int):
    t = store.types
    k = np.array([camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1], dtype=np.float64)
    p = np.array([camera.fx, 0, camera.cx, 0, 0, camera.fy, camera.cy, 0, 0, 0, 1, 0], dtype=np.float64)
    roi = t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    names = ("D", "K", "R", "P") if store is ROS1 else ("d", "k", "r", "p")
    matrices = dict(zip(names, (np.zeros(5), k, np.eye(3).ravel(), p)))
    return t[INFO](header=_header(store, stamp_ns), height=camera.height, width=camera.width,
                   distortion_model="plumb_bob", binning_x=0, binning_y=0, roi=roi, **matrices)


def _serialize(store, message) -> bytes:
    kind = message.__msgtype__
    return store.serialize_ros1(message, kind) if store is ROS1 else store.serialize_cdr(message, kind)


def write_bag(path: Path, messages: list[tuple[str, int, object]], *, storage: str = "sqlite3") -> Path:
    """A bag of (topic, timestamp, message): ROS 1 for a .bag path, else ROS 2 (sqlite3 or mcap)."""
    store = ROS1 if path.suffix == ".bag" else ROS2
    if store is ROS1:
        writer = Writer1(path)
    else:
        writer = Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
    connections = {}
    with writer:
        for topic, stamp, message in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, message.__msgtype__, typestore=store)
            writer.write(connections[topic], stamp, _serialize(store, message))
    return path


# ----------------------------------------------------------------------------- frames


def _scene_depth(kind: str, seed: int, **overrides) -> np.ndarray:
    scene = make_scene(kind, np.random.default_rng([41, seed]), **overrides)
    return render_depth(scene, SMALL_CAMERA, np.random.default_rng([41, seed, 1]))


def _points(depth: np.ndarray) -> np.ndarray:
    """Camera-frame points of a depth image, with NaN rows where it has no depth (as a driver sends)."""
    v, u = np.indices(depth.shape)
    z = np.where(depth > 0, depth, np.nan)
    xyz = np.column_stack([((u - SMALL_CAMERA.cx) * z / SMALL_CAMERA.fx).ravel(),
                           ((v - SMALL_CAMERA.cy) * z / SMALL_CAMERA.fy).ravel(), z.ravel()])
    return xyz.astype(np.float32)


def _intrinsics() -> dict[str, float]:
    return {"fx": SMALL_CAMERA.fx, "fy": SMALL_CAMERA.fy, "cx": SMALL_CAMERA.cx, "cy": SMALL_CAMERA.cy}


@pytest.fixture(scope="module")
def frames() -> dict[str, np.ndarray]:
    sunk = _scene_depth("cover", 0, offset_m=-0.04, radius_m=0.30)
    road = _scene_depth("road", 1)
    box = _scene_depth("box", 2, box_height_m=0.06)
    return {"sunk_points": _points(sunk), "road_points": _points(road), "sunk_mm": np.round(sunk * 1000).astype(np.uint16),
            "box_m": box.astype(np.float32), "road_m": road.astype(np.float32)}


@pytest.fixture(scope="module")
def bags(frames, tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("bags")
    ros2 = write_bag(root / "drive_ros2", [
        ("/camera/depth/camera_info", T0, _info_msg(ROS2, SMALL_CAMERA, T0)),
        ("/camera/depth/points", T0 + 10, _cloud_msg(ROS2, frames["sunk_points"], T0 + 10)),
        ("/camera/depth/image_raw", T0 + 20, _image_msg(ROS2, frames["sunk_mm"], T0 + 20)),
        ("/camera/depth/points", T0 + 30, _cloud_msg(ROS2, frames["road_points"], T0 + 30, rows=2)),
        ("/notes", T0 + 40, ROS2.types[STRING](data="not a frame")),
    ])
    mcap = write_bag(root / "drive_mcap", [
        ("/cam/depth/camera_info", T0, _info_msg(ROS2, SMALL_CAMERA, T0)),
        ("/cam/depth/image_rect", T0 + 5, _image_msg(ROS2, frames["box_m"], T0 + 5)),
    ], storage="mcap")
    ros1 = write_bag(root / "drive.bag", [
        ("/camera/depth/camera_info", T0, _info_msg(ROS1, SMALL_CAMERA, T0)),
        ("/camera/depth/image_raw", T0 + 1, _image_msg(ROS1, frames["road_m"], T0 + 1)),
        ("/velodyne_points", T0 + 2, _cloud_msg(ROS1, frames["road_points"], T0 + 2, big_endian=True, rows=4)),
    ])
    notes = write_bag(root / "notes_only", [("/notes", T0, ROS2.types[STRING](data="hello"))])
    return {"ros2": ros2, "mcap": next(mcap.glob("*.mcap")), "ros1": ros1, "notes": notes}


def _expected(report, bag: Path, topic: str, stamp: int) -> dict[str, str]:
    return {"file": str(bag), "status": report.status, "anomaly_type": report.anomaly_type,
            "height_cm": f"{report.height_cm:.4f}", "error": "", "bag": str(bag), "topic": topic,
            "timestamp_ns": str(stamp)}


def _strip(row: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in row.items() if k not in ("seconds", "report", "method")}


def test_every_frame_of_every_bag_is_a_row_equal_to_inspecting_it_in_memory(bags, frames, tmp_path):
    summary = run_batch([bags["ros2"], bags["mcap"], bags["ros1"]], tmp_path / "out", progress=False)
    rows = read_results(summary.results_csv)
    expected = [
        _expected(inspect_frame(frames["sunk_points"].astype(np.float64)), bags["ros2"], "/camera/depth/points", T0 + 10),
        _expected(inspect_frame(frames["sunk_mm"], _intrinsics()), bags["ros2"], "/camera/depth/image_raw", T0 + 20),
        _expected(inspect_frame(frames["road_points"][: len(frames["road_points"]) // 2 * 2].astype(np.float64)),
                  bags["ros2"], "/camera/depth/points", T0 + 30),
        _expected(inspect_frame(frames["box_m"], _intrinsics()), bags["mcap"], "/cam/depth/image_rect", T0 + 5),
        _expected(inspect_frame(frames["road_m"], _intrinsics()), bags["ros1"], "/camera/depth/image_raw", T0 + 1),
        _expected(inspect_frame(frames["road_points"][: len(frames["road_points"]) // 4 * 4].astype(np.float64)),
                  bags["ros1"], "/velodyne_points", T0 + 2),
    ]
    assert [_strip(r) for r in rows] == expected
    assert [r["status"] for r in rows] == ["abnormal", "abnormal", "normal", "abnormal", "normal", "normal"]
    assert rows[0]["anomaly_type"] == rows[1]["anomaly_type"] == "manhole_cover"
    report = json.loads((tmp_path / "out" / rows[1]["report"]).read_text(encoding="utf-8"))
    assert (report["bag"], report["topic"], report["timestamp_ns"]) == (str(bags["ros2"]), "/camera/depth/image_raw",
                                                                        T0 + 20)
    assert rows[1]["report"] == f"reports/drive_ros2_camera_depth_image_raw_{T0 + 20}.json"
    assert summary.errors == 0


def test_pointcloud2_decoding_drops_nan_rows_and_reads_big_endian():
    points = np.array([[0.1, 0.2, 1.0], [np.nan, np.nan, np.nan], [0.3, -0.1, 1.2], [0.0, 0.0, 2.0]], np.float32)
    for big in (False, True):
        xyz = pointcloud2_xyz(_cloud_msg(ROS2, points, T0, big_endian=big, rows=2))
        np.testing.assert_array_equal(xyz, points[[0, 2, 3]].astype(np.float64))


def test_topic_chooses_and_resume_skips_frames_already_done(bags, tmp_path):
    out = tmp_path / "out"
    first = run_batch([bags["ros2"]], out, progress=False, topics=["/camera/depth/points"])
    assert [r["timestamp_ns"] for r in first.rows] == [str(T0 + 10), str(T0 + 30)]
    again = run_batch([bags["ros2"]], out, progress=False, resume=True)  # all topics now: one frame more
    assert again.earlier == 2 and again.total == 3
    assert [r["topic"] for r in again.rows] == ["/camera/depth/points", "/camera/depth/image_raw",
                                                "/camera/depth/points"]


def test_bags_are_found_in_folders_and_not_entered(bags):
    found = expand_inputs([str(bags["ros2"].parent)])
    assert bags["ros2"] in found and bags["ros1"] in found and bags["notes"] in found
    assert not any(p.suffix == ".db3" for p in found)  # the storage file inside a bag folder is not a bag


def test_a_bag_without_usable_topics_is_an_input_error_and_a_missing_one_an_error_row(bags, tmp_path):
    with pytest.raises(InputError, match="bag has no PointCloud2 topic and no depth Image topic"):
        list(iter_scans([bags["notes"]]))
    (row,) = run_batch([tmp_path / "gone.bag"], tmp_path / "out", progress=False).rows  # as a listed missing file
    assert row["error"].endswith("gone.bag: file not found")


def test_a_topic_that_is_not_there_or_not_a_frame_is_an_input_error(bags):
    with pytest.raises(InputError, match="no topic /nope in the bag"):
        list(iter_scans([bags["ros2"]], ["/nope"]))
    with pytest.raises(InputError, match="topic /notes is std_msgs/msg/String"):
        list(iter_scans([bags["ros2"]], ["/notes"]))


def test_bag_errors_on_the_command_line_are_one_line_and_exit_2(bags, tmp_path, capsys):
    assert main(["batch", str(tmp_path / "missing.bag"), "--out", str(tmp_path / "o1"), "--no-progress"]) == 2
    assert main(["batch", str(bags["notes"]), "--out", str(tmp_path / "o2"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("manholescan: error: ") for line in err)
    assert "missing.bag: no such file or folder" in err[0] and "no PointCloud2 topic" in err[1]


def test_without_rosbags_a_bag_is_one_line_saying_what_to_install(bags, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)  # as if the extra were not installed
    assert main(["batch", str(bags["ros1"]), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err == "manholescan: error: reading ROS bags needs the rosbags library: install manholescan[bags]\n"


def test_a_frame_that_does_not_decode_is_an_error_row(tmp_path):
    bad = ROS2.types[IMAGE](header=_header(ROS2, T0), height=4, width=4, encoding="rgb8", is_bigendian=0, step=12,
                            data=np.zeros(48, np.uint8))
    bag = write_bag(tmp_path / "rgb", [("/cam/depth/camera_info", T0, _info_msg(ROS2, SMALL_CAMERA, T0)),
                                       ("/cam/depth/image", T0 + 1, bad)])
    summary = run_batch([bag], tmp_path / "out", Config(), progress=False)
    (row,) = summary.rows
    assert "image encoding 'rgb8' is not a depth encoding" in row["error"] and row["topic"] == "/cam/depth/image"
