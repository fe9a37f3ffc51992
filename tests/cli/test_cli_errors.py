"""Bad input through the command line: one clear line on stderr naming the file, exit 2, never a traceback.

Most cases run in-process through ``manholescan.cli.main``; two run the real ``manholescan`` entry point.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import manholescan.pipeline
from manholescan.cli import EXIT_INPUT, EXIT_INTERNAL, main
from manholescan.io import write_las, write_ply
from manholescan.simulate import make_scene, simulate_points

ENTRY_POINT = Path(sys.executable).with_name("manholescan")


@pytest.fixture(scope="module")
def good_ply(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small but complete simulated frame: the cover and road around it, every third point (~70k)."""
    scene = make_scene("cover", np.random.default_rng(1), offset_m=-0.04)
    pts, _ = simulate_points(scene)
    truth = scene.truth(scene.camera)
    centre = np.array([truth["cover_cx_m"], truth["cover_cy_m"], truth["cover_cz_m"]])
    path = tmp_path_factory.mktemp("good") / "good.ply"
    return write_ply(path, pts[np.linalg.norm(pts - centre, axis=1) < 0.5][::3])


@pytest.fixture(scope="module")
def bad(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of bad inputs."""
    d = tmp_path_factory.mktemp("bad")
    rng = np.random.default_rng(0)
    ten = rng.uniform(-0.5, 0.5, (10, 3))
    (d / "empty.ply").write_bytes(b"")
    (d / "empty.xyz").write_bytes(b"")
    write_ply(d / "ten.ply", ten)
    np.savetxt(d / "ten.xyz", ten)
    (d / "nan.xyz").write_text("nan nan nan\n" * 20 + "inf 1 2\n", encoding="utf-8")
    write_ply(d / "nan.ply", np.full((30, 3), np.nan))
    whole = write_ply(d / "whole.ply", rng.uniform(0.0, 1.0, (2000, 3))).read_bytes()
    (d / "half.ply").write_bytes(whole[: len(whole) // 2])
    (d / "garbage.ply").write_text("hello, I am not a point cloud\n", encoding="utf-8")
    whole = write_las(d / "whole.las", rng.uniform(0.0, 1.0, (2000, 3))).read_bytes()
    (d / "half.las").write_bytes(whole[: len(whole) // 2])
    (d / "cloud.foo").write_text("1 2 3\n", encoding="utf-8")
    (d / "cloud").write_text("1 2 3\n", encoding="utf-8")
    Image.fromarray(np.full((24, 32), 1000, np.uint16)).save(d / "lonely_depth.png")
    write_ply(d / "noise.ply", rng.uniform(0.0, 1.0, (20_000, 3)))
    (d / "folder.ply").mkdir()
    (d / "syntax.toml").write_text("sor_k = = 3\n", encoding="utf-8")
    (d / "unknown.toml").write_text("bogus_key = 3\n", encoding="utf-8")
    (d / "wrongtype.toml").write_text('sor_k = "ten"\n', encoding="utf-8")
    (d / "badrange.toml").write_text("[manholescan]\nvoxel_size_m = -0.5\n", encoding="utf-8")
    (d / "a_file").write_text("not a folder\n", encoding="utf-8")
    return d


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["inspect", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _one_clear_line(err: str) -> str:
    """The whole of stderr is one ``manholescan...: error: ...`` line; return it."""
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert err.endswith("\n")
    line = lines[0]
    assert line.startswith("manholescan") and ": error: " in line, line
    return line


# --- bad input files ------------------------------------------------------------------------------

@pytest.mark.parametrize(
    ("name", "problem"),
    [
        ("empty.ply", "empty file"),
        ("empty.xyz", "empty file"),
        ("ten.ply", "too few points"),
        ("ten.xyz", "too few points"),
        ("nan.xyz", "NaN or Inf"),
        ("nan.ply", "NaN or Inf"),
        ("half.ply", "cannot read ply file"),
        ("garbage.ply", "cannot read ply file"),
        ("half.las", "truncated LAS file"),
        ("cloud.foo", "unsupported file type '.foo'"),
        ("cloud", "unsupported file type"),
        ("lonely_depth.png", "without intrinsics"),
        ("folder.ply", "is a directory"),
        ("missing.ply", "file not found"),
    ],
)
def test_bad_file_is_one_line_naming_the_file(capsys: pytest.CaptureFixture[str], bad: Path, name: str,
                                               problem: str) -> None:
    path = bad / name
    code, out, err = _run(capsys, str(path))
    assert code == EXIT_INPUT
    assert out == ""
    line = _one_clear_line(err)
    assert f"{path}: " in line
    assert problem in line


def test_too_few_points_says_which_stage_and_how_many(capsys: pytest.CaptureFixture[str], bad: Path) -> None:
    _, _, err = _run(capsys, str(bad / "ten.ply"))
    line = _one_clear_line(err)
    assert "stage" in line and "needed" in line


def test_cloud_without_a_plane(capsys: pytest.CaptureFixture[str], bad: Path) -> None:
    """Uniform noise in a 1 m cube: no road plane, so nothing to measure against."""
    code, out, err = _run(capsys, str(bad / "noise.ply"))
    assert code == EXIT_INPUT and out == ""
    line = _one_clear_line(err)
    assert str(bad / "noise.ply") in line
    assert "plane" in line.lower()


def test_depth_png_with_missing_intrinsics_file(capsys: pytest.CaptureFixture[str], bad: Path) -> None:
    missing = bad / "nope_intrinsics.json"
    code, _, err = _run(capsys, str(bad / "lonely_depth.png"), "--intrinsics", str(missing))
    assert code == EXIT_INPUT
    line = _one_clear_line(err)
    assert str(missing) in line and "not found" in line


# --- bad configuration files and options ----------------------------------------------------------

@pytest.mark.parametrize(
    ("name", "problem"),
    [
        ("syntax.toml", "cannot read configuration"),
        ("unknown.toml", "unknown configuration key(s): bogus_key"),
        ("wrongtype.toml", "sor_k must be an int, got 'ten'"),
        ("badrange.toml", "voxel_size_m must be positive"),
        ("missing.toml", "configuration file not found"),
        ("folder.ply", "is a directory"),
    ],
)
def test_bad_config_file(capsys: pytest.CaptureFixture[str], bad: Path, name: str, problem: str) -> None:
    config = bad / name
    code, out, err = _run(capsys, str(bad / "ten.ply"), "--config", str(config))
    assert code == EXIT_INPUT and out == ""
    line = _one_clear_line(err)
    assert f"{config}: " in line
    assert problem in line


@pytest.mark.parametrize(
    ("option", "value", "problem"),
    [
        ("--voxel-size-m", "-1", "--voxel-size-m must be positive, got -1.0"),
        ("--voxel-size-m", "0", "--voxel-size-m must be positive"),
        ("--voxel-size-m", "abc", "--voxel-size-m must be a float, got 'abc'"),
        ("--voxel-size-m", "nan", "--voxel-size-m must be a finite number"),
        ("--sor-k", "2.5", "--sor-k must be an int"),
        ("--sor-k", "0", "--sor-k must be positive"),
        ("--seed", "-1", "--seed must not be negative"),
        ("--ransac-sample-size", "2", "--ransac-sample-size must be at least 3"),
        ("--min-road-fraction", "1.5", "--min-road-fraction must be in [0, 1], got 1.5"),
    ],
)
def test_bad_option_value(capsys: pytest.CaptureFixture[str], bad: Path, option: str, value: str,
                          problem: str) -> None:
    code, out, err = _run(capsys, str(bad / "ten.ply"), f"{option}={value}")
    assert code == EXIT_INPUT and out == ""
    line = _one_clear_line(err)
    assert "bad option value" in line
    assert problem in line


def test_bad_option_is_not_blamed_on_a_good_config_file(capsys: pytest.CaptureFixture[str], bad: Path,
                                                       tmp_path: Path) -> None:
    config = tmp_path / "fine.toml"
    config.write_text("sor_k = 10\n", encoding="utf-8")
    code, _, err = _run(capsys, str(bad / "ten.ply"), "--config", str(config), "--voxel-size-m", "-1")
    assert code == EXIT_INPUT
    line = _one_clear_line(err)
    assert "--voxel-size-m" in line and str(config) not in line


@pytest.mark.parametrize(
    "argv",
    [
        ["--up", "down"],
        ["--method", "other"],
        ["--units", "km"],
        ["--cloud-format", "xyz"],
        ["--no-such-option"],
    ],
)
def test_usage_errors_are_one_line(capsys: pytest.CaptureFixture[str], bad: Path, argv: list[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["inspect", str(bad / "ten.ply"), *argv])
    assert info.value.code == EXIT_INPUT
    out, err = capsys.readouterr()
    assert out == ""
    line = _one_clear_line(err)
    assert argv[0] in line


def test_missing_file_argument_and_command(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (["inspect"], []):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == EXIT_INPUT
        _one_clear_line(capsys.readouterr().err)


def test_simulate_with_bad_count(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["simulate", "--out", str(tmp_path / "sim"), "--n", "0"]) == EXIT_INPUT
    line = _one_clear_line(capsys.readouterr().err)
    assert "--n must be at least 1" in line
    assert not (tmp_path / "sim").exists()


def test_out_is_a_file(capsys: pytest.CaptureFixture[str], bad: Path, good_ply: Path) -> None:
    code, out, err = _run(capsys, str(good_ply), "--out", str(bad / "a_file"), "--json", "--voxel-size-m", "0.01")
    assert code == EXIT_INPUT and out == ""
    line = _one_clear_line(err)
    assert str(bad / "a_file") in line and "cannot write outputs" in line


# --- several files --------------------------------------------------------------------------------

def test_bad_files_are_reported_and_the_good_one_still_inspected(capsys: pytest.CaptureFixture[str], bad: Path,
                                                                  good_ply: Path) -> None:
    missing, ten = bad / "missing.ply", bad / "ten.ply"
    code, out, err = _run(capsys, str(missing), str(good_ply), str(ten))
    assert code == EXIT_INPUT
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 2
    assert f"{missing}: file not found" in lines[0]
    assert f"{ten}: too few points" in lines[1]
    assert out.startswith(f"{good_ply}: ABNORMAL  type: manhole_cover")
    assert str(missing) not in out and str(ten) not in out


# --- internal errors ------------------------------------------------------------------------------

def _boom(*args: object, **kwargs: object) -> None:
    raise RuntimeError("boom in a stage\nwith a second line")


def test_internal_error_exits_1_with_one_line(capsys: pytest.CaptureFixture[str], bad: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MANHOLESCAN_DEBUG", raising=False)
    monkeypatch.setattr(manholescan.pipeline, "inspect_cloud", _boom)
    code, out, err = _run(capsys, str(bad / "ten.ply"))
    assert code == EXIT_INTERNAL
    assert out == ""
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("manholescan: internal error: RuntimeError: boom in a stage")
    assert "MANHOLESCAN_DEBUG" in lines[0]


def test_internal_error_raises_with_debug(bad: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MANHOLESCAN_DEBUG", "1")
    monkeypatch.setattr(manholescan.pipeline, "inspect_cloud", _boom)
    with pytest.raises(RuntimeError, match="boom"):
        main(["inspect", str(bad / "ten.ply")])


# --- the real entry point -------------------------------------------------------------------------

def _entry(*argv: str) -> subprocess.CompletedProcess[str]:
    assert ENTRY_POINT.exists(), f"{ENTRY_POINT} not installed"
    env = {k: v for k, v in os.environ.items() if k != "MANHOLESCAN_DEBUG"}
    return subprocess.run([str(ENTRY_POINT), *argv], capture_output=True, text=True, timeout=120, env=env)


def test_entry_point_bad_file(bad: Path) -> None:
    path = bad / "ten.ply"
    proc = _entry("inspect", str(path))
    assert proc.returncode == EXIT_INPUT
    assert proc.stdout == ""
    assert "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stderr.endswith("\n")
    assert proc.stderr.startswith(f"manholescan: error: {path}: too few points")


def test_entry_point_bad_option_and_config(bad: Path) -> None:
    config = bad / "unknown.toml"
    proc = _entry("inspect", str(bad / "ten.ply"), "--config", str(config))
    assert proc.returncode == EXIT_INPUT
    assert "Traceback" not in proc.stderr
    assert proc.stderr == f"manholescan: error: {config}: unknown configuration key(s): bogus_key\n"


def test_output_piped_into_head_stops_quietly(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
                                              tmp_path: Path) -> None:
    """A closed stdout (``manholescan ... | head``) ends the run with 141 and no traceback or error line."""
    from manholescan import cli

    class ClosedPipe:
        def write(self, text: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self) -> None:
            pass

        def fileno(self) -> int:
            return os.open(os.devnull, os.O_WRONLY)

    monkeypatch.setattr(cli, "cmd_inspect", lambda args: print("report") or 0)
    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    code = cli.main(["inspect", str(tmp_path / "any.ply")])
    assert code == 141
    assert capsys.readouterr().err == ""


def test_a_cloud_in_millimetres_read_as_metres_says_which_units_to_give(
        capsys: pytest.CaptureFixture[str], good_ply: Path, tmp_path: Path) -> None:
    from manholescan.io import read_cloud

    mm = write_ply(tmp_path / "mm.ply", read_cloud(good_ply).points * 1000.0)
    code, out, err = _run(capsys, str(mm), "--out", str(tmp_path / "out"))
    assert code == EXIT_INPUT and out == ""
    line = _one_clear_line(err)
    assert "mm.ply" in line and "no road plane" in line and "--units mm" in line
    code, out, err = _run(capsys, str(mm), "--units", "mm", "--out", str(tmp_path / "ok"))
    assert code == 0 and "--units" not in out + err  # read in millimetres it spans a metre: no note
