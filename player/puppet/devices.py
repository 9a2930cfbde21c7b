"""Open the inputs a rig declares; each device library is imported only when its input is used."""

from __future__ import annotations

from contextlib import ExitStack

from player.errors import InputError, UnknownNameError
from player.puppet.input_event import InputSource
from player.puppet.rig import Rig


def open_inputs(rig: Rig, stack: ExitStack) -> list[InputSource]:
    """Open every input the rig declares and register its close on ``stack``.

    Raises:
        InputError: A port cannot be bound or a device is missing.
        NotSupportedError: The library an input needs is not installed, or the input is not built yet.
    """
    opened: list[InputSource] = []
    for kind, settings in rig.inputs.items():
        source: InputSource
        if kind == "osc":
            from player.puppet.osc_input import OscInput

            source = OscInput(
                int(settings.get("port", 9000)), str(settings.get("host", "127.0.0.1")), source=rig.source
            )
        elif kind == "midi":
            from player.puppet.midi_input import MidiInput

            wanted = [c.source.address for c in rig.channels if c.source.kind == "midi"]
            source = MidiInput(
                port=settings.get("port"), virtual=settings.get("virtual"), wanted=wanted, source=rig.source
            )
        elif kind == "gamepad":
            from player.puppet.gamepad_input import GamepadInput

            wanted = [c.source.address for c in rig.channels if c.source.kind == "gamepad"]
            source = GamepadInput(int(settings.get("index", 0)), wanted, source=rig.source)
        elif kind == "leader":
            from player.backends.registry import create_backend
            from player.puppet.leader_input import LeaderInput, leader_robot_path
            from player.robot import load_robot

            robot_path = leader_robot_path(rig.source, str(settings["robot"]))
            if not robot_path.is_file():
                raise InputError(
                    f"the leader's robot file {robot_path} does not exist (a path relative to the rig's folder)",
                    source=rig.source,
                    field="inputs.leader.robot",
                )
            leader = load_robot(robot_path)
            for channel in rig.channels:  # before the leader's bus is opened
                name = channel.source.address.split(":", 1)[1]
                if channel.source.kind == "leader" and name not in leader.joint_names:
                    raise UnknownNameError(
                        f"joint of the leader ({leader.source})",
                        name,
                        leader.joint_names,
                        source=rig.source,
                        field=f"channels.{channel.joint}.source",
                    )
            backend = create_backend(
                "dynamixel", leader, port=str(settings["port"]), baud=settings.get("baud")
            )
            leading = [c for c in rig.channels if c.source.kind == "leader"]
            joints = [c.source.address.split(":", 1)[1] for c in leading]
            try:
                source = LeaderInput(backend, joints, [c.unit_scale for c in leading])
            except InputError as exc:
                if exc.source != str(settings["port"]):
                    raise
                # The port's own message (no such device, not a serial port), told as the rig's setting.
                raise InputError(
                    f"{exc.source}: {exc.problem}", source=rig.source, field="inputs.leader.port"
                ) from None
        else:
            from player.errors import NotSupportedError

            raise NotSupportedError(
                f"input {kind!r} is not available in this version",
            )
        stack.callback(source.close)
        opened.append(source)
    return opened
