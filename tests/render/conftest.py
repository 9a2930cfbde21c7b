"""Fixtures for the render tests: a short animation with holds and a move, and an independent reference render."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from player.kinematics import load_model
from player.render.offscreen import bound_infinite_planes
from player.render.presets import RenderPreset
from player.robot import Robot, load_robot

#: 2 s: every joint holds until 0.7 s, base and elbow move until 1.3 s, then everything holds.
HOLD_MOVE_HOLD = """\
version: 1
units: deg
tracks:
  base: {keys: [[0, 0], [0.7, 0], [1.3, 40], [2.0, 40]]}
  elbow: {keys: [[0, 75], [0.7, 75], [1.3, 50], [2.0, 50]]}
"""


@pytest.fixture
def hold_move_hold(tmp_path: Path) -> Path:
    path = tmp_path / "hold_move_hold.yaml"
    path.write_text(HOLD_MOVE_HOLD)
    return path


@pytest.fixture(scope="session")
def sim_arm() -> Robot:
    return load_robot(None)


def green_pixels(rgb: np.ndarray) -> int:
    """Pixels of the ghost's mint green: nothing else in the scene (blue sky, blue floor, grey arm) is green."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return int(np.count_nonzero((g > r + 60) & (g > b + 30)))


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a.astype(float) - b.astype(float)) ** 2))
    return float("inf") if mse == 0 else 10 * np.log10(255.0**2 / mse)


class ReferenceRender:
    """MuJoCo's own ``mujoco.Renderer`` at a joint state: the oracle our renderer is compared with."""

    def __init__(self, robot: Robot, preset: RenderPreset) -> None:
        from player.render.gl_context import open_gl_context

        open_gl_context(8, 8).context.free()  # sets PyOpenGL's platform up the way the renderer does
        import mujoco.egl  # noqa: F401
        from mujoco.rendering.classic import gl_context

        self.model = load_model(robot)
        self.model.vis.quality.offsamples = preset.offsamples
        self.model.vis.quality.shadowsize = preset.shadowsize
        self.model.vis.quality.numslices = preset.numslices
        self.model.vis.quality.numstacks = preset.numstacks
        self.model.vis.quality.numquads = preset.numquads
        bound_infinite_planes(self.model)
        previous = getattr(gl_context, "GLContext", None)
        gl_context.GLContext = mujoco.egl.GLContext  # MuJoCo chose its class at import, from MUJOCO_GL
        try:
            self.renderer = mujoco.Renderer(self.model, preset.height, preset.width)
        finally:
            gl_context.GLContext = previous
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = preset.shadows
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = preset.reflection
        self.data = mujoco.MjData(self.model)
        self.adr = [
            self.model.jnt_qposadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in robot.joint_names
        ]

    def __call__(self, positions: np.ndarray, camera: str = "front") -> np.ndarray:
        self.data.qpos[self.adr] = positions
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, camera=camera)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


@pytest.fixture
def reference_render():
    made: list[ReferenceRender] = []

    def make(robot: Robot, preset: RenderPreset) -> ReferenceRender:
        made.append(ReferenceRender(robot, preset))
        return made[-1]

    yield make
    for reference in made:
        reference.close()
