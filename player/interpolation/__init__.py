"""Pure curve math on numpy: tangent rules, piecewise cubics, polynomials, joint curves and rotations.

Nothing here knows of files, robots or MuJoCo. Curves validate and precompute in their constructors and evaluate
cheaply many times (see :class:`JointCurve` for the per-tick and batch paths).
"""

from player.interpolation.joint_curve import INTERPOLATIONS, TANGENT_RULES, JointCurve, Key
from player.interpolation.joint_curve_bundle import JointCurveBundle
from player.interpolation.orientation_curve import ORIENTATION_METHODS, OrientationCurve
from player.interpolation.piecewise_cubic import PiecewiseCubic
from player.interpolation.polynomial import BarycentricPolynomial
from player.interpolation.rotation_comparison import COMPARISON_METHODS, compare_methods
from player.interpolation.rotations import nlerp, quat_multiply, quat_normalize, slerp

__all__ = [
    "COMPARISON_METHODS",
    "INTERPOLATIONS",
    "ORIENTATION_METHODS",
    "TANGENT_RULES",
    "BarycentricPolynomial",
    "JointCurve",
    "JointCurveBundle",
    "Key",
    "OrientationCurve",
    "PiecewiseCubic",
    "compare_methods",
    "nlerp",
    "quat_multiply",
    "quat_normalize",
    "slerp",
]
