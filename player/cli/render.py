"""`player render`: an MP4 of an animation played on the simulated arm, or of a recorded run, made headless."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Any

from player.cli import common_options
from player.errors import InputError

if TYPE_CHECKING:
    from player.render.preview import Preview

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
    from player.cli import ik_progress
    from player.render.preview import render_preview

    if args.animation is None and args.log is None:
        raise InputError("expected an animation file (ANIM), or --log RUN.csv to render a recorded run")
    _check_out(args)
    with ExitStack() as solving_bar, _progress(enabled=not args.quiet) as frame_bar:
        solving = solving_bar.enter_context(ik_progress())

        def rendering(done: int, total: int) -> None:
            solving_bar.close()  # the pose tracks are solved: their bar goes
            if frame_bar is not None:
                frame_bar(done, total)

        preview = render_preview(
            args.out,
            args.animation,
            robot=args.robot,
            log=args.log,
            preset=args.preset,
            fps=args.fps,
            camera=args.camera,
            ghost=args.ghost,
            start=args.start,
            end=args.end,
            rate=args.rate,
            clamp=args.clamp,
            encoder=args.encoder,
            solve_progress=solving,
            frame_progress=rendering,
        )
    if not args.quiet:
        _print_summary(args.out, preview)
    return 0


def _print_summary(out: str, preview: Preview) -> None:
    """What was written, and where the time went per frame."""
    per_frame = preview.timings.per_frame_ms()
    # The whole animation is simulated, also for a clip: per frame of the whole run.
    run_frames = max(preview.run_s * preview.fps, 1.0)
    physics = 1e3 * preview.physics_s / run_frames
    video_s = preview.frames / preview.fps
    wall_s = preview.timings.wall_s + preview.physics_s
    speed = video_s / wall_s if wall_s > 0 else math.inf
    print(
        f"wrote {out}: {preview.frames} frames, {preview.width}x{preview.height} at {preview.fps:g} fps, "
        f"{video_s:.2f} s of t = {preview.start:g} to {preview.end:g} s, {preview.encoder}, "
        f"MUJOCO_GL={preview.gl_backend}"
    )
    print(
        f"ms per frame: render {per_frame['render']:.1f}, hud {per_frame['hud']:.1f}, "
        f"encode {per_frame['encode']:.1f} (alongside), physics {physics:.1f}; {speed:.2f}x real time"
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
    """A tqdm bar on stderr while frames are rendered, only on a terminal; yields its update ``(done, total)`` or None.

    The bar opens at the first frame, when the total is known.
    """

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self._bar: Any = None

    def __enter__(self) -> Callable[[int, int], None] | None:
        return self._update if self.enabled else None

    def _update(self, done: int, total: int) -> None:
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit="frame", desc="rendering", file=sys.stderr, leave=False)
        self._bar.update(done)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.close()
