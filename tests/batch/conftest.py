"""Small seeded scans for the batch tests (every 9th point of a simulated frame: ~34,000 points)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from manholescan.io.ply import write_ply
from manholescan.simulate import make_scene, simulate_points

SMALL_SCENES = {"sunk": ("cover", {"offset_m": -0.04, "radius_m": 0.30}), "road": ("road", {}),
                "box": ("box", {"box_height_m": 0.06})}
SUBSAMPLE = 9


def small_points(kind: str, seed: int, **overrides) -> np.ndarray:
    """A simulated frame's points, every SUBSAMPLE-th kept."""
    rng = np.random.default_rng([31, seed])
    points, _ = simulate_points(make_scene(kind, rng, **overrides), rng=rng)
    return points[::SUBSAMPLE]


@pytest.fixture(scope="session")
def small(tmp_path_factory) -> dict[str, Path]:
    """Three small good scans, a truncated PLY and an empty PLY."""
    root = tmp_path_factory.mktemp("small_scans")
    files = {name: write_ply(root / f"{name}.ply", small_points(kind, i, **overrides))
             for i, (name, (kind, overrides)) in enumerate(SMALL_SCENES.items())}
    whole = files["road"].read_bytes()
    files["truncated"] = root / "truncated.ply"
    files["truncated"].write_bytes(whole[: len(whole) // 2])
    files["empty"] = root / "empty.ply"
    files["empty"].write_bytes(b"")
    return files


def _hard_links(sources: list[Path], folder: Path, n: int) -> list[Path]:
    """``n`` distinct paths (hard links, so distinct scans to the batch) cycling over ``sources``."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(n):
        source = sources[i % len(sources)]
        path = folder / f"scan_{i:03d}{source.suffix}"
        if not path.exists():
            os.link(source, path)
        paths.append(path)
    return paths


def _without_seconds(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


@pytest.fixture(scope="session")
def hard_links():
    """``hard_links(sources, folder, n)``: n distinct scan paths over a few files."""
    return _hard_links


@pytest.fixture(scope="session")
def without_seconds():
    """``without_seconds(rows)``: the rows without their timing column (the only one that may differ)."""
    return _without_seconds
