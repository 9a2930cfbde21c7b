"""IK over the driven joints when followers sit on the chain (a Stretch-like telescoping arm, tied by <equality>)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from player.animation import PoseConstraint, parse_animation
from player.cli import main
from player.kinematics import IKSolver, compile_pose_tracks, load_model
from player.kinematics.couplings import joint_couplings
from player.robot import load_robot

MODEL = Path(__file__).resolve().parents[1] / "robots" / "telescoping" / "model.xml"


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    out = tmp_path_factory.mktemp("tele") / "tele.yaml"
    assert main(["robot", "init", str(MODEL), "--out", str(out)]) == 0
    return load_robot(out)


def fk_with_followers(model, q: dict[str, float]) -> np.ndarray:
    """The tool's position with every arm segment extended as far as the driven one (the model's couplings)."""
    data = mujoco.MjData(model)
    for name, value in {**q, "arm_l2": q["arm"], "arm_l1": q["arm"]}.items():
        data.qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]] = value
    mujoco.mj_kinematics(model, data)
    return data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tool")].copy()


def test_the_couplings_are_followed_to_the_driven_joint(robot):
    model = load_model(robot)
    couplings = {
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j): c
        for j, c in joint_couplings(model, robot.joint_names).items()
    }
    assert set(couplings) == {"arm_l2", "arm_l1"}
    assert {c.leader for c in couplings.values()} == {"arm"}  # arm_l1 follows arm_l2, which follows arm
    assert couplings["arm_l1"].value(0.08) == pytest.approx(0.08) and couplings["arm_l1"].slope(0.08) == 1.0


def test_ik_solves_over_the_driven_joints_with_the_followers_moved(robot):
    model = load_model(robot)
    solver = IKSolver(robot, "tool", model=model, constraint=PoseConstraint(mode="position"))
    assert solver.joint_names == ("lift", "arm", "wrist_yaw")
    wanted = {"lift": 0.33, "arm": 0.1, "wrist_yaw": 0.4}
    target = fk_with_followers(model, wanted)
    result = solver.solve(target, (1.0, 0.0, 0.0, 0.0))
    assert result.converged and result.position_error < 1e-4
    assert result.q == pytest.approx((0.33, 0.1, 0.4), abs=2e-3)
    # The independent oracle: the solution placed through the model's own couplings reaches the target.
    reached = fk_with_followers(model, dict(zip(solver.joint_names, result.q, strict=True)))
    assert np.linalg.norm(reached - target) < 5e-4


def test_a_pose_track_on_the_telescoping_chain_compiles_clean(robot):
    model = load_model(robot)
    start = fk_with_followers(model, {"lift": 0.2, "arm": 0.05, "wrist_yaw": 0.0})
    end = fk_with_followers(model, {"lift": 0.3, "arm": 0.09, "wrist_yaw": 0.3})
    doc = {
        "version": 1,
        "poses": {
            "tool": {
                "orientation": "none",
                "keys": [{"t": 0, "position": start.tolist()}, {"t": 2, "position": end.tolist()}],
            }
        },
    }
    compiled = compile_pose_tracks(parse_animation(doc, "a.yaml"), robot, 50.0)
    assert compiled.report.is_clean, compiled.report.format()
    table = np.asarray(compiled.table)
    arm = table[:, compiled.joint_names.index("arm")]
    assert arm[0] == pytest.approx(0.05, abs=2e-3) and arm[-1] == pytest.approx(0.09, abs=2e-3)


def test_a_pinned_two_joint_tendon_couples_like_an_equality(tmp_path):
    """The same arm with its segments tied by fixed tendons held at their length (arm - l2 = 0, l2 - l1 = 0)."""
    text = MODEL.read_text()
    text = text.replace(
        """    <joint name="l2_follows_arm" joint1="arm_l2" joint2="arm" polycoef="0 1 0 0 0"/>
    <joint name="l1_follows_l2" joint1="arm_l1" joint2="arm_l2" polycoef="0 1 0 0 0"/>""",
        """    <tendon tendon1="arm_l2_tie"/>
    <tendon tendon1="arm_l1_tie"/>""",
    ).replace(
        "  <actuator>",
        """  <tendon>
    <fixed name="arm_l2_tie"><joint joint="arm" coef="1"/><joint joint="arm_l2" coef="-1"/></fixed>
    <fixed name="arm_l1_tie"><joint joint="arm_l2" coef="2"/><joint joint="arm_l1" coef="-2"/></fixed>
  </tendon>
  <actuator>""",
    )
    assert "<tendon tendon1" in text
    model_path = tmp_path / "model.xml"
    model_path.write_text(text)
    out = tmp_path / "tele.yaml"
    assert main(["robot", "init", str(model_path), "--out", str(out)]) == 0
    robot = load_robot(out)
    model = load_model(robot)
    couplings = {
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j): c
        for j, c in joint_couplings(model, robot.joint_names).items()
    }
    assert {n: c.leader for n, c in couplings.items()} == {"arm_l2": "arm", "arm_l1": "arm"}
    assert couplings["arm_l1"].value(0.08) == pytest.approx(0.08)  # both ties: equal extension
    solver = IKSolver(robot, "tool", model=model, constraint=PoseConstraint(mode="position"))
    target = fk_with_followers(model, {"lift": 0.3, "arm": 0.07, "wrist_yaw": 0.2})
    result = solver.solve(target, (1.0, 0.0, 0.0, 0.0))
    assert result.converged and result.q == pytest.approx((0.3, 0.07, 0.2), abs=2e-3)
