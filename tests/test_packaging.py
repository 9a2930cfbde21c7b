"""Packaging: every package is listed for the wheel, the shipped files are found as package data."""

from __future__ import annotations

import tomllib
from pathlib import Path

from player.robot import configs_dir, load_robot, resolve_model_path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_in_the_tree_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for top in ("player", "sim")
        for init in (ROOT / top).rglob("__init__.py")
    }
    # Each folder of configs/ with shipped files is a data package of its own (no __init__.py).
    data = {
        f"player.configs.{folder.name}"
        for folder in (ROOT / "configs").iterdir()
        if folder.is_dir() and any(folder.glob("*.yaml"))
    }
    assert found | {"player.configs"} | data == listed


def test_the_shipped_files_are_package_data_and_the_shipped_robot_finds_its_model_from_anywhere(tmp_path):
    assert (configs_dir() / "animations" / "demo.yaml").is_file()
    robot = load_robot()
    assert robot.model_path == (ROOT / "sim" / "scene.xml").resolve()
    assert resolve_model_path("package://sim/arm.xml", tmp_path) == (ROOT / "sim" / "arm.xml").resolve()
    assert resolve_model_path("arm.xml", tmp_path) == tmp_path / "arm.xml"


def test_a_model_in_a_package_that_does_not_exist_is_a_one_line_error(tmp_path):
    from player.errors import RobotConfigError

    text = (configs_dir() / "robots" / "sim_arm.yaml").read_text()
    (tmp_path / "r.yaml").write_text(text.replace("package://sim/scene.xml", "package://no_such_pkg/x.xml"))
    try:
        load_robot(tmp_path / "r.yaml")
    except RobotConfigError as exc:
        assert "model" in str(exc) and "no_such_pkg" in str(exc) and "\n" not in str(exc)
    else:
        raise AssertionError("loaded a robot whose model does not exist")
