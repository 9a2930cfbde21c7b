"""``player info``: what an animation holds: tracks, modes, key counts, duration, ranges, peak speeds."""

from __future__ import annotations

import argparse

import numpy as np

from player.animation import Animation, JointTrack, PoseTrack, load_animation
from player.cli import common_options

EPILOG = """\
Peak velocity and acceleration of a joint track are what `player check` measures: the track sampled at the
control rate (--rate, default 100 Hz) exactly as playback sends it, differenced tick to tick, in the file's units.
A corner in a curve (a step, a linear key, a key whose tangent_in and tangent_out differ) shows up as the
acceleration it takes at that rate; info marks step and linear tracks. Range is the smallest and largest value
reached.

examples:
  player info demo
  player info pose_demo
"""

#: Sampling step for ranges and pose-track peaks (s).
_STEP_S = 0.001
#: At most this many samples per track (a very long animation is sampled more coarsely).
_MAX_SAMPLES = 200_000


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``info`` subcommand."""
    parser = subparsers.add_parser(
        "info",
        parents=[common_options()],
        help="summarise an animation: tracks, modes, duration, peak speeds",
        description="Validate an animation file and print its tracks, modes, key counts, duration, value "
        "ranges and per-track peak velocity and acceleration.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("animation", metavar="ANIM", help="animation file (YAML or JSON, format version 1)")
    parser.add_argument(
        "--rate",
        type=float,
        default=100.0,
        metavar="HZ",
        help="control rate the peaks are measured at (default: 100)",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Print the summary."""
    from player.playback.options import PlaybackOptions

    PlaybackOptions(rate=args.rate).validate()
    animation = load_animation(args.animation)
    print("\n".join(describe(animation, args.rate)))
    return 0


def describe(animation: Animation, rate: float = 100.0) -> list[str]:
    """The lines ``player info`` prints."""
    lines = [
        f"{animation.source}: format version 1, joint units {animation.units}, duration {animation.duration:.3f} s, "
        f"{len(animation.tracks)} joint track(s), {len(animation.poses)} pose track(s); peaks at {rate:g} Hz"
    ]
    u = animation.units
    if animation.tracks:
        lines.append("")
        lines.append(
            _row(
                "joint track", "interpolation", "tangents", "keys", "start s", "end s",
                f"range {u}", f"peak |v| {u}/s", f"peak |a| {u}/s^2",
            )
        )  # fmt: skip
        from player.playback.options import PlaybackOptions
        from player.playback.schedule import animation_times

        ticks = np.asarray(animation_times(PlaybackOptions(rate=rate), animation.duration))
        lines += [_joint_row(track, ticks, 1.0 / rate) for track in animation.tracks.values()]
    if animation.poses:
        lines.append("")
        lines.append(
            _row(
                "pose track", "orientation", "tangents", "keys", "start s", "end s",
                "peak |v| m/s", "peak |a| m/s^2", "peak |w| deg/s",
            )
        )  # fmt: skip
        lines += [_pose_row(pose) for pose in animation.poses.values()]
    return lines


def _row(*cells: str) -> str:
    widths = (14, 13, 16, 5, 8, 8, 18, 15, 17)
    return "  ".join(
        cell.ljust(w) if i < 3 else cell.rjust(w)
        for i, (cell, w) in enumerate(zip(cells, widths, strict=True))
    ).rstrip()


def _dense_times(start: float, end: float) -> np.ndarray:
    count = min(_MAX_SAMPLES, max(2, int(np.ceil(min((end - start) / _STEP_S, _MAX_SAMPLES))) + 1))
    return np.linspace(start, end, count)


def _joint_row(track: JointTrack, ticks: np.ndarray, dt: float) -> str:
    curve = track.curve
    values = curve(_dense_times(curve.start, curve.end))
    lo, hi = (
        min(float(values.min()), *curve.values.tolist()),
        max(float(values.max()), *curve.values.tolist()),
    )
    # As `check` measures: the curve at every tick, differenced (velocity), and differenced again.
    sampled = curve(ticks)
    speed = np.diff(sampled) / dt
    accel = np.diff(speed) / dt
    velocity = f"{float(np.max(np.abs(speed), initial=0.0)):.2f}"
    acceleration = f"{float(np.max(np.abs(accel), initial=0.0)):.2f}"
    moving = len(curve.keys) > 1 and curve.values.min() != curve.values.max()
    if moving and curve.interpolation in ("step", "linear"):
        acceleration += " (steps)" if curve.interpolation == "step" else " (kinks)"
    tangents = curve.tangents if curve.interpolation == "hermite" else "-"
    return _row(
        track.name, curve.interpolation, tangents, str(len(curve.keys)), f"{curve.start:.3f}", f"{curve.end:.3f}",
        f"{lo:.2f} .. {hi:.2f}", velocity, acceleration,
    )  # fmt: skip


def _pose_row(pose: PoseTrack) -> str:
    times = _dense_times(pose.start, pose.end)
    velocity = np.stack([axis(times, 1) for axis in pose.position], axis=1)
    acceleration = np.stack([axis(times, 2) for axis in pose.position], axis=1)
    omega = pose.orientation.angular_velocity(times)
    return _row(
        pose.site, pose.orientation_method, pose.tangents, str(len(pose.times)), f"{pose.start:.3f}",
        f"{pose.end:.3f}", f"{np.linalg.norm(velocity, axis=1).max():.3f}",
        f"{np.linalg.norm(acceleration, axis=1).max():.3f}", f"{np.degrees(np.linalg.norm(omega, axis=1).max()):.2f}",
    )  # fmt: skip
