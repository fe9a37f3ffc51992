"""A cover partly out of view: its height uncertainty carries the road ring's tilt across the unseen part."""

import numpy as np

from manholescan.config import Config
from manholescan.io import Cloud
from manholescan.measure.planes import split_slope_spread
from manholescan.pipeline import inspect_cloud
from manholescan.simulate import Camera, simulate_points
from manholescan.simulate.catalogue import make_scene


def test_split_slope_spread_is_nil_on_a_plane_and_the_undulation_on_a_curved_road():
    g = np.arange(-0.5, 0.5, 0.01)
    x, y = (v.ravel() for v in np.meshgrid(g, g))
    ring = (np.hypot(x, y) > 0.3) & (x > 0.1)  # a ring of road seen on one side only
    xy = np.c_[x[ring], y[ring]]
    plane = 0.01 * xy[:, 0] - 0.02 * xy[:, 1]
    assert split_slope_spread(xy, plane, centre=np.zeros(2)) < 1e-9
    curved = 0.02 * xy[:, 1] ** 2  # 5 mm over 0.5 m: the halves lean +-0.02 * y_mean
    spread = split_slope_spread(xy, curved, centre=np.zeros(2))
    assert 0.004 < spread < 0.012


def test_partial_covers_on_an_undulating_road_are_within_their_uncertainty():
    covered, uncertainty = 0, []
    for seed in range(8):
        camera = Camera(height_m=1.0, pitch_deg=70.0)
        scene = make_scene("cover_partial", np.random.default_rng(seed), camera=camera, undulation_amplitude_m=0.004)
        points, _ = simulate_points(scene, rng=np.random.default_rng(seed + 100))
        covers = [o for o in inspect_cloud(Cloud(points), Config()).report.objects if o.type == "manhole_cover"]
        assert covers and covers[0].partial
        error = abs(covers[0].height_cm - scene.truth()["true_height_cm"])
        covered += error <= covers[0].height_uncertainty_cm
        uncertainty.append(covers[0].height_uncertainty_cm)
    assert covered >= 6, covered  # 3 of 8 without the ring's tilt carried across
    assert np.median(uncertainty) < 0.5  # centimetres: a bound, not a shrug
