"""benchmarks/two_mounts.py: one cover from two mounts (a one-draw run; the figures are the benchmark's)."""


def test_two_mounts_runs_and_writes_its_table(tmp_path, run_benchmark):
    out = tmp_path / "TWO_MOUNTS.md"
    proc = run_benchmark("two_mounts.py", "--draws", "1", "--output", str(out))
    assert proc.returncode == 0, proc.stderr[-3000:]
    text = out.read_text(encoding="utf-8")
    assert text == proc.stdout
    rows = [line for line in text.splitlines() if line.startswith(("| circle", "| square"))]
    assert len(rows) == 7
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[3] == "1"  # the one draw found its cover from both mounts
        assert float(cells[4]) < 5.0 and cells[7] in ("0/2", "1/2", "2/2")


def test_bad_draw_count_is_a_one_line_error(run_benchmark):
    proc = run_benchmark("two_mounts.py", "--draws", "0", timeout=60)
    assert proc.returncode == 2 and proc.stderr.strip() == "two_mounts: --draws must be at least 1"
