"""keep_freed_memory: a 40 MB block freed and allocated again is served from the kept heap, not faulted in anew."""

import subprocess
import sys

import pytest

from manholescan import keep_freed_memory

#: allocate, touch and free a 40 MB block ten times; print the minor page faults of the last nine
_PROBE = """
import resource, sys
import numpy as np
if sys.argv[1] == "keep":
    from manholescan import keep_freed_memory
    assert keep_freed_memory()
np.ones(5_000_000)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(9):
    np.ones(5_000_000)
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _faults(mode: str) -> int:
    run = subprocess.run([sys.executable, "-c", _PROBE, mode], capture_output=True, text=True, check=True)
    return int(run.stdout.strip())


@pytest.mark.skipif(not keep_freed_memory(), reason="the C library is not glibc: nothing to set")
def test_freed_blocks_stay_mapped_for_the_next_frame():
    # 40 MB is over glibc's largest automatic threshold (32 MB): mapped and unmapped each time by default, its
    # pages faulted in anew (hundreds to thousands of faults a block, as transparent huge pages allow); kept,
    # the heap serves it again
    default, kept = _faults("default"), _faults("keep")
    assert default >= 9 * 10 and kept <= default / 10, (default, kept)


@pytest.mark.parametrize(("cap", "kept"), [([], True), (["--max-memory-mb", "800"], False)])
def test_the_command_line_keeps_freed_memory_unless_memory_is_capped(monkeypatch, tmp_path, cap, kept):
    from manholescan import cli

    calls = []
    monkeypatch.setattr(cli, "keep_freed_memory", lambda: calls.append(1) or True)
    # no scan to run: a clear error after the set-up
    assert cli.main(["batch", str(tmp_path / "none"), "--out", str(tmp_path / "out"), *cap]) == cli.EXIT_INPUT
    assert bool(calls) is kept
