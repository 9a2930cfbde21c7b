"""Inverse kinematics of one MJCF site: damped least squares on MuJoCo's site Jacobian.

The solver moves only the joints on the kinematic chain of the site (found by walking from the site's body to the
world); every other joint cannot move the site and is left alone. Each iteration is one Levenberg-Marquardt step
on the weighted 6-D pose error ([1], eq. 13, with the damping of Sugihara [2])::

    e   = [p* - p ; w * log(q* q^-1)]          (world frame; w in metres per radian)
    dq  = (J^T J + lambda I)^-1 J^T e,        J = [J_p ; w * J_r] restricted to the chain's dofs
    lambda = lambda_0 + e^T e / 2             (large far from the target, vanishing near it: fast final convergence)

Joint limits are respected by box projection with an active set: a joint at a limit whose step points outward
is frozen (its column removed) and the step recomputed; the result is clipped to the limits.

[1] S. R. Buss, "Introduction to inverse kinematics with Jacobian transpose, pseudoinverse and damped least
    squares methods", 2004.  [2] T. Sugihara, "Solvability-unconcerned inverse kinematics by the
    Levenberg-Marquardt method", IEEE T-RO 27(5), 2011.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from player.errors import KinematicsError, RobotConfigError, UnknownNameError
from player.robot import Robot

#: Default tolerances: 0.5 mm and 0.1 degree.
POSITION_TOLERANCE = 5e-4
ORIENTATION_TOLERANCE = math.radians(0.1)

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


class IKResult(NamedTuple):
    """The outcome of one solve.

    Attributes:
        q: Chain joint positions (rad, or m for slide joints), in :attr:`IKSolver.joint_names` order; always within
            the joint limits. The best configuration found even when not converged.
        position_error: Distance between the site and the target position (m).
        orientation_error: Angle between the site and the target orientation (rad).
        converged: Both errors are within the solver's tolerances.
        iterations: Number of Jacobian steps taken.
    """

    q: tuple[float, ...]
    position_error: float
    orientation_error: float
    converged: bool
    iterations: int


def load_model(robot: Robot) -> mujoco.MjModel:
    """Load the robot's MJCF model, re-raising MuJoCo's errors as :class:`RobotConfigError`."""
    try:
        return mujoco.MjModel.from_xml_path(str(robot.model_path))
    except ValueError as exc:
        raise RobotConfigError(f"cannot load the MJCF model: {exc}", source=str(robot.model_path)) from exc


def site_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """Names of every named site of ``model``."""
    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(model.nsite))
    return tuple(n for n in names if n)


def chain_joint_names(model: mujoco.MjModel, robot: Robot, site: str) -> tuple[str, ...]:
    """The robot joints that move ``site``, in robot joint order.

    Raises:
        UnknownNameError: ``site`` is not a site of the model (the message lists the known sites).
        KinematicsError: The chain holds a ball or free joint, or a joint the robot description does not drive.
    """
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if site_id < 0:
        raise UnknownNameError("site", site, site_names(model), source=str(robot.model_path))
    found: set[str] = set()
    body = int(model.site_bodyid[site_id])
    while body > 0:
        for j in range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body]):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint #{j}"
            if int(model.jnt_type[j]) not in (_HINGE, _SLIDE):
                raise KinematicsError(
                    f"site {site!r}: joint {name!r} is a ball or free joint; IK needs 1-dof joints"
                )
            if name not in robot.joint_names:
                raise KinematicsError(
                    f"site {site!r}: joint {name!r} moves the site but is not in the robot description "
                    f"{robot.source} (joints: {', '.join(robot.joint_names)})"
                )
            found.add(name)
        body = int(model.body_parentid[body])
    if not found:
        raise KinematicsError(f"site {site!r} is not moved by any joint")
    return tuple(n for n in robot.joint_names if n in found)


class IKSolver:
    """Damped-least-squares IK for one site of a robot's MJCF model.

    Owns its own ``MjData``; allocates every working array once, so :meth:`solve` allocates almost nothing.

    Args:
        robot: The robot description (joint limits come from it: the limits the safety layer enforces).
        site: Name of the MJCF site to place.
        model: An already loaded model of ``robot`` (loaded from ``robot.model_path`` when omitted).
        position_tolerance: Converged when the position error is at most this (m).
        orientation_tolerance: ... and the orientation error at most this (rad).
        orientation_weight: Metres of position error one radian of orientation error is worth; the default makes
            the two tolerances equal in the weighted norm.
        max_iterations: Iteration cap for a warm-started solve.
        damping: The constant part ``lambda_0`` of the Levenberg-Marquardt damping (m^2).
        max_step: Largest joint change per iteration (rad); larger steps are scaled down.

    Raises:
        UnknownNameError: ``site`` is not in the model.
        KinematicsError: The site's chain cannot be solved (see :func:`chain_joint_names`).
    """

    def __init__(
        self,
        robot: Robot,
        site: str,
        *,
        model: mujoco.MjModel | None = None,
        position_tolerance: float = POSITION_TOLERANCE,
        orientation_tolerance: float = ORIENTATION_TOLERANCE,
        orientation_weight: float | None = None,
        max_iterations: int = 50,
        damping: float = 1e-6,
        max_step: float = 0.5,
    ) -> None:
        self.model = model if model is not None else load_model(robot)
        self.robot = robot
        self.site = site
        self.joint_names = chain_joint_names(self.model, robot, site)
        self.position_tolerance = float(position_tolerance)
        self.orientation_tolerance = float(orientation_tolerance)
        if orientation_weight is None:
            orientation_weight = position_tolerance / orientation_tolerance
        self.orientation_weight = float(orientation_weight)
        self.max_iterations = int(max_iterations)
        self.damping = float(damping)
        self.max_step = float(max_step)

        m = self.model
        self._site_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.joint_names]
        self._qpos_index = np.array([m.jnt_qposadr[j] for j in ids], dtype=np.intp)
        self._dof_index = np.array([m.jnt_dofadr[j] for j in ids], dtype=np.intp)
        specs = [robot.joint(n) for n in self.joint_names]
        self.lower = _readonly(np.array([s.lower for s in specs]))
        self.upper = _readonly(np.array([s.upper for s in specs]))
        self.home = _readonly(np.array([s.home for s in specs]))

        self.data = mujoco.MjData(m)
        n = len(ids)
        self._n = n
        self._jac = np.zeros((6, m.nv))
        self._jw = np.zeros((6, n))
        self._weights = np.array([1.0, 1.0, 1.0, *([self.orientation_weight] * 3)]).reshape(6, 1)
        self._e = np.zeros(6)
        self._ew = np.zeros(6)
        self._a = np.zeros((n, n))
        self._b = np.zeros(n)
        self._dq = np.zeros(n)
        self._q = np.zeros(n)
        self._best = np.zeros(n)
        self._target_pos = np.zeros(3)
        self._target_quat = np.zeros(4)
        self._quat = np.zeros(4)
        self._quat_inv = np.zeros(4)
        self._quat_err = np.zeros(4)
        self._diag = np.arange(n) * (n + 1)

    def forward(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics: the site's (position (m), quat_wxyz) in the world frame for chain positions ``q``."""
        self.data.qpos[self._qpos_index] = q
        mujoco.mj_kinematics(self.model, self.data)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self._site_id])
        return self.data.site_xpos[self._site_id].copy(), quat

    def solve(
        self,
        position: Sequence[float],
        quat_wxyz: Sequence[float],
        initial: Sequence[float] | None = None,
        *,
        max_iterations: int | None = None,
    ) -> IKResult:
        """Find chain joint positions placing the site at ``position`` (m) with orientation ``quat_wxyz``.

        Args:
            position: Target position in the world frame (m).
            quat_wxyz: Target orientation (unit quaternion, w first); either sign.
            initial: Start configuration (the previous solution for a warm start); home when omitted. Clipped
                to the limits.
            max_iterations: Overrides the solver's iteration cap for this call.

        Returns:
            The best configuration found (within the limits), its errors and whether it converged.
        """
        m, d, sid = self.model, self.data, self._site_id
        cap = self.max_iterations if max_iterations is None else max_iterations
        q, dq, e, ew, jw, jac, a, b = (
            self._q,
            self._dq,
            self._e,
            self._ew,
            self._jw,
            self._jac,
            self._a,
            self._b,
        )
        self._target_pos[:] = position
        self._target_quat[:] = quat_wxyz
        mujoco.mju_normalize4(self._target_quat)
        np.clip(self.home if initial is None else initial, self.lower, self.upper, out=q)
        qpos, qidx, didx = d.qpos, self._qpos_index, self._dof_index
        site_xpos, site_xmat = d.site_xpos[sid], d.site_xmat[sid]
        e_pos, e_rot = e[:3], e[3:]
        weights, w_rot = self._weights, self.orientation_weight
        tol_p2, tol_o2 = self.position_tolerance**2, self.orientation_tolerance**2
        best_cost = math.inf
        best_p2 = best_o2 = math.inf
        stalled = 0
        iterations = 0
        while True:
            qpos[qidx] = q
            mujoco.mj_kinematics(m, d)
            np.subtract(self._target_pos, site_xpos, out=e_pos)
            mujoco.mju_mat2Quat(self._quat, site_xmat)
            mujoco.mju_negQuat(self._quat_inv, self._quat)
            mujoco.mju_mulQuat(self._quat_err, self._target_quat, self._quat_inv)
            mujoco.mju_quat2Vel(e_rot, self._quat_err, 1.0)
            p2 = float(e_pos @ e_pos)
            o2 = float(e_rot @ e_rot)
            cost = p2 + w_rot * w_rot * o2
            if cost < best_cost:
                # A real improvement resets the stall counter; tiny ones (< 1 %) do not.
                stalled = 0 if cost < 0.98 * best_cost else stalled + 1
                best_cost, best_p2, best_o2 = cost, p2, o2
                self._best[:] = q
            else:
                stalled += 1
            if (p2 <= tol_p2 and o2 <= tol_o2) or iterations >= cap or stalled >= 5:
                break
            iterations += 1
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, jac[:3], jac[3:], sid)
            np.multiply(jac[:, didx], weights, out=jw)
            np.multiply(e, weights[:, 0], out=ew)
            lam = self.damping + 0.5 * cost
            self._step(jw, ew, a, b, dq, lam, q)
            q += dq
            np.clip(q, self.lower, self.upper, out=q)
        converged = best_p2 <= tol_p2 and best_o2 <= tol_o2
        return IKResult(
            tuple(self._best.tolist()), math.sqrt(best_p2), math.sqrt(best_o2), converged, iterations
        )

    def _step(
        self,
        jw: np.ndarray,
        ew: np.ndarray,
        a: np.ndarray,
        b: np.ndarray,
        dq: np.ndarray,
        lam: float,
        q: np.ndarray,
    ) -> None:
        """Levenberg-Marquardt step into ``dq``, freezing joints whose step would push past a limit."""
        np.dot(jw.T, jw, out=a)
        a.flat[self._diag] += lam
        np.dot(jw.T, ew, out=b)
        dq[:] = np.linalg.solve(a, b)
        blocked = ((q <= self.lower) & (dq < 0.0)) | ((q >= self.upper) & (dq > 0.0))
        if blocked.any():
            # Active set: drop the blocked joints from the least-squares problem and solve again.
            jw[:, blocked] = 0.0
            np.dot(jw.T, jw, out=a)
            a.flat[self._diag] += lam
            np.dot(jw.T, ew, out=b)
            dq[:] = np.linalg.solve(a, b)
            dq[blocked] = 0.0
        largest = float(np.max(np.abs(dq)))
        if largest > self.max_step:
            dq *= self.max_step / largest


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array
