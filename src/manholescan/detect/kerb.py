"""A kerb in view: a straight step across the view up to a level footway, not a road anomaly."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..measure.planes import fit_height_plane
from ..segment.cells import EIGHT
from ..segment.grid import HeightGrid, fill_holes


@dataclass(frozen=True)
class KerbStep:
    """The step's height up to the region (m), its line's two ends (2, 2) and its straightness (RMS, m)."""

    height_m: float
    ends: np.ndarray
    rms_m: float


def kerb_step(grid: HeightGrid, height: np.ndarray, region: np.ndarray, *, min_height_m: float = 0.06,
              max_height_m: float = 0.30, max_rms_m: float = 0.02, max_slope: float = 0.08,
              sharp_share: float = 0.7) -> KerbStep | None:
    """The kerb step that bounds ``region`` (a mask of ``grid``; ``height`` over the road), or None.

    A kerb and the footway behind it, up from the road: the region's edge towards the road (away from the view's border)
    is one straight line (RMS under ``max_rms_m``) whose two ends reach the view's border, the region lies
    on one side of it, its surface is a plane within ``max_slope`` of the road's (footway cross falls are
    2-4 %), and that level is reached at the edge: the cells 1-3 cm inside it stand at ``sharp_share`` of
    the step or more (a speed bump's or a ramp's sides rise over tens of centimetres). The step is
    ``min_height_m``-``max_height_m`` (kerb upstands of 60-300 mm).
    """
    seen = fill_holes(grid.valid)
    border = seen & ~ndimage.binary_erosion(seen, EIGHT, iterations=2, border_value=0)
    road = grid.valid & ~region
    edge = region & ndimage.binary_dilation(road, EIGHT) & ~border
    ij = np.argwhere(edge)
    if len(ij) * grid.cell_m < 0.3:  # a kerb across any useful view is longer
        return None
    xy = grid.centres(ij)
    middle = xy.mean(axis=0)
    _, _, axes = np.linalg.svd(xy - middle, full_matrices=False)
    direction, normal = axes[0], axes[1]
    along, across = (xy - middle) @ direction, (xy - middle) @ normal
    rms = float(np.sqrt(np.mean(across**2)))
    if rms > max_rms_m:
        return None
    ends = middle + np.outer([along.min(), along.max()], direction)
    border_xy = grid.centres(np.argwhere(border))
    reach = 4 * grid.cell_m
    if len(border_xy) == 0 or any(np.min(np.linalg.norm(border_xy - end, axis=1)) > reach for end in ends):
        return None
    cells = np.argwhere(region & grid.valid)
    cxy = grid.centres(cells)
    side = (cxy - middle) @ normal
    sign = 1.0 if np.median(side) >= 0 else -1.0
    if np.mean(side * sign < -2 * grid.cell_m) > 0.02:  # region cells on the road's side of the line
        return None
    values = height[tuple(cells.T)]
    inner = side * sign > 0.04
    if inner.sum() < 20:
        return None
    plane = fit_height_plane(cxy[inner], values[inner], np.ones(int(inner.sum())))
    if plane is None or float(np.hypot(*plane.gradient)) > max_slope:
        return None
    step = float(plane.at(middle[None])[0])
    if not min_height_m <= step <= max_height_m:  # up from the road: a step down may be a trench's edge
        return None
    near = (side * sign >= 0.01) & (side * sign <= 0.03)
    if near.sum() < 5 or np.median(values[near] / plane.at(cxy[near])) < sharp_share:
        return None
    return KerbStep(step, ends, rms)
