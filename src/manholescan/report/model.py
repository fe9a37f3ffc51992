"""The report of one inspection: what the JSON holds, and the processed cloud beside it."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np


@dataclass
class DetectedObject:
    """One off-plane cluster: its type, height and, for a cover, the fitted circle (input coordinates)."""

    type: str
    height_cm: float
    highest_cm: float
    lowest_cm: float
    points: int
    centre_m: list[float]
    radius_m: float | None = None
    sf_iterations: int | None = None
    sf_converged: bool | None = None
    shape: str | None = None
    diameter_m: float | None = None
    side_m: float | None = None
    mean_offset_cm: float | None = None
    max_raise_cm: float | None = None
    max_sink_cm: float | None = None
    tilt_deg: float | None = None
    tilt_azimuth_deg: float | None = None
    height_uncertainty_cm: float | None = None
    partial: bool | None = None
    road_noise_cm: float | None = None
    within_noise: bool | None = None


@dataclass
class Report:
    """Everything an inspection decides and measures, JSON-ready (lengths in m, heights in cm)."""

    file: str | None
    method: str
    status: str
    anomaly_type: str
    height_cm: float
    structure_height_cm: float
    road_plane: dict[str, Any]
    objects: list[DetectedObject]
    points: dict[str, int]
    timings_ms: dict[str, float]
    warnings: list[str]
    parameters: dict[str, Any]
    seed: int
    versions: dict[str, str]
    version: str

    def to_dict(self) -> dict[str, Any]:
        """The report as plain JSON-able values."""
        return asdict(self)


@dataclass
class ProcessedCloud:
    """The filtered points, with plane-frame coordinates, height and LAS class per point.

    ``local`` are the points recentred by ``origin`` (``points`` adds it back, when asked: a camera-rate
    caller that never writes the cloud does not pay for the copy). ``outlines`` are the detected covers, the
    kerbs' step lines and (robust) the hulls of the other objects that count, in the plane frame: dicts with
    ``kind`` ("circle" | "polygon"), ``centre`` (x, y), ``radius``, ``vertices`` (K, 2), ``label`` and, for
    the objects' hulls, ``style`` "dashed". ``shapes`` holds them as the method left them: an object's as a
    sample of its points (``hull_of``), whose hull ``outlines`` draws on first asking, so that a caller that
    never draws the map does not pay for it either.
    """

    local: np.ndarray
    plane_xyz: np.ndarray
    label: np.ndarray
    shapes: list[dict[str, Any]] = field(default_factory=list)
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def outlines(self) -> list[dict[str, Any]]:
        """The shapes for the elevation map, each object's sample of points replaced by its convex hull (once)."""
        for shape in self.shapes:
            if "hull_of" in shape:
                shape.update(_hull_outline(shape.pop("hull_of")))
        return self.shapes

    @property
    def points(self) -> np.ndarray:
        """The points in input coordinates (float64)."""
        return self.local + self.origin if np.any(self.origin) else self.local

    @property
    def height_m(self) -> np.ndarray:
        """Signed height above the road plane (sunk is negative)."""
        return self.plane_xyz[:, 2]


def _hull_outline(xy: np.ndarray) -> dict[str, Any]:
    """The convex hull of points (K, 2) as a polygon outline's ``kind``, ``centre`` and ``vertices``; a 1 cm circle
    where there is none (too few points, or all on a line)."""
    # imported here: at the module's import it would add 0.3 s to every cold start
    from scipy.spatial import ConvexHull, QhullError

    try:
        vertices = xy[ConvexHull(xy).vertices]
    except (QhullError, ValueError):
        return {"kind": "circle", "centre": xy.mean(axis=0), "radius": 0.01}
    return {"kind": "polygon", "centre": vertices.mean(axis=0), "vertices": vertices}


@dataclass
class Inspection:
    """A report and the processed cloud it was computed from."""

    report: Report
    cloud: ProcessedCloud
