"""A height map of the road-plane frame: points binned into square cells (mean height and count per cell)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .._stats import median as median_of
from .._stats import robust_sigma


@dataclass(frozen=True)
class HeightGrid:
    """Cells of side ``cell_m`` from ``origin`` (x, y); ``mean``/``count`` are (nx, ny).

    ``cell_of`` is each point's flat cell index, ``count.size`` for a point outside the grid.
    """

    origin: np.ndarray
    cell_m: float
    mean: np.ndarray
    count: np.ndarray
    cell_of: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        """Cells holding at least one point."""
        return self.count > 0

    def centres(self, ij: np.ndarray) -> np.ndarray:
        """Centres (K, 2) of the cells with indices ij (K, 2)."""
        return self.origin + (np.asarray(ij) + 0.5) * self.cell_m

    def per_point(self, values: np.ndarray, outside) -> np.ndarray:
        """A per-cell array read at every point's cell; ``outside`` for the points outside the grid (``np.take``:
        a quarter less time than indexing on a 1-D table)."""
        return np.take(np.append(np.asarray(values).ravel(), np.asarray(outside, dtype=np.asarray(values).dtype)),
                       self.cell_of)

    def crop(self, window: tuple[slice, slice]) -> HeightGrid:
        """The cells of an index window as a grid of their own (same cell positions; no per-point map)."""
        lo = np.array([window[0].start, window[1].start])
        return HeightGrid(self.origin + lo * self.cell_m, self.cell_m, self.mean[window], self.count[window],
                          np.zeros(0, dtype=np.int64))

    def cells_of(self, xy: np.ndarray) -> np.ndarray:
        """Cell indices (K, 2) of positions xy, not clipped."""
        return np.floor((np.asarray(xy) - self.origin) / self.cell_m).astype(np.int64)


def height_grid(x: np.ndarray, y: np.ndarray, height: np.ndarray, *, cell_m: float,
                keep: np.ndarray | None = None) -> HeightGrid:
    """Bin points (plane-frame x, y and height, 1-D each) into square cells: mean height and count per cell, O(N).

    ``keep`` marks the points that enter the grid (default: all); the others get the cell index
    ``count.size``, one past the last cell (see ``HeightGrid.per_point``), so no column is copied to drop
    them. The cell of a point is the truncation of its offset from the grid's origin (the smallest kept x
    and y), which is never negative.
    """
    if keep is None:
        lo, hi = np.array([x.min(), y.min()]), np.array([x.max(), y.max()])
    else:
        lo = np.array([np.min(v, where=keep, initial=np.inf) for v in (x, y)])
        hi = np.array([np.max(v, where=keep, initial=-np.inf) for v in (x, y)])
    if len(x) == 0 or not np.isfinite(lo).all():
        return HeightGrid(np.zeros(2), cell_m, np.zeros((1, 1)), np.zeros((1, 1), dtype=np.int64),
                          np.ones(len(x), dtype=np.int64))
    scale = 1.0 / cell_m
    shape = (int((hi[0] - lo[0]) * scale) + 1, int((hi[1] - lo[1]) * scale) + 1)
    size = shape[0] * shape[1]
    flat = _truncated(x, lo[0], scale)
    flat *= shape[1]
    flat += _truncated(y, lo[1], scale)
    if keep is not None:
        flat[~keep] = size
    count = np.bincount(flat, minlength=size + 1)[:size]
    total = np.bincount(flat, weights=height, minlength=size + 1)[:size]
    mean = np.divide(total, count, out=np.zeros(size), where=count > 0)
    return HeightGrid(lo, cell_m, mean.reshape(shape), count.reshape(shape), flat)


def _truncated(v: np.ndarray, origin: float, scale: float) -> np.ndarray:
    """int64 of (v - origin) * scale, with one temporary."""
    t = v - origin
    t *= scale
    return t.astype(np.int64)


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """``mask`` with its holes filled: the 4-connected background parts that do not reach the border.

    The same result as ``scipy.ndimage.binary_fill_holes`` (default structure), from one labelling of the
    background instead of an iterated dilation: several times faster on a sparse map.
    """
    background, n = ndimage.label(~mask)
    if n == 0:
        return mask.copy()
    outside = np.zeros(n + 1, dtype=bool)
    outside[0] = True  # label 0: the mask itself
    outside[background[0]] = outside[background[-1]] = True
    outside[background[:, 0]] = outside[background[:, -1]] = True
    return mask | ~outside[background]


def without_points(grid: HeightGrid, height: np.ndarray, index: np.ndarray) -> HeightGrid:
    """The grid's means and counts with the indexed points taken out (same cells; cost O(len(index)) + O(cells))."""
    flat = grid.cell_of[index]
    size = grid.count.size
    count = grid.count.ravel() - np.bincount(flat, minlength=size + 1)[:size]
    total = grid.mean.ravel() * grid.count.ravel() - np.bincount(flat, weights=height[index], minlength=size + 1)[:size]
    mean = np.divide(total, count, out=np.zeros(size), where=count > 0)
    return HeightGrid(grid.origin, grid.cell_m, mean.reshape(grid.count.shape), count.reshape(grid.count.shape),
                      grid.cell_of)


def cell_std(grid: HeightGrid, height: np.ndarray, member: np.ndarray) -> np.ndarray:
    """Per cell, the standard deviation of its member points' heights (``inf`` under three points).

    ``member`` marks the points in the grid's means (``without_points`` took the others out).
    """
    size = grid.count.size
    flat = np.where(member, grid.cell_of, size)
    square = np.bincount(flat, weights=height * height, minlength=size + 1)[:size].reshape(grid.count.shape)
    count = grid.count
    var = np.divide(square, count, out=np.zeros_like(square), where=count > 0) - grid.mean**2
    return np.where(count >= 3, np.sqrt(np.clip(var, 0.0, None)), np.inf)


def local_noise(std: np.ndarray, *, block: int = 4) -> np.ndarray:
    """Per cell, the depth noise around it: the median of the per-cell height std (``cell_std``) over its block of cells.

    The median over a ``block`` x ``block`` square ignores the few cells a thin structure (a gap's wall)
    crosses; a cell of a block without any cell of three points gets the frame's median.
    """
    nx, ny = std.shape
    padded = np.pad(std, ((0, -nx % block), (0, -ny % block)), constant_values=np.inf)
    bx, by = padded.shape[0] // block, padded.shape[1] // block
    blocks = np.sort(padded.reshape(bx, block, by, block).transpose(0, 2, 1, 3).reshape(bx, by, -1), axis=2)
    finite = np.isfinite(blocks).sum(axis=2)
    median = np.take_along_axis(blocks, (finite // 2)[..., None], axis=2)[..., 0]
    fallback = median_of(median[finite > 0]) if (finite > 0).any() else 0.0
    median = np.where(finite > 0, median, fallback)
    return np.repeat(np.repeat(median, block, axis=0), block, axis=1)[:nx, :ny]


def box_mean(values: np.ndarray, valid: np.ndarray, window: int, *,
             min_share: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Mean of the valid cells in each cell's ``window`` x ``window`` square, and the valid cells where that
    square holds ``min_share`` or more data (elsewhere the cell keeps its own value): the map at a coarser
    scale, its noise averaged down."""
    total = ndimage.uniform_filter(np.where(valid, values, 0.0), window, mode="constant")
    share = ndimage.uniform_filter(valid.astype(np.float64), window, mode="constant")
    enough = valid & (share >= min_share)
    return np.where(enough, total / np.maximum(share, 1e-12), np.where(valid, values, 0.0)), enough


def cell_scatter(values: np.ndarray, valid: np.ndarray, member: np.ndarray, *, window: int = 5) -> float:
    """Robust sigma of the member cells' values about the mean of their ``window`` x ``window`` neighbourhood (valid cells).

    The scatter of one cell mean against the cells beside it: the depth noise a cell keeps, without the
    surface's slow shape (a road's undulation of metre wavelengths, a slope) that a single plane leaves
    in its residuals. Scaled by 1 / sqrt(1 - 1 / window^2), so that independent cells give their own
    sigma; 0.0 without a member cell that has half its neighbourhood valid.
    """
    mean, half_seen = box_mean(values, valid, window, min_share=0.5)
    use = member & half_seen
    if not use.any():
        return 0.0
    return robust_sigma(values[use] - mean[use]) / float(np.sqrt(1.0 - 1.0 / window**2))


def trough_depth(values: np.ndarray, valid: np.ndarray, allowed: np.ndarray,
                 window: int) -> tuple[np.ndarray, np.ndarray]:
    """How far each judged cell lies below the mean of its ``window`` square (0 elsewhere), and the cells judged.

    A cell is judged where it is ``allowed`` and its square is seen nearly all round (90 %: at a hole's or
    the view's edge a square keeps too few cells to judge by).
    """
    mean, averaged = box_mean(values, valid, window, min_share=0.9)
    judged = averaged & allowed
    return np.where(judged, mean - values, 0.0), judged


def trough_cells(below: np.ndarray, judged: np.ndarray, sigmas: float) -> np.ndarray:
    """Cells more than ``sigmas`` robust sigmas below the mean of their square (``trough_depth``).

    The sigma is that of every 4th judged cell's depth below its square's mean; under 400 judged cells
    nothing is marked.
    """
    if judged.sum() < 400:
        return np.zeros_like(judged)
    return judged & (below > sigmas * robust_sigma(below[judged][::4]))


def deep_point_cells(grid: HeightGrid, height: np.ndarray, member: np.ndarray, limit: np.ndarray,
                     std: np.ndarray, *, min_points: int = 2) -> np.ndarray:
    """Cells holding at least ``min_points`` member points more than ``limit`` (per cell, metres) below their cell's mean.

    A gap seen along its width is a wall: its points run centimetres down at one place, while the cell
    mean, shared with the lid and the frame, moves by millimetres. Only cells whose spread allows it
    (``min_points`` deviations of ``limit`` need n std^2 >= min_points limit^2; ``std`` from ``cell_std``)
    have their points looked at.
    """
    size = grid.count.size
    finite = np.isfinite(std)
    spread = np.zeros_like(finite)
    spread[finite] = grid.count[finite] * std[finite] ** 2 >= min_points * limit[finite] ** 2
    index = np.flatnonzero(member & grid.per_point(spread, False))
    cells = grid.cell_of[index]
    below = height[index] - grid.mean.ravel()[cells] < -limit.ravel()[cells]
    return (np.bincount(cells[below], minlength=size + 1)[:size] >= min_points).reshape(grid.count.shape)
