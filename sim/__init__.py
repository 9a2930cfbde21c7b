"""The simulated arm: MJCF model, the MuJoCo simulation, the sim backend, and the bus emulator (``sim.bus``).

MuJoCo is imported by the submodules that need it (``sim.simulation``, ``sim.backend``), not here, so that
importing ``sim`` stays cheap.
"""

from __future__ import annotations

from pathlib import Path

#: The robot alone (Menagerie layout) and the scene that includes it with floor, light and camera.
ARM_XML = Path(__file__).resolve().parent / "arm.xml"
SCENE_XML = Path(__file__).resolve().parent / "scene.xml"

__all__ = ["ARM_XML", "SCENE_XML"]
