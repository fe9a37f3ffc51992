"""What every inspection method returns, in the road-plane frame (metres)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Stopwatch:
    """Milliseconds per named stage (summed over the blocks timed under one name)."""

    ms: dict[str, float] = field(default_factory=dict)

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time the enclosed block under ``name`` (added to what was timed under it before)."""
        start = time.perf_counter()
        yield
        self.ms[name] = round(self.ms.get(name, 0.0) + (time.perf_counter() - start) * 1000.0, 3)


@dataclass
class FoundObject:
    """One off-plane object: its points, type and measures; the robust method also fills the shape fields."""

    index: np.ndarray
    type: str
    height_m: float
    highest_m: float
    lowest_m: float
    centre: np.ndarray
    radius_m: float | None = None
    sf_iterations: int | None = None
    sf_converged: bool | None = None
    shape: str | None = None
    side_m: float | None = None
    mean_offset_m: float | None = None
    tilt_deg: float | None = None
    tilt_azimuth_deg: float | None = None
    uncertainty_m: float | None = None
    partial: bool | None = None
    polygon: np.ndarray | None = None
    noise_m: float | None = None  # robust, other objects: the road's noise around it (ring or border sigma)
    within_noise: bool = False  # robust: an other object no taller than the noise of that road


@dataclass
class MethodResult:
    """What a method computes for one cloud: points kept, labels, plane frame, objects and the decision."""

    points: np.ndarray
    label: np.ndarray
    plane_xyz: np.ndarray
    normal: np.ndarray
    offset: float
    inlier_fraction: float
    rotation: np.ndarray
    translation: np.ndarray
    structure_height_m: float
    objects: list[FoundObject]
    status: str
    anomaly_type: str
    height_m: float
    counts: dict[str, int]
    timings_ms: dict[str, float]
