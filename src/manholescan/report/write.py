"""Files of one inspection: report.json, the elevation map, the histogram and the labelled cloud."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .. import labels as L
from .model import Inspection

CLOUD_FORMATS = ("ply", "las", "laz")


@contextmanager
def atomic_text_file(path: Path, *, newline: str | None = None) -> Iterator[TextIO]:
    """A text file to write that appears at ``path`` only when complete (temporary file, fsync, rename).

    If the block raises, the temporary file is removed and ``path`` is left as it was.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline=newline) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_atomic_text(path: Path, text: str) -> Path:
    """Write text to ``path`` through a temporary file and a rename, so no half-written file is ever seen."""
    with atomic_text_file(path) as handle:
        handle.write(text)
    return path


def report_json(inspection: Inspection) -> str:
    """The report as indented JSON."""
    return json.dumps(inspection.report.to_dict(), indent=2, allow_nan=False) + "\n"


def _title(inspection: Inspection) -> str:
    """Figure title: file name, decision and height."""
    r = inspection.report
    name = Path(r.file).name if r.file else "cloud"
    return f"{name}: {r.status}, {r.anomaly_type.replace('_', ' ')}, {r.height_cm:.2f} cm ({r.method} method)"


def write_outputs(inspection: Inspection, out_dir: str | Path, *, cloud_format: str = "ply") -> dict[str, Path]:
    """Write report.json, elevation_map.png, height_histogram.png and cloud.<format> into ``out_dir``."""
    from ..io import write_las, write_ply
    from .figures import Outline, write_elevation_map, write_height_histogram

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cloud = inspection.cloud
    valid = cloud.label != L.LOW_NOISE
    outlines = [
        Outline(o["kind"], (float(o["centre"][0]), float(o["centre"][1])), float(o.get("radius", 0.0)),
                vertices_m=o.get("vertices"), label=o["label"], style=o.get("style", "solid"))
        for o in cloud.outlines
    ]
    paths: dict[str, Path] = {"report": write_atomic_text(out / "report.json", report_json(inspection))}
    r = inspection.report
    paths["elevation_map"] = write_elevation_map(
        out / "elevation_map.png", cloud.plane_xyz[valid, :2], cloud.height_m[valid],
        outlines=outlines, title=_title(inspection),
    )
    marks: dict[str, Any] = {}
    fitted = [o for o in r.objects if o.mean_offset_cm is not None]
    off = valid & (cloud.label != L.ROAD_SURFACE)
    if fitted:  # the robust method: the fitted lid, not single points
        marks = {f"{o.shape} lid, fitted plane": o.mean_offset_cm / 100.0 for o in fitted[:1]}
    elif off.any():
        marks = {"highest off-plane": float(cloud.height_m[off].max()), "lowest off-plane": float(cloud.height_m[off].min())}
    paths["histogram"] = write_height_histogram(
        out / "height_histogram.png", cloud.height_m[valid], bins=256,
        gate_cm=r.parameters["gate_height_m"] * 100.0, title=_title(inspection), marks=marks,
    )
    fields = {"height": cloud.height_m.astype(np.float32), "classification": cloud.label}
    if cloud_format == "ply":
        paths["cloud"] = write_ply(out / "cloud.ply", cloud.points, {"height": fields["height"], "label": cloud.label})
    elif cloud_format in ("las", "laz"):
        paths["cloud"] = write_las(out / f"cloud.{cloud_format}", cloud.points, fields)
    else:
        raise ValueError(f"cloud format must be one of {', '.join(CLOUD_FORMATS)}, got {cloud_format!r}")
    return paths


def summary_text(inspection: Inspection) -> str:
    """The short human summary that ``manholescan inspect`` prints."""
    r = inspection.report
    lines = [f"{r.file or 'cloud'}: {r.status.upper()}  type: {r.anomaly_type}  height: {r.height_cm:.2f} cm"]
    for obj in r.objects:
        where = ", ".join(f"{v:.3f}" for v in obj.centre_m)
        size = ""
        if obj.side_m is not None:
            size = f", side {obj.side_m:.3f} m"
        elif obj.radius_m is not None:
            size = f", radius {obj.radius_m:.3f} m"
        noise = ""
        if obj.within_noise:
            noise = f" (within the noise of the road around it, sigma {obj.road_noise_cm * 10:.1f} mm: not counted)"
        elif obj.shape == "kerb":
            noise = " (a kerb: a straight step across the view to a level footway, not a road anomaly: not counted)"
        lines.append(f"  {obj.type}: {obj.height_cm:.2f} cm, centre ({where}) m{size}, {obj.points} points{noise}")
        if obj.mean_offset_cm is not None:
            flags = " (partly out of frame)" if obj.partial else ""
            lines.append(
                f"    {obj.shape} lid: mean offset {obj.mean_offset_cm:+.2f} cm, raise {obj.max_raise_cm:.2f} cm, "
                f"sink {obj.max_sink_cm:.2f} cm, tilt {obj.tilt_deg:.2f} deg towards {obj.tilt_azimuth_deg:.0f} deg, "
                f"+- {obj.height_uncertainty_cm:.2f} cm{flags}"
            )
    plane = r.road_plane
    lines.append(
        f"  road plane: {plane['inlier_fraction']:.0%} of {r.points.get('cloud', 0)} points; "
        f"structure height {r.structure_height_cm:.2f} cm; time {r.timings_ms['total'] / 1000:.2f} s"
    )
    lines += [f"  warning: {w}" for w in r.warnings]
    return "\n".join(lines)
