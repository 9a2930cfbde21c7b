"""The files that ship with the player (robots, animations, rigs), found by name from any folder.

They live in ``configs/`` of the repository and install as the package ``player.configs``; a name such as
``wave`` or ``sim_arm.yaml`` stands for the shipped file when no file of that name exists where it is asked for.
"""

from __future__ import annotations

import os
from pathlib import Path

from player.errors import InputError
from player.robot import configs_dir

#: Kind of file -> its folder under ``configs/``.
KINDS = {"animation": "animations", "robot": "robots", "rig": "rigs"}


def shipped_files(kind: str) -> dict[str, Path]:
    """The shipped files of one kind (``animation``, ``robot`` or ``rig``) by name (file stem), sorted."""
    folder = configs_dir() / KINDS[kind]
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def resolve(text: str, kind: str) -> str:
    """The file ``text`` names: itself when it exists or is a path, else the shipped file of that name.

    Raises:
        InputError: ``text`` is a bare name that is neither a file here nor a shipped file (the message lists
            the shipped names).
    """
    if os.path.exists(text) or os.sep in text or (os.altsep and os.altsep in text):
        return text
    shipped = shipped_files(kind)
    name = text[: -len(".yaml")] if text.endswith(".yaml") else text
    if name in shipped:
        return str(shipped[name])
    raise InputError(
        f"file not found, and no shipped {kind} has that name; shipped {KINDS[kind]}: {', '.join(shipped)} "
        "(`player list` shows them with their paths)",
        source=text,
    )
