"""``player sample``: CSV layout rules, exact key values, independent oracles; bad files exit 2 with one line."""

from __future__ import annotations

import csv
import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator
from scipy.spatial.transform import Rotation, Slerp

from player.animation import load_animation
from player.cli import main

BAD_FILES = Path(__file__).resolve().parents[1] / "bad_files"
ROOT = Path(__file__).resolve().parents[2]

MIXED = """\
version: 1
units: deg
tracks:
  elbow:
    keys: [[0, 10.125], [0.25, 47.3], [0.75, -12.345678901234567], [1.37, 5]]
  gripper:
    interpolation: step
    keys: [[0, 0.1], [0.25, 33.3], [0.5, -1.0000000000000002]]
  shoulder:
    interpolation: linear
    keys: [[0.1, 0], [0.5, 20], [1.0, 20.5]]
poses:
  tool:
    keys:
      - {t: 0, position: [0.2, 0.0, 0.15], quat: [1, 0, 0, 0]}
      - {t: 0.5, position: [0.18, 0.05, 0.2], quat: [0.9238795325112867, 0.0, 0.3826834323650898, 0.0]}
      - {t: 1.2, position: [0.2, -0.05, 0.1], quat: [0.5, 0.5, 0.5, 0.5]}
"""


@pytest.fixture
def mixed(tmp_path: Path) -> Path:
    path = tmp_path / "mixed.yaml"
    path.write_text(MIXED)
    return path


def run_sample(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["sample", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def table(text: str) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], rows[1:]


def test_header_lists_joint_tracks_in_file_order_then_seven_columns_per_pose(capsys, mixed):
    code, out, err = run_sample(capsys, str(mixed))
    assert code == 0 and err == ""
    header, _ = table(out)
    assert header == [
        "t", "elbow", "gripper", "shoulder",
        "tool.x", "tool.y", "tool.z", "tool.qw", "tool.qx", "tool.qy", "tool.qz",
    ]  # fmt: skip


@pytest.mark.parametrize("rate", ["100", "30", "7.5", "1000"])
def test_rows_at_k_over_rate_up_to_round_duration_times_rate(capsys, mixed, rate):
    _, out, _ = run_sample(capsys, str(mixed), "--rate", rate)
    _, rows = table(out)
    hz = float(rate)
    assert len(rows) == round(1.37 * hz) + 1
    assert [float(r[0]) for r in rows] == [k / hz for k in range(len(rows))]


def test_default_rate_is_100_hz(capsys, mixed):
    _, out, _ = run_sample(capsys, str(mixed))
    _, rows = table(out)
    assert len(rows) == 138 and rows[1][0] == "0.01"


def test_key_times_give_the_exact_key_values_in_file_units(capsys, mixed):
    _, out, _ = run_sample(capsys, str(mixed), "--rate", "4")  # t = 0, 0.25, 0.5, ... hit the keys exactly
    header, rows = table(out)
    by_time = {row[0]: dict(zip(header, row, strict=True)) for row in rows}
    assert by_time["0.0"]["gripper"] == "0.1"
    assert by_time["0.25"]["gripper"] == "33.3"
    assert by_time["0.5"]["gripper"] == "-1.0000000000000002"  # full precision, no rounding
    assert by_time["0.75"]["gripper"] == "-1.0000000000000002"  # held after the last key
    assert by_time["0.25"]["elbow"] == "47.3"  # degrees, as typed (no radian round trip)
    assert by_time["0.75"]["elbow"] == "-12.345678901234567"
    assert by_time["0.5"]["shoulder"] == "20.0"
    assert by_time["0.0"]["shoulder"] == "0.0"  # held before its first key (t = 0.1)


def test_csv_equals_direct_curve_evaluation_and_independent_oracles(capsys, mixed):
    _, out, _ = run_sample(capsys, str(mixed), "--rate", "250")
    header, rows = table(out)
    data = np.array(rows, dtype=float)
    t = data[:, 0]
    column = {name: data[:, i] for i, name in enumerate(header)}
    animation = load_animation(mixed)
    for name, track in animation.tracks.items():  # our scalar per-tick path
        np.testing.assert_allclose(column[name], [track.curve.position(x) for x in t], rtol=0, atol=1e-12)
    pchip = PchipInterpolator([0, 0.25, 0.75, 1.37], [10.125, 47.3, -12.345678901234567, 5])
    np.testing.assert_allclose(column["elbow"], pchip(np.clip(t, 0, 1.37)), atol=1e-11)
    np.testing.assert_allclose(column["shoulder"], np.interp(t, [0.1, 0.5, 1.0], [0, 20, 20.5]), atol=1e-12)
    key_index = np.searchsorted([0, 0.25, 0.5], t, side="right") - 1
    np.testing.assert_array_equal(column["gripper"], np.array([0.1, 33.3, -1.0000000000000002])[key_index])
    quats = data[:, [header.index(c) for c in ("tool.qw", "tool.qx", "tool.qy", "tool.qz")]]
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-12)
    keys = Rotation.from_quat(
        [[0, 0, 0, 1], [0, 0.3826834323650898, 0, 0.9238795325112867], [0.5, 0.5, 0.5, 0.5]]
    )
    oracle = Slerp([0, 0.5, 1.2], keys)(np.clip(t, 0, 1.2))
    ours = Rotation.from_quat(quats[:, [1, 2, 3, 0]])
    np.testing.assert_allclose((oracle.inv() * ours).magnitude(), 0.0, atol=1e-9)  # sign-free comparison
    position = data[:, [header.index(c) for c in ("tool.x", "tool.y", "tool.z")]]
    pose_pchip = PchipInterpolator([0, 0.5, 1.2], [[0.2, 0.0, 0.15], [0.18, 0.05, 0.2], [0.2, -0.05, 0.1]])
    np.testing.assert_allclose(position, pose_pchip(np.clip(t, 0, 1.2)), atol=1e-12)


def test_out_writes_the_same_csv_to_a_file(capsys, mixed, tmp_path):
    _, stdout_csv, _ = run_sample(capsys, str(mixed), "--rate", "50")
    out = tmp_path / "samples.csv"
    code, printed, _ = run_sample(capsys, str(mixed), "--rate", "50", "--out", str(out))
    assert code == 0 and printed == ""
    assert out.read_text() == stdout_csv


@pytest.mark.parametrize("rate", ["0", "-10", "nan", "inf"])
def test_bad_rate_is_one_line_exit_2(capsys, mixed, rate):
    code, out, err = run_sample(capsys, str(mixed), "--rate", rate)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("player sample: error: --rate: expected a positive number")


def test_missing_file_is_one_line_exit_2(capsys, tmp_path):
    code, _, err = run_sample(capsys, str(tmp_path / "nope.yaml"))
    assert code == 2 and err == f"player sample: error: {tmp_path / 'nope.yaml'}: file not found\n"


@pytest.mark.parametrize("path", sorted(BAD_FILES.iterdir()), ids=lambda p: p.name)
def test_every_bad_file_exits_2_with_exactly_one_line(capsys, path):
    code, out, err = run_sample(capsys, str(path))
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and err.endswith("\n")
    assert err.startswith(f"player sample: error: {path}: ")
    assert "Traceback" not in err


def test_real_entry_point_prints_one_line_and_no_traceback():
    bad = BAD_FILES / "non_increasing_time.yaml"
    result = subprocess.run(
        [sys.executable, "-m", "player", "sample", str(bad)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr == (
        f"player sample: error: {bad}: tracks.elbow.keys[2].t: expected a time greater than 1.0 (keys[1].t), "
        "found 0.5\n"
    )


def test_normalised_quaternion_warning_goes_to_stderr_and_sampling_succeeds(capsys, tmp_path):
    path = tmp_path / "q.yaml"
    path.write_text(
        "version: 1\nposes: {tool: {keys: [{t: 0, position: [0.2, 0, 0.1], quat: [0, 0, 2, 0]}]}}\n"
    )
    code, out, err = run_sample(capsys, str(path))
    assert code == 0
    assert err.startswith(f"warning: {path}: poses.tool.keys[0].quat: quaternion [0, 0, 2, 0] has norm 2")
    assert table(out)[1] == [["0.0", "0.2", "0.0", "0.1", "0.0", "0.0", "1.0", "0.0"]]


def test_long_outputs_are_written_in_chunks_without_seams(capsys, mixed):
    _, out, _ = run_sample(capsys, str(mixed), "--rate", "60000")  # 82201 rows: more than one chunk
    header, rows = table(out)
    assert len(rows) == round(1.37 * 60000) + 1
    t = np.array([float(r[0]) for r in rows])
    np.testing.assert_array_equal(t, np.arange(len(rows)) / 60000.0)
    elbow = np.array([float(r[header.index("elbow")]) for r in rows])
    np.testing.assert_allclose(elbow, load_animation(mixed).tracks["elbow"].curve(t), rtol=0, atol=0)


def test_absurd_row_counts_are_refused_before_writing(capsys, tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text("version: 1\ntracks: {a: {keys: [[0, 0], [1.0e+9, 5]]}}\n")
    code, out, err = run_sample(capsys, str(path))
    assert (
        code == 2
        and out == ""
        and err.count("\n") == 1
        and "tracks.a.keys[1].t" in err
        and "expected at most" in err
    )


def test_joints_writes_radians_of_the_joint_tracks_in_robot_order(capsys):
    path = ROOT / "configs" / "animations" / "nod.yaml"
    code, out, err = run_sample(capsys, str(path), "--joints", "--rate", "20")
    assert code == 0 and err == ""
    header, rows = table(out)
    assert header == ["t", "shoulder", "elbow", "wrist_pitch"]  # the robot's order, driven joints only
    animation = load_animation(path)
    assert len(rows) == round(animation.duration * 20) + 1
    for row in rows:
        t = float(row[0])
        for name, cell in zip(header[1:], row[1:], strict=True):
            assert float(cell) == animation.tracks[name].position_rad(t)


def test_joints_solves_pose_tracks_and_forward_kinematics_meets_the_targets(capsys):
    import mujoco

    from player.robot import load_robot

    path = ROOT / "configs" / "animations" / "pose_demo.yaml"
    code, out, _ = run_sample(capsys, str(path), "--joints", "--rate", "50")
    assert code == 0
    header, rows = table(out)
    robot = load_robot()
    assert header[0] == "t" and set(header[1:]) <= set(robot.joint_names) and len(header) > 3
    model = mujoco.MjModel.from_xml_path(str(robot.model_path))
    data = mujoco.MjData(model)
    home = dict(zip(robot.joint_names, robot.home, strict=True))
    pose = load_animation(path).poses["tool"]
    for row in rows[:: len(rows) // 10]:
        values = dict(home, **{name: float(v) for name, v in zip(header[1:], row[1:], strict=True)})
        for name, q in values.items():
            data.qpos[model.joint(name).qposadr[0]] = q
        mujoco.mj_kinematics(model, data)
        target, _ = pose.sample(float(row[0]))
        error_mm = 1000 * np.linalg.norm(data.site("tool").xpos - np.array(target))
        assert error_mm < 1.0, (row[0], error_mm)  # the IK tolerance is 0.5 mm


def test_robot_without_joints_and_unknown_joints_are_one_line_exit_2(capsys, tmp_path):
    path = tmp_path / "jaw.yaml"
    path.write_text("version: 1\ntracks: {jaw: {keys: [[0, 0], [1, 10]]}}\n")
    code, _, err = run_sample(capsys, str(path), "--robot", "configs/robots/sim_arm.yaml")
    assert code == 2 and err == "player sample: error: --robot: applies only with --joints\n"
    code, _, err = run_sample(capsys, str(path), "--joints")
    assert code == 2 and err.count("\n") == 1
    assert "tracks.jaw: unknown joint 'jaw'; expected one of: base, shoulder" in err


@pytest.mark.parametrize("command", ["sample", "plot"])
def test_out_naming_the_animation_itself_is_refused_and_the_file_kept(capsys, mixed, command, monkeypatch):
    # `player sample take.yaml --out take.yaml` replaced the animation with its CSV (plot: with a PNG).
    monkeypatch.chdir(mixed.parent)
    before = mixed.read_bytes()
    code = main([command, str(mixed), "--out", f"./{mixed.name}"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--out: is the animation being read" in err, err
    assert mixed.read_bytes() == before


def test_a_long_sample_is_streamed_to_the_file_not_built_in_memory(capsys, tmp_path, monkeypatch):
    import tracemalloc

    from player.cli import sample

    monkeypatch.setattr(sample, "_CHUNK", 4096)  # both files span many chunks

    main(["sample", str(ROOT / "configs" / "animations" / "nod.yaml"), "--rate", "10"])  # imports done
    capsys.readouterr()
    peaks, sizes = [], []
    for seconds in (10, 80):
        anim = tmp_path / f"long{seconds}.yaml"
        anim.write_text(
            f"version: 1\ntracks: {{a: {{keys: [[0, 0], [{seconds}, 5]]}}, b: {{keys: [[0, 1], [{seconds}, 2]]}}}}\n"
        )
        out = tmp_path / f"long{seconds}.csv"
        tracemalloc.start()
        assert main(["sample", str(anim), "--rate", "2000", "--out", str(out)]) == 0
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        sizes.append(out.stat().st_size)
    assert sizes[1] > 7 * sizes[0] and sizes[1] > 4_000_000
    assert peaks[1] < 1.5 * peaks[0]  # 8x the file, about the same memory: the CSV never sits in memory
