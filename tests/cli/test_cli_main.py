"""The command line as a whole: --version, optional extras, flags named for library parameters."""

from __future__ import annotations

import sys
from importlib.metadata import version

import pytest

from player.cli import FLAGS, as_flags, main
from player.errors import OptionError
from player.robot import configs_dir


def test_version_prints_the_installed_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"player {version('servo-player')}"


def test_plot_without_matplotlib_names_the_extra(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # as if it were not installed
    code = main(["plot", str(configs_dir() / "animations" / "wave.yaml"), "--out", str(tmp_path / "w.png")])
    err = capsys.readouterr().err
    assert code == 2 and "servo-player[plot]" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "w.png").exists()


def test_every_parameter_maps_to_a_flag_that_exists():
    from player.cli import build_parser

    parser = build_parser()
    flags = {
        option
        for action in parser._subparsers._group_actions  # type: ignore[union-attr]
        for sub in action.choices.values()
        for a in sub._actions
        for option in a.option_strings
    }
    for parameter, flag in FLAGS.items():
        assert all(part in flags for part in flag.split("/")), (parameter, flag)
    renamed = as_flags(OptionError("expected a positive time scale, found 0", field="speed"))
    assert str(renamed) == "--speed: expected a positive time scale, found 0"
    assert isinstance(renamed, ValueError)
