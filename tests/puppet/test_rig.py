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
    # Issue 22.10: values that turned a channel into NaN while the summary said live.
    (GOOD.replace("to: [-45, 45]", "to: [-1.7e308, 1.7e308]"), "channels.elbow.to"),
    (GOOD.replace("range: [0, 1]", "range: [-1.7e308, 1.7e308]"), "channels.elbow.range"),
    (GOOD + "    filter: {type: none, spring_ms: 1e-300}\n", "channels.elbow.filter.spring_ms"),
    (GOOD + "    filter: {type: none, spring_ms: 1e300}\n", "channels.elbow.filter.spring_ms"),
    (GOOD.replace("to: [-45, 45]", "to: [0, 1e306]"), "channels.elbow.to"),
    (GOOD.replace("version: 1", "version: true"), "version"),
    (GOOD.replace("version: 1", "version: 1.0"), "version"),
    (GOOD + "  elbow:\n    source: osc:/other\n    to: [0, 1]\n", "channels.elbow"),
    (GOOD.replace("units: deg", "fade_s: 9.2e18"), "fade_s"),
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


def test_nan_makers_and_duplicates_are_one_line_errors(tmp_path):
    for text, expected in [
        (GOOD.replace("to: [-45, 45]", "to: [-1.7e308, 1.7e308]"), "channels.elbow.to: expected a span"),
        (
            GOOD + "    filter: {spring_ms: 1e-300}\n",
            "channels.elbow.filter.spring_ms: expected 0 (no spring)",
        ),
        (GOOD.replace("version: 1", "version: true"), "version: expected the integer 1, found True"),
        (
            GOOD + "  elbow: {source: osc:/b, to: [0, 1]}\n",
            "channels.elbow: duplicate name 'elbow' (line 10;",
        ),
    ]:
        with pytest.raises(InputError) as info:
            load_rig(write(tmp_path, text))
        message = str(info.value)
        assert "\n" not in message and message.startswith(f"{tmp_path / 'rig.yaml'}: {expected}"), message


def test_duplicate_keys_are_refused_in_every_file_we_read(tmp_path):
    """One mechanism (the shared YAML loader) for animations, robots and rigs."""
    from player.animation import load_animation
    from player.errors import AnimationError, RobotConfigError

    robot_text = (ROBOT).read_text()
    name_line = next(line for line in robot_text.splitlines() if line.startswith("name:"))
    robot = tmp_path / "robot.yaml"
    robot.write_text(robot_text.replace(name_line, f"{name_line}\n{name_line}", 1))
    with pytest.raises(RobotConfigError, match=r"name: duplicate name 'name'"):
        load_robot(robot)
    animation = tmp_path / "anim.yaml"
    animation.write_text("version: 1\nunits: deg\nunits: rad\ntracks: {}\n")
    with pytest.raises(
        AnimationError, match=r"units: duplicate name 'units' \(line 3; first given at line 2\)"
    ):
        load_animation(animation)


def test_oversized_rigs_and_channel_counts_are_refused_before_any_work(tmp_path):
    """Issue 22.13: a 50 MB rig of 1.2 million channels took 4 min and 4.9 GB before its error."""
    from player.puppet.rig import MAX_CHANNELS, MAX_RIG_BYTES

    big = write(tmp_path, GOOD + "#" * MAX_RIG_BYTES + "\n")
    with pytest.raises(InputError, match=f"larger than {MAX_RIG_BYTES:,} bytes"):
        load_rig(big)
    channels = "".join(f"  j{i}: {{source: osc:/{i}, to: [0, 1]}}\n" for i in range(MAX_CHANNELS + 1))
    many = write(tmp_path, "version: 1\ninputs: {osc: {}}\nchannels:\n" + channels)
    with pytest.raises(InputError, match=f"channels: expected at most {MAX_CHANNELS} channels, found 1,025"):
        load_rig(many)


def test_a_special_file_is_refused_after_reading_a_bounded_amount():
    with pytest.raises(InputError, match="larger than"):
        load_rig("/dev/zero")


@pytest.mark.parametrize(
    ("leader", "expected"),
    [
        (
            f"{{robot: {ROBOT}, port: /nonexistent/tty}}",
            "inputs.leader.port: /nonexistent/tty: no such device",
        ),
        ("{robot: nothere.yaml, port: /nonexistent/tty}", "inputs.leader.robot: the leader's robot file"),
    ],
)
def test_leader_port_and_robot_failures_name_the_rig(tmp_path, capsys, leader, expected):
    text = GOOD.replace("osc: {port: 9000}", f"leader: {leader}").replace("osc:/arm/elbow", "leader:elbow")
    err = one_line_error(capsys, write(tmp_path, text))
    assert f"{tmp_path / 'rig.yaml'}: {expected}" in err


SLIDE_MODEL = Path(__file__).resolve().parents[1] / "robots" / "slide_gripper" / "model.xml"


@pytest.fixture
def slide_robot(tmp_path):
    out = tmp_path / "gripper.yaml"
    assert main(["robot", "init", str(SLIDE_MODEL), "--out", str(out)]) == 0
    return load_robot(out)


def slide_rig(extra: str = "", units_line: str = "units: deg\n") -> dict:
    import yaml

    return yaml.safe_load(
        f"""version: 1
{units_line}inputs: {{osc: {{port: 9000}}}}
channels:
  finger: {{source: osc:/f, range: [0, 1], to: [4, 16]{extra}}}
  shoulder: {{source: osc:/s, range: [0, 1], to: [-30, 30]}}
"""
    )


def test_a_slide_channel_is_in_the_robot_files_unit_for_that_joint_never_the_rigs_angle_unit(slide_robot):
    # The case: `to: [17, 35]` meant as mm became 297-611 mm when read as degrees and used as metres.
    assert slide_robot.joint("finger").unit == "mm"
    rig = parse_rig(slide_rig(), "r.yaml").for_robot(slide_robot)
    assert rig.channel("finger").to == pytest.approx((0.004, 0.016))  # mm, in metres
    assert rig.channel("shoulder").to == pytest.approx((math.radians(-30), math.radians(30)))
    # A channel may state its unit: the same range in metres is the same channel.
    doc = slide_rig(", units: m")
    doc["channels"]["finger"]["to"] = [0.004, 0.016]
    assert parse_rig(doc, "r.yaml").for_robot(slide_robot).channel("finger").to == pytest.approx(
        (0.004, 0.016)
    )


@pytest.mark.parametrize(
    ("joint", "units", "expected"),
    [
        ("finger", "deg", "expected m or mm for a slide joint, found 'deg'"),
        ("shoulder", "mm", "expected deg or rad"),
    ],
)
def test_a_unit_of_the_wrong_kind_is_refused_naming_the_field(slide_robot, joint, units, expected):
    import yaml

    doc = slide_rig()
    doc["channels"][joint]["units"] = units
    with pytest.raises(InputError, match=rf"r\.yaml: channels\.{joint}\.units: {expected}"):
        parse_rig(yaml.safe_load(yaml.safe_dump(doc)), "r.yaml").for_robot(slide_robot)


def test_the_live_loop_drives_a_slide_channel_in_mm(slide_robot):
    from player.playback.clock import FakeClock
    from player.puppet import PuppetOptions, PuppetRun, ScriptedInput
    from tests.conftest import LagServo

    rig = parse_rig(slide_rig(), "r.yaml")
    clock = FakeClock()
    # The finger's input held at the top of its range (sent every 50 ms: no input loss), the shoulder centred.
    events = [(k * 0.05, a, (v,)) for k in range(40) for a, v in (("osc:/f", 1.0), ("osc:/s", 0.5))]
    source = ScriptedInput(events, clock.now, name="osc")
    backend = LagServo(slide_robot, 0.01)
    loop = PuppetRun(rig, slide_robot, backend, clock, [source], PuppetOptions(rate=100.0, duration=2.0))
    loop.run()
    finger = slide_robot.joint_names.index("finger")
    sent = [row[finger] for row in loop.telemetry.commands]
    assert max(sent) == pytest.approx(0.016, abs=2e-4)  # 16 mm (not 16 deg read as 0.28 m), inside 2..18 mm
