import math
from pathlib import Path

import pytest

from player.cli import main
from player.errors import InputError, UnknownNameError
from player.puppet.rig import load_rig, parse_rig
from player.robot import load_robot

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "rigs"

GOOD = """\
version: 1
units: deg
inputs:
  osc: {port: 9000}
channels:
  elbow:
    source: osc:/arm/elbow
    range: [0, 1]
    to: [-45, 45]
"""


def write(tmp_path, text):
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    return path


def test_good_rig_and_defaults(tmp_path):
    rig = load_rig(write(tmp_path, GOOD))
    (elbow,) = rig.channels
    assert elbow.to == pytest.approx((math.radians(-45), math.radians(45)))
    assert (elbow.mode, elbow.on_loss, elbow.timeout_s, elbow.filter.kind) == (
        "override",
        "clip",
        0.25,
        "one-euro",
    )
    assert elbow.center == 0.5
    assert elbow.source.address == "osc:/arm/elbow"


def test_shipped_example_rigs_load_and_fit_the_sim_arm():
    paths = sorted(CONFIGS.glob("*.yaml"))
    assert paths
    for path in paths:
        load_rig(path).check_joints(load_robot())


def test_midi_sources_are_canonical(tmp_path):
    text = GOOD.replace("osc: {port: 9000}", "midi: {virtual: puppet}").replace(
        "osc:/arm/elbow", "midi:cc/01/007"
    )
    assert load_rig(write(tmp_path, text)).channels[0].source.address == "midi:cc/1/7"


BAD = [
    ("version: 2\nchannels: {}\n", "version"),
    (GOOD.replace("units: deg", "units: degrees"), "units"),
    (GOOD + "    speed: 3\n", "channels.elbow"),
    (GOOD.replace("osc:/arm/elbow", "osc:arm"), "channels.elbow.source"),
    (GOOD.replace("osc:/arm/elbow", "midi:cc/1/7"), "channels.elbow.source"),
    (GOOD.replace("osc:/arm/elbow", "serial:/dev/tty"), "channels.elbow.source"),
    (GOOD.replace("osc:/arm/elbow", "osc:/player/live"), "channels.elbow.source"),
    (GOOD.replace("range: [0, 1]", "range: [1, 1]"), "channels.elbow.range"),
    (GOOD.replace("range: [0, 1]", "range: [0, 1, 2]"), "channels.elbow.range"),
    (GOOD.replace("to: [-45, 45]", "to: [-45, '45']"), "channels.elbow.to[1]"),
    (GOOD.replace("    to: [-45, 45]\n", ""), "channels.elbow.to"),
    (GOOD + "    curve: expo 2\n", "channels.elbow.curve"),
    (GOOD + "    curve: cubic\n", "channels.elbow.curve"),
    (GOOD + "    deadzone: 1.0\n", "channels.elbow.deadzone"),
    (GOOD + "    mode: replace\n", "channels.elbow.mode"),
    (GOOD + "    on_loss: freeze\n", "channels.elbow.on_loss"),
    (GOOD + "    timeout_s: 0\n", "channels.elbow.timeout_s"),
    (GOOD + "    invert: yes please\n", "channels.elbow.invert"),
    (GOOD + "    filter: kalman\n", "channels.elbow.filter"),
    (GOOD + "    filter: {type: one-euro, beta: -1}\n", "channels.elbow.filter.beta"),
    (GOOD + "    filter: {type: none, beta: 1}\n", "channels.elbow.filter"),
    (GOOD + "    center: 2\n", "channels.elbow.center"),
    (GOOD.replace("osc: {port: 9000}", "osc: {port: 99999}"), "inputs.osc.port"),
    (GOOD.replace("osc: {port: 9000}", "osc: {port: 9000}\n  keyboard: {}"), "inputs.keyboard"),
    (GOOD.replace("osc: {port: 9000}", "osc: {port: 9000}\n  midi: {}"), "inputs.midi"),
    ("version: 1\ninputs: {osc: {}}\nchannels: {}\n", "channels"),
    ("- 1\n- 2\n", None),
    ("version: 1\nchannels: {elbow: {source: osc:/a, to: [0, 1]}\n", "line"),
]


@pytest.mark.parametrize(("text", "field"), BAD)
def test_bad_rigs_name_the_file_and_field(tmp_path, text, field):
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_rig(path)
    assert info.value.source == str(path)
    if field is not None:
        assert info.value.field is not None and info.value.field.startswith(field)


def test_unknown_joint_is_named_with_the_valid_ones(tmp_path):
    rig = load_rig(write(tmp_path, GOOD.replace("  elbow:", "  knee:")))
    with pytest.raises(UnknownNameError) as info:
        rig.check_joints(load_robot())
    assert "elbow" in str(info.value) and info.value.field == "channels.knee"


def test_cli_bad_rig_is_one_line_exit_2(tmp_path, capsys):
    path = write(tmp_path, GOOD + "    mode: replace\n")
    assert main(["puppet", str(path), "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "channels.elbow.mode" in err[0] and str(path) in err[0]


def test_parse_rig_rejects_non_mapping():
    with pytest.raises(InputError):
        parse_rig([1, 2], "<test>")


@pytest.mark.parametrize(
    ("options", "field"),
    [
        (["--record-channels", "elbow"], "--record-channels"),  # needs --record
        (["--record-channels", "knee", "--record", "TAKE"], "--record-channels"),
        (["--rate", "5"], "--rate"),
        (["--duration", "-1"], "--duration"),
        (["--rt-priority", "0"], "--rt-priority"),
        (["--clip", "missing.yaml"], "missing.yaml"),
        (["--log", "RIG"], "--log"),  # would replace the rig
        (["--record", "EXISTING"], "--force"),  # a take is kept unless --force
    ],
)
def test_cli_bad_options_are_one_line_exit_2(tmp_path, capsys, options, field):
    path = write(tmp_path, GOOD)
    (tmp_path / "old.yaml").write_text("version: 1\n")
    names = {"TAKE": tmp_path / "take.yaml", "RIG": path, "EXISTING": tmp_path / "old.yaml"}
    options = [str(names.get(o, o)) for o in options]
    assert main(["puppet", str(path), "--duration", "1", *options]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0]


ROBOT = Path(__file__).resolve().parents[2] / "configs" / "robots" / "sim_arm.yaml"


def one_line_error(capsys, path, *options):
    assert main(["puppet", str(path), "--duration", "1", "--quiet", *options]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


def test_osc_bind_failure_names_the_rig(tmp_path, capsys):
    """Issue 22.12: input failures named no file."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        path = write(tmp_path, GOOD.replace("osc: {port: 9000}", f"osc: {{port: {taken.getsockname()[1]}}}"))
        err = one_line_error(capsys, path)
    assert err.startswith(f"player puppet: error: {path}: inputs.osc: cannot listen on UDP 127.0.0.1:")


def test_midi_failure_names_the_rig(tmp_path, capsys):
    pytest.importorskip("mido")
    text = GOOD.replace("osc: {port: 9000}", "midi: {port: no-such-port-anywhere}").replace(
        "osc:/arm/elbow", "midi:cc/1/7"
    )
    err = one_line_error(capsys, write(tmp_path, text))
    assert f"{tmp_path / 'rig.yaml'}: inputs.midi" in err


def test_gamepad_failure_names_the_rig(tmp_path, capsys):
    pytest.importorskip("sdl2")
    text = GOOD.replace("osc: {port: 9000}", "gamepad: {index: 7}").replace(
        "osc:/arm/elbow", "gamepad:axis/0"
    )
    err = one_line_error(capsys, write(tmp_path, text))
    assert f"{tmp_path / 'rig.yaml'}: inputs.gamepad" in err


def test_unknown_leader_joint_names_the_rig_and_channel_before_the_bus_opens(tmp_path, capsys):
    text = GOOD.replace("osc: {port: 9000}", f"leader: {{robot: {ROBOT}, port: /nonexistent/tty}}").replace(
        "osc:/arm/elbow", "leader:no_such_joint"
    )
    err = one_line_error(capsys, write(tmp_path, text))
    assert f"{tmp_path / 'rig.yaml'}: channels.elbow.source: unknown joint of the leader" in err
    assert "'no_such_joint'; expected one of: base" in err


def test_empty_osc_host_is_refused(tmp_path):
    with pytest.raises(InputError, match=r"inputs\.osc\.host: expected an address .*0\.0\.0\.0"):
        load_rig(write(tmp_path, GOOD.replace("osc: {port: 9000}", 'osc: {port: 9000, host: ""}')))
