"""The library speaks in its own words (issue 19): parameters, never flags; the CLI maps them in one table.

(a) No module under ``player/`` outside ``player/cli/`` holds a ``--flag``. (b) Every parameter an
:class:`~player.errors.OptionError` names is in :data:`player.cli.FLAGS`, and a bad value given on the command line
is reported under its flag, exit 2, for every family of subcommands.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from player.cli import FLAGS, as_flags, main
from player.errors import InputError, OptionError, RobotConfigError
from player.robot import configs_dir

PLAYER = Path(__file__).resolve().parents[1] / "player"
#: A flag as a user types it: two dashes then a letter, not inside a word or a ``----`` rule.
FLAG = re.compile(r"(?<![\w-])--[a-z]")

#: Library files that still hold flags, each with the reason; an entry whose file holds none fails the test.
NOT_YET_IN_LIBRARY_WORDS = {}

#: Parameters an OptionError names that no flag sets, each with the reason.
NOT_FLAGS = {
    "address": "osc-send's positional ADDRESS: the parameter and the argument share the name",
    "value": "the value of one OSC message: osc-send computes it (a sine), nobody types it",
    "give_up_s": "DynamixelBackend's budget of failed reads: the robot file's bus.give_up_ms sets it, not a flag",
    "current_fraction": "set_compliant's current limit: teach uses its default; a script sets it, not a flag",
}


def _library_modules() -> list[Path]:
    return sorted(p for p in PLAYER.rglob("*.py") if p.relative_to(PLAYER).parts[0] != "cli")


def test_no_library_module_holds_a_flag():
    holding = {}
    for path in _library_modules():
        lines = [
            f"{n}: {line.strip()}"
            for n, line in enumerate(path.read_text().splitlines(), 1)
            if FLAG.search(line)
        ]
        if lines:
            holding[path.relative_to(PLAYER).as_posix()] = lines
    unexpected = {name: lines for name, lines in holding.items() if name not in NOT_YET_IN_LIBRARY_WORDS}
    assert not unexpected, f"name the parameter or the command, not the flag: {unexpected}"
    stale = sorted(set(NOT_YET_IN_LIBRARY_WORDS) - set(holding))
    assert not stale, f"these files hold no flag any more: remove them from NOT_YET_IN_LIBRARY_WORDS: {stale}"


def _option_error_fields() -> dict[str, list[str]]:
    """Every constant ``field=`` of an ``OptionError(...)`` or ``UnknownOptionError(...)`` in the library."""
    fields: dict[str, list[str]] = {}
    for path in _library_modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if not (
                isinstance(node, ast.Call)
                and getattr(node.func, "id", None) in {"OptionError", "UnknownOptionError"}
            ):
                continue
            for keyword in node.keywords:
                if keyword.arg == "field":
                    names = [c.value for c in ast.walk(keyword.value) if isinstance(c, ast.Constant)]
                    assert names, f"{path}:{node.lineno}: a parameter error names its parameter as a constant"
                    for name in names:
                        fields.setdefault(name, []).append(f"{path.relative_to(PLAYER)}:{node.lineno}")
    return fields


def test_every_parameter_the_library_names_has_a_flag():
    fields = _option_error_fields()
    assert {"rate", "start", "fps", "out", "rate_hz", "frequency_hz", "joints"} <= set(
        fields
    )  # the scan works
    missing = {name: where for name, where in fields.items() if name not in FLAGS and name not in NOT_FLAGS}
    assert not missing, f"add these parameters to player.cli.FLAGS: {missing}"
    for name in fields:
        assert not name.startswith("-"), f"{name}: a parameter error names the parameter, not the flag"


def test_only_parameter_errors_are_renamed_and_whatever_their_source():
    assert (
        str(as_flags(OptionError("expected FILE.mp4", source="x.avi", field="out")))
        == "x.avi: --out: expected FILE.mp4"
    )
    # A file's own field keeps its name, with or without a source: a rig's `rate` is not the --rate flag.
    for error in (
        RobotConfigError("expected a positive rate", source="rig.yaml", field="rate"),
        InputError("expected a positive rate", field="rate"),
    ):
        assert as_flags(error) is error


@pytest.fixture
def tiny_animation(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("version: 1\ntracks: {base: {keys: [[0, 0], [0.5, 10]]}}\n")
    return path


WAVE = str(configs_dir() / "animations" / "wave.yaml")


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["check", WAVE, "--rate", "0"], "--rate"),
        (["check", WAVE, "--speed", "0"], "--speed"),
        (["play", WAVE, "--fast", "--quiet", "--start", "100"], "--start"),
        (["calibrate", "--frequency", "10"], "--frequency"),
        (["calibrate", "--cycles", "0"], "--cycles"),
        (["osc-send", "/arm/base", "--sine", "0.2", "--rate", "0"], "--rate"),
        (["osc-send", "/arm/base", "--sine", "0.2", "--seconds", "0"], "--seconds"),
        (["puppet", "osc_arm", "--rate", "1", "--duration", "0.1"], "--rate"),
    ],
    ids=lambda value: " ".join(value) if isinstance(value, list) else value,
)
def test_a_bad_parameter_is_named_by_its_flag(capsys, argv, flag):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"player {argv[0]}: error: ") and f" {flag}: expected " in err, err
    assert err.count("\n") == 1


@pytest.mark.parametrize(
    ("options", "flag"),
    [
        (["--tolerance", "0"], "--tolerance"),
        (["--joints", "nope"], "--joints"),
        (["--rate", "0"], "--rate"),
    ],
)
def test_teach_names_its_flags(tmp_path, capsys, options, flag):
    argv = ["teach", "--backend", "sim", "--continuous", "--duration", "0.3", *options]
    assert main([*argv, "--out", str(tmp_path / "take.yaml")]) == 2
    assert f"player teach: error: {flag}: " in capsys.readouterr().err


def test_render_names_its_flags_even_for_an_error_about_a_file(tmp_path, capsys, monkeypatch, tiny_animation):
    monkeypatch.chdir(tmp_path)
    assert main(["render", str(tiny_animation), "--out", "x.avi"]) == 2
    assert "player render: error: x.avi: --out: unknown video format" in capsys.readouterr().err
    assert main(["render", str(tiny_animation), "--out", "x.mp4", "--encoder", "png"]) == 2
    assert "x.mp4: --out: expected a folder (DIR/) for PNG frames" in capsys.readouterr().err
    assert main(["render", str(tiny_animation), "--out", "x.mp4", "--camera", "top", "--end", "0.2"]) == 2
    assert ": --camera: unknown camera 'top'" in capsys.readouterr().err
    log = tmp_path / "run.csv"
    assert main(["play", str(tiny_animation), "--fast", "--quiet", "--log", str(log)]) == 0
    capsys.readouterr()
    assert main(["render", "--log", str(log), "--out", "x.mp4", "--start", "99"]) == 2
    assert (
        "player render: error: --start: expected a time the run covers, found 99" in capsys.readouterr().err
    )


@pytest.mark.parametrize(
    ("argv", "command"),
    [
        (["teach", "--backend", "sim", "--continuous", "--duration", "0.3", "--out"], "--out TAKE.yaml"),
        (["puppet", "osc_arm", "--duration", "0.1", "--record"], "--record TAKE.yaml"),
    ],
)
def test_a_journal_in_the_way_says_the_command_that_recovers_it(tmp_path, capsys, argv, command):
    take = tmp_path / "take.yaml"
    journal = tmp_path / "take.yaml.journal"
    journal.write_text("")
    assert main([*argv, str(take)]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "a journal of an unfinished take is in the way; recover it or delete it" in err
    assert err.endswith(f"(`player {argv[0]} --recover {journal} {command}`)"), err
