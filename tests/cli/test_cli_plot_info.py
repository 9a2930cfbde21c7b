"""``player info`` and ``player plot``: summaries with units, PNG output, one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from player.animation import load_animation
from player.cli import main

ANIMATIONS = Path(__file__).resolve().parents[2] / "configs" / "animations"

POSES = """\
version: 1
tracks:
  base: {interpolation: step, keys: [[0, 0], [1, 10]]}
  shoulder: {interpolation: linear, keys: [[0, 0], [1, 10], [2, 0]]}
poses:
  tool:
    orientation: squad
    keys:
      - {t: 0, position: [0.2, 0.0, 0.15], quat: [1, 0, 0, 0]}
      - {t: 0.8, position: [0.18, 0.05, 0.2], quat: [0.7071067811865476, 0, 0, 0.7071067811865476]}
      - {t: 2.0, position: [0.2, -0.05, 0.1], quat: [0, 1, 0, 0]}
"""


@pytest.fixture
def poses(tmp_path: Path) -> Path:
    path = tmp_path / "poses.yaml"
    path.write_text(POSES)
    return path


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_info_lists_tracks_modes_keys_duration_and_peaks_with_units(capsys):
    path = ANIMATIONS / "showcase_tangents.yaml"
    code, out, err = run(capsys, "info", str(path))
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0] == (
        f"{path}: format version 1, joint units deg, duration 6.000 s, 6 joint track(s), 0 pose track(s); "
        "peaks at 100 Hz"
    )
    header = next(line for line in lines if line.startswith("joint track"))
    for column in ("interpolation", "tangents", "keys", "range deg", "peak |v| deg/s", "peak |a| deg/s^2"):
        assert column in header
    animation = load_animation(path)
    for name, track in animation.tracks.items():
        row = next(line for line in lines if line.startswith(name + " ")).split()
        assert row[1:4] == ["hermite", track.curve.tangents, str(len(track.curve.keys))]
        # What `check` measures: the curve at each 100 Hz tick, differenced once and twice.
        ticks = track.curve(np.linspace(0.0, 6.0, 601))
        speed = np.diff(ticks) * 100.0
        assert float(row[-2]) == pytest.approx(np.abs(speed).max(), abs=0.005)
        assert float(row[-1]) == pytest.approx(np.abs(np.diff(speed) * 100.0).max(), abs=0.005)
        # Smooth tracks: the sampled peaks approach the curve's own (a corner is where they part).
        if track.curve.tangents != "kochanek-bartels":
            assert float(row[-2]) == pytest.approx(track.curve.peak_velocity, rel=0.02)
        dense = track.curve(np.linspace(0, 6, 6001))
        assert row[6:9] == [f"{dense.min():.2f}", "..", f"{dense.max():.2f}"]


def test_info_says_step_jumps_and_linear_kinks_and_summarises_poses(capsys, poses):
    code, out, _ = run(capsys, "info", str(poses))
    assert code == 0
    lines = out.splitlines()
    base = next(line for line in lines if line.startswith("base "))
    shoulder = next(line for line in lines if line.startswith("shoulder "))
    assert base.split()[-1] == "(steps)" and float(base.split()[-3]) >= 1000  # a step: one tick's jump
    assert shoulder.split()[-3] == "10.00" and shoulder.split()[-1] == "(kinks)"
    header = next(line for line in lines if line.startswith("pose track"))
    assert "peak |v| m/s" in header and "peak |w| deg/s" in header
    tool = next(line for line in lines if line.startswith("tool ")).split()
    assert tool[1:4] == ["squad", "monotone", "3"]


def test_info_finds_the_corner_check_finds_where_tangent_in_and_out_differ(capsys, tmp_path):
    anim = tmp_path / "corner.yaml"
    anim.write_text(
        "version: 1\ntracks:\n  base:\n    keys:\n      - [0, 0]\n"
        "      - {t: 1, value: 30, tangent_in: 60, tangent_out: 0}\n      - [2, 30]\n"
    )
    code, out, _ = run(capsys, "info", str(anim))
    row = next(line for line in out.splitlines() if line.startswith("base ")).split()
    assert float(row[-1]) == pytest.approx(6000.0, rel=0.05)  # 60 deg/s lost in one 10 ms tick


@pytest.mark.parametrize("extra", [[], ["--compare-rotations"]], ids=["tracks", "compare-rotations"])
def test_plot_writes_a_png(capsys, poses, tmp_path, extra):
    out = tmp_path / "figure.png"
    code, printed, err = run(capsys, "plot", str(poses), "--out", str(out), *extra)
    assert code == 0 and err == ""
    assert printed == f"wrote {out}\n"
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_compare_rotations_without_pose_tracks_is_one_line_exit_2(capsys, tmp_path):
    code, _, err = run(
        capsys, "plot", str(ANIMATIONS / "nod.yaml"), "--compare-rotations", "--out", str(tmp_path / "x.png")
    )
    assert code == 2 and err.count("\n") == 1
    assert "--compare-rotations needs a pose track" in err
    assert not (tmp_path / "x.png").exists()


def test_plot_into_a_missing_folder_is_one_line_exit_2(capsys, poses, tmp_path):
    code, _, err = run(capsys, "plot", str(poses), "--out", str(tmp_path / "missing" / "x.png"))
    assert code == 2 and err.count("\n") == 1 and "cannot write" in err


def test_plot_writes_exactly_the_path_given(capsys, poses, tmp_path):
    # Without a suffix matplotlib wrote "figure.png" while the command said it wrote "figure".
    out = tmp_path / "figure"
    code, printed, err = run(capsys, "plot", str(poses), "--out", str(out))
    assert (code, printed, err) == (0, f"wrote {out}\n", "")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figure", "poses.yaml"]


@pytest.mark.parametrize("out", ["x.xyz", "folder"])
def test_plot_to_an_unknown_format_or_a_folder_is_one_line_exit_2(capsys, poses, tmp_path, out):
    (tmp_path / "folder").mkdir()
    code, printed, err = run(capsys, "plot", str(poses), "--out", str(tmp_path / out))  # a traceback before
    assert code == 2 and printed == "" and err.count("\n") == 1
    assert ("unknown image format '.xyz'; expected .png" if out == "x.xyz" else "cannot write") in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder", "poses.yaml"]


def test_plot_and_info_reject_bad_files_with_one_line(capsys):
    bad = Path(__file__).resolve().parents[1] / "bad_files" / "zero_quaternion.yaml"
    for command in (["info", str(bad)], ["plot", str(bad), "--out", "/tmp/never.png"]):
        code, out, err = run(capsys, *command)
        assert code == 2 and out == "" and err.count("\n") == 1
        assert "poses.tool.keys[1].quat: expected a non-zero quaternion" in err


def test_compare_rotations_on_a_constant_orientation_draws_flat_lines(tmp_path, monkeypatch):
    from player import plotting
    from player.animation import load_animation as load

    anim = tmp_path / "still.yaml"
    anim.write_text(
        "version: 1\nposes:\n  tool:\n    keys:\n"
        + "".join(
            f"      - {{t: {t}, position: [0.2, 0, 0.1], quat: [0.7071068, 0, 0.7071068, 0]}}\n"
            for t in (0, 1, 2)
        )
    )
    figures = []
    monkeypatch.setattr(plotting, "_save", lambda figure, path: figures.append(figure))
    plotting.plot_rotation_comparison(load(anim), tmp_path / "x.png")
    lines = [line for ax in figures[0].axes for line in ax.get_lines() if len(line.get_ydata()) > 10]
    assert lines and all(np.all(np.asarray(line.get_ydata()) == 0.0) for line in lines)
