"""A frame holding several objects: any cover or counted object over 3 cm makes it abnormal, the tallest decides."""

import numpy as np
import pytest

from manholescan.config import Config
from manholescan.methods.result import FoundObject
from manholescan.methods.robust import decide_robust, run_robust

CFG = Config(method="robust")


def found(kind: str, height_m: float, points: int = 100, within_noise: bool = False) -> FoundObject:
    return FoundObject(index=np.arange(points), type=kind, height_m=height_m, highest_m=height_m, lowest_m=0.0,
                       centre=np.zeros(3), shape="circle" if kind == "manhole_cover" else "irregular",
                       within_noise=within_noise)


@pytest.mark.parametrize(("objects", "decision"), [
    # a normal lid and a 4 cm lump beside it: the lump is the hazard
    ([found("manhole_cover", 0.01, 5000), found("other", 0.04)], ("abnormal", "other", 0.04)),
    # a large normal lid and a smaller one 5 cm down: the sunk one decides
    ([found("manhole_cover", 0.01, 5000), found("manhole_cover", 0.05, 2000)], ("abnormal", "manhole_cover", 0.05)),
    # an abnormal lid and a taller lump: the tallest decides
    ([found("manhole_cover", 0.035, 5000), found("other", 0.06)], ("abnormal", "other", 0.06)),
    # nothing over 3 cm: the cover decides, not the taller 2 cm pothole
    ([found("manhole_cover", 0.01, 5000), found("other", 0.02)], ("normal", "manhole_cover", 0.01)),
    # a 5 cm blob within the road's noise counts for nothing
    ([found("manhole_cover", 0.01, 5000), found("other", 0.05, within_noise=True)],
     ("normal", "manhole_cover", 0.01)),
])
def test_the_tallest_object_over_3_cm_decides_the_frame(objects, decision):
    status, kind, height = decide_robust(objects, CFG)
    assert (status, kind) == decision[:2]
    assert height == pytest.approx(decision[2])


def road_with(objects, spacing=0.004, seed=0):
    """A z-up road patch 2.0 x 1.2 m with a little noise, and on it each (kind, centre, size, offset): a lid
    (disk of that radius set that far off the road) or a box (square of that half side, that high)."""
    gx, gy = np.arange(-1.0, 1.0, spacing), np.arange(-0.6, 0.6, spacing)
    x, y = (a.ravel() for a in np.meshgrid(gx, gy))
    z = np.random.default_rng(seed).normal(0.0, 0.0005, x.shape)
    for kind, (cx, cy), size, offset in objects:
        inside = (np.hypot(x - cx, y - cy) <= size if kind == "lid"
                  else (np.abs(x - cx) <= size) & (np.abs(y - cy) <= size))
        z[inside] += offset
    return np.c_[x, y, z]


def test_a_normal_lid_with_a_box_beside_it_is_an_abnormal_frame():
    points = road_with([("lid", (-0.45, 0.0), 0.30, 0.01), ("box", (0.55, 0.0), 0.10, 0.05)])
    result = run_robust(points, CFG, z_up=True)
    covers = [o for o in result.objects if o.type == "manhole_cover"]
    assert len(covers) == 1 and abs(covers[0].height_m - 0.01) < 0.002  # the lid is still reported, as it is
    assert (result.status, result.anomaly_type) == ("abnormal", "other")
    assert abs(result.height_m - 0.05) < 0.003
    assert result.objects[0].type == "other" and result.objects[0].height_m == result.height_m  # the box first


def test_of_two_lids_the_sunk_one_decides():
    points = road_with([("lid", (-0.45, 0.0), 0.32, 0.01), ("lid", (0.55, 0.0), 0.26, -0.05)])
    result = run_robust(points, CFG, z_up=True)
    heights = sorted(round(o.height_m, 3) for o in result.objects if o.type == "manhole_cover")
    assert len(heights) == 2 and abs(heights[0] - 0.01) < 0.002 and abs(heights[1] - 0.05) < 0.002
    assert (result.status, result.anomaly_type) == ("abnormal", "manhole_cover")
    assert abs(result.height_m - 0.05) < 0.002
    assert result.objects[0].height_m == result.height_m  # the sunk lid first


@pytest.mark.parametrize("offset", [0.01, -0.01])
def test_a_box_lying_on_a_lid_is_an_object_of_its_own(offset):
    # the lid's region holds the box, and the lid's plane fit trims it: the box used to vanish from the report
    points = road_with([("lid", (-0.2, 0.0), 0.32, offset), ("box", (-0.15, 0.05), 0.07, 0.06)])
    result = run_robust(points, CFG, z_up=True)
    covers = [o for o in result.objects if o.type == "manhole_cover"]
    assert len(covers) == 1 and abs(covers[0].height_m - 0.01) < 0.002
    assert (result.status, result.anomaly_type) == ("abnormal", "other")
    assert abs(result.height_m - 0.06) < 0.003  # its height over the lid it lies on


def test_holes_in_a_lid_below_its_plane_are_not_objects_on_it():
    # four lifting holes of 5 x 5 cm, 4 cm deep: what lies below a lid's plane (its holes, a grating's slots) is
    # the lid's own, not something lying on it
    points = road_with([("lid", (-0.2, 0.0), 0.32, 0.01)])
    x, y = points[:, 0], points[:, 1]
    for hx, hy in ((-0.32, 0.1), (-0.08, 0.1), (-0.32, -0.1), (-0.08, -0.1)):
        points[(np.abs(x - hx) <= 0.025) & (np.abs(y - hy) <= 0.025), 2] -= 0.04
    result = run_robust(points, CFG, z_up=True)
    assert [o.type for o in result.objects] == ["manhole_cover"]
    assert (result.status, result.anomaly_type) == ("normal", "manhole_cover")
    assert abs(result.height_m - 0.01) < 0.002


def test_the_elevation_map_outlines_each_object_that_counts(tmp_path):
    # the cover's circle, and a dashed hull round each other object that counts, labelled with its height
    from manholescan.io import Cloud
    from manholescan.pipeline import inspect_cloud
    from manholescan.report.write import write_outputs

    points = road_with([("lid", (-0.2, 0.0), 0.32, -0.01), ("box", (-0.15, 0.05), 0.07, 0.06),
                        ("box", (0.6, 0.2), 0.05, 0.02)])
    inspection = inspect_cloud(Cloud(points, z_up=True), CFG)
    outlines = inspection.cloud.outlines
    assert sorted(o["label"] for o in outlines) == ["circle cover 1.00 cm", "other 2.01 cm", "other 6.01 cm"]
    hulls = [o for o in outlines if o.get("style") == "dashed"]
    assert len(hulls) == 2 and all(o["kind"] == "polygon" for o in hulls)
    on_lid = next(o for o in hulls if o["label"] == "other 6.01 cm")
    assert np.allclose(np.ptp(on_lid["vertices"], axis=0), 0.14, atol=0.01)  # the 14 cm box's hull
    assert write_outputs(inspection, tmp_path)["elevation_map"].stat().st_size > 0
