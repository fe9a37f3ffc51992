"""Noise blobs at the far edge of a noisy view: judged against the road's noise right beside them.

The scenes are rendered by `benchmarks/generalisation.py` (the other sensor model: noise growing with
range and grazing incidence, spatially correlated), from its seeds, so the test data is the project's own.
"""

import pytest

from manholescan.config import Config
from manholescan.methods.robust import run_robust


# (data-set seed, scene): a square lid 0.9 cm sunk, a tilted lid 1.4 cm and a 2.2 cm pothole, all normal,
# seen from 1.6-1.7 m; each frame's far edge holds a blob of 11-36 cells (15-88 points) standing 4.8-8.2
# cm, 5.4-6.4 times the noise of the ring around it (which reaches into nearer, quieter road) and 3.7-4.8
# times the noise of the road right beside it (9.9-22 mm). Before that noise counted, each read abnormal.
@pytest.mark.parametrize(("seed", "index"), [(123, 101), (99, 94), (99, 59)])
def test_a_blob_of_the_far_edges_noise_does_not_decide(generalisation, seed, index):
    _kind, camera, scene, s = generalisation.scene_setup(index, seed)
    points, _ = generalisation.render(scene, camera, s)
    result = run_robust(points, Config())
    deciding = [(o.type, round(o.height_m, 4), round(o.noise_m, 4)) for o in result.objects
                if o.type == "other" and not o.within_noise and o.height_m > 0.03]
    assert result.status == "normal", deciding
    assert not deciding
    assert scene.obj.true_height_m(scene) < 0.03  # the truth is normal: the test asks for the right answer
