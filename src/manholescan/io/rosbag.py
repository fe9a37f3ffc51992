"""Frames from ROS1 and ROS2 bags, read with the ``rosbags`` library (no ROS install needed).

A bag is a ROS1 ``.bag`` file, a ROS2 bag folder (with ``metadata.yaml``) or a ROS2 storage file
(``.db3``, ``.mcap``). Two kinds of topics give frames:

* ``sensor_msgs/PointCloud2``: every message is one frame; its ``x``, ``y``, ``z`` fields are decoded
  with NumPy from the message's ``fields``, ``point_step``, ``row_step`` and ``is_bigendian`` (as
  ``sensor_msgs_py.point_cloud2.read_points_numpy`` does) and rows with NaN are dropped. The points
  are taken in the camera's optical frame (x right, y down, z forward), as ``inspect_frame`` takes them;
* ``sensor_msgs/Image`` depth images (``16UC1``/``mono16`` in millimetres, ``32FC1`` in metres) with
  the ``sensor_msgs/CameraInfo`` topic beside them (``/ns/image_raw`` -> ``/ns/camera_info``): every
  image is a frame, back-projected with the K matrix of the latest camera info at or before it.

``bag_frames`` lists the frames of a bag cheaply (message timestamps only, nothing is deserialised but
the camera infos' timestamps); ``read_frame`` reads one frame back as a :class:`Cloud`. Every failure
raises :class:`~manholescan.errors.InputError` naming the bag.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from manholescan.errors import InputError

BAG_SUFFIXES = (".bag", ".db3", ".mcap")  #: ROS1 bag files and ROS2 storage files
POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
DEPTH_ENCODINGS = {"16UC1": "u2", "mono16": "u2", "32FC1": "f4"}  #: depth encoding -> NumPy type
MM_DEPTH_SCALE = 0.001  #: metres per unit of a 16-bit depth image (REP 118: millimetres)
#: sensor_msgs/PointField datatype -> NumPy type
POINTFIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
OPEN_READERS = 2  #: bags kept open per process by read_frame (LRU)
MISSING = "reading ROS bags needs the rosbags library: install manholescan[bags]"


@dataclass(frozen=True)
class BagFrame:
    """One frame of a bag: its topic and timestamp, and for a depth image the camera info to use."""

    topic: str
    timestamp_ns: int
    info_topic: str = ""
    info_timestamp_ns: int | None = None  #: None: the first camera info of info_topic


def is_bag(path: Path) -> bool:
    """True for a ``.bag``/``.db3``/``.mcap`` file and for a folder holding a ROS2 ``metadata.yaml``."""
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    return path.suffix.lower() in BAG_SUFFIXES and path.is_file()


def _any_reader() -> Any:
    """rosbags' AnyReader class, or InputError telling how to install it."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        raise InputError(MISSING) from None
    return AnyReader


def _open(path: Path) -> Any:
    """An open AnyReader on ``path`` (close it); the ROS2 Humble types serve bags without definitions."""
    AnyReader = _any_reader()
    from rosbags.typesys import Stores, get_typestore

    if not path.exists():
        raise InputError("bag not found", path=path)
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises many kinds for a bad bag
        raise InputError(f"cannot read bag: {exc.__class__.__name__}: {_first_line(exc)}", path=path) from None
    return reader


def _first_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0][:200] if lines else "(no message)"


def _info_topic(topic: str, info_topics: Sequence[str]) -> str:
    """The camera info beside an image topic: ``/ns/camera_info`` for ``/ns/<image>``, else ''."""
    namespace = topic.rsplit("/", 1)[0]
    wanted = f"{namespace}/camera_info"
    return wanted if wanted in info_topics else ""


def choose_topics(path: Path, available: dict[str, str], topics: Sequence[str] = ()) -> dict[str, str]:
    """Frame topics of a bag -> their camera info topic ('' for point clouds).

    ``available`` maps each topic of the bag to its message type. With no ``topics``: every
    PointCloud2 topic, and every Image topic with "depth" in its name and a camera info beside it.
    A topic asked for that is not in the bag, is of another type, or is an image without camera info
    raises InputError; so does a bag with no usable topic.
    """
    infos = [t for t, kind in available.items() if kind == CAMERA_INFO]
    chosen: dict[str, str] = {}
    if topics:
        for topic in topics:
            kind = available.get(topic)
            if kind is None:
                raise InputError(f"no topic {topic} in the bag (topics: {', '.join(sorted(available)) or 'none'})",
                                 path=path)
            if kind == POINTCLOUD2:
                chosen[topic] = ""
            elif kind == IMAGE:
                info = _info_topic(topic, infos)
                if not info:
                    raise InputError(f"image topic {topic} has no camera info beside it "
                                     f"({topic.rsplit('/', 1)[0]}/camera_info)", path=path)
                chosen[topic] = info
            else:
                raise InputError(f"topic {topic} is {kind}, expected PointCloud2 or a depth Image", path=path)
        return chosen
    for topic, kind in sorted(available.items()):
        if kind == POINTCLOUD2:
            chosen[topic] = ""
        elif kind == IMAGE and "depth" in topic.lower() and _info_topic(topic, infos):
            chosen[topic] = _info_topic(topic, infos)
    if not chosen:
        listing = ", ".join(f"{t} ({k.rsplit('/', 1)[-1]})" for t, k in sorted(available.items())) or "none"
        raise InputError(f"bag has no PointCloud2 topic and no depth Image topic with a camera_info beside it "
                         f"(topics: {listing})", path=path)
    return chosen


def bag_frames(path: str | Path, topics: Sequence[str] = ()) -> Iterator[BagFrame]:
    """Every frame of the chosen topics (see ``choose_topics``), in time order, streamed from the bag.

    A depth image is paired with the latest camera info at or before it (the first one when none came
    before). Reading the index of the bag is the only cost: no frame is decoded.
    """
    path = Path(path)
    reader = _open(path)
    try:
        available = {t: info.msgtype or "" for t, info in reader.topics.items()}
        chosen = choose_topics(path, available, topics)
        wanted = set(chosen) | {i for i in chosen.values() if i}
        connections = [c for c in reader.connections if c.topic in wanted]
        latest: dict[str, int] = {}
        try:
            for connection, timestamp, _ in reader.messages(connections=connections):
                topic = connection.topic
                if topic in chosen:
                    info = chosen[topic]
                    yield BagFrame(topic, int(timestamp), info, latest.get(info) if info else None)
                else:
                    latest[topic] = int(timestamp)
        except InputError:
            raise
        except Exception as exc:  # noqa: BLE001 - a damaged bag
            raise InputError(f"cannot read bag: {exc.__class__.__name__}: {_first_line(exc)}", path=path) from None
    finally:
        reader.close()


# ------------------------------------------------------------------------------------ reading frames

_readers: OrderedDict[str, Any] = OrderedDict()


def _cached_reader(path: Path) -> Any:
    """An open reader on ``path``, kept open for the next frames of the same bag (a small LRU)."""
    key = str(path.resolve())
    reader = _readers.get(key)
    if reader is not None:
        _readers.move_to_end(key)
        return reader
    reader = _open(path)
    _readers[key] = reader
    while len(_readers) > OPEN_READERS:
        _, old = _readers.popitem(last=False)
        try:
            old.close()
        except Exception:  # noqa: BLE001 - closing a read-only bag
            pass
    return reader


def _message(reader: Any, path: Path, topic: str, timestamp_ns: int | None) -> Any:
    """The deserialised message of ``topic`` at ``timestamp_ns`` (the first of the topic if None)."""
    connections = [c for c in reader.connections if c.topic == topic]
    if not connections:
        raise InputError(f"no topic {topic} in the bag", path=path)
    window = {} if timestamp_ns is None else {"start": timestamp_ns, "stop": timestamp_ns + 1}
    for connection, _, raw in reader.messages(connections=connections, **window):
        return reader.deserialize(raw, connection.msgtype)
    raise InputError(f"no message on {topic} at {timestamp_ns} ns", path=path)


def read_frame(path: str | Path, frame: BagFrame) -> Any:
    """One frame of a bag as a :class:`~manholescan.io.cloud.Cloud` (source: the bag)."""
    from manholescan.frame import frame_cloud

    path = Path(path)
    reader = _cached_reader(path)
    try:
        message = _message(reader, path, frame.topic, frame.timestamp_ns)
        if frame.info_topic:
            info = _message(reader, path, frame.info_topic, frame.info_timestamp_ns)
            cloud = frame_cloud(depth_image(message), camera_info_intrinsics(info))
        else:
            cloud = frame_cloud(pointcloud2_xyz(message))
    except InputError as exc:
        raise InputError(f"{frame.topic} at {frame.timestamp_ns} ns: {exc}", path=path) from None
    except Exception as exc:  # noqa: BLE001 - a message that does not decode is a bad input
        raise InputError(f"{frame.topic} at {frame.timestamp_ns} ns: cannot decode: "
                         f"{exc.__class__.__name__}: {_first_line(exc)}", path=path) from None
    cloud.source = path
    return cloud


# ------------------------------------------------------------------------------------ decoding


def pointcloud2_xyz(message: Any) -> Any:
    """The (N, 3) float64 x, y, z of a PointCloud2 message, rows with NaN dropped."""
    import numpy as np

    fields = {f.name: f for f in message.fields}
    missing = [axis for axis in "xyz" if axis not in fields]
    if missing:
        raise InputError(f"PointCloud2 lacks field(s) {', '.join(missing)}")
    order = ">" if message.is_bigendian else "<"
    formats = []
    for axis in "xyz":
        kind = POINTFIELD_TYPES.get(int(fields[axis].datatype))
        if kind is None:
            raise InputError(f"PointCloud2 field {axis} has unknown datatype {fields[axis].datatype}")
        formats.append(order + kind)
    dtype = np.dtype({"names": list("xyz"), "formats": formats,
                      "offsets": [int(fields[a].offset) for a in "xyz"], "itemsize": int(message.point_step)})
    width, height = int(message.width), int(message.height)
    data = np.frombuffer(np.asarray(message.data, dtype=np.uint8), dtype=np.uint8)
    row_step = int(message.row_step) or width * dtype.itemsize
    if width * height == 0:
        raise InputError("PointCloud2 message has no points")
    if len(data) < row_step * (height - 1) + width * dtype.itemsize:
        raise InputError(f"PointCloud2 data is {len(data)} bytes, too short for {height} x {width} points")
    rows = [data[r * row_step: r * row_step + width * dtype.itemsize] for r in range(height)]
    packed = rows[0] if height == 1 else np.concatenate(rows)
    points = packed.view(dtype)
    xyz = np.column_stack([points[a].astype(np.float64) for a in "xyz"])
    keep = ~np.isnan(xyz).any(axis=1)
    return xyz if keep.all() else xyz[keep]


def depth_image(message: Any) -> Any:
    """The (H, W) depth array of an Image message: uint16 millimetres or float32 metres."""
    import numpy as np

    kind = DEPTH_ENCODINGS.get(message.encoding)
    if kind is None:
        raise InputError(f"image encoding {message.encoding!r} is not a depth encoding "
                         f"({', '.join(DEPTH_ENCODINGS)})")
    dtype = np.dtype((">" if message.is_bigendian else "<") + kind)
    width, height, step = int(message.width), int(message.height), int(message.step)
    data = np.frombuffer(np.asarray(message.data, dtype=np.uint8), dtype=np.uint8)
    if width * height == 0 or step < width * dtype.itemsize or len(data) < step * height:
        raise InputError(f"image data is {len(data)} bytes, too short for {width}x{height} {message.encoding}")
    rows = data[: step * height].reshape(height, step)[:, : width * dtype.itemsize]
    return np.ascontiguousarray(rows).view(dtype).reshape(height, width).astype(dtype.newbyteorder("="))


def camera_info_intrinsics(message: Any) -> Any:
    """Intrinsics from a CameraInfo message's K matrix (row-major fx 0 cx / 0 fy cy / 0 0 1)."""
    from manholescan.io.depth import intrinsics_from_dict

    matrix = message.k if hasattr(message, "k") else message.K  # ROS 2 names it k, ROS 1 K
    k = [float(v) for v in matrix]
    if len(k) != 9:
        raise InputError(f"CameraInfo K has {len(k)} values, expected 9")
    return intrinsics_from_dict({"width": int(message.width), "height": int(message.height), "fx": k[0],
                                 "fy": k[4], "cx": k[2], "cy": k[5], "depth_scale": MM_DEPTH_SCALE})
