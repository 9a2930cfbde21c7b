"""Shipped files by name from any folder (`player play wave`, `--robot sim_arm`, `player puppet osc_arm`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from player.cli import main
from player.errors import InputError
from player.robot import configs_dir
from player.shipped import resolve, shipped_files


@pytest.fixture(autouse=True)
def elsewhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # not the checkout: what a user of the wheel sees


def test_names_resolve_to_the_shipped_files():
    assert Path(resolve("wave", "animation")) == configs_dir() / "animations" / "wave.yaml"
    assert Path(resolve("wave.yaml", "animation")) == configs_dir() / "animations" / "wave.yaml"
    assert Path(resolve("sim_arm", "robot")) == configs_dir() / "robots" / "sim_arm.yaml"
    assert Path(resolve("osc_arm", "rig")) == configs_dir() / "rigs" / "osc_arm.yaml"


def test_a_file_here_comes_first_and_a_path_is_never_replaced(tmp_path):
    (tmp_path / "wave.yaml").write_text("version: 1\n")
    assert resolve("wave.yaml", "animation") == "wave.yaml"
    assert resolve("./nod.yaml", "animation") == "./nod.yaml"  # a path: its own "file not found" later


def test_an_unknown_name_lists_the_shipped_ones():
    with pytest.raises(InputError) as caught:
        resolve("wav", "animation")
    message = str(caught.value)
    assert message.startswith("wav: file not found")
    assert all(name in message for name in shipped_files("animation"))
    assert "player list" in message


def test_commands_take_shipped_names(capsys):
    assert main(["check", "wave", "--robot", "sim_arm"]) == 0
    assert "clean" in capsys.readouterr().out
    assert main(["info", "wav"]) == 2
    assert "shipped animations: demo, nod" in capsys.readouterr().err


def test_list_prints_every_shipped_file_with_a_path_that_exists(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    listed = [Path(line.split()[-1]) for line in out.splitlines() if line.startswith("  ")]
    expected = sorted(
        p for folder in ("animations", "robots", "rigs") for p in (configs_dir() / folder).glob("*.yaml")
    )
    assert sorted(listed) == expected
    assert all(p.is_file() for p in listed)


def test_help_names_no_checkout_paths_and_no_readme(capsys):
    from player.cli import COMMANDS

    NAMES = {"listing": "list", "osc_send": "osc-send"}  # modules named otherwise than their subcommand

    texts = []
    for command in [None, *COMMANDS]:
        with pytest.raises(SystemExit):
            main(["--help"] if command is None else [NAMES.get(command, command), "--help"])
        texts.append(capsys.readouterr().out)
    text = "\n".join(texts)
    assert "configs/" not in text and "README" not in text
