"""A lid's rim: edges of its cells, how much of a circle they cover, and the rim refined on the points."""

from __future__ import annotations

from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from .._stats import median_and_sigma
from ..measure.planes import LocalPlane
from ..segment.cells import bounding_window, disk_cells
from ..segment.grid import HeightGrid
from .shapes import CircleModel, RectangleModel

_DEEPER_M = 0.03  #: the lid points just inside a rim's band (2-5 cm inside the outline) that ``_lid_scatter`` reads


def edge_midpoints(grid: HeightGrid, region: np.ndarray, across: np.ndarray | None = None) -> np.ndarray:
    """Midpoints between region cells and their 4-neighbours outside the region that hold data (and ``across``).

    Edges towards cells without data (occlusion behind a step, the image border) are not the lid's edge
    and are left out, so a partly hidden lid is fitted on what is seen of its rim. ``across`` further
    restricts the outside cells (e.g. to those off the lid's plane: no height step, no edge).
    """
    win = bounding_window(region, 1)  # every region cell's neighbours lie in it (or beyond the map)
    grid, region = grid.crop(win), region[win]
    valid = grid.valid if across is None else grid.valid & across[win]
    points = []
    for axis, step in ((0, 1), (0, -1), (1, 1), (1, -1)):
        neighbour_in = np.roll(region, -step, axis=axis)
        neighbour_valid = np.roll(valid, -step, axis=axis)
        edge = region & ~neighbour_in & neighbour_valid
        border = [slice(None), slice(None)]
        border[axis] = slice(-1, None) if step == 1 else slice(0, 1)
        edge[tuple(border)] = False
        ij = np.argwhere(edge).astype(np.float64)
        ij[:, axis] += 0.5 * step
        points.append(grid.centres(ij))
    return np.vstack(points) if points else np.zeros((0, 2))


def rim_coverage_deg(xy: np.ndarray, centre: np.ndarray) -> float:
    """Angle around ``centre`` covered by the points, in 10-degree sectors."""
    if len(xy) == 0:
        return 0.0
    angle = np.degrees(np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0])) % 360.0
    return 10.0 * np.count_nonzero(np.bincount(np.minimum(angle // 10, 35).astype(np.intp), minlength=36))


@dataclass(frozen=True)
class PointHeights:
    """The points behind a height grid: plane-frame x, y and height (N,) each, the global road refit and its cell noise."""

    x: np.ndarray
    y: np.ndarray
    height: np.ndarray
    reference: LocalPlane | None = None
    noise_m: float = 0.0
    camera: np.ndarray | None = None  # the sensor's position (x, y, z) in the plane frame, when known

    def xy(self, index: np.ndarray) -> np.ndarray:
        """Plane-frame x-y (K, 2) of the indexed points."""
        return np.c_[self.x[index], self.y[index]]

    def over_road(self, index: np.ndarray, xy: np.ndarray | None = None) -> np.ndarray:
        """Heights of the indexed points over the global road refit (the frame of the grid's heights)."""
        h = self.height[index]
        if self.reference is None:
            return h
        return h - self.reference.at(self.xy(index) if xy is None else xy)


def refine_circle_on_points(points: PointHeights, grid: HeightGrid, lid_height, circle: CircleModel, *,
                            band_m: float = 0.02, tolerance_m: float = 0.01, top_m: float = 0.003,
                            stop_share: float = 0.25, bin_m: float = 0.002, sectors: int = 72,
                            inner_bins: int = 5, skip_at=None, noise_sigmas: float = 3.0, inward_m: float = 0.0,
                            road_step=None, shadowed_at=None, stray_share: float = 0.15,
                            stray_m: float = 0.008) -> CircleModel:
    """Sub-cell rim: per angular sector, how far the lid's top surface reaches; a circle through those edges.

    ``lid_height(xy)`` is the lid plane in the points' height frame. In each sector, of the points within
    ``band_m`` of the cell-based circle, those within ``tolerance_m`` of the lid plane, or within
    ``noise_sigmas`` robust sigmas of the lid points more than 8 mm inside that circle (or of those 2-5 cm
    inside, where the first are off the lid's level: ``_lid_scatter``) if more, are the lid's;
    ``road_step(xy)`` (the road's level less the lid's, > 0 for a sunk lid), where given, further takes from
    the lid the points nearer the road's level than the lid's wherever the two levels lie ``noise_sigmas``
    lid sigmas (and twice ``top_m``) apart: beyond the far rim of a lid sunk or raised by under the
    tolerance the gap is hidden and the frame, at the road's level, counted as lid.
    Going outwards in ``bin_m`` radial bins (a depth camera samples the lid every 2-4 mm), the lid has
    ended by the first bin where ``stop_share`` (a quarter) or more of the points, and at least two, are
    off it (the gap's floor and walls, the road step: a lone flying pixel does not end it); empty bins
    (an unseen gap) are passed over, and a sector where no bin ends the lid keeps no edge (beyond a
    near-flush lid the frame lies at the lid's level, and its points would count as lid), nor does one
    whose next bin with points is back on the lid (noise ended it on such a frame). The edge is then found
    from how many points lie on the lid's top surface (within ``top_m`` of its plane, above the gap's
    walls; a raised lid's down to half its step, at most ``tolerance_m``: a blurred edge's middle) up to
    that bin (up to the last bin with lid points, where bins without any lie between: an
    unseen gap, and the stop is the frame's wall beyond it, whose points pass through the lid's level),
    against their density in the first ``inner_bins`` bins, which lie on the lid:
    E = sqrt(a^2 + (b^2 - a^2) n / n_inner) for a wedge, at most the band's outer end. Depth noise moves
    points both ways along the rim and keeps their number, so this extent is not pushed outwards as the
    farthest lid point is (sectors without that density use it).
    Sectors with too few points, and those ``skip_at(rim_xy, outward)`` marks (where the road's edge
    hides the lid's rim from the camera, ``occluded_rim``), keep no edge; those ``shadowed_at`` marks (a
    raised lid's far rim, ``shadowed_rim``) end where their lid points do, with nothing seen beyond. Fewer
    than a third of the sectors with an edge returns the input circle. The circle through the edges may
    leave out up to ``stray_share`` of them, those ``stray_m`` or more off the circle that fits the rest
    (``CircleModel.from_estimate``'s strays: beyond a near-flush lid's far rim, where the gap is hidden,
    noise on the frame at the lid's level ends a few sectors a cm out). ``inward_m`` widens the band
    inwards (a circle found on a smoothed map, where a sunk lid's gap and frame blur into its outline, may
    lie that much outside the rim).
    Where the lid ends within the first ``inner_bins`` in an eighth of the sectors or more, the band began
    at or beyond the rim there and its first bins are not the lid's density: the rim is read once more
    about the circle found (without ``inward_m``). A map outline that took in the frame's wall beyond a
    sunk lid's far rim, seen face-on at the lid's level, puts the band there (``_refine_twice``).
    """
    return _refine_twice(lambda model, inward: _refine_circle_once(
        points, grid, lid_height, model, band_m=band_m, tolerance_m=tolerance_m, top_m=top_m,
        stop_share=stop_share, bin_m=bin_m, sectors=sectors, inner_bins=inner_bins, skip_at=skip_at,
        noise_sigmas=noise_sigmas, inward_m=inward, road_step=road_step, shadowed_at=shadowed_at,
        stray_share=stray_share, stray_m=stray_m), circle, inward_m)


def _refine_twice(refine_once, model, inward_m: float):
    """``refine_once(model, inward_m) -> (refined, past_rim, looked)``, again about its result (without ``inward_m``)
    where ``past_rim``, the sectors or strips whose lid ended within the band's first bins, is an eighth of the
    ``looked`` at or more (``refine_circle_on_points``; two sunk lids of the seed-555 standard set, their map
    circles 1-1.5 cm off centre: diameters 1.2-1.6 % large, 0.2-0.3 % now)."""
    refined, past_rim, looked = refine_once(model, inward_m)
    if refined is not model and past_rim >= max(looked // 8, 1):
        refined, _, _ = refine_once(refined, 0.0)
    return refined


def _refine_circle_once(points: PointHeights, grid: HeightGrid, lid_height, circle: CircleModel, *, band_m: float,
                        tolerance_m: float, top_m: float, stop_share: float, bin_m: float, sectors: int,
                        inner_bins: int, skip_at, noise_sigmas: float, inward_m: float, road_step,
                        shadowed_at, stray_share: float, stray_m: float) -> tuple[CircleModel, int, int]:
    """One reading of the rim about ``circle`` (``refine_circle_on_points``): the circle, the sectors whose lid
    ended within the band's first bins, and the sectors."""
    lo_m = circle.radius_m - band_m - inward_m
    cells = disk_cells(grid, circle.centre, circle.radius_m + band_m + grid.cell_m,
                        inner=lo_m - _DEEPER_M - grid.cell_m)
    if len(cells) == 0:
        return circle, 0, sectors
    near = _points_of_cells(grid, cells)
    # by column (a boolean mask of 1-D arrays costs less than one of (K, 2) rows)
    dx, dy = points.x[near] - circle.centre[0], points.y[near] - circle.centre[1]
    r = np.hypot(dx, dy)
    deeper = near[(r >= lo_m - _DEEPER_M) & (r < lo_m)]
    inside = np.flatnonzero((r >= lo_m) & (r <= circle.radius_m + band_m))
    near, dx, dy, r = near[inside], dx[inside], dy[inside], r[inside]
    near_xy = points.xy(near)
    lid, on_top = _lid_points(points, near, near_xy, lid_height, r < circle.radius_m - inward_m - 0.008, deeper,
                              tolerance_m=tolerance_m, top_m=top_m, noise_sigmas=noise_sigmas,
                              road_step=road_step, stop_share=stop_share)
    sector = ((np.arctan2(dy, dx) + np.pi) / (2 * np.pi) * sectors).astype(int) % sectors
    rim_xy, outward = _sector_rim(circle.centre, circle.radius_m, sectors)
    skip = None if skip_at is None else skip_at(rim_xy, outward)
    shadowed = None if shadowed_at is None else shadowed_at(rim_xy, outward)
    rows, edge_r, past_rim = _lid_extents(r, sector, lid, on_top, sectors, lo_m, circle.radius_m + band_m,
                                          bin_m=bin_m, stop_share=stop_share, inner_bins=inner_bins, skip=skip,
                                          wedge=True, shadowed=shadowed)
    angle = -np.pi + (rows + 0.5) * 2 * np.pi / sectors
    edges = circle.centre + edge_r[:, None] * np.c_[np.cos(angle), np.sin(angle)]
    if len(edges) < sectors // 3:
        return circle, past_rim, sectors
    refined = CircleModel.from_estimate(edges, strays=stray_share, stray_m=stray_m)
    if refined is None or abs(refined.radius_m - circle.radius_m) > band_m + inward_m:
        return circle, past_rim, sectors
    return refined, past_rim, sectors


@dataclass(frozen=True)
class RectangleStrips:
    """A rectangle's four sides cut into strips: per side (0-3) its outward normal, tangent, offset from the
    centre, first strip, number of strips and strip length; strips are numbered side by side."""

    rect: RectangleModel
    normal: np.ndarray  # (4, 2)
    tangent: np.ndarray  # (4, 2)
    offset_m: np.ndarray  # (4,)
    first: np.ndarray  # (4,)
    count: np.ndarray  # (4,)
    strip_m: np.ndarray  # (4,)

    @property
    def side(self) -> np.ndarray:
        """The side of each strip."""
        return np.repeat(np.arange(4), self.count)

    @property
    def middle_m(self) -> np.ndarray:
        """Each strip's middle along its side, from the side's middle."""
        return np.concatenate([(np.arange(n) + 0.5 - 0.5 * n) * length for n, length in zip(self.count, self.strip_m)])

    def rim(self) -> np.ndarray:
        """The middle of each strip on the rectangle's outline (K, 2)."""
        side = self.side
        return (self.rect.centre + self.offset_m[side, None] * self.normal[side]
                + self.middle_m[:, None] * self.tangent[side])


def rectangle_strips(rect: RectangleModel, *, strip_m: float = 0.025, corner_m: float = 0.03) -> RectangleStrips:
    """A rectangle's sides cut into strips about ``strip_m`` long, ``corner_m`` clear of the corners (where two sides meet)."""
    c, s = np.cos(rect.angle_rad), np.sin(rect.angle_rad)
    axes = np.array([[c, s], [-s, c]])
    half = rect.extent()[1]  # half extents along the two axes
    normal = np.array([axes[0], axes[1], -axes[0], -axes[1]])
    tangent = np.array([axes[1], -axes[0], -axes[1], axes[0]])
    offset = np.array([half[0], half[1], half[0], half[1]])
    length = np.maximum(2.0 * np.array([half[1], half[0], half[1], half[0]]) - 2.0 * corner_m, 0.0)
    count = (length // strip_m).astype(np.int64)
    first = np.r_[0, np.cumsum(count)[:-1]]
    return RectangleStrips(rect, normal, tangent, offset, first, count, length / np.maximum(count, 1))


def refine_rectangle_on_points(points: PointHeights, grid: HeightGrid, lid_height, rect: RectangleModel, *,
                               band_m: float = 0.02, tolerance_m: float = 0.01, top_m: float = 0.003,
                               stop_share: float = 0.25, bin_m: float = 0.002, inner_bins: int = 5,
                               skip_at=None, noise_sigmas: float = 3.0, inward_m: float = 0.0,
                               road_step=None, shadowed_at=None) -> RectangleModel:
    """Sub-cell outline of a square lid: how far its top surface reaches across each strip of its sides.

    ``refine_circle_on_points`` with strips of the sides for sectors: in each strip (2.5 cm along a
    side, 3 cm clear of the corners), the points within ``band_m`` of the side, taken outwards in
    ``bin_m`` bins, end the lid at the first bin where a quarter of them are off it, and the side lies
    where the count of points on the lid's top surface puts it (E = a + (b - a) n / n_inner across a
    strip of constant width). ``skip_at(rim_xy, outward)`` marks the strips whose rim the camera does not
    see (the road's edge over a sunk lid), ``shadowed_at(rim_xy, outward)`` those a raised lid's shadow
    follows (``shadowed_rim``). The rectangle is then refit to those edges
    (``RectangleModel.refit``); fewer than a third of the strips with an edge, or a side that moves by
    more than the band, returns ``rect``. Where the lid ends within the first ``inner_bins`` in an eighth of
    the strips or more, the rim is read once more about the rectangle found, as a circle's is.
    """
    return _refine_twice(lambda model, inward: _refine_rectangle_once(
        points, grid, lid_height, model, band_m=band_m, tolerance_m=tolerance_m, top_m=top_m,
        stop_share=stop_share, bin_m=bin_m, inner_bins=inner_bins, skip_at=skip_at, noise_sigmas=noise_sigmas,
        inward_m=inward, road_step=road_step, shadowed_at=shadowed_at), rect, inward_m)


def _refine_rectangle_once(points: PointHeights, grid: HeightGrid, lid_height, rect: RectangleModel, *,
                           band_m: float, tolerance_m: float, top_m: float, stop_share: float, bin_m: float,
                           inner_bins: int, skip_at, noise_sigmas: float, inward_m: float, road_step,
                           shadowed_at) -> tuple[RectangleModel, int, int]:
    """One reading of the rim about ``rect`` (``refine_rectangle_on_points``): the rectangle, the strips whose lid
    ended within the band's first bins, and the strips."""
    strips = rectangle_strips(rect)
    total = int(strips.count.sum())
    if total == 0:
        return rect, 0, total
    reach = float(np.hypot(strips.offset_m[0], strips.offset_m[1])) + band_m + grid.cell_m
    cells = disk_cells(grid, rect.centre, reach)
    # the cells along the outline, each with the side it lies nearest beyond (or least inside) and its strip
    rel = grid.centres(cells) - rect.centre
    across = rel @ strips.normal.T - strips.offset_m
    side = np.argmax(across, axis=1)
    beyond = across[np.arange(len(cells)), side]
    index = np.floor(np.einsum("ij,ij->i", rel, strips.tangent[side]) / strips.strip_m[side]
                     + 0.5 * strips.count[side]).astype(np.int64)
    lo_m = -band_m - inward_m
    on = ((beyond >= lo_m - _DEEPER_M - grid.cell_m) & (beyond <= band_m + grid.cell_m)
          & (index >= 0) & (index < strips.count[side]))
    if not on.any():
        return rect, 0, total
    strip_of_cell = np.full(grid.count.size + 1, -1, dtype=np.int64)
    strip_of_cell[cells[on, 0] * grid.count.shape[1] + cells[on, 1]] = strips.first[side[on]] + index[on]
    near = _points_of_cells(grid, cells[on])
    strip = strip_of_cell[grid.cell_of[near]]
    side = strips.side[strip]
    beyond = ((points.x[near] - rect.centre[0]) * strips.normal[side, 0]
              + (points.y[near] - rect.centre[1]) * strips.normal[side, 1] - strips.offset_m[side])
    deeper = near[(beyond >= lo_m - _DEEPER_M) & (beyond < lo_m)]
    inside = (beyond >= lo_m) & (beyond <= band_m)
    near, beyond, strip = near[inside], beyond[inside], strip[inside]
    near_xy = points.xy(near)
    lid, on_top = _lid_points(points, near, near_xy, lid_height, beyond < -inward_m - 0.008, deeper,
                              tolerance_m=tolerance_m, top_m=top_m, noise_sigmas=noise_sigmas,
                              road_step=road_step, stop_share=stop_share)
    rim_xy, outward = strips.rim(), strips.normal[strips.side]
    skip = None if skip_at is None else skip_at(rim_xy, outward)
    shadowed = None if shadowed_at is None else shadowed_at(rim_xy, outward)
    kept, edge, past_rim = _lid_extents(beyond, strip, lid, on_top, total, lo_m, band_m, bin_m=bin_m,
                                        stop_share=stop_share, inner_bins=inner_bins, skip=skip, wedge=False,
                                        shadowed=shadowed)
    if len(kept) < total // 3:
        return rect, past_rim, total
    side = strips.side[kept]
    edges = (rect.centre + (strips.offset_m[side] + edge)[:, None] * strips.normal[side]
             + strips.middle_m[kept, None] * strips.tangent[side])
    refined = rect.refit(edges, min_per_side=3)
    if refined is rect or max(abs(a - b) for a, b in zip(refined.sides_m, rect.sides_m)) > 2 * (band_m + inward_m):
        return rect, past_rim, total
    return refined, past_rim, total


def _points_of_cells(grid: HeightGrid, cells: np.ndarray) -> np.ndarray:
    """Indices of the points in the given cells (K, 2) of the grid."""
    mask = np.zeros(grid.count.size, dtype=bool)
    mask[cells[:, 0] * grid.count.shape[1] + cells[:, 1]] = True
    return np.flatnonzero(grid.per_point(mask, False))


def _lid_points(points: PointHeights, near: np.ndarray, near_xy: np.ndarray, lid_height, inner: np.ndarray,
                deeper: np.ndarray, *, tolerance_m: float, top_m: float, noise_sigmas: float, road_step,
                stop_share: float) -> tuple[np.ndarray, np.ndarray]:
    """Which points near a rim are the lid's, and which lie on its top surface (see ``refine_circle_on_points``).

    ``inner`` marks the points well inside the rim, whose scatter about the lid's plane widens the tolerance;
    ``deeper`` (indices of points) are those 2-5 cm further in, which stand in for them where they are not
    at the lid's level (``_lid_scatter``).
    """
    signed = points.over_road(near, near_xy) - lid_height(near_xy)
    deviation = np.abs(signed)
    # the lid's own points scatter by the depth noise: where that is several mm (far, grazing, a noisier
    # sensor) a fixed 1 cm let noise end sectors inside the lid (7-9 mm noise: diameters 2-3 % small)
    inside_points = signed[inner]
    further_in = _lid_offsets(points, deeper, lid_height) if len(inside_points) >= 30 else inside_points[:0]
    lid_sigma = _lid_scatter(inside_points, further_in, stop_share)
    if noise_sigmas > 0:
        tolerance_m = max(tolerance_m, noise_sigmas * lid_sigma)
    lid = deviation <= tolerance_m
    on_top = deviation <= top_m
    if road_step is not None:
        # a point nearer the road's level than the lid's is not the lid's, where noise tells the two apart
        # (a lid 7 mm down seen at 57 deg: beyond its far rim the frame, within 1 cm, read 1.3 % large)
        step = road_step(near_xy)
        apart = np.abs(step) >= max(2.0 * top_m, noise_sigmas * lid_sigma)
        towards = np.where(step > 0, signed, -signed)  # how far towards the road's level
        within = towards <= np.minimum(tolerance_m, 0.5 * np.abs(step))
        lid &= ~apart | within
        # a raised lid's edge that the sensor blurs into a ramp down to the road (its matching window, mixed
        # pixels) lies at the ramp's half height: its top is counted down to there, at most the lid's
        # tolerance (below it the gap's walls). Only 3 mm down, a blurred rim read 0.6-1.5 % small on the
        # generalisation sets. A sunk lid's side towards the road's level (up) is its frame's wall, left out.
        on_top |= apart & within & (towards > 0) & (step < 0)
    return lid, on_top


def _lid_offsets(points: PointHeights, index: np.ndarray, lid_height) -> np.ndarray:
    """Heights off the lid plane of a sample of the indexed points, at most about two thousand (enough to read a
    level and a sigma to 3 %)."""
    sample = index[:: max(1, len(index) // 2000)]
    xy = points.xy(sample)
    return points.over_road(sample, xy) - lid_height(xy)


def _lid_scatter(inner: np.ndarray, deeper: np.ndarray, stop_share: float) -> float:
    """The robust sigma of the lid's points about its plane: of those just inside the rim, or of those further in
    where the first are off the lid's level (their median shifted by as much as ``stop_share`` of them off it).

    Where the map's outline lies out over the gap (a sunk lid's gap and frame wall blurred by the sensor into
    the lid's cells), the points 8 mm inside it are partly the gap's and their scatter, widened by it, let the
    gap count as lid (a lid 4.7 cm down with an 18 mm gap read 3.7 % large). A share f of the points moved
    off to one side shifts their median by Phi^-1(1 / (2 (1 - f))) sigma: a quarter of them (the share that ends
    the lid in a bin) by 0.43 sigma. Otherwise the points nearer the rim, whose scatter the sensor's blur of
    the rim widens, are the ones the tolerance is for.
    """
    if len(inner) < 30:
        return 0.0
    level, sigma = median_and_sigma(inner)
    if len(deeper) >= 30:
        deeper_level, deeper_sigma = median_and_sigma(deeper)
        if abs(level - deeper_level) > NormalDist().inv_cdf(0.5 / (1.0 - stop_share)) * deeper_sigma:
            return deeper_sigma
    return sigma


def _lid_extents(r: np.ndarray, sector: np.ndarray, lid: np.ndarray, on_top_point: np.ndarray, sectors: int,
                 lo_m: float, hi_m: float, *, bin_m: float, stop_share: float, inner_bins: int,
                 skip: np.ndarray | None, wedge: bool,
                 shadowed: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """Per sector (or strip), where the lid ends along ``r`` (outwards, binned from ``lo_m`` to ``hi_m``).

    Returns the sectors with an edge, the edge's ``r`` (see ``refine_circle_on_points``) and how many sectors
    (not skipped, with five lid points or more) end the lid within the first ``inner_bins``; ``wedge``:
    the sector widens outwards (a circle's), else a strip of constant width (a side's). ``shadowed``
    (booleans per sector): the camera's rays over the rim meet nothing within the band beyond it (a raised
    lid's far side), so where the lid's points end with next to none beyond them is the rim, with no
    off-lid points to stop at.
    """
    bins = np.arange(lo_m, hi_m + bin_m, bin_m)
    nb = len(bins)
    key = sector * nb + np.clip(np.digitize(r, bins) - 1, 0, nb - 1)

    def per_bin(weights=None) -> np.ndarray:
        return np.bincount(key, weights=weights, minlength=sectors * nb).reshape(sectors, nb)

    total, on_lid, on_top = per_bin(), per_bin(lid), per_bin(on_top_point)
    off_lid = total - on_lid
    good = total > 0
    bad = good & (off_lid >= stop_share * total) & (off_lid >= 2)
    column = np.arange(nb)
    stop = np.where(bad.any(axis=1), bad.argmax(axis=1), nb)
    usable = good & (column[None, :] < stop[:, None])
    has = usable.any(axis=1)
    first = usable.argmax(axis=1)
    # the last bin before the stop that holds lid points (those after it, up to the stop, are the gap's)
    with_lid = usable & (on_lid > 0)
    last = np.where(with_lid.any(axis=1), nb - 1 - with_lid[:, ::-1].argmax(axis=1),
                    nb - 1 - usable[:, ::-1].argmax(axis=1))
    counts_on = on_lid.sum(axis=1)
    a, b = bins[0], bins[inner_bins]
    n_inner = on_top[:, :inner_bins].sum(axis=1)
    dense = (n_inner >= 5) & good[:, :inner_bins].all(axis=1)
    # in the shadow the lid ends where its points do: three bins or more before the band's end, beyond them
    # under a quarter of the lid's density (a stray pixel mixing the lid's depth and the shadowed road's);
    # only where the lid is dense enough for the count (a farthest point there is a noise sigma out)
    in_shadow = np.zeros(sectors, dtype=bool)
    if shadowed is not None:
        lid_density = total[:, :inner_bins].sum(axis=1) / inner_bins
        beyond = (total * (column[None, :] > last[:, None])).sum(axis=1) / np.maximum(nb - 1 - last, 1)
        in_shadow = shadowed & dense & (last <= nb - 4) & (beyond <= 0.25 * lid_density)
    keep = has & (first <= 2) & (counts_on >= 5) & ((total.sum(axis=1) - counts_on >= 5) | in_shadow)
    if skip is not None:
        keep &= ~skip
    keep &= (stop < nb) | in_shadow  # no end seen: the frame beyond may lie at the lid's level (a near-flush lid)
    # a stop the next populated bin does not confirm (back on the lid): noise on a frame at the lid's level
    after = good & (column[None, :] > stop[:, None])
    nxt = np.where(after.any(axis=1), after.argmax(axis=1), nb)
    confirmed = (nxt >= nb) | bad[np.arange(sectors), np.minimum(nxt, nb - 1)] | in_shadow
    if (keep & confirmed).sum() >= sectors // 3:
        keep &= confirmed
    rows = np.flatnonzero(keep)
    # where the lid ends among the bins taken as its density, the band began at or beyond the rim
    past_rim = has & (counts_on >= 5) & (stop < inner_bins)
    if skip is not None:
        past_rim &= ~skip
    # the extent of the lid's top surface from its point count
    # up to and with the stop bin, where the rim's bin holds the gap's first points; up to the last lid bin
    # where a hidden stretch of gap lies between (the stop bin is then the frame's wall, not the rim)
    upto = np.where(stop == last + 1, np.minimum(stop, nb - 1), last)
    n_edge = (on_top * (column[None, :] <= upto[:, None])).sum(axis=1)
    share = n_edge[rows] / np.maximum(n_inner[rows], 1)
    # within the band looked at: where the first bins hold few of the lid's top points (its relief or tilt
    # takes them off ``top_m``, a sparse patch) the count runs on far past it (a square lid 6 mm up read
    # 7.5 % small, sides placed 6-10 cm out in its first refinement)
    edge_r = np.minimum(np.sqrt(a * a + (b * b - a * a) * share) if wedge else a + (b - a) * share, hi_m)
    sparse = ~dense[rows]
    if sparse.any():  # those sectors: the farthest lid point of the last usable bin
        far = np.full(sectors * nb, -np.inf)
        np.maximum.at(far, key[lid], r[lid])
        last_far = far.reshape(sectors, nb)[rows[sparse], last[rows[sparse]]]
        edge_r[sparse] = np.where(np.isfinite(last_far), last_far, bins[last[rows[sparse]]])
    return rows, edge_r, int(past_rim.sum())


def _sector_rim(centre: np.ndarray, radius_m: float, sectors: int) -> tuple[np.ndarray, np.ndarray]:
    """The middle of each sector's rim on the circle (K, 2) and its outward normal (K, 2)."""
    angle = -np.pi + (np.arange(sectors) + 0.5) * 2 * np.pi / sectors
    outward = np.c_[np.cos(angle), np.sin(angle)]
    return centre + radius_m * outward, outward


def shadowed_rim(camera: np.ndarray, rim: np.ndarray, outward: np.ndarray, lift_at, road_at, *,
                 reach_m: float) -> np.ndarray:
    """Which rim points (K, 2), of outward normals ``outward``, a raised lid's shadow follows for ``reach_m`` or more.

    ``lift_at(xy)`` is how far the lid's top lies above the road at rim points xy, ``road_at(xy)`` the road's
    height there in the camera's height frame. A ray over the rim on the side away from the camera, a height
    A above the lid's top and D out from it, falls the lift L by L D / A beyond the rim: over the band there is
    nothing to see but the lid (``occluded_rim`` is the same geometry over a sunk lid's near rim).
    """
    towards = camera[:2] - rim
    lift = np.maximum(lift_at(rim), 0.0)
    above = np.maximum(camera[2] - road_at(rim) - lift, 1e-6)
    away = np.maximum(-np.einsum("ij,ij->i", outward, towards), 0.0)
    return lift * away / above >= reach_m


def occluded_rim(camera: np.ndarray, rim: np.ndarray, outward: np.ndarray, depth_at, road_at, *,
                 limit_m: float = 0.003) -> np.ndarray:
    """Which rim points (K, 2), of outward normals ``outward``, the road's edge hides from the camera.

    ``depth_at(xy)`` is how far the lid lies below the road at rim points xy (> 0 sunk) and
    ``road_at(xy)`` the road's height there, in the camera's height frame. A ray over the near edge of a
    sunk lid descends H/D (camera height over the road H, horizontal distance D) and meets the lid a
    further depth D / H inwards: over ``limit_m`` of the lid is not seen, and its visible edge is not the rim.
    """
    towards = camera[:2] - rim
    distance = np.hypot(towards[:, 0], towards[:, 1])
    above = np.maximum(camera[2] - road_at(rim), 1e-6)
    facing = np.einsum("ij,ij->i", outward, towards) / np.maximum(distance, 1e-9)
    hidden = np.maximum(depth_at(rim), 0.0) * distance / above * np.maximum(facing, 0.0)
    return hidden > limit_m
