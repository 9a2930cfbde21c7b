"""OffscreenRenderer: draws the robot's own MJCF at a joint state, headless, with an optional ghost pose.

The renderer never steps physics. A frame is a *state*: the measured joint positions pose the solid arm, and the
commanded positions, when given, pose a second copy of the moving geometry drawn translucent (the ghost). The
same path serves a simulated run and a run recorded on servos.

The ghost follows MuJoCo's recipe for extra states in one scene (``doc/programming/visualization.rst``,
``mjv_addGeoms``): after ``mjv_updateScene`` for the measured state, the geoms of a second ``MjData`` are appended
in the dynamic category only, so the floor and the fixed base are not drawn twice, and recoloured. Both states
get ``mj_kinematics``, ``mj_comPos`` and ``mj_camlight``: a camera that tracks a body needs the last two, or it
renders from the origin (``shared/reference/preview.md`` section 1.3).
"""

from __future__ import annotations

from collections.abc import Sequence
from types import TracebackType

import mujoco
import numpy as np

from player.errors import RobotConfigError, UnknownOptionError
from player.render.framing import frame_reach
from player.render.gl_context import open_gl_context
from player.render.presets import RenderPreset

__all__ = ["FREE_CAMERA", "GHOST_RGBA", "OffscreenRenderer", "bound_infinite_planes", "camera_names"]

#: The ghost's colour: a translucent mint green, which neither the blue sky, the floor nor the grey arm has.
GHOST_RGBA = (0.2, 1.0, 0.45, 0.4)
#: The camera name that asks for MuJoCo's free camera (the model's default view).
FREE_CAMERA = "free"
#: The camera used when none is named and the model has it (``sim/scene.xml`` does).
DEFAULT_CAMERA = "front"
#: An infinite floor is drawn this many model extents (``<statistic extent>``) wide, at least FLOOR_MIN_HALF_SIZE_M.
FLOOR_EXTENTS = 15.0
FLOOR_MIN_HALF_SIZE_M = 3.0
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
#: Joint types a robot joint may be: one qpos entry each.
_POSITION_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def camera_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """The model's named cameras, then :data:`FREE_CAMERA`."""
    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam))
    return (*(n for n in names if n), FREE_CAMERA)


class OffscreenRenderer:
    """Renders RGB frames of a model at given joint positions, in an offscreen OpenGL buffer.

    Args:
        model: The robot's MuJoCo model. Its quality settings are changed to the preset's (load a fresh one).
        joint_names: The joints, in the order of every position vector passed to :meth:`render`.
        preset: Frame size and quality.
        camera: A camera of the model, :data:`FREE_CAMERA`, or ``None`` for ``front`` when the model has it
            (the free camera otherwise).
        source: The model's file, named in errors.
        ghost_rgba: The ghost's colour and opacity.

    Raises:
        RobotConfigError: The model's offscreen buffer is smaller than the preset's frame (the message says
            which ``<visual><global>`` attributes to add), or a joint is not a hinge or slide joint of the model.
        UnknownOptionError: ``camera`` is not one of the model's cameras.
        RenderError: No offscreen OpenGL context could be created.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        joint_names: Sequence[str],
        preset: RenderPreset,
        *,
        camera: str | None = None,
        source: str | None = None,
        ghost_rgba: tuple[float, float, float, float] = GHOST_RGBA,
    ) -> None:
        self.model = model
        self.preset = preset
        self.width, self.height = preset.width, preset.height
        self.ghost_rgba = np.asarray(ghost_rgba, dtype=np.float32)
        _check_buffer(model, preset, source)
        self._qpos_adr = _qpos_addresses(model, joint_names, source)
        self._camera = _camera(model, camera, source)
        #: Whether :meth:`frame_motion` moves the camera: no camera was named and the model has no ``front``.
        self.frames_motion = camera is None and DEFAULT_CAMERA not in camera_names(model)
        model.vis.quality.offsamples = preset.offsamples
        model.vis.quality.shadowsize = preset.shadowsize
        model.vis.quality.numslices = preset.numslices
        model.vis.quality.numstacks = preset.numstacks
        model.vis.quality.numquads = preset.numquads
        bound_infinite_planes(model)
        self._data = mujoco.MjData(model)
        self._ghost = mujoco.MjData(model)
        self._option = mujoco.MjvOption()
        self._perturb = mujoco.MjvPerturb()
        self._scene = mujoco.MjvScene(model, maxgeom=2 * model.ngeom + 100)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = preset.shadows
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = preset.reflection
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._pixels = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._gl = open_gl_context(self.width, self.height)
        self.gl_backend = self._gl.backend
        try:
            self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        except Exception:
            self._gl.context.free()
            raise
        self._closed = False

    def frame_motion(self, positions: Sequence[Sequence[float]] | np.ndarray) -> None:
        """Keep the whole motion in frame, when no camera was named and the model has no ``front``.

        The free camera then looks at the bounding sphere of the robot over ``positions`` (``(n, joints)``, rad,
        see :mod:`player.render.framing`); otherwise nothing changes.
        """
        if self.frames_motion:
            frame_reach(self.model, self._qpos_adr, np.asarray(positions, dtype=float), self._camera)

    def render(
        self, measured: Sequence[float] | np.ndarray, ghost: Sequence[float] | np.ndarray | None = None
    ) -> np.ndarray:
        """One frame: the arm at ``measured`` (rad), and the ghost at ``ghost`` (rad) when given.

        Returns:
            A new ``(height, width, 3)`` uint8 RGB array, top row first.
        """
        if self._closed:
            raise RuntimeError("render called after close")
        model, scene = self.model, self._scene
        self._pose(self._data, measured)
        mujoco.mjv_updateScene(
            model, self._data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL.value, scene
        )
        if ghost is not None:
            self._pose(self._ghost, ghost)
            first = scene.ngeom
            mujoco.mjv_addGeoms(
                model, self._ghost, self._option, self._perturb, mujoco.mjtCatBit.mjCAT_DYNAMIC.value, scene
            )
            for i in range(first, scene.ngeom):
                geom = scene.geoms[i]
                geom.rgba[:] = self.ghost_rgba
                geom.transparent = 1
        self._gl.context.make_current()
        mujoco.mjr_render(self._rect, scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._context)
        return np.flipud(self._pixels).copy()  # OpenGL reads bottom row first

    def close(self) -> None:
        """Free the OpenGL resources. Safe to call more than once."""
        if self._closed:
            return
        self._closed = True
        self._gl.context.make_current()
        self._context.free()
        self._gl.context.free()

    def __enter__(self) -> OffscreenRenderer:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def _pose(self, data: mujoco.MjData, positions: Sequence[float] | np.ndarray) -> None:
        data.qpos[self._qpos_adr] = positions
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
        mujoco.mj_camlight(self.model, data)


def bound_infinite_planes(model: mujoco.MjModel) -> None:
    """Draw infinite planes (a zero half-size) as finite ones reaching well past the haze at the horizon.

    MuJoCo draws an infinite plane as a grid of up to 200 x 200 quads whatever its grid spacing; lit per vertex
    on llvmpipe, that floor alone cost about 15 ms a frame here, at any frame size. A plane
    :data:`FLOOR_EXTENTS` model extents wide with a coarse grid looks the same from the model's cameras, for a
    few hundred quads. Only rendering changes: this model is the renderer's own copy.
    """
    half = max(FLOOR_MIN_HALF_SIZE_M, FLOOR_EXTENTS * float(model.stat.extent))
    for geom in range(model.ngeom):
        if int(model.geom_type[geom]) != _PLANE:
            continue
        size = model.geom_size[geom]
        if size[0] <= 0 or size[1] <= 0:
            size[0] = size[0] if size[0] > 0 else half
            size[1] = size[1] if size[1] > 0 else half
            size[2] = max(float(size[2]), half / 12)


def _check_buffer(model: mujoco.MjModel, preset: RenderPreset, source: str | None) -> None:
    width, height = int(model.vis.global_.offwidth), int(model.vis.global_.offheight)
    if width >= preset.width and height >= preset.height:
        return
    raise RobotConfigError(
        f"the model's offscreen buffer is {width}x{height} pixels, the {preset.name} preset needs "
        f'{preset.width}x{preset.height}: add <visual><global offwidth="{max(width, preset.width)}" '
        f'offheight="{max(height, preset.height)}"/></visual> to the MJCF, or use a smaller preset',
        source=source,
    )


def _qpos_addresses(model: mujoco.MjModel, joint_names: Sequence[str], source: str | None) -> np.ndarray:
    addresses = []
    for name in joint_names:
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint < 0 or int(model.jnt_type[joint]) not in _POSITION_JOINTS:
            raise RobotConfigError(f"no hinge or slide joint named {name!r} in the model", source=source)
        addresses.append(int(model.jnt_qposadr[joint]))
    return np.asarray(addresses, dtype=int)


def _camera(model: mujoco.MjModel, name: str | None, source: str | None) -> mujoco.MjvCamera:
    camera = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, camera)
    if name is None:
        name = DEFAULT_CAMERA if DEFAULT_CAMERA in camera_names(model) else FREE_CAMERA
    if name == FREE_CAMERA:
        return camera
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    if index < 0:
        raise UnknownOptionError("camera", name, camera_names(model), source=source, field="camera")
    camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
    camera.fixedcamid = index
    return camera
