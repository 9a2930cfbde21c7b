"""A video preview made from a script: an animation played on the simulated arm, or a recorded run, to MP4 or PNG.

:func:`render_preview` is what ``player render`` runs: it plays the animation exactly as a fast ``player play``
does (soft start, pre-flight check, safety filter, MuJoCo physics on a simulated clock), or reads a run recorded
in ``player play``'s log, and renders what was measured, frame by frame at the video rate, with the commanded
pose as an optional ghost and a HUD. The :class:`Preview` it returns says what was written and where the time went.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

from player.animation import Animation, load_animation
from player.errors import InputError, OptionError, PlayerWarning, UnknownNameError
from player.render.frame_source import FrameSource
from player.render.hud import Hud
from player.render.presets import RenderPreset, preset_named
from player.render.run_log import RunLog, read_run_log
from player.render.video import RenderTimings
from player.robot import Robot, load_robot

__all__ = ["MAX_FRAMES", "Preview", "render_preview"]

#: Most frames a render makes (over 9 hours at 30 fps): a longer log is a typo or a hostile row, as for a run's ticks.
MAX_FRAMES = 1_000_000

#: Told ``(done, total)``: pose samples solved, or frames rendered.
Progress = Callable[[int, int], None]


class Preview(NamedTuple):
    """A finished preview.

    Attributes:
        out: The video file, or the folder of PNG frames.
        frames: Frames written.
        width: Frame width (px).
        height: Frame height (px).
        fps: Video frames per second.
        start: Animation time of the first frame (s).
        end: Animation time the video ends at (s).
        encoder: ``PNG frames``, or the H.264 encoder's name.
        gl_backend: The ``MUJOCO_GL`` value that rendered.
        timings: Where the rendering time went.
        physics_s: Wall time of the simulated run (s; 0 for a recorded run).
        run_s: Length of the whole run the frames were sampled from (s), soft start and settle included.
    """

    out: Path
    frames: int
    width: int
    height: int
    fps: float
    start: float
    end: float
    encoder: str
    gl_backend: str
    timings: RenderTimings
    physics_s: float
    run_s: float


def render_preview(
    out: str | os.PathLike[str],
    animation: str | os.PathLike[str] | Animation | None = None,
    *,
    robot: str | os.PathLike[str] | Robot | None = None,
    log: str | os.PathLike[str] | None = None,
    preset: str = "draft",
    fps: float = 30.0,
    camera: str | None = None,
    ghost: bool = False,
    start: float | None = None,
    end: float | None = None,
    rate: float = 100.0,
    clamp: bool = False,
    encoder: str = "auto",
    solve_progress: Progress | None = None,
    frame_progress: Progress | None = None,
) -> Preview:
    """Render ``animation`` played on the simulated arm (or the run recorded in ``log``) into ``out``.

    Args:
        out: ``FILE.mp4``, or a folder (ending in ``/``) for PNG frames.
        animation: An animation file or a loaded animation; optional with ``log`` (it then marks the keys).
        robot: The robot file (or robot) whose MJCF is drawn; the shipped simulated arm when None.
        log: A run's log (as ``player play`` writes it), rendered instead of simulating.
        preset: ``draft`` or ``review`` (:mod:`player.render.presets`).
        fps: Video frames per second (1 to 240).
        camera: A camera of the model, or ``free`` (default: ``front`` if any, else the whole motion in frame).
        ghost: Draw the commanded pose translucent over the measured one.
        start: Animation time of the first frame (s); 0 (or the log's first row) when None.
        end: Animation time the video ends at (s); the end when None.
        rate: Control rate of the simulated run (Hz).
        clamp: Render even if the pre-flight check finds limit violations (clamped).
        encoder: ``auto``, ``pyav``, ``ffmpeg`` or ``png`` (:mod:`player.render.encoders`).
        solve_progress: Told ``(solved, total)`` pose samples while pose tracks are solved.
        frame_progress: Told ``(1, total)`` after each frame.

    Raises:
        InputError: Bad input (neither animation nor log, a frame rate, a time outside the animation, a log
            the robot does not fit).
        PlayerError: What loading, planning, simulating or rendering raises (no GL or encoder, an unsafe plan).
    """
    from player.kinematics import load_model
    from player.render.encoders import BackgroundEncoder, open_encoder, wants_folder
    from player.render.offscreen import OffscreenRenderer
    from player.render.video import render_video

    if animation is None and log is None:
        raise InputError("expected an animation or a run log to render, found neither", field="animation")
    if not (math.isfinite(fps) and 1 <= fps <= 240):
        raise OptionError(
            f"expected a frame rate from 1 to 240 frames per second, found {fps:g}", field="fps"
        )
    look = preset_named(preset)
    robot, animation, run = _inputs(robot, animation, log, fps, start, end)
    joint_names = run.joint_names if run is not None else robot.joint_names
    # The renderer first: a missing GL or a small offscreen buffer fails before any simulation.
    with OffscreenRenderer(
        load_model(robot), joint_names, look, camera=camera, source=str(robot.model_path)
    ) as renderer:
        physics_s = 0.0
        if run is None:
            assert animation is not None
            run, physics_s, start, end = _simulate(animation, robot, rate, clamp, start, end, solve_progress)
        elif end is None and animation is not None:
            end = min(animation.duration, float(run.times[-1]))
        frames = FrameSource(run, fps, start=start, end=end)
        renderer.frame_motion(frames.poses())  # no camera and no `front`: keep the whole motion in frame
        title = Path(log if log is not None else _source_of(animation)).name
        hud, total = _hud(look, frames, run, animation, ghost, title), len(frames)
        writer = BackgroundEncoder(open_encoder(str(out), look.width, look.height, fps, encoder))
        each = None if frame_progress is None else lambda done: frame_progress(done, total)
        timings = render_video(frames, renderer, writer, hud=hud, ghost=ghost, progress=each)
        gl = renderer.gl_backend
    kind = "PNG frames" if wants_folder(str(out)) else f"H.264 ({writer.name})"
    run_s = float(run.times[-1]) - float(run.times[0])
    return Preview(
        Path(out), len(frames), look.width, look.height, fps, frames.start, frames.end, kind, gl, timings,
        physics_s, run_s,
    )  # fmt: skip


def _inputs(
    robot: str | os.PathLike[str] | Robot | None,
    animation: str | os.PathLike[str] | Animation | None,
    log: str | os.PathLike[str] | None,
    fps: float,
    start: float | None,
    end: float | None,
) -> tuple[Robot, Animation | None, RunLog | None]:
    """The robot, the animation and the recorded run, loaded (the run checked against the robot)."""
    robot = robot if isinstance(robot, Robot) else load_robot(robot)
    if animation is not None and not isinstance(animation, Animation):
        animation = load_animation(animation)
    run = read_run_log(log) if log is not None else None
    if run is not None:
        _check_log(run, robot, fps, start, end, str(log))
    return robot, animation, run


def _hud(
    look: RenderPreset, frames: FrameSource, run: RunLog, animation: Animation | None, ghost: bool, title: str
) -> Hud:
    """The overlay, its timeline the whole animation (or the whole logged run), also when a clip is rendered."""
    whole_end = animation.duration if animation is not None else float(run.times[-1])
    return Hud(
        look.width,
        look.height,
        min(0.0, frames.start) if run.times[0] <= 0 else float(run.times[0]),
        max(whole_end, frames.end),
        _key_times(animation),
        ghost=ghost,
        title=title,
    )


def _simulate(
    animation: Animation,
    robot: Robot,
    rate: float,
    clamp: bool,
    start: float | None,
    end: float | None,
    progress: Progress | None,
) -> tuple[RunLog, float, float, float]:
    """Play the whole animation as a fast `play` does; return its log, the time it took and the video's span.

    The whole animation, whatever ``start`` and ``end`` say: a clip of it then shows the arm as it moves in the
    full performance (with its lag and sag carried in), rather than a fresh soft start at ``start``.
    """
    from player.backends.registry import open_backend
    from player.playback.options import PlaybackOptions
    from player.playback.session import plan
    from player.render.simulated_run import simulate_run

    the_plan = plan(animation, robot, PlaybackOptions(rate=rate), progress)
    the_plan.raise_if_unsafe(clamp=clamp)
    for moving in the_plan.moving_at_end:
        warnings.warn(f"{_source_of(animation)}: {moving.describe()}", PlayerWarning, stacklevel=3)
    with open_backend(robot, "sim", dt=the_plan.options.dt) as backend:
        result = simulate_run(the_plan, backend, clamp=clamp)
    duration = the_plan.motion.duration
    start = 0.0 if start is None else start
    end = duration if end is None else end
    if not (0.0 <= start < duration):
        raise OptionError(
            f"expected a time within the animation (0 to {duration:g} s), found {start:g}", field="start"
        )
    if not start < end <= duration:
        raise OptionError(
            f"expected a time after the start ({start:g} s) and within the animation (up to {duration:g} s), "
            f"found {end:g}",
            field="end",
        )
    return result.log, result.physics_s, start, end


def _source_of(animation: Animation | None) -> str:
    return str(animation.source) if animation is not None and animation.source else "animation"


def _key_times(animation: Animation | None) -> list[float]:
    if animation is None:
        return []
    times: list[float] = []
    for track in animation.tracks.values():
        times += [float(t) for t in track.curve.times]
    for pose in animation.poses.values():
        times += [float(t) for t in pose.times]
    return times


def _check_log(
    log: RunLog, robot: Robot, fps: float, start: float | None, end: float | None, source: str
) -> None:
    """Refuse a log whose joints the robot lacks (naming the log's header) or whose span is too many frames."""
    for name in log.joint_names:
        if name not in robot.joint_names:
            raise UnknownNameError("joint", name, robot.joint_names, source=source, field="header")
    first = float(log.times[0]) if start is None else max(float(log.times[0]), start)
    last = float(log.times[-1]) if end is None else min(float(log.times[-1]), end)
    frames = (last - first) * fps
    if frames > MAX_FRAMES:
        raise InputError(
            f"from t = {first:g} to {last:g} s is {frames:,.0f} frames at {fps:g} fps, more than "
            f"{MAX_FRAMES:,}; is a time a typo? (a start and an end render a part)",
            source=source,
            field="t",
        )
