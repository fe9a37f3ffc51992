"""Figures of one inspection: an elevation map (paper Fig. 7) and a height histogram (Fig. 8).

Heights are in metres relative to the fitted road plane (positive = above the road) everywhere in the
code; the figures show centimetres. The functions build a :class:`matplotlib.figure.Figure` directly
and save it through the Agg canvas, so they never touch pyplot or the global backend.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
from matplotlib import colormaps, patheffects
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

__all__ = ["Outline", "write_elevation_map", "write_height_histogram"]

CM_PER_M = 100.0
#: Default raster cell of the elevation map (5 mm); coarsened so the raster stays ~``MAX_CELLS`` wide.
DEFAULT_CELL_M = 0.005
MAX_CELLS = 600
#: ... and so that a sparse cloud has about this many points per cell.
POINTS_PER_CELL = 2.0
#: The map shows at least this much road even for a single point.
MIN_VIEW_M = 0.2
#: The colour scale of the map is never narrower than +/- this (a flat road would be all noise).
MIN_LIMIT_CM = 3.0
#: ... and otherwise covers this percentile of |height|.
LIMIT_PERCENTILE = 99.5
#: Sunk = red, raised = blue (paper Fig. 7 shows low terrain red); empty cells light grey.
MAP_CMAP = "RdBu"
EMPTY_COLOUR = "0.72"
HEIGHT_LABEL = "height above road plane (cm)"

_OUTLINE_STROKE = [patheffects.withStroke(linewidth=3.5, foreground="white")]
_LABEL_BOX = {"boxstyle": "round,pad=0.25", "facecolor": "white", "edgecolor": "0.3", "alpha": 0.85}
_MARK_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")


@dataclass(frozen=True)
class Outline:
    """A shape drawn on top of the elevation map, in road-plane metres.

    ``kind`` is ``"circle"`` (``centre_m`` and ``radius_m``) or ``"polygon"`` (``vertices_m``, (K, 2);
    ``centre_m`` then only anchors the label when there are no vertices). ``label`` is written next to
    the shape, e.g. ``"cover  -4.1 cm"``.
    """

    kind: str
    centre_m: tuple[float, float]
    radius_m: float = 0.0
    vertices_m: np.ndarray | None = None
    label: str = ""
    style: str = "solid"  #: "solid" (a cover, a kerb) or "dashed" (round an other object)

    def __post_init__(self) -> None:
        if self.kind not in ("circle", "polygon"):
            raise ValueError(f"Outline.kind must be 'circle' or 'polygon', not {self.kind!r}")
        if self.style not in ("solid", "dashed"):
            raise ValueError(f"Outline.style must be 'solid' or 'dashed', not {self.style!r}")
        if self.kind == "polygon" and self.vertices_m is not None:
            vertices = np.asarray(self.vertices_m, dtype=float)
            if vertices.ndim != 2 or vertices.shape[1] != 2:
                raise ValueError(f"Outline.vertices_m must be (K, 2), got shape {vertices.shape}")


# --------------------------------------------------------------------------------------------------
# helpers


def _new_figure(figsize: tuple[float, float], layout: str | None = "constrained") -> Figure:
    fig = Figure(figsize=figsize, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | os.PathLike[str], dpi: float, *, tight: bool = False) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    extra = {"bbox_inches": "tight", "pad_inches": 0.12} if tight else {}
    fig.savefig(out, dpi=dpi, facecolor="white", **extra)
    return out


def _no_points(ax, what: str = "no points") -> None:
    ax.text(0.5, 0.5, what, transform=ax.transAxes, ha="center", va="center", fontsize=14, color="0.4")


def _points(n: int) -> str:
    return f"{n:,} point{'s' if n != 1 else ''}"


def _as_xy(xy_m: np.ndarray) -> np.ndarray:
    xy = np.asarray(xy_m, dtype=float)
    if xy.size == 0:
        return np.empty((0, 2))
    if xy.shape == (2,):
        return xy.reshape(1, 2)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"xy_m must be (N, 2), got shape {xy.shape}")
    return xy


def _finite_heights(height_m: np.ndarray) -> np.ndarray:
    h = np.asarray(height_m, dtype=float).ravel()
    return h[np.isfinite(h)]


def _grid_cell(xy_m: np.ndarray, cell_m: float | None) -> float:
    """The raster cell: ``cell_m`` if given, else 5 mm, coarsened so the raster stays <= ~600 cells
    across and so a sparse cloud still has ~2 points per cell on average (bounding-box density)."""
    if cell_m is not None:
        if not cell_m > 0:
            raise ValueError(f"cell_m must be positive, got {cell_m}")
        return float(cell_m)
    span = np.ptp(xy_m, axis=0)
    density_cell = math.sqrt(POINTS_PER_CELL * float(span[0] * span[1]) / max(len(xy_m), 1))
    return max(DEFAULT_CELL_M, float(span.max()) / MAX_CELLS, density_cell)


def _fill_holes(grid: np.ndarray, min_neighbours: int = 5) -> np.ndarray:
    """One pass: an empty cell with at least ``min_neighbours`` of its 8 neighbours filled takes their
    mean (cosmetic: closes the pinholes of uneven sampling, keeps real gaps and the cloud's border)."""
    if min(grid.shape) < 3:
        return grid
    valid = np.isfinite(grid)
    values = np.where(valid, grid, 0.0)
    pv, pc = np.pad(values, 1), np.pad(valid.astype(np.int32), 1)
    total = np.zeros_like(values)
    count = np.zeros(grid.shape, dtype=np.int32)
    ny, nx = grid.shape
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            if dy == 1 and dx == 1:
                continue
            total += pv[dy:dy + ny, dx:dx + nx]
            count += pc[dy:dy + ny, dx:dx + nx]
    fill = ~valid & (count >= min_neighbours)
    out = grid.copy()
    out[fill] = total[fill] / count[fill]
    return out


def _rasterise(
    xy_m: np.ndarray, height_m: np.ndarray, cell_m: float
) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """Mean height per cell, NaN where empty; rows are y (row 0 = lowest y). Extent in metres."""
    x0, y0 = xy_m.min(axis=0)
    ix = np.floor((xy_m[:, 0] - x0) / cell_m).astype(np.int64)
    iy = np.floor((xy_m[:, 1] - y0) / cell_m).astype(np.int64)
    nx, ny = int(ix.max()) + 1, int(iy.max()) + 1
    flat = iy * nx + ix
    total = np.bincount(flat, weights=height_m, minlength=nx * ny)
    count = np.bincount(flat, minlength=nx * ny)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    extent = (float(x0), float(x0 + nx * cell_m), float(y0), float(y0 + ny * cell_m))
    return mean.reshape(ny, nx), extent


def _colour_limit_cm(height_cm: np.ndarray, limit_cm: float | None) -> float:
    """Half-width of the symmetric colour scale: given, or p99.5 of |h| (>= 3 cm) rounded up to 0.5 cm."""
    if limit_cm is not None:
        if not limit_cm > 0:
            raise ValueError(f"limit_cm must be positive, got {limit_cm}")
        return float(limit_cm)
    if height_cm.size == 0:
        return MIN_LIMIT_CM
    p = float(np.percentile(np.abs(height_cm), LIMIT_PERCENTILE))
    return max(MIN_LIMIT_CM, math.ceil(p * 2.0 - 1e-9) / 2.0)


def _draw_outline(ax, outline: Outline) -> None:
    kw = {"fill": False, "edgecolor": "black", "linewidth": 1.8, "zorder": 3, "linestyle": outline.style}
    cx, cy = (float(v) * CM_PER_M for v in outline.centre_m)
    if outline.kind == "circle":
        patch = Circle((cx, cy), float(outline.radius_m) * CM_PER_M, **kw)
    elif outline.vertices_m is not None and len(outline.vertices_m):
        patch = Polygon(np.asarray(outline.vertices_m, dtype=float) * CM_PER_M, closed=True, **kw)
    else:
        return
    patch.set_path_effects(_OUTLINE_STROKE)
    ax.add_patch(patch)


def _label_anchor(outline: Outline, sx: int, sy: int) -> tuple[float, float]:
    """The point of the shape towards direction (sx, sy) (each -1, 0 or 1), in cm."""
    cx, cy = (float(v) * CM_PER_M for v in outline.centre_m)
    if outline.kind == "circle":
        r = float(outline.radius_m) * CM_PER_M * (0.72 if sx and sy else 1.0)
        return cx + sx * r, cy + sy * r
    if outline.vertices_m is None or len(outline.vertices_m) == 0:
        return cx, cy
    v = np.asarray(outline.vertices_m, dtype=float) * CM_PER_M
    if sx == 0:
        return float(v[:, 0].min() + v[:, 0].max()) / 2.0, float(v[:, 1].max() if sy > 0 else v[:, 1].min())
    k = int(np.argmax(sx * v[:, 0] + sy * v[:, 1]))
    return float(v[k, 0]), float(v[k, 1])


def _draw_label(ax, outline: Outline) -> None:
    """The label next to the shape: at its upper-right, else the first of upper-left, lower-right,
    lower-left, above, below whose box fits inside the map (measured with the Agg renderer), else the
    one that overlaps the map most, shifted inside. Call once the axis limits are final."""
    (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
    ax.apply_aspect()
    box = ax.get_window_extent()
    renderer = ax.figure.canvas.get_renderer()
    best, best_overlap = None, -1.0
    for sx, sy in ((1, 1), (-1, 1), (1, -1), (-1, -1), (0, 1), (0, -1)):
        x, y = _label_anchor(outline, sx, sy)
        x, y = min(max(x, x0), x1), min(max(y, y0), y1)  # shapes reaching outside the map
        text = ax.annotate(
            outline.label, (x, y), xytext=(6 * sx, 6 * sy), textcoords="offset points",
            ha={1: "left", 0: "center", -1: "right"}[sx], va="bottom" if sy > 0 else "top",
            fontsize=9, bbox=_LABEL_BOX, zorder=4, annotation_clip=False,
        )
        ext = text.get_window_extent(renderer)
        width = max(0.0, min(ext.x1, box.x1) - max(ext.x0, box.x0))
        height = max(0.0, min(ext.y1, box.y1) - max(ext.y0, box.y0))
        overlap = width * height / max(ext.width * ext.height, 1e-9)
        if overlap > best_overlap:
            if best is not None:
                best.remove()
            best, best_overlap = text, overlap
        else:
            text.remove()
        if overlap >= 0.999:
            return
    # nothing fits: push the best one inside the map (as far as it is smaller than the map)
    ext = best.get_window_extent(renderer)
    pad = 3.0
    dx = (box.x1 - pad - ext.x1) if ext.x1 > box.x1 - pad else max(0.0, box.x0 + pad - ext.x0)
    dy = (box.y1 - pad - ext.y1) if ext.y1 > box.y1 - pad else max(0.0, box.y0 + pad - ext.y0)
    if ext.x0 + dx < box.x0:  # wider than the map: keep its start visible
        dx = box.x0 + pad - ext.x0
    to_points = 72.0 / ax.figure.dpi
    ox, oy = best.xyann
    best.xyann = (ox + dx * to_points, oy + dy * to_points)


# --------------------------------------------------------------------------------------------------
# elevation map


def write_elevation_map(
    path: str | os.PathLike[str],
    xy_m: np.ndarray,
    height_m: np.ndarray,
    *,
    outlines: Sequence[Outline] = (),
    title: str = "",
    limit_cm: float | None = None,
    dpi: float = 120,
    cell_m: float | None = None,
) -> Path:
    """Top view of the points in the road-plane frame, coloured by height above the plane.

    ``xy_m`` (N, 2) are road-plane coordinates and ``height_m`` (N,) the signed distance to the plane,
    both in metres; rows with a NaN anywhere are dropped. The points are binned into square cells
    (``cell_m``, default 5 mm, coarsened so the raster is at most ~600 cells across) and each cell
    shows its mean height; an empty cell with >= 5 of its 8 neighbours filled takes their mean (closes
    sampling pinholes), other empty cells are grey. The colour scale is diverging and symmetric
    about 0 (red = sunk, blue = raised), +/- ``limit_cm`` or by default the 99.5th percentile of
    |height| but at least 3 cm. ``outlines`` are drawn on top with their labels. Returns the path.
    """
    xy = _as_xy(xy_m)
    h = np.asarray(height_m, dtype=float).ravel()
    if len(xy) != len(h):
        raise ValueError(f"xy_m has {len(xy)} rows but height_m has {len(h)} values")
    keep = np.isfinite(h) & np.isfinite(xy).all(axis=1)
    xy, h_cm = xy[keep], h[keep] * CM_PER_M

    grid = extent = None
    if len(h_cm):
        cell = _grid_cell(xy, cell_m)
        grid, extent = _rasterise(xy, h_cm, cell)
        grid = _fill_holes(grid)
    # size the figure to the data's aspect ratio; savefig(bbox_inches="tight") trims the rest
    aspect = 0.75 if grid is None else grid.shape[0] / grid.shape[1]
    fig = _new_figure((7.5, float(np.clip(6.2 * aspect + 1.0, 3.0, 9.5))), layout=None)
    ax = fig.add_subplot()
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)

    if grid is None:
        _no_points(ax)
    else:
        lim = _colour_limit_cm(h_cm, limit_cm)
        cmap = colormaps[MAP_CMAP].with_extremes(bad=EMPTY_COLOUR)
        extent_cm = tuple(e * CM_PER_M for e in extent)
        image = ax.imshow(
            grid, origin="lower", extent=extent_cm, cmap=cmap, vmin=-lim, vmax=lim,
            interpolation="nearest", zorder=1,
        )
        ax.set_facecolor(EMPTY_COLOUR)
        over, under = bool(h_cm.max() > lim), bool(h_cm.min() < -lim)
        extend = {(False, False): "neither", (True, False): "max", (False, True): "min"}.get((over, under), "both")
        # an inset colour bar follows the (aspect-adjusted) map box, so it is exactly as tall as the map
        cax = ax.inset_axes([1.025, 0.0, 0.035, 1.0])
        bar = fig.colorbar(image, cax=cax, extend=extend)
        bar.set_label(HEIGHT_LABEL)
        ax.text(
            0.01, 0.01, f"{_points(len(h_cm))}, cell {cell * 1000:.3g} mm", transform=ax.transAxes,
            ha="left", va="bottom", fontsize=8, color="0.15", zorder=5,
            bbox={"boxstyle": "square,pad=0.2", "facecolor": "white", "edgecolor": "none", "alpha": 0.75},
        )
        # the whole raster in view (outlines reaching outside are clipped), at least MIN_VIEW_M wide
        for lo, hi, setter in ((extent_cm[0], extent_cm[1], ax.set_xlim), (extent_cm[2], extent_cm[3], ax.set_ylim)):
            grow = max(0.0, MIN_VIEW_M * CM_PER_M - (hi - lo)) / 2.0
            setter(lo - grow, hi + grow)
    for outline in outlines:
        _draw_outline(ax, outline)
    if outlines and grid is None:
        ax.autoscale_view()
    for outline in outlines:
        if outline.label:
            _draw_label(ax, outline)
    return _save(fig, path, dpi, tight=True)


# --------------------------------------------------------------------------------------------------
# histogram


def write_height_histogram(
    path: str | os.PathLike[str],
    height_m: np.ndarray,
    *,
    bins: int = 256,
    gate_cm: float = 3.0,
    title: str = "",
    marks: Mapping[str, float] = MappingProxyType({}),
    dpi: float = 120,
) -> Path:
    """Histogram of the heights above the road plane in cm (paper Fig. 8), log count axis.

    NaN heights are ignored. Dashed lines mark +/- ``gate_cm`` (the road/anomaly gate); each entry of
    ``marks`` (name -> height in metres, e.g. ``{"highest": 0.021, "lowest": -0.04}``) gets its own
    solid line in the legend. Returns the path.
    """
    if bins < 1:
        raise ValueError(f"bins must be >= 1, got {bins}")
    h_cm = _finite_heights(height_m) * CM_PER_M
    mark_cm = {str(k): float(v) * CM_PER_M for k, v in marks.items() if np.isfinite(v)}

    fig = _new_figure((7.2, 4.5))
    ax = fig.add_subplot()
    ax.set_xlabel(HEIGHT_LABEL)
    ax.set_ylabel("points (log scale)")
    if title:
        ax.set_title(title)

    if len(h_cm) == 0:
        _no_points(ax)
        ax.set_yticks([])
    else:
        lo, hi = float(h_cm.min()), float(h_cm.max())
        n_bins = bins
        if hi - lo < 1e-6:  # all equal: one visible 1 mm bar instead of 256 invisible ones
            lo, hi, n_bins = lo - 0.05, hi + 0.05, 1
        ax.hist(
            h_cm, bins=n_bins, range=(lo, hi), log=True, histtype="stepfilled", color="0.45", edgecolor="0.25",
            linewidth=0.6, label=f"{_points(len(h_cm))}, {n_bins} bin{'s' if n_bins != 1 else ''}", zorder=2,
        )
        ax.set_ylim(bottom=0.7)
    if gate_cm and gate_cm > 0:
        label = f"{gate_cm:g} cm gate"
        for x in (-gate_cm, gate_cm):
            ax.axvline(x, color="black", linestyle="--", linewidth=1.2, label=label, zorder=3)
            label = "_nolegend_"
    for i, (name, x) in enumerate(mark_cm.items()):
        ax.axvline(x, color=_MARK_COLOURS[i % len(_MARK_COLOURS)], linewidth=1.6,
                   label=f"{name} {x:+.1f} cm", zorder=4)
    # room for every line: the data range plus the gate and the marks, with a small margin
    xs = [float(h_cm.min()), float(h_cm.max())] if len(h_cm) else []
    if gate_cm and gate_cm > 0:
        xs += [-gate_cm, gate_cm]
    xs += list(mark_cm.values())
    if xs:
        a, b = min(xs), max(xs)
        pad = max(0.05 * (b - a), 0.1)
        ax.set_xlim(a - pad, b + pad)
    ax.grid(True, which="major", axis="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=9, framealpha=0.9)
    return _save(fig, path, dpi)
