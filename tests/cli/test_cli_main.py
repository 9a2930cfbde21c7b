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


def test_names_from_files_cannot_break_the_line_or_drive_the_terminal(capsys, tmp_path):
    anim = tmp_path / "evil.yaml"
    anim.write_text('version: 1\ntracks:\n  "\\e[2J\\e[31mbase\\nsecond line": {keys: [[0, 0], [1, 10]]}\n')
    assert main(["check", str(anim)]) == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and len(err.strip().splitlines()) == 1
    assert "\\x1b[2J" in err  # shown, escaped


def test_an_extra_argument_points_to_the_commands_own_help(capsys):
    wave = str(configs_dir() / "animations" / "wave.yaml")
    with pytest.raises(SystemExit) as info:
        main(["check", wave, "surplus"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "unrecognized arguments: surplus" in err and "player check --help" in err


def test_a_rate_beyond_what_the_clock_holds_is_refused(capsys):
    wave = str(configs_dir() / "animations" / "wave.yaml")
    assert main(["play", wave, "--fast", "--rate", "100000", "--clamp"]) == 2
    assert "--rate: expected a control rate of at most 2000 Hz" in capsys.readouterr().err


def test_ctrl_c_while_a_library_loads_is_an_interruption_not_a_traceback(capsys, monkeypatch):
    import player.cli.info as info

    def run(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise ImportError("mujoco: initialisation failed") from exc

    monkeypatch.setattr(info, "run", run)
    assert main(["info", str(configs_dir() / "animations" / "wave.yaml")]) == 130
    assert "interrupted" in capsys.readouterr().err


def test_an_error_about_a_whole_file_quotes_only_an_excerpt(capsys, tmp_path):
    csv = tmp_path / "run.csv"
    csv.write_text("t,base\n" + "".join(f"{k / 100},{k}\n" for k in range(5000)))
    assert main(["info", str(csv)]) == 2
    err = capsys.readouterr().err
    assert len(err) < 400 and "characters" in err and len(err.strip().splitlines()) == 1
