"""One typed configuration: every parameter of the pipeline, the paper's values as defaults, units in the name.

The field order follows the pipeline. A TOML file sets any subset of the fields at top level (or under a
``[manholescan]`` table); every field is also a command-line option (``voxel_size_m`` -> ``--voxel-size-m``).
Each default and each decision on a point the paper leaves open is explained in ``docs/method.md``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Literal, get_args, get_type_hints

from .errors import ConfigError

Method = Literal["paper", "robust"]
Up = Literal["auto", "sensor", "z"]


@dataclass(frozen=True)
class Config:
    """Parameters of an inspection (paper section in brackets)."""

    method: Method = "robust"
    seed: int = 0
    # 3.2.1 voxel centroid downsampling
    voxel_size_m: float = 0.005
    # 3.2.2 median filter (eq. 1-3): sphere radius d, not given by the paper
    median_radius_m: float = 0.015
    # 3.2.3 statistical filter (eq. 4)
    sor_k: int = 20
    sor_multiplier: float = 1.817
    # 3.2.4 radius filter: the paper's "0.15 cm" read as 1.5 cm
    radius_filter_radius_m: float = 0.015
    radius_filter_min_neighbours: int = 12
    # 4.1.2 RANSAC road plane
    ransac_threshold_m: float = 0.0075
    ransac_sample_size: int = 5
    ransac_max_iterations: int = 500_000
    ransac_confidence: float = 0.99999999
    min_road_fraction: float = 0.2
    up: Up = "auto"
    # 4.1.2 off-plane clusters under this many points are removed
    min_cluster_points: int = 5
    cluster_tolerance_m: float = 0.01
    # 4.1.1 structure-height gate (GB 55011-2021)
    gate_height_m: float = 0.03
    # 4.1.3 DBSCAN: eps = cover diameter / 3
    cover_diameter_m: float = 0.7
    dbscan_eps_fraction: float = 1.0 / 3.0
    dbscan_min_points: int = 10
    # 4.1.4 sector fitting
    sf_gamma_m: float = 0.0005
    sf_max_iterations: int = 100
    sf_rim_tolerance_m: float = 0.02
    cover_radius_min_m: float = 0.25
    cover_radius_max_m: float = 0.45
    # 4.2.2 decision
    abnormal_height_m: float = 0.03
    # --method robust (docs/method.md, "The robust method")
    robust_min_points: int = 1_000
    robust_plane_sample_points: int = 5_000
    robust_plane_threshold_m: float = 0.01
    robust_plane_iterations: int = 2_000
    robust_cell_m: float = 0.01
    robust_min_points_per_cell: float = 4.0
    robust_max_height_m: float = 0.5
    robust_object_threshold_m: float = 0.008
    robust_lid_floor_m: float = 0.004
    robust_min_object_area_m2: float = 0.001
    robust_ring_inner_m: float = 0.10
    robust_ring_outer_m: float = 0.35
    robust_min_ring_coverage_deg: float = 60.0
    robust_ring_sectors: int = 24
    robust_ring_max_weight: float = 4.0
    robust_lid_tolerance_m: float = 0.006
    robust_lid_dish_m: float = 0.01
    robust_circle_max_rms_fraction: float = 0.04
    robust_min_rim_coverage_deg: float = 120.0
    robust_min_fill: float = 0.85
    robust_rim_stop_share: float = 0.25
    robust_rim_top_m: float = 0.003
    robust_other_quantile: float = 0.02
    robust_far_share: float = 0.2
    robust_gap_sigmas: float = 4.0
    robust_noise_sigmas: float = 3.0
    robust_noise_side_ratio: float = 4.0
    robust_cover_radius_min_m: float = 0.20
    robust_other_sigmas: float = 5.0
    robust_other_min_height_m: float = 0.01
    robust_kerb_min_m: float = 0.06
    robust_kerb_max_m: float = 0.30
    robust_smooth_m: float = 0.05
    robust_smooth_circle_rms_fraction: float = 0.06
    robust_ring_block_m: float = 0.02
    robust_trough_ring_sigmas: float = 7.0
    robust_step_ring_sigmas: float = 7.0
    robust_step_half_width_m: float = 0.04
    robust_step_min_m: float = 0.002
    square_side_min_m: float = 0.45
    square_side_max_m: float = 0.85

    @property
    def dbscan_eps_m(self) -> float:
        """DBSCAN neighbourhood radius: a third of the cover diameter (4.1.3)."""
        return self.cover_diameter_m * self.dbscan_eps_fraction

    def replace(self, **changes: Any) -> Config:
        """A copy with some fields changed, each checked against its type."""
        return from_mapping({**self.as_dict(), **changes})

    def as_dict(self) -> dict[str, Any]:
        """All fields as plain values (for reports and TOML)."""
        return dataclasses.asdict(self)


def field_types() -> dict[str, Any]:
    """The declared type of every field."""
    hints = get_type_hints(Config)
    return {f.name: hints[f.name] for f in fields(Config)}


def _coerce(name: str, kind: Any, value: Any) -> Any:
    """One value checked (and, from strings, converted) to its field's type."""
    choices = get_args(kind)
    if choices:
        if value not in choices:
            raise ConfigError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
        return value
    try:
        if kind is int:
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise ValueError
            return int(value)
        if kind is float and not isinstance(value, bool):
            number = float(value)
            if not math.isfinite(number):
                raise ConfigError(f"{name} must be a finite number, got {value!r}")
            return number
    except (TypeError, ValueError, OverflowError):
        pass
    article = "an" if kind.__name__[0] in "aeiou" else "a"
    raise ConfigError(f"{name} must be {article} {kind.__name__}, got {value!r}")


def _check(cfg: Config) -> Config:
    """Ranges a run cannot work outside of."""
    positive = [
        "voxel_size_m", "median_radius_m", "sor_k", "radius_filter_radius_m", "ransac_threshold_m",
        "ransac_max_iterations", "cluster_tolerance_m", "cover_diameter_m", "dbscan_eps_fraction",
        "dbscan_min_points", "sf_gamma_m", "sf_max_iterations", "cover_radius_max_m",
        "robust_plane_sample_points", "robust_plane_threshold_m", "robust_plane_iterations", "robust_cell_m",
        "robust_min_points_per_cell",
        "robust_max_height_m", "robust_object_threshold_m", "robust_lid_floor_m", "robust_min_object_area_m2",
        "robust_ring_outer_m", "robust_ring_sectors",
        "robust_lid_tolerance_m", "robust_lid_dish_m", "robust_circle_max_rms_fraction", "square_side_max_m", "robust_rim_top_m",
        "robust_gap_sigmas", "robust_noise_sigmas", "robust_other_sigmas", "robust_kerb_min_m", "robust_kerb_max_m",
        "robust_smooth_m", "robust_smooth_circle_rms_fraction", "robust_ring_block_m", "robust_trough_ring_sigmas",
        "robust_step_ring_sigmas", "robust_step_half_width_m", "robust_step_min_m",
    ]
    for name in positive:
        if getattr(cfg, name) <= 0:
            raise ConfigError(f"{name} must be positive, got {getattr(cfg, name)}")
    for name in ("seed", "radius_filter_min_neighbours", "min_cluster_points", "gate_height_m", "abnormal_height_m",
                 "robust_other_min_height_m"):
        if getattr(cfg, name) < 0:
            raise ConfigError(f"{name} must not be negative, got {getattr(cfg, name)}")
    if not 0 <= cfg.min_road_fraction <= 1:
        raise ConfigError(f"min_road_fraction must be in [0, 1], got {cfg.min_road_fraction}")
    if cfg.robust_ring_max_weight < 1:
        raise ConfigError(f"robust_ring_max_weight must be at least 1, got {cfg.robust_ring_max_weight}")
    if cfg.robust_noise_side_ratio < 1:
        raise ConfigError(f"robust_noise_side_ratio must be at least 1, got {cfg.robust_noise_side_ratio}")
    if not 0 <= cfg.robust_min_ring_coverage_deg <= 360:
        raise ConfigError(f"robust_min_ring_coverage_deg must be in [0, 360], got {cfg.robust_min_ring_coverage_deg}")
    if not 0 < cfg.robust_rim_stop_share <= 1:
        raise ConfigError(f"robust_rim_stop_share must be in (0, 1], got {cfg.robust_rim_stop_share}")
    if not 0 < cfg.robust_far_share <= 1:
        raise ConfigError(f"robust_far_share must be in (0, 1], got {cfg.robust_far_share}")
    if not 0 <= cfg.robust_other_quantile < 0.5:
        raise ConfigError(f"robust_other_quantile must be in [0, 0.5), got {cfg.robust_other_quantile}")
    if cfg.ransac_sample_size < 3:
        raise ConfigError(f"ransac_sample_size must be at least 3, got {cfg.ransac_sample_size}")
    if not 0 < cfg.ransac_confidence < 1:
        raise ConfigError(f"ransac_confidence must be in (0, 1), got {cfg.ransac_confidence}")
    if not 0 <= cfg.robust_cover_radius_min_m < cfg.cover_radius_max_m:
        raise ConfigError("robust_cover_radius_min_m must be at least 0 and below cover_radius_max_m, got "
                          f"{cfg.robust_cover_radius_min_m} and {cfg.cover_radius_max_m}")
    if not cfg.robust_kerb_min_m < cfg.robust_kerb_max_m:
        raise ConfigError("robust_kerb_min_m must be below robust_kerb_max_m, got "
                          f"{cfg.robust_kerb_min_m} and {cfg.robust_kerb_max_m}")
    if not 0 <= cfg.cover_radius_min_m < cfg.cover_radius_max_m:
        raise ConfigError("cover_radius_min_m must be at least 0 and below cover_radius_max_m, got "
                          f"{cfg.cover_radius_min_m} and {cfg.cover_radius_max_m}")
    return cfg


def from_mapping(values: dict[str, Any]) -> Config:
    """A Config from a mapping of field names to values; unknown names are an error."""
    types = field_types()
    unknown = sorted(set(values) - set(types))
    if unknown:
        raise ConfigError(f"unknown configuration key(s): {', '.join(unknown)}")
    return _check(Config(**{k: _coerce(k, types[k], v) for k, v in values.items()}))


def load_config(path: str | Path | None = None, **overrides: Any) -> Config:
    """The defaults, then a TOML file, then per-option overrides (None means: not given)."""
    values: dict[str, Any] = {}
    if path is not None:
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError("configuration file not found", path=path) from None
        except IsADirectoryError:
            raise ConfigError("is a directory, expected a TOML configuration file", path=path) from None
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"cannot read configuration: {exc}", path=path) from None
        table = data.get("manholescan", data)
        if not isinstance(table, dict):
            raise ConfigError("[manholescan] must be a table", path=path)
        try:  # the file on its own must be valid, so that its errors name it
            from_mapping(table)
        except ConfigError as exc:
            raise ConfigError(str(exc), path=path) from None
        values.update(table)
    values.update({k: v for k, v in overrides.items() if v is not None})
    return from_mapping(values)


def to_toml(cfg: Config) -> str:
    """The configuration as a TOML document that load_config reads back."""
    lines = []
    for key, value in cfg.as_dict().items():
        lines.append(f"{key} = {value!r}" if not isinstance(value, str) else f'{key} = "{value}"')
    return "\n".join(lines) + "\n"
