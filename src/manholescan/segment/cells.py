"""Cell masks of a height map: disks, windows, convex hulls and what lies near seen cells."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .grid import HeightGrid

EIGHT = np.ones((3, 3), dtype=bool)


def disk(radius_cells: int) -> np.ndarray:
    """A boolean disk structuring element."""
    r = max(1, radius_cells)
    y, x = np.ogrid[-r : r + 1, -r : r + 1]
    return x * x + y * y <= r * r


def disk_cells(grid: HeightGrid, centre: np.ndarray, radius: float, *, inner: float = 0.0) -> np.ndarray:
    """Indices of the grid cells whose centres lie within ``radius`` of ``centre`` (and not within ``inner``)."""
    lo = np.maximum(grid.cells_of((centre - radius)[None])[0], 0)
    hi = np.minimum(grid.cells_of((centre + radius)[None])[0] + 1, np.array(grid.count.shape))
    if (hi <= lo).any():
        return np.zeros((0, 2), dtype=np.int64)
    ii, jj = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij")
    ij = np.c_[ii.ravel(), jj.ravel()]
    d = grid.centres(ij) - centre
    r = np.hypot(d[:, 0], d[:, 1])
    return ij[(r <= radius) & (r >= inner)]


def label_sizes(labels: np.ndarray, count: int) -> np.ndarray:
    """Cells of each label 1..``count`` of a labelled map: ``ndimage.sum_labels`` of ones, as floats, at a third
    of its cost."""
    return np.bincount(labels.ravel(), minlength=count + 1)[1:].astype(np.float64)


def bounding_window(mask: np.ndarray, pad: int) -> tuple[slice, slice]:
    """The index window of a mask's cells, ``pad`` cells wider on every side (clipped to the map)."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return slice(0, 0), slice(0, 0)
    return (slice(max(rows[0] - pad, 0), rows[-1] + pad + 1), slice(max(cols[0] - pad, 0), cols[-1] + pad + 1))


def seen_near(valid: np.ndarray, ij: np.ndarray, radius_cells: int) -> np.ndarray:
    """For each cell index (K, 2), inside the map or not: is a valid cell within ``radius_cells`` of it?"""
    offsets = np.argwhere(disk(radius_cells)) - radius_cells
    around = ij[:, None, :] + offsets[None, :, :]
    inside = ((around >= 0) & (around < np.array(valid.shape))).all(axis=2)
    hit = np.zeros(inside.shape, dtype=bool)
    hit[inside] = valid[around[inside][:, 0], around[inside][:, 1]]
    return hit.any(axis=1)


def _row_ends(ij: np.ndarray) -> np.ndarray:
    """The first and last cell of each row of ``np.argwhere`` cells (rows ascending, columns within them):
    the same convex hull as all of them, from a few points per row instead of every cell."""
    starts = np.flatnonzero(np.r_[True, ij[1:, 0] != ij[:-1, 0]])
    ends = np.r_[starts[1:] - 1, len(ij) - 1]
    return ij[np.unique(np.r_[starts, ends])]


def hull_cell_count(mask: np.ndarray) -> int:
    """Number of cells inside or on the convex hull of a mask's cells (Pick's theorem: A + B/2 + 1)."""
    ij = np.argwhere(mask)
    if len(ij) < 4:
        return len(ij)
    count, ij = len(ij), _row_ends(ij)
    try:
        hull = ConvexHull(ij)
    except QhullError:  # collinear cells
        return count
    corners = ij[hull.vertices]
    step = np.abs(np.diff(np.vstack([corners, corners[:1]]), axis=0))
    boundary = int(np.gcd(step[:, 0], step[:, 1]).sum())
    return int(round(hull.volume + boundary / 2 + 1))


def points_in_hull(outer: np.ndarray, query: np.ndarray) -> np.ndarray | None:
    """Which ``query`` points (K, 2) lie inside or on the convex hull of the ``outer`` points (N, 2);
    None when the outer points enclose nothing (fewer than 3, or collinear)."""
    if len(outer) < 3:
        return None
    try:
        hull = ConvexHull(outer)
    except QhullError:
        return None
    # on the inner side of every edge's line (unit normals, outwards), within rounding: no triangulation
    # to search (a Delaunay's point location took 0.3-60 ms on a pair of regions' cells)
    tolerance = 1e-9 * max(1.0, float(np.ptp(outer, axis=0).max()))
    return (np.asarray(query) @ hull.equations[:, :2].T + hull.equations[:, 2] <= tolerance).all(axis=1)


def hull_share(outer: np.ndarray, inner: np.ndarray) -> float:
    """Share of the ``inner`` points (top view) inside the convex hull of the ``outer`` points."""
    inside = points_in_hull(outer, inner) if len(inner) else None
    return 0.0 if inside is None else float(inside.mean())


def span_m(xy: np.ndarray) -> float:
    """The largest distance between two of the points (top view), over the vertices of their convex hull."""
    if len(xy) < 3:
        return 0.0
    try:
        corners = xy[ConvexHull(xy).vertices]
    except QhullError:  # collinear: the span is the segment's, its bounding box's diagonal
        return float(np.linalg.norm(xy.max(axis=0) - xy.min(axis=0)))
    return float(np.max(np.linalg.norm(corners[:, None] - corners[None], axis=2)))


def hull_mask(mask: np.ndarray) -> np.ndarray:
    """The cells inside the convex hull of a mask's cells."""
    ij = np.argwhere(mask)
    if len(ij) < 4:
        return mask.copy()
    lo, hi = ij.min(axis=0), ij.max(axis=0) + 1
    ii, jj = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij")
    box = np.c_[ii.ravel(), jj.ravel()]
    inside = points_in_hull(_row_ends(ij), box)
    out = mask.copy()
    if inside is not None:
        out[tuple(box[inside].T)] = True
    return out
