"""Gamepad input through an SDL virtual joystick: axes and buttons round-trip, unplugging is an input loss."""

import math
import os

import pytest

from player.playback.clock import FakeClock
from player.puppet import PuppetOptions, PuppetRun, parse_rig
from tests.conftest import LagServo, make_robot

sdl2 = pytest.importorskip("sdl2", reason="PySDL2 is not installed (the gamepad extra)")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


@pytest.fixture
def virtual_pad():
    assert sdl2.SDL_InitSubSystem(sdl2.SDL_INIT_JOYSTICK) == 0
    index = sdl2.SDL_JoystickAttachVirtual(sdl2.SDL_JOYSTICK_TYPE_GAMECONTROLLER, 6, 15, 0)
    assert index >= 0, sdl2.SDL_GetError()
    handle = sdl2.SDL_JoystickOpen(index)
    state = {"index": index, "attached": True}
    yield handle, state
    sdl2.SDL_JoystickClose(handle)
    if state["attached"]:
        sdl2.SDL_JoystickDetachVirtual(index)
    sdl2.SDL_QuitSubSystem(sdl2.SDL_INIT_JOYSTICK)


def test_axes_and_buttons_round_trip(virtual_pad):
    from player.puppet.gamepad_input import GamepadInput

    handle, state = virtual_pad
    pad = GamepadInput(state["index"], ["gamepad:axis/0", "gamepad:axis/1", "gamepad:button/3"])
    try:
        assert "Virtual" in pad.device_name
        for raw, expected in ((-32768, -1.0), (-16384, -16384 / 32767), (0, 0.0), (32767, 1.0)):
            sdl2.SDL_JoystickSetVirtualAxis(handle, 0, raw)
            sdl2.SDL_JoystickSetVirtualAxis(handle, 1, -raw if raw > -32768 else 32767)
            sdl2.SDL_JoystickSetVirtualButton(handle, 3, 1 if raw > 0 else 0)
            events = {e.address: e.values[0] for e in pad.poll()}
            assert events["gamepad:axis/0"] == pytest.approx(expected)
            assert events["gamepad:button/3"] == (1.0 if raw > 0 else 0.0)
    finally:
        pad.close()


def test_missing_pad_is_bad_input():
    from player.errors import InputError
    from player.puppet.gamepad_input import GamepadInput

    with pytest.raises(InputError, match="no gamepad with index 7"):
        GamepadInput(7, ["gamepad:axis/0"])


def test_stick_drives_a_joint_and_unplugging_is_a_loss(virtual_pad):
    from player.puppet.gamepad_input import GamepadInput

    handle, state = virtual_pad
    rig = parse_rig(
        {
            "version": 1,
            "inputs": {"gamepad": {"index": state["index"]}},
            "channels": {
                "j0": {"source": "gamepad:axis/0", "to": [-40, 40], "filter": "none", "on_loss": "home"}
            },
        },
        "<test>",
    )
    robot = make_robot(3)
    clock = FakeClock()
    pad = GamepadInput(state["index"], ["gamepad:axis/0"])
    sdl2.SDL_JoystickSetVirtualAxis(handle, 0, 16384)

    def unplug_at_2s(loop):
        if state["attached"] and loop.t >= 2.0:
            sdl2.SDL_JoystickDetachVirtual(state["index"])
            state["attached"] = False

    loop = PuppetRun(
        rig, robot, LagServo(robot, 0.01), clock, [pad], PuppetOptions(duration=4.0), on_tick=unplug_at_2s
    )
    try:
        summary = loop.run()
    finally:
        pad.close()
    times = loop.telemetry.times
    q = [c[0] for c in loop.telemetry.commands]
    assert math.degrees(q[times.index(pytest.approx(1.9))]) == pytest.approx(40 * 16384 / 32767, abs=1e-6)
    assert q[-1] == pytest.approx(0.0, abs=1e-9)  # on_loss home
    assert summary.channels[0].losses == 1
