"""The per-stage timings of a method (``methods.result.Stopwatch``)."""

import time

from manholescan.methods.result import Stopwatch


def test_blocks_timed_under_one_name_add_up():
    watch = Stopwatch()
    for _ in range(2):  # a stage that runs twice (the robust method's second pass over another road plane)
        with watch.stage("ransac"):
            time.sleep(0.01)
    with watch.stage("measure"):
        pass
    assert set(watch.ms) == {"ransac", "measure"}
    assert watch.ms["ransac"] >= 20.0 and watch.ms["measure"] < watch.ms["ransac"]
