"""A mesh that cannot be found: `check` (and the loader) names the absolute path MuJoCo looked in.

MuJoCo itself prints the file relative to the model's folder under ``<compiler meshdir>`` ("Error opening file
'../assets/link.obj'"), which a user reads against their working directory: the wrong folder.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from player.cli import main
from player.errors import RobotConfigError
from player.kinematics import check_robot_model, load_mjcf
from player.robot import load_robot

MODEL = """
<mujoco model="meshy">
  <compiler angle="radian" meshdir="{meshdir}" autolimits="true"/>
  <asset><mesh name="link" file="link.obj"/></asset>
  <worldbody>
    <body name="link">
      <joint name="j" axis="0 0 1" range="-2 2"/>
      <geom type="mesh" mesh="link" mass="0.1"/>
    </body>
  </worldbody>
  <actuator><position name="j" joint="j" kp="5"/></actuator>
</mujoco>
"""

#: A tetrahedron, in the Wavefront OBJ format MuJoCo reads.
TETRA = "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


def setup(tmp_path: Path, meshdir: str) -> Path:
    (tmp_path / "model").mkdir()
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "link.obj").write_text(TETRA)
    (tmp_path / "model" / "meshy.xml").write_text(MODEL.format(meshdir=meshdir))
    robot = {
        "version": 1,
        "name": "meshy",
        "model": "model/meshy.xml",
        "units": "deg",
        "joints": {
            "j": {"limits": {"lower": -90, "upper": 90, "velocity": 90, "acceleration": 500}, "home": 0}
        },
    }
    (tmp_path / "robot.yaml").write_text(yaml.safe_dump(robot))
    (tmp_path / "still.yaml").write_text(yaml.safe_dump({"version": 1, "tracks": {"j": {"keys": [[0, 0]]}}}))
    return tmp_path / "robot.yaml"


def test_a_mesh_under_the_right_meshdir_loads(tmp_path: Path) -> None:
    robot = load_robot(setup(tmp_path, "../meshes"))
    assert check_robot_model(robot).nmesh == 1


def test_a_missing_mesh_names_the_folder_mujoco_looked_in(tmp_path: Path) -> None:
    robot = load_robot(setup(tmp_path, "../assets"))  # the meshes are in ../meshes
    looked = (tmp_path / "assets" / "link.obj").resolve()
    with pytest.raises(RobotConfigError) as caught:
        check_robot_model(robot)
    message = str(caught.value)
    assert f"file not found: {looked}" in message
    assert '<compiler meshdir="../assets">' in message and "mesh 'link'" in message
    assert str((tmp_path / "model").resolve()) in message  # what meshdir is relative to
    with pytest.raises(RobotConfigError, match="file not found"):
        load_mjcf(robot.model_path)


def test_check_says_it_in_one_line_with_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot_file = setup(tmp_path, "../assets")
    code = main(["check", str(tmp_path / "still.yaml"), "--robot", str(robot_file)])
    err = capsys.readouterr().err
    assert code == 2
    assert str((tmp_path / "assets" / "link.obj").resolve()) in err
    assert len(err.strip().splitlines()) == 1


def test_mujocos_warnings_are_ours_and_write_no_log_file(tmp_path, monkeypatch):
    import math
    import warnings

    import mujoco

    import player.kinematics.mjcf  # noqa: F401  (installs the handler)
    from player.errors import PlayerWarning

    monkeypatch.chdir(tmp_path)
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><joint/><geom size=".1"/></body></worldbody></mujoco>'
    )
    data = mujoco.MjData(model)
    data.qpos[0] = math.nan
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mujoco.mj_step(model, data)
    said = [str(w.message) for w in caught if issubclass(w.category, PlayerWarning)]
    assert (
        len(said) == 1
        and said[0].startswith("MuJoCo: Nan, Inf or huge value in QPOS")
        and "\n" not in said[0]
    )
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
