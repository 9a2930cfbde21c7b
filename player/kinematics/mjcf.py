"""The one MJCF loader: a robot's MuJoCo model as the sim drives it, with MuJoCo's errors re-raised as ours.

:func:`load_model` is what IK, gravity feedforward, the sim (backend and bus emulator), ``render`` and ``check``
all use, so they all see the same model: with ``base: fixed`` the floating base welded at its home pose
(:mod:`player.kinematics.floating_base`), and each actuator whose joint has ``gains`` rewritten into the stated PD
(:mod:`player.kinematics.actuators`).
"""

from __future__ import annotations

import contextlib
import os
import re
import warnings
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import mujoco

from player.errors import PlayerWarning, RobotConfigError
from player.kinematics.actuators import drive_with_gains
from player.kinematics.floating_base import hold_floating_base
from player.robot import Robot

__all__ = ["body_names", "load_mjcf", "load_model", "load_spec", "site_names"]

_OPENING = re.compile(r"Error opening file '([^']*)'")


def _mujoco_warning(text: str) -> None:
    """MuJoCo's warnings (an unstable simulation, a compiler remark) as ours, on one line.

    Without a handler MuJoCo prints them to the terminal and appends them to ``MUJOCO_LOG.TXT`` in the current
    folder; as a :class:`~player.errors.PlayerWarning` the CLI shows them as its other warnings, once each.
    """
    warnings.warn(f"MuJoCo: {' '.join(text.split())}", PlayerWarning, stacklevel=2)


# Installed once, when the one MJCF loader is imported (everything that loads a model imports it).
mujoco.set_mju_user_warning(_mujoco_warning)


@contextlib.contextmanager
def _warnings_kept_on_success() -> Iterator[None]:
    """MuJoCo's warnings while a file is parsed or compiled, shown only if it loads: a refusal says it all."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    for warning in caught:
        warnings.warn_explicit(warning.message, warning.category, warning.filename, warning.lineno)


def load_spec(path: str | os.PathLike[str]) -> mujoco.MjSpec:
    """Parse an MJCF file into a spec (not compiled).

    Raises:
        RobotConfigError: MuJoCo cannot parse it; the message is MuJoCo's, on one line.
    """
    with _warnings_kept_on_success():
        try:
            return mujoco.MjSpec.from_file(str(path))
        except ValueError as exc:
            raise _mujoco_error(path, exc) from exc


def compile_spec(spec: mujoco.MjSpec, path: str | os.PathLike[str]) -> mujoco.MjModel:
    """Compile ``spec`` (parsed from ``path``).

    Raises:
        RobotConfigError: MuJoCo cannot compile it. A missing mesh, texture or height field is named with the
            absolute path MuJoCo looked for it at (its ``file`` under the ``<compiler meshdir/texturedir>``,
            relative to the model's folder), not the relative path MuJoCo prints.
    """
    with _warnings_kept_on_success():
        try:
            return spec.compile()
        except ValueError as exc:
            raise _mujoco_error(path, exc, spec) from exc


def load_mjcf(path: str | os.PathLike[str]) -> mujoco.MjModel:
    """Load (parse and compile) an MJCF file as it is.

    Raises:
        RobotConfigError: When MuJoCo cannot parse or compile it (see :func:`compile_spec`).
    """
    return compile_spec(load_spec(path), path)


def load_model(robot: Robot, body_frames: Mapping[str, Sequence[float]] | None = None) -> mujoco.MjModel:
    """Load the robot's MJCF model as the sim drives it.

    With ``base: fixed``, the free joints that carry the robot's joints are removed and their bodies welded at the
    home pose (the ``home`` keyframe, else qpos0); each actuator whose joint has ``gains`` becomes the PD position
    servo of :mod:`player.kinematics.actuators`. Lenient about the robot's joints and actuators: the strict check
    is :func:`player.kinematics.robot_model.check_robot_model`.

    Args:
        robot: The robot description.
        body_frames: Bodies to key pose tracks on, by name, each with an offset (m) in the body's frame: a site
            of the same name is added there (most models have no site at the tool; a pose track may name the
            body instead). A name that is already a site is left alone.

    Raises:
        RobotConfigError: When MuJoCo cannot parse or compile it (see :func:`compile_spec`), or a body of
            ``body_frames`` is not in the model.
    """
    path = robot.model_path
    try:
        spec = load_spec(path)
        for name, offset in (body_frames or {}).items():
            body = spec.body(name)
            if body is None:
                raise RobotConfigError(f"no body named {name!r} to key a pose track on", source=str(path))
            body.add_site(name=name, pos=[float(x) for x in offset])
        model = compile_spec(spec, path)
    except RobotConfigError as exc:  # the robot file's `model` names a file MuJoCo refuses: say both
        raise RobotConfigError(f"{path}: {exc.problem}", source=robot.source, field="model") from None
    if robot.base == "fixed" and hold_floating_base(spec, model, robot.joint_names):
        model = compile_spec(spec, path)
    drive_with_gains(
        model, robot.joint_names, [j.actuator for j in robot.joints], [j.gains for j in robot.joints]
    )
    return model


def site_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """Names of every named site of ``model``."""
    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(model.nsite))
    return tuple(n for n in names if n)


def body_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """Names of every named body of ``model`` but the world."""
    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(1, model.nbody))
    return tuple(n for n in names if n)


def _mujoco_error(
    path: str | os.PathLike[str], exc: ValueError, spec: mujoco.MjSpec | None = None
) -> RobotConfigError:
    # MuJoCo's message spans lines ("XML parse error 6:\nError=..."); the CLI promises one line.
    problem = " ".join(str(exc).split())
    opening = _OPENING.search(problem)
    if opening is not None:
        missing = _missing_asset(Path(path), opening.group(1), spec)
        if missing is not None:
            return RobotConfigError(missing, source=str(path))
    return RobotConfigError(f"cannot load the MJCF model: {problem} (reported by MuJoCo)", source=str(path))


def _missing_asset(path: Path, opened: str, spec: mujoco.MjSpec | None) -> str | None:
    """Say which asset file is missing and where MuJoCo looked, for the file MuJoCo could not open."""
    model_dir = Path(spec.modelfiledir) if spec is not None and spec.modelfiledir else path.resolve().parent
    looked = (model_dir / opened).resolve()
    if spec is None:
        return (
            f"cannot open {looked} (MuJoCo looked for {opened!r} relative to the model's folder {model_dir})"
        )
    kinds = (
        ("mesh", spec.meshes, spec.meshdir, "meshdir"),
        ("texture", spec.textures, spec.texturedir, "texturedir"),
        ("height field", spec.hfields, spec.meshdir, "meshdir"),
    )
    for kind, assets, folder, attribute in kinds:
        for asset in assets:
            if not asset.file or Path(asset.file).name != Path(opened).name:
                continue
            where = f'<compiler {attribute}="{folder}">' if folder else f"no <compiler {attribute}>"
            return (
                f"{kind} {asset.name or asset.file!r}: file not found: {looked} (MuJoCo looked in "
                f"{looked.parent}: the file {asset.file!r} under {where}, relative to the model's folder "
                f"{model_dir}); fix the path or {attribute}"
            )
    return f"cannot open {looked} (MuJoCo looked for {opened!r} relative to the model's folder {model_dir})"
