"""A free camera that keeps the whole motion in frame: the bounding sphere of the robot over the sampled poses.

MuJoCo's default free camera frames the model's extent at ``qpos0``; a raised arm (a WidowX reaching up) then
leaves the frame. :func:`frame_reach` instead bounds every geom of every body but the world (infinite planes
aside) over poses sampled from the run, and backs the camera off until that sphere fits the vertical field of
view (the narrower one at a landscape aspect), looking from MuJoCo's default azimuth and elevation.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

__all__ = ["MAX_FRAMING_POSES", "frame_reach", "reach_sphere"]

#: The most poses sampled from a run to bound it (evenly spread; each costs one forward kinematics).
MAX_FRAMING_POSES = 120
#: Room around the sphere, as a fraction of the distance that would just fit it.
_MARGIN = 1.1
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)


def reach_sphere(
    model: mujoco.MjModel, qpos_addresses: np.ndarray, positions: np.ndarray
) -> tuple[np.ndarray, float]:
    """Centre (m, world) and radius (m) of a sphere holding every geom over the poses ``positions``.

    Args:
        model: The model.
        qpos_addresses: The qpos index of each column of ``positions``.
        positions: ``(n, joints)`` joint positions (rad, m); at most :data:`MAX_FRAMING_POSES` evenly spread
            rows are used.
    """
    rows = np.asarray(positions, dtype=float).reshape(-1, len(qpos_addresses))
    if len(rows) > MAX_FRAMING_POSES:
        rows = rows[np.linspace(0, len(rows) - 1, MAX_FRAMING_POSES).round().astype(int)]
    geoms = np.array(
        [g for g in range(model.ngeom) if model.geom_bodyid[g] > 0 and int(model.geom_type[g]) != _PLANE],
        dtype=int,
    )
    data = mujoco.MjData(model)
    if geoms.size == 0 or len(rows) == 0:
        mujoco.mj_kinematics(model, data)
        return np.asarray(model.stat.center, dtype=float).copy(), float(model.stat.extent)
    radius = model.geom_rbound[geoms]
    centres = []
    for row in rows:
        data.qpos[qpos_addresses] = row
        mujoco.mj_kinematics(model, data)
        centres.append(data.geom_xpos[geoms].copy())
    points = np.concatenate(centres)
    radii = np.tile(radius, len(rows))
    low = (points - radii[:, None]).min(axis=0)
    high = (points + radii[:, None]).max(axis=0)
    centre = (low + high) / 2.0
    reach = float(np.max(np.linalg.norm(points - centre, axis=1) + radii))
    return centre, reach


def frame_reach(
    model: mujoco.MjModel, qpos_addresses: np.ndarray, positions: np.ndarray, camera: mujoco.MjvCamera
) -> None:
    """Point the free ``camera`` at the sphere of :func:`reach_sphere`, far enough back to see all of it."""
    centre, radius = reach_sphere(model, qpos_addresses, positions)
    mujoco.mjv_defaultFreeCamera(model, camera)  # MuJoCo's azimuth and elevation
    half_fov = math.radians(float(model.vis.global_.fovy)) / 2.0
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = centre
    camera.distance = _MARGIN * radius / math.sin(half_fov)
