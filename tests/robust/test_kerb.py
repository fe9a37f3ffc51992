"""A kerb in view is a straight step across the view to a level footway: reported, not counted as an anomaly."""

import numpy as np
import pytest

from manholescan.config import Config
from manholescan.io import Cloud
from manholescan.methods.robust import run_robust
from manholescan.pipeline import inspect_cloud
from manholescan.report.write import summary_text

CFG = Config(method="robust")


def patch(seed=1, noise=0.001, spacing=0.004, half=0.7):
    g = np.arange(-half, half, spacing)
    x, y = np.meshgrid(g, g)
    return x.ravel(), y.ravel(), np.random.default_rng(seed).normal(0, noise, x.size)


def with_kerb(x, y, z, *, step=0.12, at=0.3, angle_deg=0.0, fall=0.0):
    """Raise the side beyond a straight line (``at`` from the centre, normal at ``angle_deg``) by ``step``."""
    n = np.array([np.sin(np.radians(angle_deg)), np.cos(np.radians(angle_deg))])
    across = x * n[0] + y * n[1] - at
    z = z.copy()
    z[across > 0] += step - fall * across[across > 0]  # a footway falls towards the road
    return z


def kinds(result):
    return [(o.type, o.shape, round(o.height_m * 100, 1)) for o in result.objects]


@pytest.mark.parametrize("kw", [{}, {"step": 0.18}, {"at": 0.1}, {"angle_deg": 25.0, "at": 0.2},
                                {"fall": 0.03}])
def test_a_kerb_alone_is_reported_and_does_not_decide(kw):
    x, y, z = patch()
    result = run_robust(np.c_[x, y, with_kerb(x, y, z, **kw)], CFG, z_up=True)
    kerbs = [o for o in result.objects if o.shape == "kerb"]
    assert len(kerbs) == 1, kinds(result)
    assert abs(kerbs[0].height_m - kw.get("step", 0.12)) < 0.03  # a footway's fall tilts its top
    assert (result.status, result.anomaly_type) == ("normal", "none")  # old code: abnormal, other 12 cm


def test_a_cover_beside_a_kerb_decides():
    x, y, z = patch(seed=2)
    z = with_kerb(x, y, z)
    lid = np.hypot(x, y + 0.3) <= 0.28
    z[lid] -= 0.04
    result = run_robust(np.c_[x, y, z], CFG, z_up=True)
    assert (result.status, result.anomaly_type) == ("abnormal", "manhole_cover"), kinds(result)
    assert abs(result.height_m - 0.04) < 0.002
    assert any(o.shape == "kerb" for o in result.objects)


@pytest.mark.parametrize("name", ["ramped bump", "low step", "box at the edge", "step with a notch", "step down"])
def test_what_is_not_a_kerb_still_counts(name):
    x, y, z = patch(seed=3)
    z = z.copy()
    if name == "ramped bump":  # a speed bump wider than the view: 8 cm, ramps of 30 cm
        z += np.clip((y - 0.1) / 0.3, 0.0, 1.0) * 0.08
    elif name == "low step":  # a 4 cm settlement step across the view: below a kerb's upstand
        z = with_kerb(x, y, z, step=0.04)
    elif name == "step down":  # the edge of a trench or an excavation across the view: not a kerb
        z = with_kerb(x, y, z, step=-0.10)
    elif name == "box at the edge":  # a box against one side of the view: its edge towards the road is not one line
        z[(np.abs(x) < 0.25) & (y > 0.35)] += 0.12
    else:  # a raised slab whose edge towards the road has a step in it
        z[(y > 0.3) | ((y > 0.1) & (x > 0.0))] += 0.12
    result = run_robust(np.c_[x, y, z], CFG, z_up=True)
    assert not any(o.shape == "kerb" for o in result.objects), kinds(result)
    assert (result.status, result.anomaly_type) == ("abnormal", "other"), kinds(result)


def test_the_report_says_a_kerb_is_not_counted_and_the_map_draws_its_line():
    x, y, z = patch(seed=4)
    inspection = inspect_cloud(Cloud(np.c_[x, y, with_kerb(x, y, z)], z_up=True), CFG)
    text = summary_text(inspection)
    assert "NORMAL" in text and "a kerb" in text and "not counted" in text
    assert inspection.report.objects[0].shape == "kerb"
    (outline,) = inspection.cloud.outlines
    assert outline["label"].startswith("kerb 12") and np.asarray(outline["vertices"]).shape == (2, 2)


@pytest.mark.parametrize("beyond_m", [0.35, 0.15])
def test_a_kerb_seen_by_the_simulated_camera(beyond_m):
    """The footway as a 4 x 2 m block 12 cm high whose edge crosses the view beyond the aim point."""
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene
    from manholescan.simulate.scene import aim_point

    camera = Camera(height_m=1.1, pitch_deg=70.0)
    ax, ay = aim_point(camera, make_scene("road", np.random.default_rng(3), camera=camera))
    scene = make_scene("box", np.random.default_rng(3), camera=camera, box_height_m=0.12, box_size_m=(4.0, 2.0),
                       box_yaw_deg=0.0, centre_xy=(ax, ay + 1.0 + beyond_m))
    points, _ = simulate_points(scene, rng=np.random.default_rng(1))
    result = run_robust(points, CFG)
    assert (result.status, result.anomaly_type) == ("normal", "none"), kinds(result)
    assert [o.shape for o in result.objects] == ["kerb"]
    assert abs(result.objects[0].height_m - 0.12) < 0.01
