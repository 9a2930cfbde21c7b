"""Figures for ``player plot``: track positions and velocities, the rotation-interpolation comparison, and runs.

Matplotlib is imported here and nowhere else in the library; the CLI imports this module inside its command so
that other commands start without it. Figures are drawn with the object API (no pyplot state, Agg canvas).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from player.animation import Animation, JointTrack, PoseTrack
from player.errors import InputError
from player.render.run_log import RunLog

__all__ = ["image_format", "plot_rotation_comparison", "plot_run", "plot_tracks", "run_figure", "run_phases"]

#: Samples per second used to draw curves.
PLOT_RATE_HZ = 500.0
#: Keys beyond this count are marked by ticks instead of vertical lines.
_MAX_KEY_LINES = 30
#: At most this many samples per curve (long animations are drawn more coarsely).
_MAX_SAMPLES = 50_000
#: Line style per comparison method: colour, label.
_METHOD_STYLE = {
    "slerp": ("tab:blue", "slerp"),
    "squad": ("tab:green", "squad (default)"),
    "nlerp": ("tab:orange", "nlerp"),
    "euler": ("tab:red", "Euler-angle lerp"),
    "axis-angle": ("tab:purple", "axis-angle lerp"),
    "matrix": ("tab:gray", "matrix lerp"),
}


def plot_tracks(animation: Animation, path: str | os.PathLike[str]) -> None:
    """Draw position (left) and velocity (right) of every track over time, keys marked; save as PNG."""
    rows = len(animation.tracks) + 2 * len(animation.poses)
    figure = _figure(rows, 2, title=f"{os.path.basename(animation.source)}  ({animation.duration:g} s)")
    axes = figure.subplots(rows, 2, sharex=True, squeeze=False)
    times = _times(animation.duration)
    row = 0
    for track in animation.tracks.values():
        _joint_row(axes[row], track, times, animation.units)
        row += 1
    for pose in animation.poses.values():
        _pose_rows(axes[row], axes[row + 1], pose, times)
        row += 2
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0][0].set_title("position")
    axes[0][1].set_title("velocity")
    _save(figure, path)


def plot_rotation_comparison(animation: Animation, path: str | os.PathLike[str]) -> None:
    """For each pose track: angle travelled, angular speed and matrix-lerp orthogonality error per method."""
    from player.interpolation.rotation_comparison import compare_methods

    poses = list(animation.poses.values())
    figure = _figure(
        len(poses),
        3,
        title="rotation interpolation compared: why squad (the default) and slerp",
        row_height=3.4,
    )
    axes = figure.subplots(len(poses), 3, sharex=True, squeeze=False)
    times = _times(animation.duration)
    for row, pose in zip(axes, poses, strict=True):
        with np.errstate(divide="ignore", invalid="ignore"):  # 180-degree keys hit masked divisions
            traces = compare_methods(pose.orientation.times, pose.orientation.quats_wxyz, times)
        angle_ax, speed_ax, error_ax = row
        for name, trace in traces.items():
            color, label = _METHOD_STYLE.get(name, ("black", name))
            if name == "matrix":
                error = _quiet(_field(trace, "orthogonality_error"), 1e-12)
                error_ax.plot(times, error, color=color, lw=1.4, label=label)
                continue
            # slerp thickest and on top, so that it stays visible where squad and nlerp follow it closely
            style = {"color": color, "label": label, "lw": 2.4 if name == "slerp" else 1.4}
            style["zorder"] = 3 if name == "slerp" else 2
            angle_ax.plot(times, np.degrees(_quiet(_field(trace, "angle_travelled"), 1e-9)), **style)
            speed_ax.plot(times, np.degrees(_quiet(_field(trace, "angular_speed"), 1e-9)), **style)
        for ax in row:
            _mark_keys(ax, pose.times)
            ax.grid(alpha=0.3)
        angle_ax.set_ylabel(f"{pose.site}\nangle travelled (deg)")
        speed_ax.set_ylabel("angular speed (deg/s)")
        error_ax.set_ylabel("matrix lerp: max |R^T R - I|")
        angle_ax.legend(fontsize=7, loc="upper left")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0][0].set_title("angle travelled from the first key")
    axes[0][1].set_title("angular speed")
    axes[0][2].set_title("matrix lerp is not a rotation")
    _save(figure, path)


def _quiet(values: np.ndarray, floor: float) -> np.ndarray:
    """Rounding noise (|v| < ``floor``) as exact zeros.

    A constant orientation then plots as flat lines, not as autoscaled 1e-12 spikes.
    """
    result: np.ndarray = np.where(np.abs(values) < floor, 0.0, values)
    return result


def _field(trace: Any, name: str) -> np.ndarray:
    return np.asarray(getattr(trace, name), dtype=float)


def _figure(rows: int, columns: int, title: str, row_height: float = 1.9) -> Figure:
    figure = Figure(figsize=(5.2 * columns, row_height * rows + 0.9), layout="constrained")
    FigureCanvasAgg(figure)
    figure.suptitle(title)
    return figure


def _times(duration: float) -> np.ndarray:
    end = max(duration, 1e-3) * 1.02
    return np.linspace(0.0, end, max(2, int(math.ceil(min(end * PLOT_RATE_HZ, _MAX_SAMPLES))) + 1))


def _dot(key_times: np.ndarray) -> float:
    return 4.0 if len(key_times) <= _MAX_KEY_LINES else 2.0


def _mark_keys(ax: Any, key_times: np.ndarray) -> None:
    """A faint line per key; with many keys only ticks along the bottom edge, which stay readable."""
    if len(key_times) <= _MAX_KEY_LINES:
        for t in key_times:
            ax.axvline(float(t), color="0.8", lw=0.6, zorder=0)
    else:
        ax.plot(
            key_times, np.zeros(len(key_times)), "|", color="0.45", ms=6, transform=ax.get_xaxis_transform()
        )


def _joint_row(row: Any, track: JointTrack, times: np.ndarray, units: str) -> None:
    position_ax, velocity_ax = row
    curve = track.curve
    mode = curve.interpolation if curve.interpolation != "hermite" else f"hermite, {curve.tangents}"
    position_ax.plot(times, curve(times), color="tab:blue", lw=1.5)
    position_ax.plot(curve.times, curve.values, "o", color="tab:red", ms=_dot(curve.times), label="keys")
    position_ax.set_ylabel(f"{track.name} ({units})")
    _label(position_ax, mode)
    if curve.interpolation == "step":
        _label(velocity_ax, "step: the position jumps at each key (unbounded speed there)")
    velocity_ax.plot(times, curve(times, 1), color="tab:green", lw=1.5)
    # At a key the curve reports the leaving slope (0 at the last key: the hold); mark the arriving one there.
    key_velocity = [*curve.tangents_out.tolist()[:-1], float(curve.tangents_in[-1])]
    velocity_ax.plot(
        curve.times,
        key_velocity if curve.interpolation != "step" else 0 * curve.times,
        "o",
        color="tab:red",
        ms=3,
    )
    velocity_ax.set_ylabel(f"{units}/s")
    for ax in row:
        _mark_keys(ax, curve.times)
        ax.grid(alpha=0.3)


def _pose_rows(position_row: Any, orientation_row: Any, pose: PoseTrack, times: np.ndarray) -> None:
    position_ax, velocity_ax = position_row
    for axis, color, name in zip(pose.position, ("tab:red", "tab:green", "tab:blue"), "xyz", strict=True):
        position_ax.plot(times, axis(times), color=color, lw=1.5, label=name)
        position_ax.plot(axis.times, axis.values, "o", color=color, ms=_dot(axis.times))
        velocity_ax.plot(times, axis(times, 1), color=color, lw=1.5, label=name)
    position_ax.set_ylabel(f"{pose.site} position (m)")
    velocity_ax.set_ylabel("m/s")
    position_ax.legend(fontsize=7, loc="upper right", ncols=3)
    angle_ax, speed_ax = orientation_row
    quats = pose.orientation(times)
    first = pose.orientation.quats_wxyz[0]
    angle = 2.0 * np.arctan2(
        np.linalg.norm(quats - first, axis=1), np.linalg.norm(quats + first, axis=1)
    )  # geodesic angle, stable near 0 and pi
    key_quats = pose.orientation(pose.times)
    key_angle = 2.0 * np.arctan2(
        np.linalg.norm(key_quats - first, axis=1), np.linalg.norm(key_quats + first, axis=1)
    )
    angle_ax.plot(times, np.degrees(angle), color="tab:purple", lw=1.5)
    angle_ax.plot(pose.times, np.degrees(key_angle), "o", color="tab:red", ms=_dot(pose.times))
    angle_ax.set_ylabel(f"{pose.site} angle from key 0 (deg)")
    _label(angle_ax, pose.orientation_method)
    speed = np.linalg.norm(pose.orientation.angular_velocity(times), axis=1)
    speed_ax.plot(times, np.degrees(speed), color="tab:purple", lw=1.5)
    speed_ax.set_ylabel("angular speed (deg/s)")
    for ax in (*position_row, *orientation_row):
        _mark_keys(ax, pose.times)
        ax.grid(alpha=0.3)


def _label(ax: Any, text: str) -> None:
    ax.text(
        0.01, 0.96, text, transform=ax.transAxes, va="top", fontsize=8, color="0.3",
        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none", "pad": 1.5},
    )  # fmt: skip


def image_format(path: str | os.PathLike[str]) -> str:
    """The image format a file name asks for by its suffix (``png`` when it has none).

    Raises:
        InputError: The suffix names no format matplotlib can write.
    """
    suffix = os.path.splitext(os.fspath(path))[1].lower().lstrip(".")
    if not suffix:
        return "png"
    supported = sorted(FigureCanvasAgg.get_supported_filetypes())
    if suffix not in supported:
        raise InputError(
            f"unknown image format '.{suffix}'; expected .png (or one of: {', '.join(supported)})",
            source=os.fspath(path),
        )
    return suffix


def _save(figure: Figure, path: str | os.PathLike[str]) -> None:
    # An explicit format: matplotlib would otherwise append ".png" to a name without a suffix, and write
    # somewhere other than the path it was given.
    figure.savefig(path, dpi=110, format=image_format(path))


def run_figure(
    log: RunLog, animation: Animation | None = None, units: Mapping[str, tuple[str, float]] | None = None
) -> Figure:
    """The figure of a run: per joint, command and measured position and the tracking error; the tick lateness.

    Phases are shaded: the soft start (``t < 0``, or before the animation's first key time when it starts
    later) and, after the motion, the part where the command is at rest (a hold, a stop or a return home that
    has ended). With ``animation`` the end of the animation bounds that part instead, and the keys are marked.

    Args:
        log: The run (see :func:`player.render.run_log.read_run_log`).
        animation: The animation that was played, for its keys and its end; optional.
        units: Per joint, the unit to draw it in and its SI size (``("mm", 0.001)`` for a slide, see
            :attr:`player.robot.JointSpec.readable`); degrees for a joint not named.
    """
    joints = log.joint_names
    units = units or {}
    rows = len(joints) + 1
    figure = _figure(rows, 2, title=f"{os.path.basename(log.source)}  ({len(log.times)} ticks)")
    axes = figure.subplots(rows, 2, sharex=True, squeeze=False)
    t = log.times
    starts_at, ends_at = run_phases(log, animation)
    key_times = _animation_key_times(animation)
    for j, name in enumerate(joints):
        position_ax, error_ax = axes[j]
        unit, size = units.get(name, ("deg", math.pi / 180.0))
        position_ax.plot(t, log.commands[:, j] / size, color="tab:blue", lw=1.3, label="command")
        position_ax.plot(t, log.measured[:, j] / size, color="tab:orange", lw=1.1, ls="--", label="measured")
        position_ax.set_ylabel(f"{name} ({unit})")
        error = log.errors[:, j] / size
        error_ax.plot(t, error, color="tab:red", lw=1.1)
        error_ax.axhline(0.0, color="0.6", lw=0.6)
        error_ax.set_ylabel(f"error ({unit})")
        _label(
            error_ax,
            f"rms {np.sqrt(np.mean(error[t >= starts_at] ** 2)) if np.any(t >= starts_at) else 0.0:.2f} {unit}",
        )
    lateness_ax, _ = axes[-1]
    lateness_ax.plot(t, log.lateness_s * 1e3, color="tab:purple", lw=1.0)
    lateness_ax.set_ylabel("tick lateness (ms)")
    axes[-1][1].set_visible(False)
    for ax in (ax for row in axes for ax in row if ax.get_visible()):
        if t[0] < starts_at:
            ax.axvspan(t[0], starts_at, color="tab:green", alpha=0.12, lw=0, label="soft start")
        if ends_at < t[-1]:
            ax.axvspan(ends_at, t[-1], color="0.5", alpha=0.15, lw=0, label="after the motion")
        if key_times.size:
            _mark_keys(ax, key_times)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="upper right", ncols=2)
    axes[0][0].set_title("position")
    axes[0][1].set_title("tracking error: measured - command")
    axes[-1][0].set_xlabel("time (s)")
    axes[-2][1].set_xlabel("time (s)")
    axes[-2][1].xaxis.set_tick_params(labelbottom=True)
    return figure


def plot_run(
    log: RunLog,
    path: str | os.PathLike[str],
    animation: Animation | None = None,
    units: Mapping[str, tuple[str, float]] | None = None,
) -> None:
    """Draw :func:`run_figure` and save it (PNG, or the format the suffix names)."""
    _save(run_figure(log, animation, units), path)


def run_phases(log: RunLog, animation: Animation | None = None) -> tuple[float, float]:
    """Where the motion starts and ends in a run's log (s): the soft start is before, the settle after.

    The log has no phase column, so: the soft start ends at t = 0 (the loop's ramp runs at negative time; a
    run made with ``start`` S ramps before S, which shows as motion). The motion ends at the animation's end
    when it is given, else at the last tick where the command still changed.
    """
    t = log.times
    start = 0.0 if t[0] < 0.0 else float(t[0])
    if animation is not None:
        return start, min(float(animation.duration), float(t[-1]))
    moving = np.flatnonzero(np.any(np.abs(np.diff(log.commands, axis=0)) > 1e-9, axis=1))
    end = float(t[moving[-1] + 1]) if moving.size else float(t[-1])
    return start, max(end, start)


def _animation_key_times(animation: Animation | None) -> np.ndarray:
    if animation is None:
        return np.empty(0)
    times = [track.curve.times for track in animation.tracks.values()]
    times += [pose.times for pose in animation.poses.values()]
    return np.unique(np.concatenate(times)) if times else np.empty(0)
