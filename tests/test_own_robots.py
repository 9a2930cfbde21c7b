"""Bring your own robot: each test robot of ``tests/robots`` through the whole chain, from its MJCF alone.

``robot init`` -> ``check`` (a one-key and a multi-key animation) -> ``play --backend sim --fast --log`` ->
the emulated bus (``python -m sim.bus``) + ``play --backend dynamixel`` -> ``teach --continuous`` moved by a
scripted hand -> ``calibrate``. One robot file per robot, drafted once by ``player robot init`` and used
unedited by every stage (calibrate writes its copy's lag_s): what a new user does.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
import yaml

from player.animation import load_animation
from player.cli import main
from player.robot import Robot, load_robot

ROBOTS_DIR = Path(__file__).resolve().parent / "robots"


class Case(NamedTuple):
    """A test robot and what its chain does.

    Attributes:
        joints: The joints ``robot init`` must drive, in model order.
        moved: The joints the multi-key animation moves ((joint, offset from home), SI).
        taught: The joint the scripted hand moves during teach, and by how much (SI).
    """

    joints: tuple[str, ...]
    moved: tuple[tuple[str, float], ...]
    taught: tuple[str, float]


CASES = {
    "slide_gripper": Case(
        ("base_yaw", "shoulder", "elbow", "finger"), (("elbow", 0.2), ("finger", 0.005)), ("finger", 0.006)
    ),
    "five_joint": Case(
        ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll"),
        (("elbow", 0.2), ("wrist_pitch", -0.2)),
        ("elbow", 0.3),
    ),
    "humanoid20": Case(
        tuple(
            f"{side}_{j}"
            for side in ("left", "right")
            for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
        )
        + tuple(
            f"{side}_{j}"
            for side in ("left", "right")
            for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow")
        ),
        (("left_elbow", -0.3), ("right_shoulder_pitch", -0.3)),
        ("left_elbow", -0.4),
    ),
    "renamed": Case(
        ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper"),
        (("elbow_flex", 0.2), ("gripper", 0.3)),
        ("wrist_flex", 0.3),
    ),
    "general": Case(
        ("base", "shoulder", "elbow", "wrist"), (("shoulder", 0.2), ("wrist", -0.2)), ("wrist", -0.3)
    ),
    # A Stretch-like slide lift with a telescoping arm (two segments follow the driven one through
    # <equality><joint>) and a wrist whose range is lopsided past half a servo turn.
    "telescoping": Case(("lift", "arm", "wrist_yaw"), (("lift", 0.05), ("arm", 0.015)), ("wrist_yaw", 0.4)),
}

ROBOTS = list(CASES)


@pytest.fixture(scope="module")
def drafted(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Each robot's file, written by ``player robot init`` from its MJCF (once for the module)."""
    out = tmp_path_factory.mktemp("own_robots")
    files = {}
    for name in CASES:
        path = out / f"{name}.yaml"
        assert main(["robot", "init", str(ROBOTS_DIR / name / "model.xml"), "--out", str(path)]) == 0
        files[name] = path
    return files


def write_animation(path: Path, tracks: dict[str, list[tuple[float, float]]], robot: Robot) -> Path:
    """A version-1 animation in SI (``units: rad`` for hinges, a slide joint's track says ``units: m``)."""
    doc = {
        "version": 1,
        "units": "rad",
        "tracks": {
            n: {**({"units": "m"} if robot.joint(n).kind == "slide" else {}), "keys": [list(k) for k in keys]}
            for n, keys in tracks.items()
        },
    }
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


#: The multi-key animation: rest at home, go to home + offset, hold, come back, rest (s).
KEY_TIMES = (0.0, 0.2, 0.7, 1.0, 1.5, 1.7)
HOLD_END = 1.0


def multi_key(robot: Robot, case: Case, path: Path) -> Path:
    """Each moved joint from home to home + offset and back, starting and ending at rest."""
    tracks = {}
    for name, offset in case.moved:
        home = robot.joint(name).home
        values = (home, home, home + offset, home + offset, home, home)
        tracks[name] = list(zip(KEY_TIMES, values, strict=True))
    return write_animation(path, tracks, robot)


def one_key(robot: Robot, path: Path) -> Path:
    """One key of the first joint at its home."""
    first = robot.joints[0]
    return write_animation(path, {first.name: [(0.0, first.home)]}, robot)


def read_log(path: Path) -> tuple[list[str], list[list[float]]]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in row] for row in rows[1:]]


def assert_reached_keys(log: Path, robot: Robot, case: Case) -> None:
    """The log shows each moved joint commanded to its keys and measured there at the end of the hold."""
    header, rows = read_log(log)
    times = [row[0] for row in rows]
    for name, offset in case.moved:
        home = robot.joint(name).home
        command, measured = header.index(f"{name}.command"), header.index(f"{name}.measured")
        at_hold_end = min(range(len(rows)), key=lambda i: abs(times[i] - HOLD_END))
        # Commanded: the held key exactly (the planner passes through every key).
        assert rows[at_hold_end][command] == pytest.approx(home + offset, abs=1e-6), name
        # Measured: the servo lags (20-125 ms for these models) and sags under gravity; after a 0.3 s hold it is
        # within a fifth of the move from the key, and it went there from home (the move happened).
        assert abs(rows[at_hold_end][measured] - (home + offset)) < 0.2 * abs(offset), name
        start = min(range(len(rows)), key=lambda i: abs(times[i] - KEY_TIMES[1]))
        assert abs(rows[start][measured] - home) < 0.2 * abs(offset) + _sag_allowance(robot, name), name


def _sag_allowance(robot: Robot, name: str) -> float:
    # Gravity sag at home is the actuator's static error: well under a degree (or a millimetre) here.
    return 1e-3 if robot.joint(name).kind == "slide" else math.radians(1.0)


# ----------------------------------------------------------------------------------------------- the models
HOLD_S = 2.0


@pytest.mark.parametrize("name", list(CASES))
def test_each_model_holds_still_at_home(name: str) -> None:
    """Loaded by MuJoCo itself, started at ``home`` and held there (position servos at home, motors at 0)."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(ROBOTS_DIR / name / "model.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    start = data.qpos.copy()
    mujoco.mj_step(model, data, round(HOLD_S / model.opt.timestep))
    hinges = [
        model.jnt_qposadr[j] for j in range(model.njnt) if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE
    ]
    # Gravity sag of a position servo (gravity torque / kp) stays under a degree or so; nothing drifts away.
    assert float(np.max(np.abs(data.qpos[hinges] - start[hinges]))) < 0.02
    assert float(np.max(np.abs(data.qvel))) < 1e-3, "at rest after 2 s"
    if name == "humanoid20":  # it stands: the torso neither falls nor slides
        assert abs(data.qpos[2] - start[2]) < 0.01 and np.linalg.norm(data.qpos[:2] - start[:2]) < 0.01
        assert abs(data.qpos[3]) > math.cos(math.radians(5) / 2), "the torso stays within 5 deg of upright"


# ----------------------------------------------------------------------------------------------- robot init
@pytest.mark.parametrize("name", list(CASES))
def test_robot_init_drafts_a_file_that_loads(drafted: dict[str, Path], name: str) -> None:
    robot = load_robot(drafted[name])
    case = CASES[name]
    assert robot.joint_names == case.joints
    assert [j.servo.id for j in robot.joints if j.servo] == list(range(1, len(case.joints) + 1))
    assert robot.model_path == (ROBOTS_DIR / name / "model.xml").resolve()
    assert all(j.lag_s is None for j in robot.joints), "lag_s comes from `player calibrate`"
    text = drafted[name].read_text()
    assert "player calibrate" in text and "player robot init" in text


# ----------------------------------------------------------------------------------------------- check
@pytest.mark.parametrize("name", ROBOTS)
def test_check_is_clean_on_a_one_key_and_a_multi_key_animation(
    drafted: dict[str, Path], name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    robot = load_robot(drafted[name])
    single = one_key(robot, tmp_path / "one.yaml")
    multi = multi_key(robot, CASES[name], tmp_path / "multi.yaml")
    for animation in (single, multi):
        code = main(["check", str(animation), "--robot", str(drafted[name])])
        out = capsys.readouterr()
        assert code == 0, out
        assert "clean" in out.out


# ----------------------------------------------------------------------------------------------- sim
@pytest.mark.parametrize("name", ROBOTS)
def test_play_on_the_sim_moves_the_joints_to_their_keys(
    drafted: dict[str, Path], name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    robot = load_robot(drafted[name])
    animation = multi_key(robot, CASES[name], tmp_path / "multi.yaml")
    log = tmp_path / "sim.csv"
    code = main(
        [
            "play",
            str(animation),
            "--robot",
            str(drafted[name]),
            "--backend",
            "sim",
            "--fast",
            "--log",
            str(log),
        ]
    )
    assert code == 0, capsys.readouterr()
    assert_reached_keys(log, robot, CASES[name])


@pytest.mark.parametrize("name", ["slide_gripper", "five_joint", "renamed", "telescoping"])
def test_a_listed_site_follows_a_pose_track_on_the_sim(
    drafted: dict[str, Path], name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import mujoco

    text = drafted[name].read_text()
    site = re.search(r"^# Sites \(pose-track candidates.*\): (\w+)", text, re.M).group(1)
    model = mujoco.MjModel.from_xml_path(str(ROBOTS_DIR / name / "model.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_kinematics(model, data)
    home = data.site(site).xpos.copy()
    target = home + [0.0, 0.0, 0.02]  # 2 cm up from where the site is at home
    keys = [
        {"t": t, "position": [float(v) for v in p]}
        for t, p in ((0.0, home), (0.3, home), (1.0, target), (1.3, target))
    ]
    animation = tmp_path / "pose.yaml"
    animation.write_text(
        yaml.safe_dump({"version": 1, "poses": {site: {"orientation": "none", "keys": keys}}})
    )
    assert main(["check", str(animation), "--robot", str(drafted[name])]) == 0, capsys.readouterr()
    log = tmp_path / "pose.csv"
    assert main(["play", str(animation), "--robot", str(drafted[name]), "--fast", "--log", str(log)]) == 0
    header, rows = read_log(log)
    robot = load_robot(drafted[name])

    def tip(column: str) -> np.ndarray:
        """Forward kinematics by MuJoCo itself of the last logged pose (command or measured)."""
        for joint in robot.joints:
            data.qpos[model.joint(joint.name).qposadr[0]] = rows[-1][header.index(f"{joint.name}.{column}")]
        mujoco.mj_kinematics(model, data)
        return data.site(site).xpos.copy()

    assert float(np.linalg.norm(tip("command") - target)) < 1e-3  # the IK solved it
    # The servos sag under gravity (up to about 1 deg on these arms): the tip, by a few millimetres.
    assert float(np.linalg.norm(tip("measured") - target)) < 0.01


# ----------------------------------------------------------------------------------------------- bus
@pytest.mark.parametrize("name", ROBOTS)
def test_play_over_the_emulated_bus_moves_the_joints_to_their_keys(
    drafted: dict[str, Path], name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sim.bus.testing import start_emulator

    robot = load_robot(drafted[name])
    animation = multi_key(robot, CASES[name], tmp_path / "multi.yaml")
    log = tmp_path / "bus.csv"
    with start_emulator(drafted[name]) as emu:
        code = main(
            [
                "play",
                str(animation),
                "--robot",
                str(drafted[name]),
                "--backend",
                "dynamixel",
                "--port",
                emu.port,
            ]
            + ["--log", str(log)]
        )
        torque = [emu.register(j.servo.id, "torque_enable") for j in robot.joints if j.servo]
    assert code == 0, capsys.readouterr()
    assert torque == [1] * len(robot.joints), "every servo was driven and holds"
    assert_reached_keys(log, robot, CASES[name])


# ----------------------------------------------------------------------------------------------- teach
TEACH_S = 1.2
HAND_MOVE_S = 0.8


@pytest.mark.parametrize("name", ROBOTS)
def test_teach_continuous_over_the_emulated_bus_records_the_hand(
    drafted: dict[str, Path], name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sim.bus.testing import start_emulator

    robot = load_robot(drafted[name])
    joint, offset = CASES[name].taught
    home = robot.joint(joint).home
    hand = write_animation(
        tmp_path / "hand.yaml",
        {joint: [(0.0, home), (HAND_MOVE_S, home + offset), (10.0, home + offset)]},
        robot,
    )
    take = tmp_path / "take.yaml"
    with start_emulator(drafted[name], hand=hand) as emu:
        code = main(
            [
                "teach",
                "--robot",
                str(drafted[name]),
                "--backend",
                "dynamixel",
                "--port",
                emu.port,
                "--continuous",
            ]
            + ["--duration", str(TEACH_S), "--joints", joint, "--out", str(take)]
        )
    out = capsys.readouterr().out
    assert code == 0, out
    samples, dropped = (int(v) for v in re.search(r"\((\d+) samples, (\d+) dropped", out).groups())
    # A loaded machine may lose a few samples (reported, not fatal); a teach that loses the bus loses most.
    assert dropped <= 0.5 * samples, out
    # Read as play reads it (SI): a slide joint's take says units: mm on its track.
    track = load_animation(take).tracks[joint]
    if robot.joint(joint).kind == "slide":
        assert track.units == "mm", take.read_text()
    first, last = track.position_rad(0.0), track.position_rad(TEACH_S)
    # The hand moved the limp joint from home to home + offset in 0.8 s and held it: the take says so, within
    # the encoder's resolution, the reduction's tolerance (0.3 deg) and gravity's pull on the limp joint.
    tolerance = 0.1 * abs(offset)
    assert first == pytest.approx(home, abs=tolerance), out
    assert last == pytest.approx(home + offset, abs=tolerance), out
    # In between it went one way, as the hand did (when the recording started after the hand is scheduling).
    low, high = sorted((home, home + offset))
    path = [track.position_rad(TEACH_S * i / 50) for i in range(51)]
    assert low - tolerance <= min(path) and max(path) <= high + tolerance, out


# ----------------------------------------------------------------------------------------------- calibrate
def _calibrate(robot_file: Path, joints: tuple[str, ...]) -> Robot:
    """`player calibrate --backend sim` for ``joints`` on a copy of the drafted file beside it; the copy, loaded.

    Skipped until ``player calibrate`` exists on this branch.
    """
    copy = robot_file.with_name(f"{robot_file.stem}_calibrated.yaml")
    copy.write_text(robot_file.read_text())
    code = main(
        ["calibrate", "--robot", str(copy), "--backend", "sim", "--joints", ",".join(joints), "--quiet"]
    )
    assert code == 0
    text = copy.read_text()
    assert text.count("# note:") == robot_file.read_text().count("# note:"), "comments kept"
    return load_robot(copy)


def servo_lag(model: object, joint: str, robot: Robot) -> tuple[float, float]:
    """Bounds on a servo's lag behind a slow setpoint, from the model: first order, damping / stiffness.

    A position servo lags (joint damping + kv) / kp; a torque actuator's PD (the robot file's gains)
    (damping + kd) / kp. A joint that an ``<equality><joint>`` ties a mimic to also drags the mimic's damping,
    through a soft constraint: between none of it and all of it.
    """
    import mujoco

    assert isinstance(model, mujoco.MjModel)
    spec = robot.joint(joint)
    index = model.joint(joint).id
    damping = float(model.dof_damping[model.jnt_dofadr[index]])
    followers = [
        int(model.eq_obj1id[e])
        for e in range(model.neq)
        if model.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT and model.eq_obj2id[e] == index
    ]
    dragged = sum(float(model.dof_damping[model.jnt_dofadr[f]]) for f in followers)
    if spec.gains is not None:
        kp, kv = spec.gains.kp, spec.gains.kd
    else:
        actuator = model.actuator(spec.actuator)
        kp, kv = float(actuator.gainprm[0]), -float(actuator.biasprm[2])
    return (damping + kv) / kp, (damping + kv + dragged) / kp


#: The joints calibrate measures per robot (one per servo type or drive, to keep the run short).
CALIBRATED = {
    "slide_gripper": ("elbow", "finger"),
    "five_joint": ("elbow", "wrist_pitch"),
    "humanoid20": ("left_elbow", "left_knee"),
    "renamed": ("shoulder_lift", "wrist_flex"),
    "general": ("elbow", "wrist"),
    "telescoping": ("lift", "wrist_yaw"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_calibrate_writes_the_lag_of_each_joint(drafted: dict[str, Path], name: str) -> None:
    import mujoco

    joints = CALIBRATED[name]
    calibrated = _calibrate(drafted[name], joints)
    model = mujoco.MjModel.from_xml_path(str(ROBOTS_DIR / name / "model.xml"))
    for joint in calibrated.joints:
        if joint.name in joints:
            assert joint.lag_s is not None
            # The servo's own lag (the hold's dt / 2 taken out) against the model's first-order lag, +-15 %.
            low, high = servo_lag(model, joint.name, calibrated)
            assert 0.85 * low <= joint.lag_s <= 1.15 * high, (joint.name, joint.lag_s, low, high)
        else:
            assert joint.lag_s is None, "only the joints asked for are measured"


# ----------------------------------------------------------------------------------------------- puppet, render
@pytest.mark.parametrize("name", ROBOTS)
def test_a_puppet_pass_on_the_sim_records_a_take_that_replays_without_clamp(
    drafted: dict[str, Path], name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A rig channel on the taught joint, in its own unit, driven by a scripted fader; the take replays as is."""
    from player.backends.registry import create_backend
    from player.playback.clock import FakeClock
    from player.puppet import PuppetOptions, PuppetRun, ScriptedInput, parse_rig
    from player.puppet.recorder import TakeRecorder

    robot = load_robot(drafted[name])
    joint_name, amount = CASES[name].taught
    joint = robot.joint(joint_name)
    centre = joint.display(joint.home)
    span = joint.display(joint.home + amount) - centre
    rig = parse_rig(
        {
            "version": 1,
            "inputs": {"osc": {}},
            "channels": {joint_name: {"source": "osc:/f", "range": [0, 1], "to": [centre, centre + span]}},
        },
        "rig.yaml",
    )
    clock = FakeClock()
    fader = [(k * 0.01, "osc:/f", (0.5 - 0.5 * math.cos(math.pi * k * 0.01),)) for k in range(300)]
    out = tmp_path / "take.yaml"
    recorder = TakeRecorder(out, robot, [joint_name], 100.0, clock=clock)
    with create_backend("sim", robot, dt=0.01) as backend:
        loop = PuppetRun(
            rig, robot, backend, clock, [ScriptedInput(fader, clock.now, name="osc")],
            PuppetOptions(duration=3.0), recorder=recorder,
        )  # fmt: skip
        loop.run()
    take = recorder.finish()
    assert take is not None and take.violations == 0
    moved = max(row[robot.joint_names.index(joint_name)] for row in loop.telemetry.commands)
    assert moved == pytest.approx(
        max(joint.home, joint.home + amount), abs=0.1 * abs(amount)
    )  # it went there
    capsys.readouterr()
    args = ["play", str(out), "--robot", str(drafted[name]), "--fast", "--quiet"]
    assert main(args) == 0, capsys.readouterr().err


@pytest.mark.parametrize("name", ROBOTS)
def test_render_draws_the_robot(
    drafted: dict[str, Path], name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    robot = load_robot(drafted[name])
    animation = multi_key(robot, CASES[name], tmp_path / "multi.yaml")
    out = tmp_path / "frames"
    code = main(["render", str(animation), "--robot", str(drafted[name]), "--out", f"{out}/", "--end", "0.3"])
    err = capsys.readouterr().err
    if code != 0 and ("OpenGL" in err or "EGL" in err or "OSMesa" in err):
        pytest.skip(reason=f"no offscreen OpenGL here: {err.strip()}")
    assert code == 0, err
    frames = sorted(out.glob("*.png"))
    assert len(frames) == 9  # 0.3 s at 30 fps
    from PIL import Image

    pixels = Image.open(frames[-1]).convert("L")
    assert pixels.getextrema()[1] - pixels.getextrema()[0] > 30  # something is drawn, not a blank frame
