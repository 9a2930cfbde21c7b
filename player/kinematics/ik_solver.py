"""Inverse kinematics of one MJCF site: damped least squares on MuJoCo's site Jacobian.

The solver moves only the joints on the kinematic chain of the site (found by walking from the site's body to the
world); every other joint cannot move the site and is left alone. Each iteration is one Levenberg-Marquardt step
on the weighted 6-D pose error (damped least squares [1] with the damping of Sugihara [2])::

    e   = [p* - p ; w * log(q* q^-1)]          (world frame; w in metres per radian)
    dq  = (J^T J + lambda I)^-1 J^T e,        J = [J_p ; w * J_r] restricted to the chain's dofs
    lambda = lambda_0 + e^T e / 2             (large far from the target, vanishing near it: fast final convergence)

What is constrained follows the track's :class:`~player.animation.PoseConstraint`: the full pose (above), the
position only (the rotation rows get weight 0), or the position and one tool axis ``a`` (``align``): then the
rotation error is the turn taking the site's axis onto the target's, ``e_r = angle * (a x a*) / |a x a*|``, and
the rotation rows are expressed in a frame whose third axis is the site's ``a``, whose row gets weight 0 (the turn
about the axis is free). Weights scale the rows, and the tolerances apply to the weighted errors.

Joints on the chain that are not 1-dof (a floating base's free joint, a ball joint) are held where they are: the
solver never moves them: they stay at the ``home`` keyframe's pose (else ``qpos0``), where the sim starts a floating
base, or at ``held_qpos`` (for example a humanoid torso's present pose). With ``base: fixed`` the model has no free
joint left: the base is welded at that same home pose (:mod:`player.kinematics.floating_base`).

Joint limits are respected by box projection with an active set: a joint at a limit whose step points outward
is frozen (its column removed) and the step recomputed; the result is clipped to the limits.

[1] S. R. Buss, "Introduction to inverse kinematics with Jacobian transpose, pseudoinverse and damped least
    squares methods", 2004.  [2] T. Sugihara, "Solvability-unconcerned inverse kinematics by the
    Levenberg-Marquardt method", IEEE T-RO 27(5), 2011.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from player.animation.pose_constraint import PoseConstraint
from player.errors import KinematicsError, UnknownNameError
from player.kinematics.couplings import joint_couplings
from player.kinematics.floating_base import home_qpos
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
        orientation_error: The constrained orientation error (rad): the angle between the site's and the target's
            orientation (``pose``), between the site's and the target's tool axis (``align``), or 0 (``position``).
        converged: Both weighted errors are within the solver's tolerances.
        iterations: Number of Jacobian steps taken.
    """

    q: tuple[float, ...]
    position_error: float
    orientation_error: float
    converged: bool
    iterations: int


def chain_joint_names(model: mujoco.MjModel, robot: Robot, site: str) -> tuple[str, ...]:
    """The robot joints that move ``site``, in robot joint order.

    Free and ball joints on the chain (a floating base) are not in the result: IK holds them.

    Raises:
        UnknownNameError: ``site`` is not a site of the model (the message lists the known sites).
        KinematicsError: A 1-dof joint on the chain is not in the robot description, or no joint moves the site.
    """
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if site_id < 0:
        raise UnknownNameError("site", site, site_names(model), source=str(robot.model_path))
    couplings = joint_couplings(model, robot.joint_names)
    found: set[str] = set()
    body = int(model.site_bodyid[site_id])
    while body > 0:
        for j in range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body]):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint #{j}"
            if int(model.jnt_type[j]) not in (_HINGE, _SLIDE):
                continue  # a floating base or a ball joint: held where it is
            if name not in robot.joint_names:
                if j in couplings:  # a follower: IK moves the robot joint it follows
                    found.add(couplings[j].leader)
                    continue
                raise KinematicsError(
                    f"site {site!r}: joint {name!r} moves the site but is not in the robot description "
                    f"{robot.source}, nor tied to one of its joints by an <equality><joint> "
                    f"(joints: {', '.join(robot.joint_names)})"
                )
            found.add(name)
        body = int(model.body_parentid[body])
    if not found:
        raise KinematicsError(f"site {site!r} is not moved by any hinge or slide joint")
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
        constraint: What to meet (full pose by default; see :class:`~player.animation.PoseConstraint`).
        held_qpos: The whole model ``qpos`` to hold the joints the solver does not move at (a free-joint base's
            position and quaternion); the ``home`` keyframe's (else the model's ``qpos0``) when omitted.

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
        constraint: PoseConstraint | None = None,
        held_qpos: Sequence[float] | np.ndarray | None = None,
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
        self.constraint = constraint if constraint is not None else PoseConstraint()
        self._index_chain()
        self._hold(held_qpos)
        self._weigh_rows()
        self._allocate_working_memory()

    def _index_chain(self) -> None:
        """The chain joints' addresses in the model, their limits and home, and the followers on the chain."""
        m, robot = self.model, self.robot
        self._site_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, self.site)
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.joint_names]
        self._qpos_index = np.array([m.jnt_qposadr[j] for j in ids], dtype=np.intp)
        self._dof_index = np.array([m.jnt_dofadr[j] for j in ids], dtype=np.intp)
        specs = [robot.joint(n) for n in self.joint_names]
        self.lower = _readonly(np.array([s.lower for s in specs]))
        self.upper = _readonly(np.array([s.upper for s in specs]))
        self.home = _readonly(np.array([s.home for s in specs]))
        # Followers on the site's chain (<equality><joint> to a chain joint): (qpos index, dof index, the chain
        # index of the joint they follow, the coupling), set from it at every step (couplings module).
        self._followers = [
            (int(m.jnt_qposadr[f]), int(m.jnt_dofadr[f]), self.joint_names.index(c.leader), c)
            for f, c in joint_couplings(m, robot.joint_names).items()
            if c.leader in self.joint_names
        ]

    def _hold(self, held_qpos: Sequence[float] | np.ndarray | None) -> None:
        """Own an ``MjData`` whose joints off the chain stay at ``held_qpos`` (else the home pose)."""
        m = self.model
        self.data = mujoco.MjData(m)
        self.data.qpos[:] = home_qpos(m)
        if held_qpos is not None:
            if len(held_qpos) != m.nq:
                raise ValueError(f"held_qpos: expected {m.nq} qpos values, found {len(held_qpos)}")
            self.data.qpos[:] = held_qpos

    def _weigh_rows(self) -> None:
        """The squared row weights and squared tolerances the constraint gives the 6-D error."""
        c = self.constraint
        wp2 = c.position_weight**2
        wo2 = (c.orientation_weight * self.orientation_weight) ** 2
        self._align = c.axis is not None
        self._axis = np.array(c.axis if c.axis is not None else (0.0, 0.0, 1.0))
        rotation_rows = {"pose": [wo2] * 3, "position": [0.0] * 3, "align": [wo2, wo2, 0.0]}[c.mode]
        self._w2 = np.array([wp2] * 3 + rotation_rows)
        # Converged when the weighted errors are within the tolerances: compare the raw errors with these.
        self._tol_p2 = (self.position_tolerance / c.position_weight) ** 2
        self._tol_o2 = (
            (self.orientation_tolerance / c.orientation_weight) ** 2 if c.constrains_orientation else math.inf
        )
        self._cost_o2 = wo2 if c.constrains_orientation else 0.0

    def _allocate_working_memory(self) -> None:
        """Every array :meth:`solve` works in, allocated once."""
        m, n = self.model, len(self.joint_names)
        # The chain's dofs are usually the model's first n: then the Jacobian is used in place, otherwise its
        # chain columns are gathered into _jc.
        self._jac = np.zeros((6, m.nv))
        self._gather = bool(self._followers) or not np.array_equal(self._dof_index, np.arange(m.nv))
        self._jc = np.zeros((6, n)) if self._gather else self._jac
        self._frame = np.zeros((3, 3))
        self._axis_target = np.zeros(3)
        self._axis_site = np.zeros(3)
        self._rot_rows = np.zeros((3, n))
        self._e = np.zeros(6)
        self._e_pos, self._e_rot = self._e[:3], self._e[3:]  # views: the position and rotation rows of e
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
        self._qpos = self.data.qpos  # MjData's arrays, looked up once (each lookup goes through the binding)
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
        self._set_followers(list(q))
        mujoco.mj_kinematics(self.model, self.data)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self._site_xmat)
        return self._site_xpos.copy(), quat

    def solve(
        self,
        position: Sequence[float] | np.ndarray,
        quat_wxyz: Sequence[float] | np.ndarray,
        initial: Sequence[float] | np.ndarray | None = None,
        *,
        max_iterations: int | None = None,
        min_iterations: int = 0,
        limits: tuple[Sequence[float], Sequence[float]] | None = None,
    ) -> IKResult:
        """Find chain joint positions placing the site at ``position`` (m) with orientation ``quat_wxyz``.

        Args:
            position: Target position in the world frame (m).
            quat_wxyz: Target orientation (unit quaternion, w first); either sign. Ignored by a position-only
                constraint; with ``align`` only where it turns the tool axis matters.
            initial: Start configuration (the previous solution for a warm start); home when omitted. Clipped
                to the limits.
            max_iterations: Overrides the solver's iteration cap for this call.
            min_iterations: Steps to take even when ``initial`` is already within tolerance. One step from a
                warm start lands far inside the tolerance (the convergence is quadratic), so a stream of solves
                with ``min_iterations=1`` is smooth instead of a staircase of tolerance-sized steps.
            limits: (lower, upper) to use instead of the robot's limits (to ask whether only a limit is in the
                way; see :mod:`player.kinematics.path_tracker`).

        Returns:
            The best configuration found (within the limits), its errors and whether it converged.
        """
        cap = self.max_iterations if max_iterations is None else max_iterations
        lower, upper = (
            (self._lower_list, self._upper_list) if limits is None else (list(limits[0]), list(limits[1]))
        )
        self._set_target(position, quat_wxyz)
        q = _clipped(self._home_list if initial is None else initial, lower, upper)
        wp2, wo2 = self._w2[0], self._cost_o2
        tol_p2, tol_o2 = self._tol_p2, self._tol_o2
        pose_error, step_from = self._pose_error, self._step_from
        best_q = q
        best_cost = best_p2 = best_o2 = math.inf
        stalled = 0
        iterations = 0
        while True:
            p2, o2 = pose_error(q)
            cost = wp2 * p2 + wo2 * o2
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
            q = step_from(q, cost, lower, upper)
        converged = best_p2 <= tol_p2 and best_o2 <= tol_o2
        o_err = math.sqrt(best_o2) if self.constraint.constrains_orientation else 0.0
        return IKResult(tuple(best_q), math.sqrt(best_p2), o_err, converged, iterations)

    def _set_target(
        self, position: Sequence[float] | np.ndarray, quat_wxyz: Sequence[float] | np.ndarray
    ) -> None:
        """Keep the target pose (its quaternion normalised) and, for ``align``, the target's tool axis."""
        self._target_pos[:] = position
        self._target_quat[:] = quat_wxyz
        mujoco.mju_normalize4(self._target_quat)
        if self._align:
            mujoco.mju_rotVecQuat(self._axis_target, self._axis, self._target_quat)

    def _pose_error(self, q: list[float]) -> tuple[float, float]:
        """Place the chain at ``q``, set the 6-D error ``e``; return its squared position and orientation parts."""
        e_pos, e_rot, site_xmat = self._e_pos, self._e_rot, self._site_xmat
        self._qpos[self._qpos_slice] = q
        if self._followers:
            self._set_followers(q)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mju_sub3(e_pos, self._target_pos, self._site_xpos)
        if self._align:
            mujoco.mju_mulMatVec3(self._axis_site, site_xmat, self._axis)
            o2 = self._axis_error(self._axis_site, self._axis_target, e_rot)
        else:
            quat, quat_inv, quat_err = self._quat, self._quat_inv, self._quat_err
            mujoco.mju_mat2Quat(quat, site_xmat)
            mujoco.mju_negQuat(quat_inv, quat)
            mujoco.mju_mulQuat(quat_err, self._target_quat, quat_inv)
            mujoco.mju_quat2Vel(e_rot, quat_err, 1.0)
            o2 = mujoco.mju_dot3(e_rot, e_rot)
        return mujoco.mju_dot3(e_pos, e_pos), o2

    def _step_from(self, q: list[float], cost: float, lower: list[float], upper: list[float]) -> list[float]:
        """One Levenberg-Marquardt step from ``q`` (where :meth:`_pose_error` left the data), within the limits."""
        jc = self._chain_jacobian(q)
        # Normal equations of the weighted problem: (J^T W J + lambda I) dq = J^T W e.
        np.multiply(self._e, self._w2, out=self._we)
        lam = self.damping + 0.5 * cost
        step = self._solve_step(jc, lam)
        blocked = [
            i
            for i in range(len(q))
            if (q[i] <= lower[i] and step[i] < 0.0) or (q[i] >= upper[i] and step[i] > 0.0)
        ]
        if blocked:
            # Active set: drop the joints held at a limit from the least-squares problem and solve again.
            jc[:, blocked] = 0.0
            step = self._solve_step(jc, lam)
            for i in blocked:
                step[i] = 0.0
        norm = math.sqrt(sum(s * s for s in step))
        scale = self.max_step / norm if norm > self.max_step else 1.0
        return _clipped((qi + scale * si for qi, si in zip(q, step, strict=True)), lower, upper)

    def _chain_jacobian(self, q: list[float]) -> np.ndarray:
        """The site's Jacobian over the chain's dofs at ``q`` (followers folded in; axis frame for ``align``)."""
        jac, jc = self._jac, self._jc
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_jacSite(self.model, self.data, jac[:3], jac[3:], self._site_id)
        if self._gather:
            np.take(jac, self._dof_index, axis=1, out=jc)
            for _, dof, leader, coupling in self._followers:  # chain rule: the follower moves with its leader
                jc[:, leader] += jac[:, dof] * coupling.slope(q[leader])
        if self._align:
            self._to_axis_frame(self._axis_site, jc, self._e_rot)
        return jc

    def _set_followers(self, q: Sequence[float]) -> None:
        """Place each follower joint where its coupling puts it for the chain positions ``q``."""
        qpos = self.data.qpos
        for address, _, leader, coupling in self._followers:
            qpos[address] = coupling.value(q[leader])

    @staticmethod
    def _axis_error(axis_site: np.ndarray, axis_target: np.ndarray, e_rot: np.ndarray) -> float:
        """Set ``e_rot`` to the rotation vector turning ``axis_site`` onto ``axis_target``; return its angle squared."""
        mujoco.mju_cross(e_rot, axis_site, axis_target)
        s = mujoco.mju_norm3(e_rot)
        angle = math.atan2(s, mujoco.mju_dot3(axis_site, axis_target))
        if s > 1e-12:
            mujoco.mju_scl3(e_rot, e_rot, angle / s)
        elif (
            angle > 1.0
        ):  # opposite axes: any perpendicular turn; take one about the site frame's first choice
            perpendicular = np.cross(
                axis_site, [1.0, 0.0, 0.0] if abs(axis_site[0]) < 0.9 else [0.0, 1.0, 0.0]
            )
            e_rot[:] = perpendicular * (angle / np.linalg.norm(perpendicular))
        else:
            e_rot[:] = 0.0
        return angle * angle

    def _to_axis_frame(self, axis_site: np.ndarray, jc: np.ndarray, e_rot: np.ndarray) -> None:
        """Express the rotation rows in a frame whose third axis is the site's tool axis (that row has weight 0)."""
        frame = self._frame
        frame[2] = axis_site
        helper = (1.0, 0.0, 0.0) if abs(axis_site[0]) < 0.9 else (0.0, 1.0, 0.0)
        mujoco.mju_cross(frame[0], axis_site, np.asarray(helper))
        mujoco.mju_normalize3(frame[0])
        mujoco.mju_cross(frame[1], axis_site, frame[0])
        np.matmul(frame, jc[3:], out=self._rot_rows)
        jc[3:] = self._rot_rows
        e_rot[:] = frame @ e_rot

    def _solve_step(self, jc: np.ndarray, lam: float) -> list[float]:
        """Solve ``(J^T W J + lam I) dq = J^T W e`` (``w2`` = diag W) by Cholesky (MuJoCo's dense routines: no allocation)."""
        a = self._a
        mujoco.mju_sqrMatTD(a, jc, self._w2)
        mujoco.mju_addToScl(self._a_flat, self._eye_flat, lam)
        mujoco.mju_mulMatTVec(self._b, jc, self._we)
        mujoco.mju_cholFactor(a, 0.0)
        mujoco.mju_cholSolve(self._dq, a, self._b)
        return self._dq.tolist()


def _clipped(values: Iterable[float], lower: Sequence[float], upper: Sequence[float]) -> list[float]:
    """``values`` clipped to ``[lower, upper]`` (float comparisons: cheaper than numpy for a handful)."""
    return [lo if v < lo else hi if v > hi else v for v, lo, hi in zip(values, lower, upper, strict=True)]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array
