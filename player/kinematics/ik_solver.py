"""Inverse kinematics of one MJCF site: damped least squares on MuJoCo's site Jacobian.

The solver moves only the joints on the kinematic chain of the site (found by walking from the site's body to the
world); every other joint cannot move the site and is left alone. Each iteration is one Levenberg-Marquardt step
on the weighted 6-D pose error (damped least squares [1] with the damping of Sugihara [2])::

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

from player.errors import KinematicsError, UnknownNameError
from player.kinematics.mjcf import load_model, site_names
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
        # Working memory, allocated once. The chain's dofs are usually the model's first n: then the Jacobian
        # is used in place, otherwise its chain columns are gathered into _jc.
        self._jac = np.zeros((6, m.nv))
        self._gather = not np.array_equal(self._dof_index, np.arange(m.nv))
        self._jc = np.zeros((6, n)) if self._gather else self._jac
        self._w2 = np.array([1.0, 1.0, 1.0, *([self.orientation_weight**2] * 3)])
        self._e = np.zeros(6)
        self._we = np.zeros(6)
        self._a = np.zeros((n, n))
        self._a_flat = self._a.reshape(-1)
        self._eye_flat = np.eye(n).reshape(-1)
        self._b = np.zeros(n)
        self._dq = np.zeros(n)
        self._target_pos = np.zeros(3)
        self._target_quat = np.zeros(4)
        self._quat = np.zeros(4)
        self._quat_inv = np.zeros(4)
        self._quat_err = np.zeros(4)
        self._site_xpos = self.data.site_xpos[self._site_id]
        self._site_xmat = self.data.site_xmat[self._site_id]
        self._lower_list = self.lower.tolist()
        self._upper_list = self.upper.tolist()
        self._home_list = self.home.tolist()
        self._qpos_slice = (
            slice(int(self._qpos_index[0]), int(self._qpos_index[0]) + n)
            if np.array_equal(self._qpos_index, np.arange(self._qpos_index[0], self._qpos_index[0] + n))
            else self._qpos_index
        )

    def forward(self, q: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics: the site's (position (m), quat_wxyz) in the world frame for chain positions ``q``."""
        self.data.qpos[self._qpos_index] = q
        mujoco.mj_kinematics(self.model, self.data)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self._site_xmat)
        return self._site_xpos.copy(), quat

    def solve(
        self,
        position: Sequence[float],
        quat_wxyz: Sequence[float],
        initial: Sequence[float] | np.ndarray | None = None,
        *,
        max_iterations: int | None = None,
        min_iterations: int = 0,
    ) -> IKResult:
        """Find chain joint positions placing the site at ``position`` (m) with orientation ``quat_wxyz``.

        Args:
            position: Target position in the world frame (m).
            quat_wxyz: Target orientation (unit quaternion, w first); either sign.
            initial: Start configuration (the previous solution for a warm start); home when omitted. Clipped
                to the limits.
            max_iterations: Overrides the solver's iteration cap for this call.
            min_iterations: Steps to take even when ``initial`` is already within tolerance. One step from a
                warm start lands far inside the tolerance (the convergence is quadratic), so a stream of solves
                with ``min_iterations=1`` is smooth instead of a staircase of tolerance-sized steps.

        Returns:
            The best configuration found (within the limits), its errors and whether it converged.
        """
        m, d, sid = self.model, self.data, self._site_id
        cap = self.max_iterations if max_iterations is None else max_iterations
        e, we, jac, jc, a, b, dq = self._e, self._we, self._jac, self._jc, self._a, self._b, self._dq
        a_flat, eye_flat, w2 = self._a_flat, self._eye_flat, self._w2
        target_pos, target_quat = self._target_pos, self._target_quat
        quat, quat_inv, quat_err = self._quat, self._quat_inv, self._quat_err
        site_xpos, site_xmat = self._site_xpos, self._site_xmat
        lower, upper = self._lower_list, self._upper_list
        qpos, qslice, didx, gather = d.qpos, self._qpos_slice, self._dof_index, self._gather
        target_pos[:] = position
        target_quat[:] = quat_wxyz
        mujoco.mju_normalize4(target_quat)
        q = [
            lo if v < lo else hi if v > hi else v
            for v, lo, hi in zip(self._home_list if initial is None else initial, lower, upper, strict=True)
        ]
        n = len(q)
        e_pos, e_rot = e[:3], e[3:]
        w_rot2 = w2[3]
        tol_p2, tol_o2 = self.position_tolerance**2, self.orientation_tolerance**2
        damping, max_step = self.damping, self.max_step
        best_q = q
        best_cost = best_p2 = best_o2 = math.inf
        stalled = 0
        iterations = 0
        while True:
            qpos[qslice] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mju_sub3(e_pos, target_pos, site_xpos)
            mujoco.mju_mat2Quat(quat, site_xmat)
            mujoco.mju_negQuat(quat_inv, quat)
            mujoco.mju_mulQuat(quat_err, target_quat, quat_inv)
            mujoco.mju_quat2Vel(e_rot, quat_err, 1.0)
            p2 = mujoco.mju_dot3(e_pos, e_pos)
            o2 = mujoco.mju_dot3(e_rot, e_rot)
            cost = p2 + w_rot2 * o2
            if cost < best_cost:
                # A real improvement resets the stall counter; tiny ones (< 2 %) do not.
                stalled = 0 if cost < 0.98 * best_cost else stalled + 1
                best_cost, best_p2, best_o2, best_q = cost, p2, o2, q
            else:
                stalled += 1
            if (
                (p2 <= tol_p2 and o2 <= tol_o2 and iterations >= min_iterations)
                or iterations >= cap
                or stalled >= 5
            ):
                break
            iterations += 1
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, jac[:3], jac[3:], sid)
            if gather:
                np.take(jac, didx, axis=1, out=jc)
            # Normal equations of the weighted problem: (J^T W J + lambda I) dq = J^T W e.
            np.multiply(e, w2, out=we)
            lam = damping + 0.5 * cost
            self._solve_step(jc, w2, we, a, a_flat, eye_flat, b, dq, lam)
            step = dq.tolist()
            blocked = [
                i
                for i in range(n)
                if (q[i] <= lower[i] and step[i] < 0.0) or (q[i] >= upper[i] and step[i] > 0.0)
            ]
            if blocked:
                # Active set: drop the joints held at a limit from the least-squares problem and solve again.
                jc[:, blocked] = 0.0
                self._solve_step(jc, w2, we, a, a_flat, eye_flat, b, dq, lam)
                step = dq.tolist()
                for i in blocked:
                    step[i] = 0.0
            norm = math.sqrt(sum(s * s for s in step))
            scale = max_step / norm if norm > max_step else 1.0
            q = [
                lo if v < lo else hi if v > hi else v
                for v, lo, hi in zip(
                    (qi + scale * si for qi, si in zip(q, step, strict=True)), lower, upper, strict=True
                )
            ]
        converged = best_p2 <= tol_p2 and best_o2 <= tol_o2
        return IKResult(tuple(best_q), math.sqrt(best_p2), math.sqrt(best_o2), converged, iterations)

    @staticmethod
    def _solve_step(
        jc: np.ndarray,
        w2: np.ndarray,
        we: np.ndarray,
        a: np.ndarray,
        a_flat: np.ndarray,
        eye_flat: np.ndarray,
        b: np.ndarray,
        dq: np.ndarray,
        lam: float,
    ) -> None:
        """Solve ``(J^T W J + lam I) dq = J^T W e`` (``w2`` = diag W) by Cholesky (MuJoCo's dense routines: no allocation)."""
        mujoco.mju_sqrMatTD(a, jc, w2)
        mujoco.mju_addToScl(a_flat, eye_flat, lam)
        mujoco.mju_mulMatTVec(b, jc, we)
        mujoco.mju_cholFactor(a, 0.0)
        mujoco.mju_cholSolve(dq, a, b)


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array
