"""`player render`: an MP4 of an animation played on the simulated arm, or of a recorded run, made headless."""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

from player.cli import common_options
from player.errors import InputError, PlayerWarning

if TYPE_CHECKING:
    from player.animation import Animation
    from player.render.run_log import RunLog
    from player.robot import Robot

EPILOG = """\
examples:
  player render demo --out demo.mp4 --ghost
  player render demo --out demo.mp4 --preset review --start 3 --end 7
  player render --log run.csv --out run.mp4                       a recorded run (servos or sim)
  player render demo --log run.csv --out run.mp4   ... with the keys marked
  player render wave --out frames/        PNG frames into a folder

The animation is played exactly as `player play ANIM --fast` plays it (soft start, pre-flight check, safety
filter, MuJoCo physics on a simulated clock) and the video shows what was measured, frame by frame, at the
video rate. --ghost draws the commanded pose as a translucent green copy of the arm: where the two part, the
servos lag or sag. The HUD shows the animation time, the keys on a timeline (highlighted as they pass) and the
worst tracking error so far. With --log the video shows a run recorded by `player play --log` (on servos or
in sim; teach replays too), measured solid and commanded as the ghost.

presets: draft 640x360, no shadows (fast); review 1280x720 with shadows (needs the model's offscreen buffer:
<visual><global offwidth="1280" offheight="720"/></visual>).
encoders: PyAV (pip install 'servo-player[preview]'), else a system ffmpeg on PATH, else --out DIR/ for PNG frames.
Rendering is headless: MUJOCO_GL=egl is tried, then osmesa (set MUJOCO_GL to choose one).
"""


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the `render` subcommand."""
    from player.render.encoders.choice import ENCODERS
    from player.render.presets import PRESETS

    parser = subparsers.add_parser(
        "render",
        parents=[common_options()],
        help="render an animation on the simulated arm (or a recorded run) to an MP4, headless",
        description="Render a video preview: the animation played on the simulated arm, or a recorded run.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "animation", metavar="ANIM", nargs="?", help="animation file (YAML or JSON); optional with --log"
    )
    parser.add_argument(
        "--out", required=True, metavar="FILE.mp4|DIR/", help="the video file, or a folder for PNG frames"
    )
    parser.add_argument(
        "--robot",
        metavar="FILE",
        help="robot description (YAML) whose MJCF is drawn; default: the shipped simulated arm, sim_arm",
    )
    parser.add_argument(
        "--preset", choices=tuple(PRESETS), default="draft", help="frame size and quality (default: draft)"
    )
    parser.add_argument(
        "--fps", type=float, default=30.0, help="video frames per second (default: %(default)g)"
    )
    parser.add_argument(
        "--camera",
        metavar="NAME",
        help="a camera of the model, or 'free' (default: front, if the model has it)",
    )
    parser.add_argument(
        "--ghost", action="store_true", help="draw the commanded pose translucent over the measured one"
    )
    parser.add_argument(
        "--log",
        metavar="RUN.csv",
        help="render this recorded run (from `player play --log`) instead of simulating",
    )
    parser.add_argument(
        "--start", type=float, default=None, metavar="S", help="first frame's animation time, s (default: 0)"
    )
    parser.add_argument(
        "--end",
        type=float,
        default=None,
        metavar="S",
        help="animation time the video ends at, s (default: the end)",
    )
    parser.add_argument(
        "--rate",
        type=float,
        default=100.0,
        metavar="HZ",
        help="control rate of the simulated run, Hz (default: %(default)g)",
    )
    parser.add_argument(
        "--clamp",
        action="store_true",
        help="render even if the pre-flight check finds limit violations (clamped)",
    )
    parser.add_argument(
        "--encoder", choices=ENCODERS, default="auto", help="how frames are written (default: auto)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run `player render`."""
    from player.kinematics import load_model
    from player.render.encoders import BackgroundEncoder, open_encoder, wants_folder
    from player.render.frame_source import FrameSource
    from player.render.hud import Hud
    from player.render.offscreen import OffscreenRenderer
    from player.render.presets import preset_named
    from player.render.run_log import read_run_log
    from player.render.video import render_video
    from player.robot import load_robot

    if args.animation is None and args.log is None:
        raise InputError("expected an animation file (ANIM), or --log RUN.csv to render a recorded run")
    _check_out(args)
    if not (math.isfinite(args.fps) and 1 <= args.fps <= 240):
        raise InputError(
            f"expected a frame rate from 1 to 240 frames per second, found {args.fps:g}", field="--fps"
        )
    preset = preset_named(args.preset)
    robot = load_robot(args.robot)
    animation = None
    if args.animation is not None:
        from player.animation import load_animation

        animation = load_animation(args.animation)
    log = read_run_log(args.log) if args.log is not None else None
    if log is not None:
        _check_log(log, robot, args)
    joint_names = log.joint_names if log is not None else robot.joint_names
    model = load_model(robot)
    # The renderer first: a missing GL or a small offscreen buffer fails before any simulation.
    with OffscreenRenderer(
        model, joint_names, preset, camera=args.camera, source=str(robot.model_path)
    ) as renderer:
        physics_s = 0.0
        if log is None:
            assert animation is not None
            log, physics_s, start, end = _simulate(args, animation, robot)
        else:
            start = args.start
            end = args.end
            if end is None and animation is not None:
                end = min(animation.duration, float(log.times[-1]))
        frames = FrameSource(log, args.fps, start=start, end=end)
        renderer.frame_motion(frames.poses())  # no --camera and no `front`: keep the whole motion in frame
        # The HUD's timeline is the whole animation (or the whole logged run), also when a clip is rendered.
        whole_end = animation.duration if animation is not None else float(log.times[-1])
        hud = Hud(
            preset.width,
            preset.height,
            min(0.0, frames.start) if log.times[0] <= 0 else float(log.times[0]),
            max(whole_end, frames.end),
            _key_times(animation),
            ghost=args.ghost,
            title=Path(args.log or args.animation).name,
        )
        encoder = BackgroundEncoder(
            open_encoder(args.out, preset.width, preset.height, args.fps, args.encoder)
        )
        with _progress(len(frames), enabled=not args.quiet) as progress:
            timings = render_video(frames, renderer, encoder, hud=hud, ghost=args.ghost, progress=progress)
        gl = renderer.gl_backend
    if not args.quiet:
        per_frame = timings.per_frame_ms()
        # The whole animation is simulated, also for a clip: per frame of the whole run.
        run_frames = max((float(log.times[-1]) - float(log.times[0])) * args.fps, 1.0)
        physics = 1e3 * physics_s / run_frames
        video_s = len(frames) / args.fps
        wall_s = timings.wall_s + physics_s
        speed = video_s / wall_s if wall_s > 0 else math.inf
        kind = "PNG frames" if wants_folder(args.out) else f"H.264 ({encoder.name})"
        print(
            f"wrote {args.out}: {len(frames)} frames, {preset.width}x{preset.height} at {args.fps:g} fps, "
            f"{video_s:.2f} s of t = {frames.start:g} to {frames.end:g} s, {kind}, MUJOCO_GL={gl}"
        )
        print(
            f"ms per frame: render {per_frame['render']:.1f}, hud {per_frame['hud']:.1f}, "
            f"encode {per_frame['encode']:.1f} (alongside), physics {physics:.1f}; {speed:.2f}x real time"
        )
    return 0


def _simulate(
    args: argparse.Namespace, animation: Animation, robot: Robot
) -> tuple[RunLog, float, float, float]:
    """Play the whole animation as `play --fast` does; return its log, the time it took and the video's span.

    The whole animation, whatever --start and --end say: a clip of it then shows the arm as it moves in the
    full performance (with its lag and sag carried in), rather than a fresh soft start at --start.
    """
    from player.backends.registry import open_backend
    from player.cli import ik_progress
    from player.playback.options import PlaybackOptions
    from player.playback.session import plan
    from player.render.simulated_run import simulate_run

    with ik_progress() as progress:
        the_plan = plan(animation, robot, PlaybackOptions(rate=args.rate), progress)
    the_plan.raise_if_unsafe(clamp=args.clamp)
    for moving in the_plan.moving_at_end:
        warnings.warn(f"{args.animation}: {moving.describe()}", PlayerWarning, stacklevel=2)
    with open_backend(robot, "sim", dt=the_plan.options.dt) as backend:
        result = simulate_run(the_plan, backend, clamp=args.clamp)
    duration = the_plan.motion.duration
    start = 0.0 if args.start is None else args.start
    end = duration if args.end is None else args.end
    if not (0.0 <= start < duration):
        raise InputError(
            f"expected a time within the animation (0 to {duration:g} s), found {start:g}", field="--start"
        )
    if not start < end <= duration:
        raise InputError(
            f"expected a time after --start ({start:g} s) and within the animation (up to {duration:g} s), "
            f"found {end:g}",
            field="--end",
        )
    return result.log, result.physics_s, start, end


def _key_times(animation: object) -> list[float]:
    if animation is None:
        return []
    times: list[float] = []
    for track in animation.tracks.values():  # type: ignore[attr-defined]
        times += [float(t) for t in track.curve.times]
    for pose in animation.poses.values():  # type: ignore[attr-defined]
        times += [float(t) for t in pose.times]
    return times


#: Most frames a render makes (over 9 hours at 30 fps): a longer log is a typo or a hostile row, as for a run's ticks.
MAX_FRAMES = 1_000_000


def _check_log(log: Any, robot: Any, args: argparse.Namespace) -> None:
    """Refuse a log whose joints the robot lacks (naming the log's header) or whose span is too many frames."""
    from player.errors import UnknownNameError

    for name in log.joint_names:
        if name not in robot.joint_names:
            raise UnknownNameError("joint", name, robot.joint_names, source=args.log, field="header")
    first = float(log.times[0]) if args.start is None else max(float(log.times[0]), args.start)
    last = float(log.times[-1]) if args.end is None else min(float(log.times[-1]), args.end)
    frames = (last - first) * args.fps
    if frames > MAX_FRAMES:
        raise InputError(
            f"from t = {first:g} to {last:g} s is {frames:,.0f} frames at {args.fps:g} fps, more than "
            f"{MAX_FRAMES:,}; is a time a typo? (--start/--end render a part)",
            source=args.log,
            field="t",
        )


def _check_out(args: argparse.Namespace) -> None:
    """Fail before anything is simulated when --out cannot be written or would replace an input."""
    from player.cli import check_output
    from player.render.encoders import wants_folder

    if wants_folder(args.out):
        parent = Path(args.out).resolve().parent
        if not parent.is_dir():
            raise InputError(f"folder {parent} does not exist", source=args.out, field="--out")
    else:
        check_output(args.out, "--out", reads=(args.animation, args.log))


class _progress:
    """A tqdm bar on stderr while frames are rendered, only on a terminal; yields its ``update`` or None."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total = total
        self.enabled = enabled and sys.stderr.isatty()
        self._bar: Any = None

    def __enter__(self):  # type: ignore[no-untyped-def]
        if not self.enabled:
            return None
        from tqdm import tqdm

        self._bar = tqdm(total=self.total, unit="frame", desc="rendering", file=sys.stderr, leave=False)
        return self._bar.update

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.close()
