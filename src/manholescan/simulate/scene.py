"""Road scenes for the simulator: a road height field plus at most one object, with ground truth.

World frame: x right (across the road), y forward (along the road), z up, metres. The camera centre
is at ``(0, 0, camera.height_m)`` (see ``camera.py``). A scene is rendered by ``geometry.first_hit``
from its ``layers``: the road, then the object's layers (frame ring, gap ring, lid; a box top; a
pothole floor; debris lumps; speed-bump strips), each a smooth surface over a footprint, with
vertical walls where the topmost layer changes.

* **Road**: the *road plane* ``z = road_z0_m + cross_slope * x + long_slope * y`` plus
  - asphalt roughness, a zero-mean Gaussian random field (std ``roughness_sigma_m``, correlation
    length about ``roughness_corr_m``): white noise on a ``roughness_cell_m`` grid over
    ``roughness_extent_m``, Gaussian-filtered, rescaled to the wanted std and bilinearly
    interpolated, generated from ``seed`` only;
  - a gentle long-wave undulation, a sum of plane waves ``A (cos(k . (p - o) + phi) - cos(phi))``
    (``undulation``: tuples ``(A, wavelength, azimuth_deg, phi)``), which is 0 at the object centre
    ``o = undulation_origin_xy``.
  Ground-truth heights are relative to the road's tangent plane at the object (the road plane
  tilted by the undulation's slope there; no roughness), which a cover's frame follows.
* **Cover** (``Cover``, circular or square): lid, gap ring and frame ring, see ``Cover``.
* **Box**, **Pothole**, **Debris** (a few lumps), **SpeedBump**: the other anomalies.

``Scene.height(x, y)`` evaluates the height field, ``Scene.intersect(origin, dirs)`` ray-casts it.
``make_scene`` (in ``catalogue.py``, re-exported here) draws scenes of the catalogue's kinds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter

from manholescan.simulate.camera import Camera, camera_pose, world_to_camera
from manholescan.simulate.geometry import (
    Disc,
    Footprint,
    Layer,
    StarPolygon,
    Surface,
    first_hit,
    height_field,
    rectangle,
)

ABNORMAL_HEIGHT_CM = 3.0  #: a cover is abnormal when its height exceeds this (Lin et al. 2024)
_LID_ITERATIONS = 16


def _raised_cosine2(phase: np.ndarray) -> np.ndarray:
    """((1 + cos) / 2)^2: a smooth ridge of height 1 at phase 0 (mod 2 pi), 0 half a period away."""
    c = 0.5 * (1.0 + np.cos(phase))
    return c * c


def _tilted_plane(scene: Scene, centre: tuple[float, float], offset_m: float, tilt_deg: float,
                  azimuth_deg: float) -> tuple[float, float, float]:
    """(a0, ax, ay) of ``local road + offset + tan(tilt) * ((p - centre) . u(azimuth))``.

    The local road is the road's tangent plane at ``centre`` (road plane plus the undulation's slope
    there): a frame is set into the road around it, so the lid follows the road's local slope.
    """
    k = math.tan(math.radians(tilt_deg))
    a = math.radians(azimuth_deg)
    ca, sa = math.cos(a), math.sin(a)
    cx, cy = centre
    z0, sx, sy = scene.local_road(centre)
    return (z0 + offset_m - k * (cx * ca + cy * sa), sx + k * ca, sy + k * sa)


# -- objects ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Cover:
    """A manhole cover: lid, gap ring and frame ring, circular (``shape="circle"``) or square.

    * **Lid**: ``road plane + offset_m + tan(tilt_deg) * s + relief`` inside the disc of
      ``radius_m`` (square: the square of side ``2 * radius_m`` rotated by ``yaw_deg``), ``s`` the
      distance from the centre along ``tilt_azimuth_deg`` (from +x towards +y). The relief is a
      raised pattern of height ``relief_m`` (0 to ``relief_m`` above the lid plane), smooth ridges
      of period ``relief_period_m``: concentric rings (``relief_pattern="rings"``) or a grid
      (``"grid"``); ``relief_m = 0`` gives a flat lid.
    * **Gap ring**: ``gap_width_m`` wide around the lid, its floor ``gap_depth_m`` below the lower
      of the lid's lowest point and the frame (so it is always deeper than both).
    * **Frame ring**: ``frame_width_m`` wide around the gap, a plane parallel to the road at
      ``road plane + frame_offset_m``.
    Widths of 0 turn the gap or the frame off. Walls between the parts are vertical.
    """

    centre_xy: tuple[float, float] = (0.0, 0.27)
    radius_m: float = 0.32  #: lid radius; half the side for a square lid
    shape: str = "circle"
    yaw_deg: float = 0.0  #: orientation of a square lid
    offset_m: float = 0.0  #: lid-plane height above the road plane at the centre (sunk < 0)
    tilt_deg: float = 0.0
    tilt_azimuth_deg: float = 0.0
    relief_m: float = 0.002
    relief_period_m: float = 0.05
    relief_pattern: str = "rings"
    frame_width_m: float = 0.06
    frame_offset_m: float = 0.0
    gap_width_m: float = 0.01
    gap_depth_m: float = 0.03

    def __post_init__(self) -> None:
        if self.shape not in ("circle", "square"):
            raise ValueError(f"Cover.shape must be 'circle' or 'square', got {self.shape!r}")
        if self.relief_pattern not in ("rings", "grid"):
            raise ValueError(f"Cover.relief_pattern must be 'rings' or 'grid', got "
                             f"{self.relief_pattern!r}")
        for name in ("radius_m", "frame_width_m", "gap_width_m", "gap_depth_m", "relief_m"):
            if getattr(self, name) < 0:
                raise ValueError(f"Cover.{name} must be >= 0")

    @property
    def anomaly_type(self) -> str:
        return "manhole_cover" if self.shape == "circle" else "square_cover"

    @property
    def side_m(self) -> float:
        return 2 * self.radius_m if self.shape == "square" else math.nan

    def footprint(self, grow_m: float = 0.0) -> Footprint:
        """The lid footprint grown by ``grow_m`` on every side."""
        r = self.radius_m + grow_m
        if self.shape == "circle":
            return Disc(tuple(self.centre_xy), r)
        return rectangle(tuple(self.centre_xy), (2 * r, 2 * r), self.yaw_deg)

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether (x, y) lies on the lid."""
        return self.footprint().contains(x, y)

    def offset_range(self) -> tuple[float, float]:
        """Lowest and highest height of the lid's mean surface above the road plane over the lid.

        The mean surface is the lid plane raised by the relief pattern's mean height: what a plane
        fitted to a scan of the lid measures (the pattern averages out), and what the truth uses.
        """
        a = math.radians(self.tilt_azimuth_deg)
        lo, hi = self.footprint().extent_along(math.cos(a), math.sin(a))
        k = math.tan(math.radians(self.tilt_deg))
        base = self.offset_m + self.relief_mean_m
        ends = (base + k * lo, base + k * hi)
        return min(ends), max(ends)

    @property
    def relief_mean_m(self) -> float:
        """Mean height of the relief pattern over the lid (0 for a flat lid)."""
        if self.relief_m <= 0:
            return 0.0
        xy = self.footprint().area_samples(200)
        return float(np.mean(self.relief(xy[:, 0], xy[:, 1])))

    def lid_offset(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Lid-plane height above the road plane (offset + tilt, no relief) at (x, y)."""
        k = math.tan(math.radians(self.tilt_deg))
        a = math.radians(self.tilt_azimuth_deg)
        cx, cy = self.centre_xy
        return self.offset_m + k * ((np.asarray(x) - cx) * math.cos(a)
                                    + (np.asarray(y) - cy) * math.sin(a))

    def relief(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The raised pattern, 0 to ``relief_m`` above the lid plane."""
        w = 2 * math.pi / self.relief_period_m
        dx, dy = np.asarray(x) - self.centre_xy[0], np.asarray(y) - self.centre_xy[1]
        if self.relief_pattern == "rings":
            return self.relief_m * _raised_cosine2(w * np.sqrt(dx * dx + dy * dy))
        a = math.radians(self.yaw_deg)
        u = dx * math.cos(a) + dy * math.sin(a)
        v = -dx * math.sin(a) + dy * math.cos(a)
        return self.relief_m * np.maximum(_raised_cosine2(w * u), _raised_cosine2(w * v))

    def gap_floor_offset(self) -> float:
        top = min(self.offset_range()[0], self.frame_offset_m if self.frame_width_m > 0 else 0.0)
        return top - self.gap_depth_m

    def layers(self, scene: Scene) -> list[Layer]:
        out = []
        road = scene.local_road(self.centre_xy)
        if self.frame_width_m > 0:
            out.append(Layer(Surface(road[0] + self.frame_offset_m, road[1], road[2]),
                             self.footprint(self.gap_width_m + self.frame_width_m), "frame"))
        if self.gap_width_m > 0:
            out.append(Layer(Surface(road[0] + self.gap_floor_offset(), road[1], road[2]),
                             self.footprint(self.gap_width_m), "gap"))
        a0, ax, ay = _tilted_plane(scene, self.centre_xy, self.offset_m, self.tilt_deg,
                                   self.tilt_azimuth_deg)
        bump = self.relief if self.relief_m > 0 else None
        out.append(Layer(Surface(a0, ax, ay, bump=bump, bump_bound=self.relief_m,
                                 max_iterations=_LID_ITERATIONS),
                         self.footprint(), "lid"))
        return out

    def reference_ring(self, scene: Scene) -> np.ndarray:
        """(864, 3) points of the noise-free road surface (plane + undulation, no roughness) on a ring
        5-30 cm outside the frame: 12 radii x 72 angles."""
        r0 = self.footprint(self.gap_width_m + self.frame_width_m).bound_radius
        radii = np.linspace(r0 + 0.05, r0 + 0.30, 12)
        angles = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)
        rr, aa = np.meshgrid(radii, angles)
        x = self.centre_xy[0] + (rr * np.cos(aa)).ravel()
        y = self.centre_xy[1] + (rr * np.sin(aa)).ravel()
        return np.column_stack([x, y, scene.road_plane(x, y) + scene.undulation_height(x, y)])

    def reference_plane(self, scene: Scene, seen: np.ndarray | None = None) -> tuple[float, float, float]:
        """(a0, ax, ay) of the road around the cover: the least-squares plane of ``reference_ring``
        (only its ``seen`` points, a mask, when given).

        This is the reference a straightedge laid across the cover on the surrounding road gives,
        and the local road plane the truth is measured from; on a flat road it is the road plane.
        """
        ring = self.reference_ring(scene)
        if seen is not None:
            ring = ring[np.asarray(seen, dtype=bool)]
        coef, *_ = np.linalg.lstsq(np.c_[np.ones(len(ring)), ring[:, :2]], ring[:, 2], rcond=None)
        return float(coef[0]), float(coef[1]), float(coef[2])

    def true_offsets(self, scene: Scene, reference: tuple[float, float, float] | None = None
                     ) -> tuple[float, float]:
        """Lowest and highest height of the lid's mean surface above the road around it (``reference``,
        default ``reference_plane``), over the lid."""
        cx, cy = self.centre_xy
        z0, sx, sy = scene.local_road(self.centre_xy)
        r0, rx, ry = self.reference_plane(scene) if reference is None else reference
        a = math.radians(self.tilt_azimuth_deg)
        k = math.tan(math.radians(self.tilt_deg))
        # lid mean surface minus the reference: a plane, centre value c and slope (gx, gy)
        gx, gy = sx + k * math.cos(a) - rx, sy + k * math.sin(a) - ry
        c = (z0 + sx * cx + sy * cy) + self.offset_m + self.relief_mean_m - (r0 + rx * cx + ry * cy)
        g = math.hypot(gx, gy)
        if g < 1e-15:
            return c, c
        lo, hi = self.footprint().extent_along(gx / g, gy / g)
        return c + g * lo, c + g * hi

    def true_tilt_deg(self, scene: Scene) -> float:
        """Angle between the lid plane and the road around the cover."""
        a = math.radians(self.tilt_azimuth_deg)
        k = math.tan(math.radians(self.tilt_deg))
        _, sx, sy = scene.local_road(self.centre_xy)
        _, rx, ry = self.reference_plane(scene)
        gx, gy = sx + k * math.cos(a) - rx, sy + k * math.sin(a) - ry
        return float(math.degrees(math.atan(math.hypot(gx, gy))))

    def true_height_m(self, scene: Scene, reference: tuple[float, float, float] | None = None) -> float:
        lo, hi = self.true_offsets(scene, reference)
        return max(0.0, hi) + max(0.0, -lo)

    def top_points(self, scene: Scene, *, area: bool = False) -> np.ndarray:
        """World points on the lid plane: along the rim, or (``area=True``) over the lid."""
        fp = self.footprint()
        xy = fp.area_samples() if area else fp.outline()
        x, y = xy[:, 0], xy[:, 1]
        return np.column_stack([x, y, scene.road_plane(x, y) + self.lid_offset(x, y)])

    def moved(self, dx: float, dy: float) -> Cover:
        from dataclasses import replace
        return replace(self, centre_xy=(self.centre_xy[0] + dx, self.centre_xy[1] + dy))

    def scaled(self, factor: float) -> Cover:
        """The same cover with the lid ``factor`` times as large (frame and gap unchanged)."""
        from dataclasses import replace
        return replace(self, radius_m=self.radius_m * factor)

    def truth_fields(self, scene: Scene, camera: Camera) -> dict[str, Any]:
        cx, cy = self.centre_xy
        world = np.array([[cx, cy, float(scene.road_plane(cx, cy)) + self.offset_m]])
        centre = world_to_camera(world, camera)[0]
        return {"cover_cx_m": float(centre[0]), "cover_cy_m": float(centre[1]),
                "cover_cz_m": float(centre[2]), "radius_m": float(self.radius_m),
                "side_m": float(self.side_m), "tilt_deg": round(self.true_tilt_deg(scene), 6),
                "offset_m": float(self.offset_m), "frame_width_m": float(self.frame_width_m),
                "gap_width_m": float(self.gap_width_m), "gap_depth_m": float(self.gap_depth_m),
                "relief_m": float(self.relief_m)}


@dataclass(frozen=True)
class Box:
    """A box standing on the road (a stone, a package): rectangle footprint, flat top."""

    centre_xy: tuple[float, float] = (0.0, 0.27)
    size_m: tuple[float, float] = (0.3, 0.4)  #: along its own x and y axes before the yaw
    yaw_deg: float = 0.0
    height_m: float = 0.06

    anomaly_type = "other"

    def footprint(self) -> Footprint:
        return rectangle(tuple(self.centre_xy), tuple(self.size_m), self.yaw_deg)

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self.footprint().contains(x, y)

    def layers(self, scene: Scene) -> list[Layer]:
        return [Layer(Surface(scene.road_z0_m + self.height_m, scene.cross_slope,
                              scene.long_slope), self.footprint(), "box")]

    def true_height_m(self, scene: Scene) -> float:
        return float(self.height_m)

    def top_points(self, scene: Scene, *, area: bool = False) -> np.ndarray:
        fp = self.footprint()
        xy = fp.area_samples() if area else fp.outline()
        return np.column_stack([xy, scene.road_plane(xy[:, 0], xy[:, 1]) + self.height_m])

    def moved(self, dx: float, dy: float) -> Box:
        from dataclasses import replace
        return replace(self, centre_xy=(self.centre_xy[0] + dx, self.centre_xy[1] + dy))

    def truth_fields(self, scene: Scene, camera: Camera) -> dict[str, Any]:
        return {}


@dataclass(frozen=True)
class Pothole:
    """A depression with an irregular (star-shaped polygon) outline and vertical edges.

    The floor is ``road plane - depth_m + q * rho^2`` (a shallow bowl, ``q = depth_m * bowl /
    R0^2`` with ``R0`` the mean outline radius, ``rho`` the distance from the centre) plus the road's
    roughness and undulation. ``depth_m`` is the depth at the centre, the deepest point.
    """

    centre_xy: tuple[float, float] = (0.0, 0.27)
    radii_m: tuple[float, ...] = (0.15,) * 8  #: outline radius at angles angle0 + 2 pi k / n
    angle0: float = 0.0
    depth_m: float = 0.04
    bowl: float = 0.3

    anomaly_type = "other"

    def footprint(self) -> StarPolygon:
        return StarPolygon(tuple(self.centre_xy), tuple(self.radii_m), self.angle0)

    def layers(self, scene: Scene) -> list[Layer]:
        r0 = float(np.mean(self.radii_m))
        q = self.depth_m * self.bowl / (r0 * r0)
        floor = Surface(scene.road_z0_m - self.depth_m, scene.cross_slope, scene.long_slope,
                        q=q, qc=tuple(self.centre_xy), bump=scene.road_bump_fn,
                        bump_bound=scene.road_bump_bound)
        return [Layer(floor, self.footprint(), "pothole")]

    def true_height_m(self, scene: Scene) -> float:
        return float(self.depth_m)

    def top_points(self, scene: Scene, *, area: bool = False) -> np.ndarray:
        fp = self.footprint()
        xy = fp.area_samples() if area else fp.outline()
        return np.column_stack([xy, scene.road_plane(xy[:, 0], xy[:, 1])])

    def moved(self, dx: float, dy: float) -> Pothole:
        from dataclasses import replace
        return replace(self, centre_xy=(self.centre_xy[0] + dx, self.centre_xy[1] + dy))

    def scaled(self, factor: float) -> Pothole:
        from dataclasses import replace
        return replace(self, radii_m=tuple(r * factor for r in self.radii_m))

    def truth_fields(self, scene: Scene, camera: Camera) -> dict[str, Any]:
        return {}


@dataclass(frozen=True)
class Lump:
    """One piece of debris: an irregular prism whose top is a (slightly tilted) plane."""

    centre_xy: tuple[float, float]
    radii_m: tuple[float, ...]
    angle0: float = 0.0
    height_m: float = 0.03  #: top height above the road plane at the lump centre
    tilt_deg: float = 0.0
    tilt_azimuth_deg: float = 0.0

    def footprint(self) -> StarPolygon:
        return StarPolygon(tuple(self.centre_xy), tuple(self.radii_m), self.angle0)

    def top_range(self) -> tuple[float, float]:
        a = math.radians(self.tilt_azimuth_deg)
        lo, hi = self.footprint().extent_along(math.cos(a), math.sin(a))
        k = math.tan(math.radians(self.tilt_deg))
        ends = (self.height_m + k * lo, self.height_m + k * hi)
        return min(ends), max(ends)


@dataclass(frozen=True)
class Debris:
    """A few irregular lumps lying on the road (later lumps lie on top where they overlap)."""

    lumps: tuple[Lump, ...] = ()

    anomaly_type = "other"

    @property
    def centre_xy(self) -> tuple[float, float]:
        c = np.mean([lump.centre_xy for lump in self.lumps], axis=0)
        return float(c[0]), float(c[1])

    def layers(self, scene: Scene) -> list[Layer]:
        out = []
        for k, lump in enumerate(self.lumps):
            a0, ax, ay = _tilted_plane(scene, lump.centre_xy, lump.height_m, lump.tilt_deg,
                                       lump.tilt_azimuth_deg)
            out.append(Layer(Surface(a0, ax, ay), lump.footprint(), f"lump{k}"))
        return out

    def true_height_m(self, scene: Scene) -> float:
        return max((lump.top_range()[1] for lump in self.lumps), default=0.0)

    def top_points(self, scene: Scene, *, area: bool = False) -> np.ndarray:
        pts = []
        for lump in self.lumps:
            fp = lump.footprint()
            xy = fp.area_samples(20) if area else fp.outline(48)
            pts.append(np.column_stack([xy, scene.road_plane(xy[:, 0], xy[:, 1]) + lump.height_m]))
        return np.vstack(pts) if pts else np.zeros((0, 3))

    def moved(self, dx: float, dy: float) -> Debris:
        from dataclasses import replace
        return Debris(tuple(replace(lump, centre_xy=(lump.centre_xy[0] + dx, lump.centre_xy[1] + dy))
                            for lump in self.lumps))

    def truth_fields(self, scene: Scene, camera: Camera) -> dict[str, Any]:
        return {}


@dataclass(frozen=True)
class SpeedBump:
    """A long trapezoidal hump across the view: ramp up, flat top, ramp down (plus roughness).

    ``centre_xy`` is a point of its centre line, ``yaw_deg`` the direction of that line from +x.
    Across the bump: ``ramp_m`` up to ``height_m``, ``top_m`` flat, ``ramp_m`` down.
    """

    centre_xy: tuple[float, float] = (0.0, 0.27)
    yaw_deg: float = 0.0
    height_m: float = 0.05
    ramp_m: float = 0.15
    top_m: float = 0.1
    length_m: float = 8.0

    anomaly_type = "other"

    def _strips(self) -> list[tuple[float, float, float, float]]:
        """(s_lo, s_hi, slope, value at s=0) of each strip; height = value + slope * s."""
        h, r, w = self.height_m, self.ramp_m, self.top_m / 2
        strips = [(-w - r, -w, h / r, h + h * w / r)]
        if w > 0:
            strips.append((-w, w, 0.0, h))
        strips.append((w, w + r, -h / r, h + h * w / r))
        return strips

    def layers(self, scene: Scene) -> list[Layer]:
        a = math.radians(self.yaw_deg)
        nx, ny = -math.sin(a), math.cos(a)  # across the bump
        cx, cy = self.centre_xy
        out = []
        for k, (s_lo, s_hi, slope, value0) in enumerate(self._strips()):
            mid = (s_lo + s_hi) / 2
            centre = (cx + nx * mid, cy + ny * mid)
            fp = rectangle(centre, (self.length_m, s_hi - s_lo), self.yaw_deg)
            # height above the road: value0 + slope * (n . (p - c))
            a0 = scene.road_z0_m + value0 - slope * (nx * cx + ny * cy)
            surf = Surface(a0, scene.cross_slope + slope * nx, scene.long_slope + slope * ny,
                           bump=scene.road_bump_fn, bump_bound=scene.road_bump_bound)
            out.append(Layer(surf, fp, f"bump{k}"))
        return out

    def true_height_m(self, scene: Scene) -> float:
        return float(self.height_m)

    def top_points(self, scene: Scene, *, area: bool = False) -> np.ndarray:
        a = math.radians(self.yaw_deg)
        s = np.linspace(-self.length_m / 2, self.length_m / 2, 200)
        x = self.centre_xy[0] + s * math.cos(a)
        y = self.centre_xy[1] + s * math.sin(a)
        return np.column_stack([x, y, scene.road_plane(x, y) + self.height_m])

    def moved(self, dx: float, dy: float) -> SpeedBump:
        from dataclasses import replace
        return replace(self, centre_xy=(self.centre_xy[0] + dx, self.centre_xy[1] + dy))

    def truth_fields(self, scene: Scene, camera: Camera) -> dict[str, Any]:
        return {}


SceneObject = Cover | Box | Pothole | Debris | SpeedBump
_OBJECT_TYPES = (Cover, Box, Pothole, Debris, SpeedBump)


# -- the scene ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Scene:
    """A road scene in world coordinates: road plane + roughness + undulation + at most one object.

    ``camera`` is the camera the scene was composed for (it places the object and gives the
    camera-frame ground truth); ``render_depth`` may still be called with another camera.
    ``kind`` is the catalogue kind the scene was drawn as (see ``catalogue.py``).
    """

    name: str = "scene"
    seed: int = 0
    kind: str = ""
    cross_slope: float = 0.015  #: dz/dx of the road plane
    long_slope: float = 0.0  #: dz/dy of the road plane
    road_z0_m: float = 0.0
    roughness_sigma_m: float = 0.0007
    roughness_corr_m: float = 0.01
    roughness_cell_m: float = 0.005
    roughness_extent_m: tuple[float, float, float, float] = (-2.0, 2.0, -1.5, 3.0)  #: x0 x1 y0 y1
    undulation: tuple[tuple[float, float, float, float], ...] = ()  #: (A, wavelength, az, phase)
    undulation_origin_xy: tuple[float, float] = (0.0, 0.0)
    obj: SceneObject | None = None
    camera: Camera = field(default_factory=Camera)

    def __post_init__(self) -> None:
        if self.obj is not None and not isinstance(self.obj, _OBJECT_TYPES):
            raise TypeError(f"obj must be one of {', '.join(t.__name__ for t in _OBJECT_TYPES)} "
                            f"or None, got {type(self.obj).__name__}")

    @property
    def cover(self) -> Cover | None:
        return self.obj if isinstance(self.obj, Cover) else None

    @property
    def box(self) -> Box | None:
        return self.obj if isinstance(self.obj, Box) else None

    @property
    def anomaly_type(self) -> str:
        return "none" if self.obj is None else self.obj.anomaly_type

    # -- road ---------------------------------------------------------------------------------
    def road_plane(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The road plane, without roughness and undulation: the ground-truth reference."""
        return self.road_z0_m + self.cross_slope * np.asarray(x) + self.long_slope * np.asarray(y)

    @cached_property
    def _roughness_grid(self) -> np.ndarray:
        x0, x1, y0, y1 = self.roughness_extent_m
        cell = self.roughness_cell_m
        nx, ny = int(round((x1 - x0) / cell)) + 1, int(round((y1 - y0) / cell)) + 1
        rng = np.random.default_rng([int(self.seed), 1])
        grid = gaussian_filter(rng.standard_normal((ny, nx)), sigma=self.roughness_corr_m / cell,
                               mode="wrap")
        grid -= grid.mean()
        grid *= self.roughness_sigma_m / grid.std()
        return grid

    @cached_property
    def _bump_grid(self) -> np.ndarray:
        """Roughness + undulation on the roughness grid (the undulation's wavelengths are >= 1 m,
        so bilinear interpolation on the 5 mm grid is exact to well under a micrometre)."""
        x0, x1, y0, y1 = self.roughness_extent_m
        cell = self.roughness_cell_m
        nx, ny = int(round((x1 - x0) / cell)) + 1, int(round((y1 - y0) / cell)) + 1
        grid = (self._roughness_grid.copy() if self.roughness_sigma_m > 0
                else np.zeros((ny, nx)))
        if self.undulation:
            gx = x0 + cell * np.arange(nx)
            gy = y0 + cell * np.arange(ny)
            grid += self.undulation_height(gx[None, :], gy[:, None])
        return grid

    def roughness(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Asphalt roughness at (x, y), bilinear in the seeded grid (edge value outside it)."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if self.roughness_sigma_m == 0:
            return np.zeros(np.broadcast(x, y).shape)
        return self._bilinear(self._roughness_grid, x, y)

    def _bilinear(self, grid: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        ny, nx = grid.shape
        x0, _, y0, _ = self.roughness_extent_m
        fx = (x - x0) * (1.0 / self.roughness_cell_m)
        fy = (y - y0) * (1.0 / self.roughness_cell_m)
        if not (np.isfinite(fx).all() and np.isfinite(fy).all()):
            fx, fy = np.nan_to_num(fx), np.nan_to_num(fy)
        np.clip(fx, 0, nx - 1.000001, out=fx)
        np.clip(fy, 0, ny - 1.000001, out=fy)
        ix, iy = fx.astype(np.intp), fy.astype(np.intp)
        wx, wy = fx - ix, fy - iy
        flat = grid.ravel()
        i00 = iy * nx + ix
        g00, g01 = flat.take(i00), flat.take(i00 + 1)
        g10, g11 = flat.take(i00 + nx), flat.take(i00 + nx + 1)
        top = g00 + wx * (g01 - g00)
        return top + wy * (g10 + wx * (g11 - g10) - top)

    def local_road(self, centre: tuple[float, float]) -> tuple[float, float, float]:
        """(a0, ax, ay) of the road's tangent plane at ``centre``: the road plane tilted by the
        undulation's slope there (the undulation itself is 0 at its origin, the object centre)."""
        cx, cy = centre
        gx = gy = 0.0
        ox, oy = self.undulation_origin_xy
        for amp, wavelength, az, phase in self.undulation:
            k = 2 * math.pi / wavelength
            a = math.radians(az)
            d = (cx - ox) * math.cos(a) + (cy - oy) * math.sin(a)
            slope = -amp * k * math.sin(k * d + phase)
            gx, gy = gx + slope * math.cos(a), gy + slope * math.sin(a)
        value = float(self.undulation_height(np.float64(cx), np.float64(cy)))
        sx, sy = self.cross_slope + gx, self.long_slope + gy
        z_centre = self.road_z0_m + self.cross_slope * cx + self.long_slope * cy + value
        return z_centre - sx * cx - sy * cy, sx, sy

    def undulation_height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The long-wave undulation at (x, y); 0 at ``undulation_origin_xy``."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        out = np.zeros(np.broadcast(x, y).shape)
        ox, oy = self.undulation_origin_xy
        for amp, wavelength, az, phase in self.undulation:
            k = 2 * math.pi / wavelength
            a = math.radians(az)
            out += amp * (np.cos(k * ((x - ox) * math.cos(a) + (y - oy) * math.sin(a)) + phase)
                          - math.cos(phase))
        return out

    def road_bump(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Roughness + undulation: the road's departure from the road plane (bilinear in a grid
        over ``roughness_extent_m``; edge values outside it)."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if self.roughness_sigma_m == 0 and not self.undulation:
            return np.zeros(np.broadcast(x, y).shape)
        return self._bilinear(self._bump_grid, x, y)

    def road_height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Road surface height (plane + roughness + undulation), ignoring any object."""
        return self.road_plane(x, y) + self.road_bump(x, y)

    # -- height field -------------------------------------------------------------------------
    @property
    def road_bump_fn(self) -> Any:
        """``road_bump``, or None when the road has neither roughness nor undulation."""
        return self.road_bump if (self.roughness_sigma_m > 0 or self.undulation) else None

    @cached_property
    def road_bump_bound(self) -> float:
        """An upper bound of ``|road_bump|`` (m)."""
        if self.road_bump_fn is None:
            return 0.0
        return float(np.abs(self._bump_grid).max()) + 1e-6

    @cached_property
    def layers(self) -> list[Layer]:
        road = Layer(Surface(self.road_z0_m, self.cross_slope, self.long_slope,
                             bump=self.road_bump_fn, bump_bound=self.road_bump_bound), None,
                     "road")
        return [road] + ([] if self.obj is None else self.obj.layers(self))

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The height field z = h(x, y), vectorised."""
        return height_field(self.layers, x, y)

    def layer_name(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Name of the topmost layer ("road", "frame", "gap", "lid", ...) at each (x, y)."""
        from manholescan.simulate.geometry import layer_index
        names = np.array([layer.name for layer in self.layers])
        return names[layer_index(self.layers, x, y)]

    def intersect(self, origin: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """Ray parameter ``t`` of the first hit of rays ``origin + t * dirs`` (nan = no hit)."""
        return first_hit(self.layers, origin, dirs)

    # -- ground truth -------------------------------------------------------------------------
    def true_height_m(self) -> float:
        """Height of the anomaly relative to the road plane (see ``truth``), metres."""
        return 0.0 if self.obj is None else float(self.obj.true_height_m(self))

    def outside_fraction(self, camera: Camera | None = None) -> float:
        """Fraction of the object's top (a cover: the lid) whose image falls outside the frame."""
        camera = self.camera if camera is None else camera
        if self.obj is None:
            return math.nan
        if isinstance(self.obj, SpeedBump):
            return math.nan
        return float(1.0 - _in_image(self.obj.top_points(self, area=True), camera).mean())

    def seen_reference(self, camera: Camera | None = None) -> tuple[float, float]:
        """For a cover: (share of its reference ring the camera sees, the true height in metres against
        the plane of that seen part alone); (nan, nan) for another object or when under 3 % is seen.

        A ring point is seen when it projects inside the image and the ray to it hits nothing else
        first (within 5 mm). Where much of the ring is out of view on an undulating road, no method can
        read the truth's reference from the cloud; this is the height against what the camera saw.
        """
        camera = self.camera if camera is None else camera
        if not isinstance(self.obj, Cover):
            return math.nan, math.nan
        ring = self.obj.reference_ring(self)
        origin = np.asarray(camera.centre_world, dtype=np.float64)
        rays = ring - origin
        with np.errstate(invalid="ignore"):
            unblocked = np.abs(self.intersect(origin, rays) - 1.0) * np.linalg.norm(rays, axis=1) < 0.005
        seen = _in_image(ring, camera) & unblocked
        share = float(seen.mean())
        if share < 0.03:
            return share, math.nan
        return share, float(self.obj.true_height_m(self, self.obj.reference_plane(self, seen)))

    def truth(self, camera: Camera | None = None) -> dict[str, Any]:
        """Ground truth of the scene as seen by ``camera`` (default: ``self.camera``).

        ``true_height_cm``: for a cover (circular or square), ``max(0, highest lid offset) +
        max(0, -lowest lid offset)`` over the lid, with the noise-free lid's mean surface (plane +
        mean relief; no gap or frame) relative to the road around the cover (``Cover.reference_plane``);
        ``tilt_deg`` is the lid's tilt relative to that plane; for a box, a debris lump or a speed bump
        its (highest) top above the road plane; for a pothole its depth; 0 for a bare road.
        ``abnormal`` is ``true_height_cm > 3.0``. ``cover_c?_m`` is the lid centre (at lid-plane
        height) in camera coordinates (x right, y down, z forward), nan without a cover;
        ``partial`` is True when part of the lid (other objects: their top outline) projects outside
        the image, ``outside_fraction`` the fraction of its area that does.
        """
        camera = self.camera if camera is None else camera
        height_cm = round(self.true_height_m() * 100.0, 6)
        out: dict[str, Any] = {
            "scene": self.name, "kind": self.kind, "anomaly_type": self.anomaly_type,
            "true_height_cm": height_cm, "abnormal": bool(height_cm > ABNORMAL_HEIGHT_CM),
            "cover_cx_m": math.nan, "cover_cy_m": math.nan, "cover_cz_m": math.nan,
            "radius_m": math.nan, "side_m": math.nan, "tilt_deg": math.nan, "offset_m": math.nan,
            "partial": False, "outside_fraction": math.nan, "frame_width_m": math.nan,
            "gap_width_m": math.nan, "gap_depth_m": math.nan, "relief_m": math.nan,
        }
        if self.obj is not None:
            if isinstance(self.obj, SpeedBump):
                out["partial"] = True
            else:
                out["partial"] = not bool(_in_image(self.obj.top_points(self), camera).all())
                out["outside_fraction"] = round(self.outside_fraction(camera), 6)
            out.update(self.obj.truth_fields(self, camera))
        noise = getattr(camera, "noise", None)
        out.update({
            "camera_height_m": float(camera.height_m), "pitch_deg": float(camera.pitch_deg),
            "roll_deg": float(camera.roll_deg),
            "sigma_at_1m_m": float(getattr(noise, "sigma_at_1m_m", math.nan)),
            "seed": int(self.seed),
        })
        return out


def _in_image(points_world: np.ndarray, camera: Camera) -> np.ndarray:
    """Whether each world point projects inside the image (and in front of the camera)."""
    uv = camera.project(world_to_camera(points_world, camera))
    with np.errstate(invalid="ignore"):
        return ((uv[:, 0] >= -0.5) & (uv[:, 0] <= camera.width - 0.5)
                & (uv[:, 1] >= -0.5) & (uv[:, 1] <= camera.height - 0.5))


def ray_plane_point(camera: Camera, u: float, v: float, plane: tuple[float, float, float]
                    ) -> np.ndarray:
    """World (x, y) where the ray of pixel (u, v) meets ``z = a0 + ax x + ay y``."""
    rot, _ = camera_pose(camera)
    d = np.array([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0]) @ rot
    t = Surface(*plane).solve(camera.centre_world, d[None, :])[0]
    if not np.isfinite(t):
        raise ValueError("the ray does not meet the road; increase the pitch")
    p = camera.centre_world + t * d
    return p[:2]


def aim_point(camera: Camera, scene: Scene | None = None) -> tuple[float, float]:
    """World (x, y) where the optical axis meets the road plane of ``scene`` (default: z = 0)."""
    plane = (0.0, 0.0, 0.0) if scene is None else (scene.road_z0_m, scene.cross_slope,
                                                     scene.long_slope)
    rot, _ = camera_pose(camera)
    axis = rot[2]
    t = Surface(*plane).solve(camera.centre_world, axis[None, :])[0]
    if not np.isfinite(t):
        raise ValueError("the optical axis does not meet the road; increase the pitch")
    x0, y0, _ = camera.centre_world
    return float(x0 + t * axis[0]), float(y0 + t * axis[1])


def __getattr__(name: str) -> Any:
    """``make_scene`` and the catalogue live in ``catalogue.py``; re-export them lazily."""
    if name in ("make_scene", "KINDS", "DEFAULT_MIX"):
        from manholescan.simulate import catalogue
        return getattr(catalogue, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
