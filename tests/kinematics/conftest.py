"""Helpers shared by the kinematics tests: an FK oracle on its own MjData and FK-made pose documents."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

ROBOTS = Path(__file__).parent / "robots"


class SiteFK:
    """Forward kinematics of a site for the robot's joint vector, on its own MjData (not the solver's).

    Args:
        model: The MuJoCo model.
        robot: The robot description (its joint order is the input order).
        site: The site name.
        qpos: The whole model qpos to start from (a floating base's pose); qpos0 when omitted.
    """

    def __init__(self, model, robot, site, qpos=None):
        self.model = model
        self.data = mujoco.MjData(model)
        if qpos is not None:
            self.data.qpos[:] = qpos
        self.site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
        self.adr = [
            int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)])
            for n in robot.joint_names
        ]

    def __call__(self, q):
        """(position, scipy Rotation) of the site."""
        self.data.qpos[self.adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.site_xpos[self.site].copy(), Rotation.from_matrix(
            self.data.site_xmat[self.site].reshape(3, 3)
        )


def pose_keys(fk, joint_keys, times):
    keys = []
    for t, q in zip(times, joint_keys, strict=True):
        pos, rot = fk(q)
        x, y, z, w = rot.as_quat()
        keys.append(
            {"t": float(t), "position": pos.tolist(), "quat": [float(w), float(x), float(y), float(z)]}
        )
    return keys


def rotation(quat_wxyz):
    w, x, y, z = quat_wxyz
    return Rotation.from_quat([x, y, z, w])


def smooth_joint_path(rng, lower, upper, amplitude=(0.1, 0.6), near_limit=None, margin_deg=1.0, duration=2.0):
    """A smooth random joint path within the limits: centre + amplitude * (three slow sines) normalised to +-1.

    ``near_limit = (joint index, side)`` swings that joint to within ``margin_deg`` of its upper (+1) or lower
    (-1) limit (the normalisation is over ``[0, duration]``, so the path does get there). Returns ``q(t)`` (rad).
    """
    n = len(lower)
    margin = np.radians(margin_deg)
    amp = np.minimum(rng.uniform(*amplitude, n), (upper - lower) / 2 - margin)
    centre = rng.uniform(lower + amp + margin, upper - amp - margin)
    if near_limit is not None:
        j, side = near_limit
        edge = (upper[j] if side > 0 else lower[j]) - side * margin
        centre[j] = edge - side * amp[j]
    freqs = rng.uniform(0.2, 0.6, (n, 3))
    phases = rng.uniform(0, 2 * np.pi, (n, 3))
    grid = np.linspace(0.0, duration, 2001)
    waves = np.sin(2 * np.pi * freqs[None] * grid[:, None, None] + phases[None]).sum(axis=2)
    peak = np.where(waves.max(axis=0) >= -waves.min(axis=0), waves.max(axis=0), waves.min(axis=0))
    if near_limit is not None and np.sign(peak[near_limit[0]]) != near_limit[1]:
        phases[near_limit[0]] += np.pi  # negate that joint's wave, so its extreme is on the limit's side
    scale = 1.0 / np.abs(peak)

    def q(t):
        return centre + amp * scale * np.sin(2 * np.pi * freqs * t + phases).sum(axis=1)

    return q
