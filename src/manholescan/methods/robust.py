"""Our default method: a road plane the cover cannot bias, a measured lid outline, heights from fitted planes.

Steps (docs/method.md, "The robust method"): a seeded RANSAC road plane on a subsample; a height map of
1 cm cells in that plane's frame; off-road regions; for each region a local road plane fitted on a ring
outside the lid and its frame, the lid's own plane, its outline (circle by geometric least squares on the
lid's edge, or a minimum-area rectangle), the type from the outline's fit, fill and size, and the heights
from the two fitted planes along the outline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .. import labels as L
from .._checks import check_points
from .._stats import median, robust_sigma
from ..config import Config
from ..detect.kerb import kerb_step
from ..detect.rim import (PointHeights, edge_midpoints, occluded_rim, refine_circle_on_points,
                          refine_rectangle_on_points, rim_coverage_deg, shadowed_rim)
from ..detect.ring import (RingVote, block_any, block_sum, outline_distance, refine_step_circle, refine_trough_circle,
                           strongest_ring, strongest_square, strongest_step_ring, strongest_trough_ring)
from ..detect.shapes import CircleModel, RectangleModel
from ..measure.height import top_level
from ..measure.planes import LocalPlane, angular_weights, dish_sag, fit_height_plane, split_slope_spread
from ..segment import orient_up, plane_frame, ransac_plane, to_plane_frame
from ..segment.cells import (EIGHT, bounding_window, disk, disk_cells, hull_cell_count, hull_mask, hull_share,
                             label_sizes, seen_near, span_m)
from ..segment.grid import (HeightGrid, box_mean, cell_scatter, cell_std, deep_point_cells, fill_holes,
                            height_grid, local_noise, trough_cells, trough_depth, without_points)
from ..segment.plane import Plane, require_road
from .result import FoundObject, MethodResult, Stopwatch


@dataclass
class Region:
    """One off-road region of the height map and what was measured on it."""

    cells: np.ndarray
    obj: FoundObject
    lid: np.ndarray
    comp: np.ndarray | None = None
    #: a cover's local road and lid planes (the lid's height over the map's road is their sum at a position)
    planes: tuple[LocalPlane, LocalPlane] | None = None


def region_cells(grid: HeightGrid, comp: np.ndarray, cfg: Config) -> np.ndarray:
    """The cells an off-road region stands for: closed and hole-filled, or the disk its arc runs around."""
    win = bounding_window(comp, 2)
    filled = np.zeros_like(comp)
    filled[win] = fill_holes(ndimage.binary_closing(comp[win], EIGHT, iterations=1)) | comp[win]
    if filled.sum() < 0.5 * hull_cell_count(comp):  # an open arc: a lid's gap ring, partly seen, or a crescent
        filled = _disk_inside_arc(grid, comp, cfg)
        if filled is None:
            filled = hull_mask(comp)
    return filled


def outline_cells(grid: HeightGrid, obj: FoundObject) -> np.ndarray:
    """Mask of the cells whose centres lie inside a cover's outline (its circle, or its rectangle)."""
    if obj.polygon is None:
        return _disk_mask(grid, obj.centre[:2], float(obj.radius_m or 0.0))
    return polygon_cells(grid, np.asarray(obj.polygon))


def polygon_cells(grid: HeightGrid, corners: np.ndarray) -> np.ndarray:
    """Mask of the cells whose centres lie inside a convex polygon (corners in order, (K, 2))."""
    mask = np.zeros(grid.count.shape, dtype=bool)
    box = disk_cells(grid, corners.mean(axis=0), float(np.max(np.linalg.norm(corners - corners.mean(axis=0), axis=1))))
    xy = grid.centres(box)
    ends = np.roll(corners, -1, axis=0)
    # the cross product of each edge with the way to the point: one sign for every edge inside a convex polygon
    side = ((ends[:, 0] - corners[:, 0])[None, :] * (xy[:, 1:2] - corners[:, 1][None, :])
            - (ends[:, 1] - corners[:, 1])[None, :] * (xy[:, 0:1] - corners[:, 0][None, :]))
    inside = (side >= 0).all(axis=1) | (side <= 0).all(axis=1)
    mask[tuple(box[inside].T)] = True
    return mask


def _measure_region(grid: HeightGrid, height: np.ndarray, comp: np.ndarray, others: np.ndarray,
                    cfg: Config, points: PointHeights | None = None, walls: np.ndarray | None = None,
                    blur_m: float = 0.0, cover_only: bool = False) -> Region | None:
    """Local road, lid plane, outline, type and heights of one off-road region (``others``: other regions' cells).

    ``walls``: cells known not to be lid whatever their mean (a gap's walls, see ``_cover_from_gap_walls``).
    ``blur_m``: ``height`` is a map smoothed over that width (``_cover_on_the_smoothed_map``).
    ``cover_only``: None unless the region is a cover (the searches where only a cover counts skip an
    other object's heights).

    Everything after the region's cells runs on the window of the map that the road ring can reach
    (the region plus ``robust_ring_outer_m``): the same result as on the whole map, at a fraction of the
    cost. The outline's seen and partial tests and the sub-cell rim look at the whole map.
    """
    filled = region_cells(grid, comp, cfg)
    pad = int(np.ceil(cfg.robust_ring_outer_m / grid.cell_m)) + 2
    win = bounding_window(filled, pad)
    region = _measure_window(grid.crop(win), height[win], filled[win], others[win], cfg, points, grid,
                             None if walls is None else walls[win], blur_m, cover_only)
    if region is None:
        return None
    if region.obj.type == "manhole_cover":
        # a lid tilted through road level is only partly off the road: its region misses the rest of the
        # lid, which then sat in the road ring and pulled the road towards the lid's tilt. Measure again
        # with the whole outline as the region (once).
        outline = outline_cells(grid, region.obj)
        if (outline & ~filled).sum() > 0.05 * max(1, outline.sum()):
            grown = filled | outline
            win2 = bounding_window(grown, pad)
            again = _measure_window(grid.crop(win2), height[win2], grown[win2], others[win2] & ~grown[win2], cfg,
                                    points, grid, None if walls is None else walls[win2], blur_m, cover_only=True)
            if again is not None and again.obj.type == "manhole_cover":
                region, win = again, win2

    def whole(mask: np.ndarray) -> np.ndarray:
        out = np.zeros_like(comp)
        out[win] = mask
        return out

    return Region(whole(region.cells), region.obj, whole(region.lid), comp, region.planes)


def _measure_window(grid: HeightGrid, height: np.ndarray, filled: np.ndarray, others: np.ndarray, cfg: Config,
                    points: PointHeights | None, whole: HeightGrid, walls: np.ndarray | None = None,
                    blur_m: float = 0.0, cover_only: bool = False) -> Region | None:
    """_measure_region on a window ``grid`` of the ``whole`` map.

    The road ring takes every seen cell around the region but those of other regions, whatever its
    height: a road that the global plane cuts at a slant stays whole, and the trimmed fit drops the rest.
    """
    cell = grid.cell_m
    valid = grid.valid
    # distances to the region in metres (one Euclidean distance transform instead of two large dilations)
    away = ndimage.distance_transform_edt(~filled) * cell
    inner = away <= cfg.robust_ring_inner_m
    outer = away <= cfg.robust_ring_outer_m
    road_cells = valid & ~others & ~stray_cells(valid, cell)
    ring_ij = np.argwhere(outer & ~inner & road_cells)
    if len(ring_ij) < 20:  # the ring is hardly seen: every seen cell of the window beyond the frame
        ring_ij = np.argwhere(road_cells & ~inner)
    centre = grid.centres(np.argwhere(filled)).mean(axis=0)
    # the reference is the road around the cover, beyond its frame: the plane a straightedge laid across
    # the cover on the surrounding road gives (on an undulating road, not the tangent at the centre); each
    # cell once, not weighted by its points: a count-weighted plane leans towards where the camera is
    road = None
    ring_xy = grid.centres(ring_ij)
    ring_coverage = rim_coverage_deg(ring_xy, centre)
    if len(ring_ij) >= 20 and ring_coverage >= cfg.robust_min_ring_coverage_deg:
        weight = angular_weights(ring_xy, centre, sectors=cfg.robust_ring_sectors,
                                 max_weight=cfg.robust_ring_max_weight)
        road = fit_height_plane(ring_xy, height[tuple(ring_ij.T)], weight, centre=centre)
    reach_m = float(np.sqrt(filled.sum() / np.pi)) * cell
    if road is None or road.slope_error * reach_m > cfg.robust_lid_tolerance_m:
        # no road beyond the frame in view, or only a patch of it on one side, or one that fixes no tilt
        # (a lid filling a low camera's view): the reference is the road refit on the view's border,
        # which ``height`` is over
        road = LocalPlane(np.zeros(3), 0.0 if points is None else points.noise_m, 1, centre)
    near_ij = np.argwhere(outer & valid)
    local = np.full(height.shape, np.nan)
    local[tuple(near_ij.T)] = height[tuple(near_ij.T)] - road.at(grid.centres(near_ij))

    core = ndimage.binary_erosion(filled, disk(2)) & valid
    if core.sum() < 10:
        core = filled & valid
    core_ij = np.argwhere(core)
    # level start: a frame ring that joined the region on one side must not lean the lid's plane
    lid_plane = fit_height_plane(grid.centres(core_ij), local[tuple(core_ij.T)], grid.count[tuple(core_ij.T)],
                                 level_start=True)
    if lid_plane is None:
        return None
    filled_ij = np.argwhere(filled & valid)
    deviation = np.abs(local[tuple(filled_ij.T)] - lid_plane.at(grid.centres(filled_ij)))
    lid = np.zeros_like(filled)
    lid[tuple(filled_ij[deviation <= cfg.robust_lid_tolerance_m + 2 * lid_plane.sigma_m].T)] = True
    if walls is not None:
        lid &= ~walls
    labels, n = ndimage.label(lid, EIGHT)
    if n == 0:
        return None
    lid = labels == 1 + int(np.argmax(label_sizes(labels, n)))
    lid = fill_holes(lid)
    lid_ij = np.argwhere(lid)
    lid_xy = grid.centres(lid_ij)

    near_xy = grid.centres(near_ij)
    off_lid = np.ones_like(lid)
    # off the lid: beyond the tolerance, and beyond the noise of the lid's cells (where the depth noise
    # does not average out in a cell, a fixed tolerance breaks the lid into pieces)
    off_lid[tuple(near_ij.T)] = (np.abs(local[tuple(near_ij.T)] - lid_plane.at(near_xy))
                                 > max(cfg.robust_lid_tolerance_m, cfg.robust_noise_sigmas * lid_plane.sigma_m))
    if walls is not None:
        off_lid |= walls
    # on a smoothed map the lid's step is spread over the blur, and the cells beside its edge lie within
    # the lid's tolerance: there its edge is where its cells end
    edges = edge_midpoints(grid, lid, None if blur_m > 0 else off_lid)

    # the sub-cell rim on the points (a circle's sectors, a square's strips): the lid's and the road's levels
    def road_step(xy: np.ndarray) -> np.ndarray:  # the road's level less the lid's (> 0: sunk)
        return -lid_plane.at(xy)

    def road_level(xy: np.ndarray) -> np.ndarray:
        return road.at(xy) + _reference_heights(points, xy)

    def lid_level(xy: np.ndarray) -> np.ndarray:
        return road.at(xy) + lid_plane.at(xy)

    shadow_m = cell  # a shadow of a cell or more beyond the rim (whether the lid ends there, its points tell)
    skip_at = shadowed_at = None  # the rim points the camera does not see, or sees a raised lid's shadow beyond
    if points is not None and points.camera is not None:
        def skip_at(rim_xy: np.ndarray, outward: np.ndarray) -> np.ndarray:
            return occluded_rim(points.camera, rim_xy, outward, road_step, road_level)

        def shadowed_at(rim_xy: np.ndarray, outward: np.ndarray) -> np.ndarray:
            return shadowed_rim(points.camera, rim_xy, outward, lid_plane.at, road_level, reach_m=shadow_m)

    rim = {"tolerance_m": max(0.01, cfg.robust_lid_tolerance_m), "top_m": cfg.robust_rim_top_m,
           "stop_share": cfg.robust_rim_stop_share, "noise_sigmas": cfg.robust_noise_sigmas, "inward_m": blur_m,
           "road_step": road_step, "skip_at": skip_at, "shadowed_at": shadowed_at}

    def dished(centre_xy: np.ndarray, radius_m: float) -> bool:
        # a lid is rigid and flat: a floor that bowls (or a top that domes) by more than robust_lid_dish_m from
        # its centre to its rim is a pit's or a bump's. Read on the cells on the lid's plane (as the fill counts
        # them) two cells inside the rim, where they fill that disk's seen cells (robust_min_fill): on part of
        # a disk a bowl is a tilt as much
        disk_ij = disk_cells(grid, centre_xy, radius_m - 2 * cell)
        seen_ij = disk_ij[valid[tuple(disk_ij.T)]] if len(disk_ij) else disk_ij
        on_ij = seen_ij[~off_lid[tuple(seen_ij.T)]]
        if len(on_ij) < cfg.robust_min_fill * len(seen_ij):
            return False
        sag, se = dish_sag(grid.centres(on_ij), local[tuple(on_ij.T)], centre_xy, radius_m)
        return abs(sag) > max(cfg.robust_lid_dish_m, 3.0 * se)

    circle = CircleModel.from_estimate(edges) if len(edges) >= 10 else None
    shape, outline_xy = "irregular", None
    if circle is not None:
        theta = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)
        circle_xy = circle.centre + circle.radius_m * np.c_[np.cos(theta), np.sin(theta)]
        seen_frac = seen_near(whole.valid, whole.cells_of(circle_xy), 2)
        # fill: the seen cells of the disk that lie on the lid's plane (where a tilted lid meets the
        # road level they are road-like too, and rightly count); spill: lid cells outside the disk
        in_disk = np.linalg.norm(lid_xy - circle.centre, axis=1) <= circle.radius_m + cell
        in_circle = disk_cells(grid, circle.centre, circle.radius_m)
        seen_disk = in_circle[valid[tuple(in_circle.T)]] if len(in_circle) else in_circle
        fill = (~off_lid[tuple(seen_disk.T)]).mean() if len(seen_disk) else 0.0
        spill = 1.0 - in_disk.mean()
        is_circle = (
            cfg.robust_cover_radius_min_m <= circle.radius_m <= cfg.cover_radius_max_m + cell
            and circle.rms_m <= cfg.robust_circle_max_rms_fraction * circle.radius_m
            and rim_coverage_deg(edges, circle.centre) >= cfg.robust_min_rim_coverage_deg
            and fill >= cfg.robust_min_fill
            and spill <= 1.0 - cfg.robust_min_fill
            and not dished(circle.centre, circle.radius_m)
        )
        if is_circle:
            if points is not None:
                circle = refine_circle_on_points(points, whole, lid_level, circle, **rim)
                circle_xy = circle.centre + circle.radius_m * np.c_[np.cos(theta), np.sin(theta)]
            shape, outline_xy = "circle", circle_xy
            partial = bool(seen_frac.mean() < 0.95)
    # the minimum-area rectangle only where the circle is not the lid's outline
    rect = None
    if shape == "irregular" and len(lid_ij) >= 10:
        rect = RectangleModel.from_estimate(edges if len(edges) >= 10 else lid_xy)
    if rect is not None:
        long_side, short_side = rect.sides_m
        if (cfg.square_side_min_m <= short_side and long_side <= cfg.square_side_max_m
                and long_side <= 1.15 * short_side and _rectangle_fill(grid, rect, lid) >= 0.9
                and not dished(rect.centre, 0.5 * short_side)):
            # the type is judged on the rectangle around every edge; the outline is the sides' fit
            fitted = rect.refit(edges) if len(edges) >= 10 else rect
            if min(fitted.sides_m) >= 0.9 * short_side:
                rect = fitted
            if points is not None:
                rect = refine_rectangle_on_points(points, whole, lid_level, rect, **rim)
            shape, outline_xy = "square", rect.corners
            ij = whole.cells_of(rect.corners)
            inside_grid = (ij >= 0).all(axis=1) & (ij < np.array(whole.count.shape)).all(axis=1)
            partial = bool(not inside_grid.all())

    kind = "manhole_cover" if shape in ("circle", "square") else "other"
    if kind == "manhole_cover":
        centre_xy = circle.centre if shape == "circle" else rect.centre
        offsets = lid_plane.at(outline_xy)
        mean_offset = float(lid_plane.at(centre_xy[None])[0])
        # the centre in the plane frame: the lid's height over the local road, over the global road refit
        centre_z = mean_offset + float(road.at(centre_xy[None])[0]) + _reference_at(points, centre_xy)
        gradient = lid_plane.gradient
        tilt = float(np.degrees(np.arctan(np.hypot(*gradient))))
        highest, lowest = float(offsets.max()), float(offsets.min())
        azimuth = float(np.degrees(np.arctan2(-gradient[1], -gradient[0])) % 360.0)
        # on a smoothed map a window of cells shares one cell's worth of noise: fewer independent cells
        shared = max(1.0, (blur_m / cell) ** 2)
        se = np.sqrt(shared * (lid_plane.sigma_m**2 / max(lid_plane.cells, 1)
                               + road.sigma_m**2 / max(road.cells, 1)))
        uncertainty = float(2.0 * se + 0.5 * road.sigma_m)
        if (partial or ring_coverage < 360.0) and road.cells > 1 and len(ring_ij) >= 40:
            # the lid or its road ring cut by the view, the ring seen on one side: its tilt rests on the part
            # seen, and is carried across the rest
            lever = float(np.max(np.linalg.norm(outline_xy - ring_xy.mean(axis=0), axis=1)))
            spread = split_slope_spread(ring_xy, height[tuple(ring_ij.T)], centre=centre)
            uncertainty = float(np.hypot(uncertainty, spread * lever))
        obj = FoundObject(
            index=np.zeros(0, dtype=np.int64), type=kind, height_m=max(0.0, highest) + max(0.0, -lowest),
            highest_m=highest, lowest_m=lowest, centre=np.r_[centre_xy, centre_z],
            radius_m=float(circle.radius_m) if shape == "circle" else float(rect.sides_m[0]) / 2,
            shape=shape, side_m=float(np.mean(rect.sides_m)) if shape == "square" else None,
            mean_offset_m=mean_offset, tilt_deg=tilt, tilt_azimuth_deg=azimuth, uncertainty_m=uncertainty,
            partial=partial, polygon=rect.corners if shape == "square" else None,
        )
        return Region(filled, obj, lid, planes=(road, lid_plane))
    if cover_only:
        return None
    region_ij = np.argwhere(filled & valid)
    values = height[tuple(region_ij.T)]  # over the global road: an object's own level, not the ring's
    centre_xy = grid.centres(region_ij).mean(axis=0)
    # extremes of 1 cm cell means (~1 mm noise each) over the region less its one-cell rim: a lump or a
    # pit's floor is a few cells across and keeps its top, while a crack or a gap ring piece one or two
    # cells wide (which a tyre bridges) has no core and no height
    core = ndimage.binary_erosion(filled & valid)
    core_values = local[core] if core.any() else np.zeros(1)
    # the floor as a tyre meets it: a trough one or two cells wide inside the region (the gap ring of a
    # lid not recognised, a crack in a pit's floor, a noise dip) is bridged by a grey closing over 3 x 3
    # cells; the top keeps the cell means (a lump's top is what a tyre hits)
    level = np.where(valid & np.isfinite(local), local, median(local[tuple(region_ij.T)]))
    low_values = ndimage.grey_closing(level, size=(3, 3))[core] if core.any() else np.zeros(1)
    # the 2nd and 98th percentiles, not the extremes: the lowest of hundreds of cell means sits 1-2 mm
    # below the floor by noise and roughness alone; 2 % of the core is a few cells even on a small lump
    highest = float(max(np.quantile(core_values, 1.0 - cfg.robust_other_quantile), 0.0))
    lowest = float(min(np.quantile(low_values, cfg.robust_other_quantile), 0.0))
    # whether it stands out of the noise is judged on those; its top is read as the level of its top cells
    detected_m = max(0.0, highest) + max(0.0, -lowest)
    if core.any() and highest > 0:
        highest = max(top_level(level, core, highest, cfg.robust_noise_sigmas), 0.0)
    # the road's noise around the object: its ring's residual, or the frame's border noise if larger (the
    # ring leaves out the other regions, which on a noisy road are the noise's own highest blobs)
    noise = max(road.sigma_m, 0.0 if points is None else points.noise_m)
    # and the road's noise right beside the object: depth noise grows with range and grazing incidence,
    # and at the view's far edge the ring (and the border band) hold nearer, quieter road than the spot;
    # other regions beside it count (on a noisy road they are its noise's own blobs; the MAD ignores a
    # real object's share of the band)
    beside = inner & ~filled & valid
    if beside.sum() >= 20:
        noise = max(noise, robust_sigma(local[beside]))
    obj = FoundObject(
        index=np.zeros(0, dtype=np.int64), type="other", height_m=max(0.0, highest) + max(0.0, -lowest),
        highest_m=highest, lowest_m=lowest,
        centre=np.r_[centre_xy, median(values) + _reference_at(points, centre_xy)],
        shape="irregular", noise_m=noise,
        # noise blobs of a far, noisy road stand a few of its sigmas high and are a few cells across; an
        # object a quarter of the smallest lid or larger is not noise, whatever the ratio
        within_noise=bool(detected_m < cfg.robust_other_sigmas * noise
                          and len(region_ij) < _quarter_lid_cells(grid, cfg)),
    )
    return Region(filled, obj, lid)


def _objects_on_lid(grid: HeightGrid, height: np.ndarray, cover: Region, cfg: Config,
                    points: PointHeights | None) -> list[Region]:
    """Objects lying on a found lid (a stone, a brick), each measured as an other object on the lid around it.

    The lid's region holds them, and its plane's trimmed fit leaves them out of the lid's heights: the cells
    inside its outline, two cells clear of the rim, that stand above that plane by the object threshold or
    its ``robust_noise_sigmas`` residual sigmas, whichever is more, over an object's least area
    (``robust_min_object_area_m2``). Only above: below a lid's plane lie its pick holes and a grating's
    slots, which are the lid's own.
    """
    obj = cover.obj
    if cover.planes is None:
        return []
    corners = (np.asarray(obj.polygon) if obj.polygon is not None
               else obj.centre[:2] + float(obj.radius_m or 0.0) * np.array([[-1.0, -1.0], [1.0, 1.0]]))
    lo = np.maximum(grid.cells_of(corners.min(axis=0)[None])[0] - 1, 0)
    hi = np.minimum(grid.cells_of(corners.max(axis=0)[None])[0] + 2, grid.count.shape)
    if (hi <= lo).any():
        return []
    win = (slice(lo[0], hi[0]), slice(lo[1], hi[1]))  # the outline's window: its mask, erosion and labels on it
    outline = outline_cells(grid.crop(win), obj)
    inside = ndimage.binary_erosion(outline, disk(2)) & grid.valid[win]
    ij = np.argwhere(inside)
    if len(ij) == 0:
        return []
    xy = grid.centres(ij + lo)
    road, lid = cover.planes
    limit = max(cfg.robust_object_threshold_m, cfg.robust_noise_sigmas * lid.sigma_m)
    off = np.zeros_like(inside)
    off[tuple(ij.T)] = height[win][tuple(ij.T)] - road.at(xy) - lid.at(xy) > limit
    labels, n = ndimage.label(off, EIGHT)
    sizes = label_sizes(labels, n)
    found = []
    for lab in np.flatnonzero(sizes >= cfg.robust_min_object_area_m2 / grid.cell_m**2) + 1:
        comp, beyond = np.zeros(grid.count.shape, dtype=bool), np.ones(grid.count.shape, dtype=bool)
        comp[win], beyond[win] = labels == lab, ~outline
        region = _measure_region(grid, height, comp, beyond, cfg, points)
        if region is not None and region.obj.type != "manhole_cover":
            found.append(region)
    return found


def _mark_kerb(grid: HeightGrid, height: np.ndarray, region: Region, cfg: Config) -> None:
    """An other region that is a kerb (``detect.kerb.kerb_step``) gets shape ``kerb`` and its step line as polygon."""
    step = kerb_step(grid, height, region.comp if region.comp is not None else region.cells,
                     min_height_m=cfg.robust_kerb_min_m, max_height_m=cfg.robust_kerb_max_m)
    if step is not None:
        region.obj.shape = "kerb"
        region.obj.polygon = step.ends


def _rectangle_fill(grid: HeightGrid, rect: RectangleModel, lid: np.ndarray, *, inset_cells: float = 1.5) -> float:
    """The share of a rectangle's seen cells that are lid cells (0 when under half of it is seen).

    A patch where the camera saw nothing (specular or dark) is not a hole in the lid; a circle's lid
    fills pi/4 of its bounding square. The rectangle encloses every edge, so a band of a cell or two
    along its sides is off the lid whatever the lid: the share is taken ``inset_cells`` inside it, or a
    lid with a large unseen patch, whose seen cells are fewer while that band is not, reads unfilled.
    """
    in_rect = polygon_cells(grid, rect.shrunk(inset_cells * grid.cell_m).corners)
    seen = in_rect & grid.valid
    if seen.sum() < 0.5 * in_rect.sum():
        return 0.0
    return float((seen & lid).sum() / max(1, seen.sum()))


def _reference_heights(points: PointHeights | None, xy: np.ndarray) -> np.ndarray:
    """The global road refit's heights at positions xy (K, 2), plane frame (0 without one): the grid's are over it."""
    xy = np.asarray(xy)
    if points is None or points.reference is None:
        return np.zeros(len(xy))
    return points.reference.at(xy)


def _reference_at(points: PointHeights | None, xy: np.ndarray) -> float:
    """``_reference_heights`` at one position xy (2,)."""
    return float(_reference_heights(points, np.asarray(xy)[None])[0])


def _disk_inside_arc(grid: HeightGrid, comp: np.ndarray, cfg: Config) -> np.ndarray | None:
    """The disk that an arc of cells (a lid's gap, seen only where the camera looks into it) runs around.

    None unless the arc's cells fit a circle of a cover's radius, to 4 % of R, over 120 degrees or more.
    """
    xy = grid.centres(np.argwhere(comp))
    ring = CircleModel.from_estimate(xy) if len(xy) >= 10 else None
    if ring is None or not (cfg.robust_cover_radius_min_m <= ring.radius_m <= cfg.cover_radius_max_m + grid.cell_m):
        return None
    if ring.rms_m > cfg.robust_circle_max_rms_fraction * ring.radius_m:
        return None
    if rim_coverage_deg(xy, ring.centre) < cfg.robust_min_rim_coverage_deg:
        return None
    return _disk_mask(grid, ring.centre, ring.radius_m) | comp


def _cover_from_gap_walls(grid: HeightGrid, height: np.ndarray, h: np.ndarray, near: np.ndarray, big: np.ndarray,
                          cfg: Config, points: PointHeights | None) -> Region | None:
    """A near-flush lid found by its gap: cells whose points drop well below their cell's mean, around a lid-sized circle.

    Seen along its width (the camera looks outwards across the gap), a 5-10 mm gap is a wall whose points
    run centimetres down inside one cell, while the cell's mean, shared with the lid and the frame, moves
    by a few millimetres: the map of means does not show it. "Well below" is ``robust_gap_sigmas`` times
    the local depth noise (and at least the object threshold).
    """
    std = cell_std(grid, h, near)
    limit = np.maximum(cfg.robust_object_threshold_m, cfg.robust_gap_sigmas * local_noise(std))
    walls = deep_point_cells(grid, h, near, limit, std) & grid.valid
    if not walls.any():
        return None
    labels, n = ndimage.label(ndimage.binary_closing(walls | big, EIGHT), EIGHT)
    sizes = label_sizes(labels, n)
    min_cells = cfg.robust_min_object_area_m2 / grid.cell_m**2
    for lab in [i + 1 for i in np.argsort(-sizes) if sizes[i] >= min_cells][:3]:
        comp = labels == lab
        # an arc of a gap holds a small share of its hull (on six sets every disk found here held 14 % or
        # less; a lump of debris with its walls, 50-100 %, cost a circle fit each: 1 ms)
        if comp.sum() >= 0.5 * hull_cell_count(comp) or _disk_inside_arc(grid, comp, cfg) is None:
            continue
        region = _measure_region(grid, height, comp, big & ~comp, cfg, points, walls, cover_only=True)
        if region is not None and region.obj.type == "manhole_cover":
            return region
    return None


@dataclass(frozen=True)
class TroughMap:
    """Each judged cell's depth below the mean of its ``robust_smooth_m`` square (``trough_depth``), the
    cells judged (not within a square of the view's edge), the seen area (``valid`` with its holes filled)."""

    below: np.ndarray
    judged: np.ndarray
    seen: np.ndarray


@dataclass(frozen=True)
class ViewEdge:
    """The seen area (``valid`` with its holes filled) and each cell's distance, in cells, to the nearest cell
    outside it (beyond the map counts as outside): what ``border_band`` and ``trough_map`` both read."""

    seen: np.ndarray
    distance: np.ndarray


def view_edge(grid: HeightGrid) -> ViewEdge:
    """The seen area of the map and each cell's distance to its edge (one distance transform)."""
    seen = fill_holes(grid.valid)
    return ViewEdge(seen, ndimage.distance_transform_edt(np.pad(seen, 1))[1:-1, 1:-1])


def trough_map(grid: HeightGrid, height: np.ndarray, cfg: Config, edge: ViewEdge) -> TroughMap:
    """The map the searches for a lid by its gap's trough read (``_cover_from_gap_ring``, ``_cover_from_trough_ring``)."""
    window = _smooth_window(grid, cfg)
    # not within a square's width of the view's edge: the view's edge is no trough (the erosion by a disk
    # of that radius, from the distance to the nearest cell not seen, at a third of its cost)
    below, judged = trough_depth(height, grid.valid, edge.distance > window, window)
    return TroughMap(below, judged, edge.seen)


def cells_near_circle(grid: HeightGrid, mask: np.ndarray, centre: np.ndarray, radius_m: float,
                      within_m: float) -> np.ndarray:
    """The cells of ``mask`` whose centres lie within ``within_m`` of the circle (a ring search's gap cells)."""
    ij = np.argwhere(mask)
    off = np.abs(np.linalg.norm(grid.centres(ij) - centre, axis=1) - radius_m)
    near = np.zeros_like(mask)
    near[tuple(ij[off <= within_m].T)] = True
    return near


def _cover_from_gap_ring(grid: HeightGrid, height: np.ndarray, big: np.ndarray, cfg: Config,
                         points: PointHeights | None, trough: TroughMap) -> Region | None:
    """A near-flush lid found by its gap ring alone: the lid-sized circle through the most trough cells.

    Under depth noise that hides a gap's wall points and keeps its cells under the thresholds, the gap
    still runs round the lid as a thin trough: cells more than ``robust_noise_sigmas`` robust sigmas below
    the mean of their ``robust_smooth_m`` square (seen nearly all round: a square at a hole's edge or the
    view's keeps too few cells to judge by, and the view's edge is no trough). The circle is the Hough
    transform's strongest (``detect.ring``) over blocks of ``robust_ring_block_m``. It is only a proposal:
    the disk inside its trough cells is measured as a lid, as a gap-wall lid is, and kept only if it
    measures as a cover, with its centre in view and half its disk seen (a circle through scattered
    trough cells at the view's edge is the noise's).
    """
    seen, judged = trough.seen, trough.judged
    marked = trough_cells(trough.below, judged, cfg.robust_noise_sigmas)
    # blocks of about robust_ring_block_m: a trough one cell wide stays whole in them, at a fraction of the cost
    b = max(1, int(round(cfg.robust_ring_block_m / grid.cell_m)))
    step = b * grid.cell_m
    radii = np.arange(cfg.robust_cover_radius_min_m, cfg.cover_radius_max_m + step, step) / step
    blocks = (block_any(marked, b), block_any(judged, b))
    vote = strongest_ring(*blocks, radii)
    if vote is None:
        return None
    centre = grid.origin + (vote.centre_ij + 0.5) * step
    centre_ij = grid.cells_of(centre[None])[0]
    if not ((centre_ij >= 0).all() and (centre_ij < np.array(seen.shape)).all() and seen[tuple(centre_ij)]):
        return None
    # the trough cells within the vote's band (a block) of its circle, and half a cell
    comp = cells_near_circle(grid, marked, centre, vote.radius_cells * step, step + 0.5 * grid.cell_m)
    inside = _disk_inside_arc(grid, comp, cfg)
    region = None
    if inside is not None and seen[inside].mean() >= 0.5:
        region = _measure_region(grid, height, inside, big & ~inside, cfg, points, comp, cover_only=True)
    circle = region if region is not None and region.obj.type == "manhole_cover" else None
    if circle is not None:  # a lid found: is its ring a square's? (only then: a square vote fits noise more freely)
        square = _square_from_gap_ring(grid, height, big, cfg, points, marked, blocks, vote, step, seen)
        if square is not None:
            return square
    return circle


def _square_from_gap_ring(grid: HeightGrid, height: np.ndarray, big: np.ndarray, cfg: Config,
                          points: PointHeights | None, marked: np.ndarray, blocks: tuple[np.ndarray, np.ndarray],
                          vote: RingVote, step: float, seen: np.ndarray) -> Region | None:
    """A square lid whose gap ring the circle vote found as the circle through its sides' middles.

    The square outlines near the vote's centre, half sides of about its radius, any angle
    (``detect.ring.strongest_square``), are scored over the same blocks; a square whose band stands well
    above the circle's (``1.25 x``) is measured as a lid, as the circle's disk is, and kept if it
    measures as a square cover. ``blocks``: the marked and judged cells in the vote's blocks of ``step``.
    """
    halves = np.arange(vote.radius_cells - 2.0, vote.radius_cells + 1.5)
    halves = halves[(halves * step >= 0.5 * cfg.square_side_min_m) & (halves * step <= 0.5 * cfg.square_side_max_m)]
    sq = strongest_square(*blocks, vote.centre_ij, halves)
    if sq is None or sq.excess < 1.25 * vote.excess:
        return None
    centre = grid.origin + (sq.centre_ij + 0.5) * step
    axes = np.array([[np.cos(sq.angle_rad), np.sin(sq.angle_rad)], [-np.sin(sq.angle_rad), np.cos(sq.angle_rad)]])
    half = sq.half_side_cells * step
    ij = np.argwhere(marked)
    along = (grid.centres(ij) - centre) @ axes.T  # along and across the square's sides
    near = outline_distance(along, np.array([half, half])) <= step + 0.5 * grid.cell_m
    # each side where its trough cells' middle is (the vote's outline is on blocks of robust_ring_block_m);
    # a side whose gap the camera does not look into keeps the vote's
    uv = along[near]
    side = np.argmax(np.abs(uv), axis=1)  # 0: a side across u, 1: across v
    lo, hi = np.full(2, -half), np.full(2, half)
    for k in (0, 1):
        neg, pos = uv[(side == k) & (uv[:, k] < 0), k], uv[(side == k) & (uv[:, k] > 0), k]
        if len(neg) >= 5:
            lo[k] = median(neg)
        if len(pos) >= 5:
            hi[k] = median(pos)
    box = np.array([[hi[0], hi[1]], [hi[0], lo[1]], [lo[0], lo[1]], [lo[0], hi[1]]])
    corners = centre + box @ axes
    # the gap: the trough cells along those sides (the band of the vote was a block wide each way)
    off = outline_distance(along - 0.5 * (hi + lo), 0.5 * (hi - lo))
    comp = np.zeros_like(marked)
    comp[tuple(ij[off <= 1.5 * grid.cell_m].T)] = True
    inside = polygon_cells(grid, corners) | comp
    if seen[inside].mean() < 0.5:
        return None
    region = _measure_region(grid, height, inside, big & ~inside, cfg, points, comp, cover_only=True)
    if region is None or region.obj.type != "manhole_cover" or region.obj.shape != "square":
        return None
    return region


def _cover_from_trough_ring(grid: HeightGrid, height: np.ndarray, big: np.ndarray, cfg: Config,
                            points: PointHeights | None, trough: TroughMap) -> Region | None:
    """A near-flush lid whose gap is a trough under the noise in nearly every cell: found by the depth summed along it.

    The last search for a lid. Each judged cell (not within a smoothing square of an off-road region,
    whose outline is a trough of its own) has its depth below its square's mean read in the local
    noise's sigmas (the robust sigma of that depth over blocks of 8 x 8 cells: depth noise grows with range
    and incidence across a frame), clipped at 3 (a stray deep cell is not a ring), and summed along every
    circle of a lid's radius (``detect.ring.strongest_trough_ring``; radii 2 cells apart, each circle's band
    a cell either side: a one-cell trough between two radii lies half in each band, a blurred one more;
    a wider band lost more lids than it found, docs/method.md). A circle scoring
    ``robust_trough_ring_sigmas`` or more over the map's own sums is refined to the trough's middle
    (``detect.ring.refine_trough_circle``) and measured as the gap-ring search's disk is, with the cells
    along it more than a sigma deep as its gap, and kept only if it measures as a cover with its centre in
    view and half its disk seen. A lid standing above the road around it (``_stands_above``) is outlined
    where it steps down instead (``detect.ring.refine_step_circle``), when that step is
    ``robust_step_min_m`` or more: its trough lies just outside it.
    """
    # an off-road region's outline is a trough too (its low side, within a smoothing square of its edge):
    # explained already, it is not a lid's gap (a 1.5 cm box beside a circle scored 8 sigmas)
    explained = ndimage.distance_transform_edt(~big) <= _smooth_window(grid, cfg) if big.any() else big
    judged = trough.judged & ~explained
    if judged.sum() < 400:
        return None
    sigma = 1.4826 * local_noise(np.where(judged, np.abs(trough.below), np.inf), block=8)
    depth = np.where(judged, np.clip(trough.below / np.maximum(sigma, 1e-9), -3.0, 3.0), 0.0)
    radii = np.arange(cfg.robust_cover_radius_min_m, cfg.cover_radius_max_m + 2 * grid.cell_m,
                      2 * grid.cell_m) / grid.cell_m
    vote = strongest_trough_ring(depth, judged, radii, min_score=cfg.robust_trough_ring_sigmas)
    if vote is None or not trough.seen[tuple(vote.centre_ij.astype(np.int64))]:
        return None
    centre_ij, radius_cells = refine_trough_circle(depth, judged, vote.centre_ij, vote.radius_cells)
    # a lid standing above the road around it: its edge is where it steps down, a cell or two inside the
    # trough (the trough is its gap, or, without one, the road's low side beside the step). A sunk lid's step
    # up is the far wall of its gap, so there the trough stays the outline
    seen = _step_cells(grid, big)
    raised = _stands_above(grid, height, seen, grid.origin + (centre_ij + 0.5) * grid.cell_m,
                           radius_cells * grid.cell_m, cfg.robust_step_half_width_m)
    if raised:
        band = 0.25 * cfg.robust_step_half_width_m / grid.cell_m
        step_ij, step_radius, step = refine_step_circle(height, seen, centre_ij, radius_cells, half_width_cells=band,
                                                        sign=1.0)
        raised = step >= cfg.robust_step_min_m
        if raised:
            centre_ij, radius_cells = step_ij, step_radius
    centre = grid.origin + (centre_ij + 0.5) * grid.cell_m
    radius = radius_cells * grid.cell_m
    inside = _disk_mask(grid, centre, radius)
    if raised:
        gap = _road_beyond(grid, inside, centre, radius, cfg)
    else:
        gap = cells_near_circle(grid, judged & (depth > 1.0), centre, radius, 1.5 * grid.cell_m)
        inside |= gap
    if trough.seen[inside].mean() < 0.5:
        return None
    region = _measure_region(grid, height, inside, big & ~inside, cfg, points, gap, cover_only=True)
    return region if region is not None and region.obj.type == "manhole_cover" else None


def _cover_from_step_ring(grid: HeightGrid, height: np.ndarray, big: np.ndarray, regions: list[Region], cfg: Config,
                          points: PointHeights | None, trough: TroughMap) -> Region | None:
    """A near-flush lid without a gap to see: found by the step at its edge (``detect.ring.strongest_step_ring``).

    A lid a few millimetres off the road, or with a relief the road has not, differs from the road by a
    step all along a circle. Each seen cell in its local noise's sigmas (clipped at 3; not within two cells
    of an unseen one, whose mean holds the edge's mixed pixels, nor on an off-road region): the mean of
    the band ``robust_step_half_width_m`` inside every lid-sized circle less that of the band outside,
    voted on blocks of half that width. A circle scoring ``robust_step_ring_sigmas`` over the map's own
    scores is placed on the cells (``detect.ring.refine_step_circle``), and its step, read on the heights,
    must be ``robust_step_min_m`` or more (a road's texture steps by about a millimetre). Its disk is
    measured as the trough search's is, the road just outside the circle marked as not the lid, and kept
    only if it measures as a cover, with half its disk seen and no counted object on it (a pothole's edge
    is a step too).
    """
    seen = _step_cells(grid, big)
    if seen.sum() < 400:
        return None
    # each cell in its local noise's sigmas (depth noise grows with range and incidence across a frame:
    # as the trough search reads it), clipped at 3 (a stray cell is no step)
    sigma = 1.4826 * local_noise(np.where(trough.judged, np.abs(trough.below), np.inf), block=8)
    values = np.clip(height / np.maximum(sigma, 1e-9), -3.0, 3.0)
    # the vote on blocks of half the band's width, radii a block apart (a quarter of the cells' cost);
    # the circle is then placed on the cells, with bands half as wide
    width = cfg.robust_step_half_width_m / grid.cell_m
    b = max(1, round(0.5 * width))
    count = block_sum(seen, b)
    block_values = block_sum(np.where(seen, values, 0.0), b) / np.maximum(count, 1.0)
    radii = np.arange(cfg.robust_cover_radius_min_m, cfg.cover_radius_max_m + 0.5 * b * grid.cell_m,
                      b * grid.cell_m) / (b * grid.cell_m)
    vote = strongest_step_ring(block_values, count >= 0.5 * b * b, radii, half_width_cells=width / b,
                               min_score=cfg.robust_step_ring_sigmas)
    if vote is None:
        return None
    centre_ij, radius_cells, step = refine_step_circle(height, seen, (vote.centre_ij + 0.5) * b - 0.5,
                                                       vote.radius_cells * b, half_width_cells=0.5 * width,
                                                       sign=float(np.sign(vote.step_m)))
    at = centre_ij.astype(np.int64)
    if abs(step) < cfg.robust_step_min_m or not ((at >= 0).all() and (at < np.array(trough.seen.shape)).all()
                                                 and trough.seen[tuple(at)]):
        return None
    centre = grid.origin + (centre_ij + 0.5) * grid.cell_m
    radius = radius_cells * grid.cell_m
    inside = _disk_mask(grid, centre, radius)
    # half the disk seen, and no object on it: a pothole's or a lump's edge is a step too
    if trough.seen[inside].mean() < 0.5 or any(counts_as_object(r.obj) and (r.cells & inside).any() for r in regions):
        return None
    beyond = _road_beyond(grid, inside, centre, radius, cfg)  # the lid ends at the step
    region = _measure_region(grid, height, inside, big & ~inside, cfg, points, beyond, cover_only=True)
    return region if region is not None and region.obj.type == "manhole_cover" else None


def _disk_mask(grid: HeightGrid, centre: np.ndarray, radius_m: float, *, inner_m: float = 0.0) -> np.ndarray:
    """``segment.cells.disk_cells`` as a mask of the map: the cells whose centres lie within ``radius_m`` of
    ``centre`` (and not within ``inner_m``)."""
    mask = np.zeros(grid.count.shape, dtype=bool)
    mask[tuple(disk_cells(grid, centre, radius_m, inner=inner_m).T)] = True
    return mask


def _step_cells(grid: HeightGrid, big: np.ndarray) -> np.ndarray:
    """The cells a step is read on: seen, not within two cells of an unseen one (whose mean holds the edge's
    mixed pixels), not on an off-road region."""
    return ndimage.binary_erosion(grid.valid, iterations=2) & ~big


def _road_beyond(grid: HeightGrid, inside: np.ndarray, centre: np.ndarray, radius_m: float, cfg: Config) -> np.ndarray:
    """The seen cells up to half the step's band outside a lid placed by its step: no lid whatever their level
    (a lid a few mm off the road lies within the lid's tolerance of it, and its cells would run on into the road)."""
    return _disk_mask(grid, centre, radius_m + 0.5 * cfg.robust_step_half_width_m) & ~inside & grid.valid


def _stands_above(grid: HeightGrid, height: np.ndarray, seen: np.ndarray, centre: np.ndarray, radius_m: float,
                  band_m: float) -> bool:
    """Whether the disk's seen cells more than ``band_m`` inside the circle stand above those ``band_m`` to
    twice that outside it (their medians): a lid above the road around it, beyond its gap and the blur."""
    core = _disk_mask(grid, centre, radius_m - band_m) & seen
    ring = _disk_mask(grid, centre, radius_m + 2.0 * band_m, inner_m=radius_m + band_m) & seen
    return bool(core.sum() >= 20 and ring.sum() >= 20 and median(height[core]) > median(height[ring]))


def _smooth_window(grid: HeightGrid, cfg: Config) -> int:
    """The odd side, in cells (3 or more), of the ``robust_smooth_m`` square."""
    return max(3, int(round(cfg.robust_smooth_m / grid.cell_m)) | 1)


def _quarter_lid_cells(grid: HeightGrid, cfg: Config) -> float:
    """A quarter of the smallest lid's area, in cells: a region (or pair) whose convex hull is smaller cannot
    hold a lid, and an object this large is no blob of the road's noise."""
    return 0.25 * np.pi * cfg.robust_cover_radius_min_m**2 / grid.cell_m**2


def _with_cover(regions: list[Region], cover: Region) -> list[Region]:
    """``regions`` less those that share a cell with ``cover``, and ``cover``."""
    return [r for r in regions if not (r.cells & cover.cells).any()] + [cover]


def _pieces_of_one_ring(grid: HeightGrid, height: np.ndarray, labels: np.ndarray, order: list, big: np.ndarray,
                        cfg: Config, points: PointHeights | None) -> tuple[Region | None, set, np.ndarray] | None:
    """Where all off-road regions are pieces: the cover their gap ring runs round (or None), its pieces' labels
    and the union tried; None when not tried (fewer than two regions, or one over a quarter of a lid).

    Where two or more regions are each under a quarter of the smallest lid and together run round a
    cover-sized circle, the disk inside them is measured first; the pieces on it need no measurement of
    their own (on the near-flush frame of ``benchmarks/bench_frame.py`` two pieces cost 10 ms). The union
    tried is handed to ``_merge_split_lids``, which need not try it again.
    """
    if len(order) < 2:
        return None
    sizes = label_sizes(labels, int(labels.max()))[np.asarray(order) - 1]
    if (sizes >= _quarter_lid_cells(grid, cfg)).any():
        return None
    disk = _disk_inside_arc(grid, big, cfg)
    cover = None if disk is None else _measure_region(grid, height, disk, big & ~disk, cfg, points, cover_only=True)
    if cover is None or cover.obj.type != "manhole_cover":
        return None, set(), big
    return cover, {lab for lab in order if (labels[cover.cells] == lab).any()}, big


def raised_apart(height: np.ndarray, valid: np.ndarray, a: np.ndarray, b: np.ndarray, level_m: float) -> bool:
    """Two regions ``a``, ``b`` that no lid's plane joins: both stand ``level_m`` or more over the road (their
    medians) and no unseen cells join them (within the box around both).

    A plane at that level on both is at least at it everywhere between them (it is linear along every
    segment), so a lid's seen cells there would be off the road too and the two would be one region; only
    an unseen band could part them. A gap, the other way one lid shows as pieces, lies below the road.
    """
    seen_a, seen_b = height[a & valid], height[b & valid]
    if not (seen_a.size and seen_b.size) or min(median(seen_a), median(seen_b)) < level_m:
        return False
    win = bounding_window(a | b, 0)
    labels, _ = ndimage.label((a | b | ~valid)[win], EIGHT)
    return not np.intersect1d(labels[a[win]], labels[b[win]]).size


def _merge_split_lids(grid: HeightGrid, height: np.ndarray, regions: list[Region], big: np.ndarray, threshold: float,
                      cfg: Config, points: PointHeights | None = None, tried: np.ndarray | None = None) -> list[Region]:
    """Join two non-cover regions into one lid when together they measure as a cover.

    A lid tilted about a line near road level shows as two regions (its raised and its sunk side) with a
    band at road height between them; the convex hull of the pair is the whole lid. ``tried``: a union of
    pieces already measured as their disk without a cover (``_pieces_of_one_ring``), not measured again.
    Two raised regions apart (``raised_apart``: beyond the ``threshold`` by a lid's tolerance) are not tried:
    on a frame of debris lumps each pair cost a measurement (3 ms) and never was a lid.
    """
    reach = 2.0 * cfg.cover_radius_max_m
    # a pair whose hull is under a quarter of the smallest lid cannot hold one (the halves of a tilted
    # lid span all of it); pieces of a gap ring are joined first, as their disk
    min_cells = _quarter_lid_cells(grid, cfg)
    # a region on a lid found already is part of it
    covers = [r.cells for r in regions if r.obj.type == "manhole_cover"]
    others = [r for r in regions if r.obj.type != "manhole_cover" and not any((r.cells & c).any() for c in covers)]
    # pieces of one gap ring (a near-flush lid whose gap is seen only in places): their cells together
    # run around a cover-sized circle; measured as the disk inside them (tried first: one measurement)
    pieces = [r for r in others if r.comp is not None]
    union = np.logical_or.reduce([r.comp for r in pieces]) if len(pieces) >= 2 else None
    if union is not None and not (tried is not None and np.array_equal(union, tried)):
        disk = _disk_inside_arc(grid, union, cfg)
        if disk is not None:
            merged = _measure_region(grid, height, disk, big & ~disk, cfg, points, cover_only=True)
            if merged is not None and merged.obj.type == "manhole_cover":
                on_ring = [r for r in pieces if (r.comp & merged.cells).any()]
                return [r for r in regions if all(r is not p for p in on_ring)] + [merged]
    for a_index, a in enumerate(others):
        for b in others[a_index + 1 :]:
            if np.linalg.norm(a.obj.centre[:2] - b.obj.centre[:2]) > reach:
                continue
            if (a.comp is not None and b.comp is not None
                    and raised_apart(height, grid.valid, a.comp, b.comp, threshold + cfg.robust_lid_tolerance_m)):
                continue
            if hull_cell_count(a.cells | b.cells) < min_cells:
                continue
            pair = hull_mask(a.cells | b.cells)
            merged = _measure_region(grid, height, pair, big & ~pair, cfg, points, cover_only=True)
            if merged is not None and merged.obj.type == "manhole_cover":
                return [r for r in regions if r is not a and r is not b] + [merged]
    return regions


def one_cover_per_lid(regions: list[Region]) -> list[Region]:
    """``regions`` with one cover per lid: of covers that share cells, the one measured on the most cells.

    Two regions of one lid can each measure as its cover (a piece of its ring measured alone, then the
    pair it was joined into): reported once, as the cover the decision takes (the most points).
    """
    covers = sorted((r for r in regions if r.obj.type == "manhole_cover"), key=lambda r: -int(r.cells.sum()))
    kept: list[Region] = []
    for cover in covers:
        if not any((cover.cells & k.cells).any() for k in kept):
            kept.append(cover)
    return [r for r in regions if r.obj.type != "manhole_cover" or any(r is k for k in kept)]


def border_shares(xy: np.ndarray, members: list[np.ndarray], *, cell_m: float = 0.02) -> list[float]:
    """Per mask of ``members``, the share of the cloud's outer border cells (top view, ``cell_m``) holding its points."""
    ij = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64) + 1
    shape = tuple(ij.max(axis=0) + 2)
    seen = np.zeros(shape, dtype=bool)
    seen[ij[:, 0], ij[:, 1]] = True
    seen = fill_holes(ndimage.binary_closing(seen, EIGHT, iterations=2))
    border = seen & ~ndimage.binary_erosion(seen, EIGHT, iterations=2)
    shares = []
    for member in members:
        hit = np.zeros(shape, dtype=bool)
        hit[ij[member, 0], ij[member, 1]] = True
        shares.append(float((border & hit).sum() / max(1, border.sum())))
    return shares


def stray_cells(valid: np.ndarray, cell_m: float, *, min_area_m2: float = 0.01) -> np.ndarray:
    """Seen cells in 8-connected patches under ``min_area_m2`` (10 cm x 10 cm): outliers and flying pixels
    beyond the edge of the view, not road: a few such cells far out of a ring decide its plane's tilt."""
    labels, n = ndimage.label(valid, EIGHT)
    area = np.bincount(labels.ravel(), minlength=n + 1) * cell_m * cell_m
    area[0] = np.inf
    return area[labels] < min_area_m2


def _ransac_kwargs(cfg: Config, rng: np.random.Generator, threshold_m: float) -> dict:
    """The robust method's RANSAC settings (3-point hypotheses, its iteration cap and confidence)."""
    return {"threshold_m": threshold_m, "sample_size": 3, "max_iterations": cfg.robust_plane_iterations,
            "confidence": cfg.ransac_confidence, "rng": rng}


def _plane_sample(points: np.ndarray, cfg: Config, rng: np.random.Generator) -> np.ndarray:
    """At most ``robust_plane_sample_points`` of the points, drawn without replacement and kept in order."""
    if len(points) <= cfg.robust_plane_sample_points:
        return points
    return points[np.sort(rng.choice(len(points), cfg.robust_plane_sample_points, replace=False))]


def _may_be_the_road(normal: np.ndarray, candidate: Plane, inliers: np.ndarray) -> bool:
    """Whether a second plane may be the road instead of the first (of unit ``normal``): within 10 degrees of
    it (a lid is set parallel to the road) and on 100 points or more."""
    return abs(float(normal @ candidate.normal)) >= np.cos(np.radians(10.0)) and int(inliers.sum()) >= 100


def road_plane(sample: np.ndarray, cfg: Config, rng: np.random.Generator) -> tuple[Plane, np.ndarray, bool]:
    """The road plane, its inliers, and whether it is the road around a lid (else the largest plane).

    With the camera low over a large lid, the lid can hold more points than the road; the road is then a
    second, parallel plane around it: one whose outline holds a lid-sized largest plane (the road may be
    seen only in strips beside the lid), or, failing that, one that holds over ``min_road_fraction`` of the
    points and meets more of the view's border (a lid meets it only where it is cut off). Raises
    InputError when the largest plane holds under ``min_road_fraction``.
    """
    kwargs = _ransac_kwargs(cfg, rng, cfg.robust_plane_threshold_m)
    first, inliers = ransac_plane(sample, **kwargs)
    require_road(float(inliers.mean()), cfg.min_road_fraction)
    rest = np.flatnonzero(~inliers)
    if len(rest) < max(100, 0.2 * len(sample)):
        return first, inliers, False
    second, rest_in = ransac_plane(sample[rest], **kwargs)
    second_in = np.zeros(len(sample), dtype=bool)
    second_in[rest[rest_in]] = True
    if not _may_be_the_road(first.normal, second, second_in):
        return first, inliers, False
    rotation, translation = plane_frame(first, sample[inliers].mean(axis=0))
    xy = to_plane_frame(sample, rotation, translation)[:, :2]
    if road_around_lid(xy[second_in], xy[inliers], cfg):
        return second, second_in, True
    large = second_in.sum() >= cfg.min_road_fraction * len(sample)
    if large:
        second_share, first_share = border_shares(xy, [second_in, inliers])
        if second_share > first_share:
            return second, second_in, False
    return first, inliers, False


def road_around_lid(road_xy: np.ndarray, lid_xy: np.ndarray, cfg: Config) -> bool:
    """Whether points ``road_xy`` (top view) surround a lid-sized patch ``lid_xy``.

    The patch spans no more than the largest lid (its diameter or a square's diagonal); the road's
    convex hull holds 90 % of the patch's points, and the patch's hull under half of the road's.
    """
    lid_m = max(2.0 * cfg.cover_radius_max_m, np.sqrt(2.0) * cfg.square_side_max_m)
    if len(lid_xy) and float(np.ptp(lid_xy, axis=0).max()) > lid_m:  # wider than a lid already along an axis
        return False
    return (span_m(lid_xy) <= lid_m and hull_share(road_xy, lid_xy) >= 0.9
            and hull_share(lid_xy, road_xy) < 0.5)


def off_road_regions(grid: HeightGrid, height: np.ndarray, threshold: float,
                     cfg: Config) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """Cells off the road (beyond ``threshold``), those with an off-road neighbour, labels, the largest labels.

    Lone cells go (an outlier cell); thin lines stay (a lid's gap ring is one cell wide). At most six
    regions of the object area or more, largest first.
    """
    off_road = grid.valid & (np.abs(height) > threshold)
    neighbours = ndimage.convolve(off_road.astype(np.uint8), EIGHT.astype(np.uint8), mode="constant") - 1
    candidates = off_road & (neighbours >= 1)
    labels, n = ndimage.label(ndimage.binary_closing(candidates, EIGHT), EIGHT)
    min_cells = cfg.robust_min_object_area_m2 / grid.cell_m**2
    sizes = label_sizes(labels, n)
    order = [int(i) + 1 for i in np.argsort(-sizes) if sizes[i] >= min_cells][:6]
    return off_road, candidates, labels, order


def _cover_under_the_noise(grid: HeightGrid, height: np.ndarray, threshold: float, cfg: Config,
                           points: PointHeights | None, blur_cells: int = 0, candidate=None) -> Region | None:
    """A lid under the noise-scaled threshold, sought beyond a lower ``threshold``: only a cover counts.

    The border band's noise holds the road's undulation and slow depth errors as well as the cells'
    own noise; that margin keeps the blobs they make out of the decision. A lid is told from a blob by
    its outline, size and plane, so it is sought over the cells beyond the cells' own noise
    (``cell_scatter``), and only a cover is kept. On a map smoothed over ``blur_cells`` a region beyond
    the threshold is the lid's core: it is grown, within the blur, over the cells beyond half its level
    above the road around it (a blurred step is at its half height). ``candidate(comp)``, if given, tells
    which regions are worth measuring.
    """
    _, _, labels, order = off_road_regions(grid, height, threshold, cfg)
    big = np.isin(labels, order)
    # a lid cut by the view, or the arc of a near-flush lid's gap, spans more; the noise's blobs are smaller
    min_cells = _quarter_lid_cells(grid, cfg)
    for lab in order:
        comp = labels == lab
        if hull_cell_count(comp) < min_cells or (candidate is not None and not candidate(comp)):
            continue
        if blur_cells:
            comp = _grown_to_half_level(grid, height, comp, blur_cells)
        region = _measure_region(grid, height, comp, big & ~comp, cfg, points,
                                 blur_m=blur_cells * grid.cell_m, cover_only=True)
        if region is not None and region.obj.type == "manhole_cover":
            return region
    return None


def _cover_below_the_floor(grid: HeightGrid, height: np.ndarray, scatter: float, regions: list[Region],
                           cfg: Config, points: PointHeights | None) -> Region | None:
    """A lid 4-8 mm off the road without a gap, sought beyond ``robust_lid_floor_m`` or 3 cell sigmas: only a cover.

    The object threshold keeps the road's few-mm undulation out of the regions; a lid is told from it by
    its outline, size and plane, as under the noise (``_cover_under_the_noise``). Sought only where the
    cells' own scatter (``scatter``: ``cell_scatter``) puts that threshold under the object threshold. Each
    measure costs milliseconds, so only regions clear of the ``regions`` found at twice the object threshold
    or more (a lid straddling the threshold left a piece of 0.8-1.2 cm, which this region may hold)
    and whose edge is roughly a lid-sized circle are measured: within a third of its radius (lids 1-25 %
    with the junk their region picks up, a square 6 %; a bare road's undulation blob at 4 mm 44 %).
    """
    threshold = max(cfg.robust_lid_floor_m, cfg.robust_noise_sigmas * scatter)
    if threshold >= cfg.robust_object_threshold_m:
        return None
    taken = np.zeros(grid.count.shape, dtype=bool)
    for region in regions:
        if region.obj.height_m >= 2 * cfg.robust_object_threshold_m:
            taken |= region.cells

    def lid_like(comp: np.ndarray) -> bool:
        return not (comp & taken).any() and _edge_is_lid_sized(grid, comp, cfg)

    return _cover_under_the_noise(grid, height, threshold, cfg, points, candidate=lid_like)


def _edge_is_lid_sized(grid: HeightGrid, comp: np.ndarray, cfg: Config) -> bool:
    """Whether a region's edge is roughly a lid-sized circle: radius within 0.75 x the smallest lid's and
    1.25 x the largest's, RMS within a third of it (lids 1-25 % with the junk their region picks up, a
    square 6 %; a bare road's undulation blob 44 %, a speed bump across the view metres)."""
    largest_m = max(cfg.cover_radius_max_m, cfg.square_side_max_m / np.sqrt(2.0)) + grid.cell_m
    circle = CircleModel.from_estimate(edge_midpoints(grid, comp))
    return (circle is not None and 0.75 * cfg.robust_cover_radius_min_m <= circle.radius_m <= 1.25 * largest_m
            and circle.rms_m <= circle.radius_m / 3.0)


def _grown_to_half_level(grid: HeightGrid, height: np.ndarray, comp: np.ndarray, blur_cells: int) -> np.ndarray:
    """``comp`` and the cells connected to it within ``blur_cells`` beyond half its level over the road around it."""
    near = ndimage.binary_dilation(comp, disk(blur_cells))
    around = ndimage.binary_dilation(comp, disk(3 * blur_cells)) & ~near & grid.valid
    base = median(height[around]) if around.sum() >= 20 else 0.0
    level = median(height[comp]) - base
    beyond = grid.valid & near & (np.sign(level) * (height - base) > 0.5 * abs(level))
    labels, _ = ndimage.label(beyond | comp, EIGHT)
    return np.isin(labels, np.unique(labels[comp]))


def _cover_on_the_smoothed_map(grid: HeightGrid, height: np.ndarray, band: np.ndarray, threshold: float,
                               cfg: Config, points: PointHeights | None) -> Region | None:
    """A lid under its cells' own noise, sought on the map's mean over ``robust_smooth_m`` squares.

    A lid is 0.4 m across or more: its level holds over hundreds of cells, while the noise of one cell
    mean (4-8 mm where the depth noise is correlated over pixels) falls in a 5 x 5 cell mean to 2-4 mm;
    so a 1 cm lid that no cell shows stands out of the smoothed map. Its outline there is blurred: the
    circle may wobble by more (``robust_smooth_circle_rms_fraction``), and the rim is refined on the points.
    """
    window = _smooth_window(grid, cfg)
    smooth, averaged = box_mean(height, grid.valid, window)
    # the smoothed map's noise, on cells whose square is mostly seen (at the view's edge a square holds
    # fewer cells and keeps more of their noise)
    sigma = cell_scatter(smooth, averaged, band, window=3 * window)
    low = max(cfg.robust_object_threshold_m, cfg.robust_noise_sigmas * sigma)
    if low >= threshold:
        return None
    blurred = cfg.replace(robust_circle_max_rms_fraction=cfg.robust_smooth_circle_rms_fraction)
    return _cover_under_the_noise(grid, smooth, low, blurred, points, blur_cells=window)


def border_band(grid: HeightGrid, edge: ViewEdge) -> np.ndarray:
    """The seen cells within 8 cm of the edge of the view (all seen cells when that is under 50)."""
    band = grid.valid & (edge.distance * grid.cell_m <= 0.08)
    return band if np.count_nonzero(band) >= 50 else grid.valid


def border_road(grid: HeightGrid, height: np.ndarray, band: np.ndarray, cfg: Config,
                rng: np.random.Generator, *, around_lid: bool = False) -> tuple[LocalPlane | None, float]:
    """The road plane of the height map, fit on the band of cells along the edge of the view, and the noise of its cells.

    The road surrounds whatever the camera is aimed at, so it holds the view's border even when a lid
    fills most of the frame (and a plane through half the lid and half the road, which can hold more
    points than either, does not). RANSAC over the band's cell means (5 mm: ~5 sigma of a cell mean),
    then a weighted least-squares refit on its inliers. The noise is the robust sigma (1.4826 x MAD) of
    every band cell's residual: the scatter of a road cell mean, whatever makes it (depth noise that does
    or does not average out in a cell, roughness, undulation), with up to half the band on an object,
    and beyond that the quieter side's (``band_noise``).
    """
    ij = np.argwhere(band)
    if len(ij) < 3:
        return None, 0.0
    xyz = np.c_[grid.centres(ij), height[tuple(ij.T)]]
    kwargs = _ransac_kwargs(cfg, rng, 0.5 * cfg.robust_plane_threshold_m)
    plane, inliers = ransac_plane(xyz, **kwargs)
    road_cells = np.ones(len(xyz), dtype=bool)
    if around_lid:
        # a lid filling a low camera's view meets the border too and can hold more of it than the road:
        # when the frame's road is the plane around a lid (``road_plane``), the refit keeps to the cells
        # near it (height 0 here), and the noise is the road's, not the lid's step
        near_road = np.abs(xyz[:, 2]) <= 2.0 * cfg.robust_plane_threshold_m
        if near_road.sum() >= 3 and not near_road[inliers].all():
            _, inliers_near = ransac_plane(xyz[near_road], **kwargs)
            inliers, road_cells = np.zeros(len(xyz), dtype=bool), near_road
            inliers[np.flatnonzero(near_road)[inliers_near]] = True
    keep = inliers if inliers.sum() >= 3 else road_cells
    plane = fit_height_plane(xyz[keep, :2], xyz[keep, 2], grid.count[tuple(ij[keep].T)])
    if plane is None:
        return None, 0.0
    residual = xyz[road_cells, 2] - plane.at(xyz[road_cells, :2])
    return plane, band_noise(residual, cfg.robust_noise_side_ratio)


def band_noise(residual: np.ndarray, side_ratio: float) -> float:
    """The road's noise from the border band's residuals about the road plane: their robust sigma, or the
    quieter side's when one side spreads over ``side_ratio`` times the other (an object holding the band).

    Road noise spreads both ways alike; an object crossing the border (a speed bump, a partial lid) lies
    on one side of the road and, over half the band, makes the MAD its own. Each side's sigma is
    1.4826 x the median distance of its residuals from the plane (a half-normal's median is 0.674 sigma).
    """
    sigma = robust_sigma(residual)
    below, above = -residual[residual < 0], residual[residual > 0]
    if len(below) < 20 or len(above) < 20:
        return sigma
    quiet, loud = sorted((1.4826 * median(below), 1.4826 * median(above)))
    return min(sigma, quiet) if loud > side_ratio * quiet else sigma


@dataclass
class RoadChoice:
    """The road plane a frame is inspected over: the plane, a point on it (the map's origin), whether it is
    the road around a lid (``road_plane``), and the share of the sampled points on it."""

    plane: Plane
    anchor: np.ndarray
    around_lid: bool
    fraction: float


@dataclass
class Inspection:
    """One pass of the robust method over a road plane: its result and the maps it measured on."""

    result: MethodResult
    grid: HeightGrid
    height: np.ndarray
    threshold: float
    #: the off-road regions' labels on the map, and the labels of the largest, largest first
    labels: np.ndarray
    order: list[int]


def run_robust(points: np.ndarray, cfg: Config, *, z_up: bool = False) -> MethodResult:
    """Run the robust method on an (N, 3) cloud in metres (recentred); raises InputError on unusable input."""
    watch, counts = Stopwatch(), {"input": len(points)}
    rng = np.random.default_rng(cfg.seed)
    pts = check_points(points, minimum=cfg.robust_min_points, stage="robust")
    with watch.stage("ransac"):
        sample = _plane_sample(pts, cfg, rng)
        plane, inliers, around_lid = road_plane(sample, cfg, rng)
        road = RoadChoice(plane, sample[inliers].mean(axis=0), around_lid, float(inliers.mean()))
    up = cfg.up if cfg.up != "auto" else ("z" if z_up else "sensor")
    first = inspect_over_road(pts, road, up, cfg, rng, watch, counts)
    with watch.stage("regions"):
        lid = road_on_a_lid(first, cfg)
    if lid is None:
        return first.result
    # the plane taken for the road is a lid's: the road is the plane of what lies beyond its rim
    with watch.stage("ransac"):
        outside = road_beyond_lid(pts, sample, first, lid, cfg, rng)
    if outside is None:
        return first.result
    return inspect_over_road(pts, outside, up, cfg, rng, watch, dict(counts)).result


def inspect_over_road(pts: np.ndarray, road: RoadChoice, up: str, cfg: Config, rng: np.random.Generator,
                      watch: Stopwatch, counts: dict[str, int]) -> Inspection:
    """The robust method's steps after the road plane (docs/method.md, robust steps 2-14) over ``road``."""
    plane, around_lid, fraction = road.plane, road.around_lid, road.fraction
    with watch.stage("ransac"):
        plane = orient_up(plane, up=up)
        rotation, translation = plane_frame(plane, road.anchor)
    with watch.stage("height_map"):
        q = to_plane_frame(pts, rotation, translation)
        x, y, h = q[:, 0], q[:, 1], q[:, 2]  # contiguous columns: q is column-major
        sane = np.abs(h) < cfg.robust_max_height_m
        keep = None if sane.all() else sane
        grid = height_grid(x, y, h, cell_m=cfg.robust_cell_m, keep=keep)
        # a cell mean needs a few points to average the depth noise: a sparser cloud (a low-resolution
        # camera, a far road) gets cells as much larger as it needs, never smaller than robust_cell_m
        per_cell = grid.count.sum() / max(1, int(grid.valid.sum()))
        if per_cell < cfg.robust_min_points_per_cell:
            cell_m = cfg.robust_cell_m * float(np.sqrt(cfg.robust_min_points_per_cell / max(per_cell, 1e-9)))
            grid = height_grid(x, y, h, cell_m=cell_m, keep=keep)
        # second pass: points far from their cell's mean (flying pixels, outliers: a few per cent of a
        # cell) leave the means, unless they are a good share of the cell: the floor of a gap narrower than
        # a cell is structure, and without it a near-flush lid's gap vanished from the map
        near = np.abs(h - grid.per_point(grid.mean, np.inf)) < 0.02
        far_count = np.bincount(grid.cell_of[~near], minlength=grid.count.size + 1)[: grid.count.size]
        structure = far_count > cfg.robust_far_share * grid.count.ravel()
        if structure.any():
            near |= grid.per_point(structure, False)
        grid = without_points(grid, h, np.flatnonzero(~near))
    counts["cells"] = int(grid.valid.sum())
    with watch.stage("regions"):
        height = grid.mean.copy()
        edge = view_edge(grid)
        band = border_band(grid, edge)
        global_road, noise = border_road(grid, height, band, cfg, rng, around_lid=around_lid)
        if global_road is not None:
            height[grid.valid] -= global_road.at(grid.centres(np.argwhere(grid.valid)))
        # off the road: beyond the fixed threshold, and beyond the noise of a road cell (a far or noisier
        # sensor whose noise does not average out in a cell would otherwise fill the map with regions)
        threshold = max(cfg.robust_object_threshold_m, cfg.robust_noise_sigmas * noise)
        off_road, candidates, labels, order = off_road_regions(grid, height, threshold, cfg)
        big = np.isin(labels, order)
    counts["regions"] = len(order)
    # a sensor-frame cloud has the camera at its origin: in the plane frame that is the translation
    points = PointHeights(x, y, h, global_road, noise, translation.copy() if up == "sensor" else None)
    regions: list[Region] = []
    with watch.stage("measure"):
        # only pieces (each under a quarter of the smallest lid): first the disk they may run around, as
        # _merge_split_lids would after measuring each (the pieces of a near-flush lid's gap ring)
        ring = _pieces_of_one_ring(grid, height, labels, order, big, cfg, points)
        ring_cover, on_ring, tried = (None, set(), None) if ring is None else ring
        for lab in order:
            if lab in on_ring:
                continue
            comp = labels == lab
            # inside a lid found already (its other side, where it is tilted through road level): that lid
            if any(r.obj.type == "manhole_cover" and not (comp & ~r.cells).any() for r in regions):
                continue
            region = _measure_region(grid, height, comp, big & ~comp, cfg, points)
            if region is not None:
                regions.append(region)
        if ring_cover is not None:
            regions.append(ring_cover)
        regions = _merge_split_lids(grid, height, regions, big, threshold, cfg, points, tried=tried)
        # a lid under the threshold that the noise sets: sought against its cell-to-cell part alone (the
        # band's noise less the road's slow shape: a cell about its neighbours)
        scatter = None  # the cells' own scatter, once, for the searches below the threshold
        if not any(r.obj.type == "manhole_cover" for r in regions) and threshold > cfg.robust_object_threshold_m:
            scatter = cell_scatter(height, grid.valid, band)
            low_threshold = max(cfg.robust_object_threshold_m, cfg.robust_noise_sigmas * scatter)
            low = None
            if low_threshold < threshold:
                low = _cover_under_the_noise(grid, height, low_threshold, cfg, points,
                                             candidate=lambda comp: _edge_is_lid_sized(grid, comp, cfg))
            if low is None and low_threshold > cfg.robust_object_threshold_m:
                # the cells' own noise keeps a lid under the threshold: averaged over 5 cm it may not
                low = _cover_on_the_smoothed_map(grid, height, band, threshold, cfg, points)
            if low is not None:
                regions = _with_cover(regions, low)
        # a lid whose gap is only a trough under the noise is proposed by its ring alone, so not where an
        # object would decide the frame (the ring's evidence is weak; an object's outline is a trough too)
        ring_may_propose = not any(counts_as_object(r.obj) and r.obj.height_m > cfg.abnormal_height_m
                                   for r in regions)
        trough = None
        if not any(r.obj.type == "manhole_cover" for r in regions):
            flush = _cover_from_gap_walls(grid, height, h, near, big, cfg, points)
            if flush is None and ring_may_propose:
                trough = trough_map(grid, height, cfg, edge)
                flush = _cover_from_gap_ring(grid, height, big, cfg, points, trough)
            if flush is not None:
                regions = _with_cover(regions, flush)
        if not any(r.obj.type == "manhole_cover" for r in regions):
            # a lid without a gap standing under the object threshold, where the cells are quiet enough to show it
            scatter = cell_scatter(height, grid.valid, band) if scatter is None else scatter
            below = _cover_below_the_floor(grid, height, scatter, regions, cfg, points)
            if below is not None:
                regions = _with_cover(regions, below)
        if ring_may_propose and not any(r.obj.type == "manhole_cover" for r in regions):
            # last: a gap that hardly a cell shows, found by its depth summed along the ring
            trough = trough_map(grid, height, cfg, edge) if trough is None else trough
            faint = _cover_from_trough_ring(grid, height, big, cfg, points, trough)
            if faint is None:  # then a lid without a gap to see, by the step at its edge
                faint = _cover_from_step_ring(grid, height, big, regions, cfg, points, trough)
            if faint is not None:
                regions = _with_cover(regions, faint)
        regions = one_cover_per_lid(regions)
        for cover in [r for r in regions if r.obj.type == "manhole_cover"]:
            regions += _objects_on_lid(grid, height, cover, cfg, points)
        for region in regions:
            if region.obj.type == "other" and region.obj.height_m >= cfg.robust_kerb_min_m:
                _mark_kerb(grid, height, region, cfg)
    label_cells = np.full(grid.count.shape, L.ROAD_SURFACE, dtype=np.uint8)
    label_cells[off_road & ~candidates] = L.LOW_NOISE
    label_cells[candidates] = L.UNCLASSIFIED
    for region in regions:
        label_cells[region.cells] = L.MANHOLE_COVER if region.obj.type == "manhole_cover" else L.OTHER_OBJECT
    label = grid.per_point(label_cells, L.LOW_NOISE)
    label[~near] = L.LOW_NOISE
    # each object's points, from one cell -> region map (a cover keeps only its points near their cell mean)
    region_of_cell = np.full(grid.count.size, -1, dtype=np.int64)
    for number, region in enumerate(regions):
        region_of_cell[region.cells.ravel()] = number
    point_region = grid.per_point(region_of_cell, -1)
    for number, region in enumerate(regions):
        mine = point_region == number
        region.obj.index = np.flatnonzero(mine & near if region.obj.type == "manhole_cover" else mine)
    counts["road"] = int((label == L.ROAD_SURFACE).sum())
    # the object that decides the frame first (``report.objects[0]``), the others as they were found
    first = deciding_object([r.obj for r in regions], cfg)
    objects = ([] if first is None else [first]) + [r.obj for r in regions if r.obj is not first]
    status, kind, value = decide_robust(objects, cfg)
    structure = max((o.height_m for o in objects), default=0.0)
    result = MethodResult(
        points=pts, label=label, plane_xyz=q, normal=plane.normal, offset=plane.offset, inlier_fraction=fraction,
        rotation=rotation, translation=translation, structure_height_m=structure, objects=objects,
        status=status, anomaly_type=kind, height_m=value, counts=counts, timings_ms=watch.ms,
    )
    return Inspection(result, grid, height, threshold, labels, order)


def road_on_a_lid(inspection: Inspection, cfg: Config) -> CircleModel | None:
    """The lid-sized circle that an off-road region's edge towards the road runs round, with the region outside
    it and most of the road plane's cells inside: then the plane taken for the road is a lid's.

    A low camera over a lid that fills most of the view, the road seen on one side only: the lid holds more
    points than the road, and ``road_plane``, which tells the road by its lying round the lid or meeting
    more of the view's border, keeps the lid (generalisation seed 2026 scene_0100: a lid 4.4 cm up read
    0.03 cm, normal, against its own plane). The road and the frame beside the lid are then an off-road
    region whose edge towards the "road" is the lid's rim, concave: a pothole's, a sunk lid's or a bump's
    edge runs round the region or straight, not round the road.
    """
    grid, height = inspection.grid, inspection.height
    on_road = grid.valid & (np.abs(height) <= inspection.threshold)
    for label in inspection.order:
        comp = inspection.labels == label
        if comp.sum() < _quarter_lid_cells(grid, cfg):  # a piece of a gap ring or a blob, not the road beside a lid
            continue
        edges = edge_midpoints(grid, comp, on_road)
        # the algebraic circle first (no iterations): a region that lies inside its edge (a pit, a sunk lid)
        # goes at once
        rough = CircleModel.from_estimate(edges, iterations=0, rounds=0) if len(edges) >= 10 else None
        if rough is None or _share_inside(grid, comp, rough) > 0.25:
            continue
        circle = CircleModel.from_estimate(edges)
        if (circle is None or not cfg.robust_cover_radius_min_m <= circle.radius_m <= cfg.cover_radius_max_m + grid.cell_m
                or circle.rms_m > cfg.robust_circle_max_rms_fraction * circle.radius_m):
            continue
        if _share_inside(grid, comp, circle) <= 0.1 and _share_inside(grid, on_road, circle) >= 0.5:
            return circle
    return None


def _share_inside(grid: HeightGrid, mask: np.ndarray, circle: CircleModel) -> float:
    """The share of the cells of ``mask`` whose centres lie inside ``circle``."""
    xy = grid.centres(np.argwhere(mask))
    inside = np.hypot(xy[:, 0] - circle.centre[0], xy[:, 1] - circle.centre[1]) < circle.radius_m
    return float(inside.mean()) if len(xy) else 0.0


def road_beyond_lid(pts: np.ndarray, sample: np.ndarray, inspection: Inspection, lid: CircleModel, cfg: Config,
                    rng: np.random.Generator) -> RoadChoice | None:
    """The road plane of the points beyond a lid's circle (``road_on_a_lid``): RANSAC as in ``road_plane``, kept
    if it is within 10 degrees of the lid's plane and holds 100 points or more (then it is the road around a
    lid, ``RoadChoice.around_lid``)."""
    grid = inspection.grid
    # the seen cells past half the step's band (the gap and the blur) outside the circle, within the ring's reach
    away = ndimage.distance_transform_edt(~_disk_mask(grid, lid.centre, lid.radius_m)) * grid.cell_m
    beyond = grid.valid & (away > 0.5 * cfg.robust_step_half_width_m) & (away <= cfg.robust_ring_outer_m)
    candidates = _plane_sample(pts[grid.per_point(beyond, False)], cfg, rng)
    if len(candidates) < 100:
        return None
    plane, inliers = ransac_plane(candidates, **_ransac_kwargs(cfg, rng, cfg.robust_plane_threshold_m))
    if not _may_be_the_road(inspection.result.normal, plane, inliers):
        return None
    fraction = float((np.abs(plane.signed_distance(sample)) <= cfg.robust_plane_threshold_m).mean())
    return RoadChoice(plane, candidates[inliers].mean(axis=0), True, fraction)


def counts_as_object(obj: FoundObject) -> bool:
    """Whether an other object may decide the frame: not ``within_noise``, and not a kerb (``decide_robust``)."""
    return not obj.within_noise and obj.shape != "kerb"


def deciding_object(objects: list[FoundObject], cfg: Config) -> FoundObject | None:
    """The object that decides the frame (``decide_robust``): the tallest cover or counted object over 3 cm, else
    the largest cover, else the tallest counted other object; None when nothing counts."""
    covers = [o for o in objects if o.type == "manhole_cover"]
    real = [o for o in objects if o.type != "manhole_cover" and counts_as_object(o)]
    over = [o for o in covers + real if o.height_m > cfg.abnormal_height_m]
    if over:
        return max(over, key=lambda o: o.height_m)
    if covers:
        return max(covers, key=lambda o: len(o.index))
    return max(real, key=lambda o: o.height_m, default=None)


def decide_robust(objects: list[FoundObject], cfg: Config) -> tuple[str, str, float]:
    """The frame's status, type and height: abnormal if any cover or counted other object stands over 3 cm.

    The tallest of those over 3 cm decides (a lid sunk beside a normal one, a lump of debris beside a
    normal cover: each a hazard the normal one does not hide). Otherwise a found cover decides (the largest,
    type ``manhole_cover`` also when normal), then the tallest other object. An other object counts only if
    it is not ``within_noise`` (see ``_measure_window``): on a far, noisy road the cell means form blobs a
    few centimetres high that are noise; nor does a kerb (shape ``kerb``, ``detect.kerb``): the step to the
    footway is not a road anomaly. A normal frame's type is ``other`` where that object is
    ``robust_other_min_height_m`` (1 cm) high or more: a 2 cm pothole is a pothole, as a normal cover is a
    cover; a lower one (a road's texture, a rut) leaves it ``none``.
    """
    obj = deciding_object(objects, cfg)
    if obj is None:
        return "normal", "none", 0.0
    status = "abnormal" if obj.height_m > cfg.abnormal_height_m else "normal"
    if obj.type == "manhole_cover":
        return status, "manhole_cover", obj.height_m
    kind = "other" if status == "abnormal" or obj.height_m >= cfg.robust_other_min_height_m else "none"
    return status, kind, obj.height_m
