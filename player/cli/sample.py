"""``player sample``: print an animation's interpolated tracks as CSV, one row per sample time."""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections.abc import Callable, Iterator
from functools import partial
from pathlib import Path
from typing import TextIO

import numpy as np

from player.animation import Animation, load_animation
from player.cli import check_output, common_options
from player.errors import InputError

#: Most rows `player sample` writes (about 11 days at 100 Hz): more is a typo in a key time or in --rate.
_CHUNK = 65_536

EPILOG = """\
columns:
  t                      sample time (s): k / rate for k = 0 .. round(duration * rate)
  <joint>                a joint track, in the file's units (deg or rad), full float precision
  <site>.x .y .z         a pose track's position (m)
  <site>.qw .qx .qy .qz  a pose track's orientation (unit quaternion, w first)

with --joints, instead:
  t, <joint>...          the resolved joint setpoints (rad) of every joint the animation drives, in the
                         robot's joint order; pose tracks solved by inverse kinematics for --robot (problems
                         of the IK report are printed as warnings on stderr)

examples:
  player sample wave                                         CSV at 100 Hz on stdout
  player sample demo --rate 50 --out demo.csv
  player sample pose_demo --joints   joint angles the pose track becomes (sim arm)
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``sample`` subcommand."""
    parser = subparsers.add_parser(
        "sample",
        parents=[common_options()],
        help="print an animation's interpolated tracks as CSV",
        description="Sample every track of an animation at a fixed rate and write CSV (stdout or --out).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("animation", metavar="ANIM", help="animation file (YAML or JSON, format version 1)")
    parser.add_argument(
        "--rate", type=float, default=100.0, metavar="HZ", help="samples per second (default: %(default)s Hz)"
    )
    parser.add_argument(
        "--out",
        metavar="FILE.csv",
        help="write the CSV to this file, replaced atomically (a regular file or a new one; a symlink is written "
        "through to its target); `-` or none: stdout",
    )
    parser.add_argument(
        "--joints",
        action="store_true",
        help="write the resolved joint setpoints (rad) instead of the targets; pose tracks go through IK",
    )
    parser.add_argument(
        "--robot",
        metavar="ROBOT.yaml",
        help="robot description for --joints (default: the shipped simulated arm, sim_arm)",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Sample the animation and write the CSV."""
    rate = check_rate(args.rate)
    if args.robot is not None and not args.joints:
        raise InputError("applies only with --joints", field="--robot")
    out = None if args.out == "-" else args.out
    refuse_overwriting_input(out, args.animation)
    check_output(out, "--out")
    animation = load_animation(args.animation)
    row_count(animation, rate)  # fail before writing anything
    if args.joints:
        write: Callable[[TextIO], None] = _joint_writer(animation, rate, args.robot)
    else:
        write = partial(write_csv, animation, rate)
    if out is None:
        write(sys.stdout)
        return 0
    from player.files import atomic_write

    try:
        with atomic_write(out) as handle:  # streamed: memory stays bounded however long the CSV
            write(handle)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", source=out, field="--out") from None
    return 0


def _joint_writer(animation: Animation, rate: float, robot_path: str | None) -> Callable[[TextIO], None]:
    """Resolve the animation for the robot (IK for pose tracks) and return a function writing the joint CSV."""
    from player.cli import ik_progress
    from player.playback.motion import build_motion
    from player.robot import load_robot

    robot = load_robot(robot_path)
    total = len(animation.poses) * (round(animation.duration * rate) + 1)
    with ik_progress() as progress:
        built = build_motion(animation, robot, rate, lambda solved: progress(solved, total))
    if built.ik_report is not None:
        for line in built.ik_report.lines():
            print(f"warning: {line}", file=sys.stderr)
    motion = built.motion
    names = [name for name in robot.joint_names if name in motion.joint_names]
    order = [motion.joint_names.index(name) for name in names]

    def write(out: TextIO) -> None:
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(["t", *names])
        for k in range(row_count(animation, rate)):
            t = k / rate
            positions = motion.positions(t)
            writer.writerow([repr(t), *(repr(positions[i]) for i in order)])

    return write


def refuse_overwriting_input(out: str | None, animation: str) -> None:
    """Fail when ``--out`` names the animation file itself (it would be replaced by the output).

    Raises:
        InputError: Naming ``--out``.
    """
    if out is None:
        return
    try:
        same = Path(out).resolve() == Path(animation).resolve() or Path(out).samefile(animation)
    except OSError:
        same = False
    if same:
        raise InputError(f"is the animation being read ({animation}); choose another file", field="--out")


def check_rate(rate: float) -> float:
    """Return ``rate`` if it is a positive finite number of Hz.

    Raises:
        InputError: Otherwise.
    """
    if not (math.isfinite(rate) and rate > 0):
        raise InputError(f"expected a positive number of samples per second, found {rate}", field="--rate")
    return rate


def header(animation: Animation) -> list[str]:
    """The CSV header: ``t``, the joint tracks in file order, then seven columns per pose track."""
    columns = ["t", *animation.tracks]
    for site in animation.poses:
        columns += [f"{site}.{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    return columns


def row_count(animation: Animation, rate: float) -> int:
    """Number of CSV rows, ``round(duration * rate) + 1``.

    Raises:
        AnimationError: When that is more than ``check`` and ``play`` sample (the same bound, naming the key).
    """
    from player.playback.schedule import check_length

    check_length(animation, rate)
    return round(animation.duration * rate) + 1


def rows(animation: Animation, rate: float) -> Iterator[list[float]]:
    """The CSV rows as floats (joint tracks in the file's units), sampled through the batch curve path.

    Rows are computed in chunks, so memory stays bounded for long animations.
    """
    count = row_count(animation, rate)
    for first in range(0, count, _CHUNK):
        times = np.arange(first, min(first + _CHUNK, count), dtype=float) / rate  # k / rate, as sample_times
        columns = [times.tolist()]
        for track in animation.tracks.values():
            columns.append(track.curve(times).tolist())
        for pose in animation.poses.values():
            columns += [axis(times).tolist() for axis in pose.position]
            columns += pose.orientation(times).T.tolist()
        yield from (list(row) for row in zip(*columns, strict=True))


def write_csv(animation: Animation, rate: float, out: TextIO) -> None:
    """Write the header and rows, each float as its shortest exact ``repr``."""
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header(animation))
    for row in rows(animation, rate):
        writer.writerow([repr(v) for v in row])
