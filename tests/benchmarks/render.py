"""Benchmark: ms per frame of `player render` (render, HUD, encode, physics) for both presets, and real-time factor.

Run: python tests/benchmarks/render.py [--seconds 4] [--repeats 3] [--quick] [--json FILE]

Prints, measured in one run, for the demo animation (its first --seconds, 30 fps, ghost on, PyAV encoder):
  1. per preset: render (scene update + rasterise + readback), HUD, encode (PyAV, x264 veryfast crf 23, on a
     worker thread alongside rendering, as `player render` does) and physics (the simulated `play --fast` run of
     the whole demo, per frame of it), ms per frame; total = wall time per frame; video seconds per wall second.
  2. beside each, the reference: MuJoCo's own `mujoco.Renderer` at the same frame size with the model's default
     quality (4x MSAA, 4096-square shadow map, shadows and reflection), as an app would get without presets,
     and the per-frame figures measured earlier on this kind of machine (shared/reference/preview.md 1.2, 1.5).
Target (issue 25): draft at least 4x faster than real time on an idle machine (2x loaded), all stages.
Medians of --repeats runs; the machine is shared, so ratios measured in one run hold better than absolutes.
--quick: 1 s of the demo, one run per preset, a 5-frame reference.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from figures import Report, Target, add_options, print_figures

from player.animation import load_animation
from player.backends.registry import create_backend
from player.kinematics import load_model
from player.playback.loop import PlaybackOptions
from player.playback.session import plan
from player.render.encoders import BackgroundEncoder, PyAVEncoder
from player.render.frame_source import FrameSource
from player.render.hud import Hud
from player.render.offscreen import OffscreenRenderer
from player.render.presets import DRAFT, REVIEW, RenderPreset
from player.render.simulated_run import simulate_run
from player.render.video import render_video
from player.robot import configs_dir, load_robot

DEMO = configs_dir() / "animations" / "demo.yaml"
FPS = 30.0
#: preview.md 1.2 ("fast + ghost" at 640x360, "soft preview + ghost" at 1280x720, EGL), render only, ms.
PREVIEW_MD_RENDER_MS = {"draft": 4.5, "review": 19.2}


def one_run(preset: RenderPreset, seconds: float) -> dict[str, float]:
    robot = load_robot(None)
    animation = load_animation(DEMO)
    options = PlaybackOptions()
    the_plan = plan(animation, robot, options)
    with create_backend("sim", robot, dt=options.dt) as backend:
        run = simulate_run(the_plan, backend)  # the whole demo, as `player render` runs it
    physics_per_frame_ms = 1e3 * run.physics_s / (animation.duration * FPS)
    frames = FrameSource(run.log, FPS, start=0.0, end=seconds)
    keys = [float(t) for track in animation.tracks.values() for t in track.curve.times]
    hud = Hud(preset.width, preset.height, 0.0, animation.duration, keys, ghost=True, title="demo.yaml")
    with tempfile.TemporaryDirectory() as folder:
        with OffscreenRenderer(load_model(robot), robot.joint_names, preset) as renderer:
            encoder = BackgroundEncoder(
                PyAVEncoder(Path(folder) / "bench.mp4", preset.width, preset.height, FPS)
            )
            cpu = time.process_time()
            timings = render_video(frames, renderer, encoder, hud=hud, ghost=True)
            cpu = time.process_time() - cpu
    per_frame = timings.per_frame_ms()
    per_frame["physics"] = physics_per_frame_ms
    # Encoding runs on a worker thread alongside rendering (as in `player render`): the total is the wall time.
    per_frame["total"] = 1e3 * timings.wall_s / timings.frames + physics_per_frame_ms
    per_frame["cpu"] = 1e3 * cpu / len(frames)  # all threads (llvmpipe, x264): what the work costs unshared
    return per_frame


def reference_render_ms(preset: RenderPreset, frames: int = 30) -> float:
    """mujoco.Renderer with the model's default quality at the preset's size, ghost-free, ms per frame."""
    import mujoco
    import mujoco.egl  # after OffscreenRenderer set PyOpenGL up for EGL
    from mujoco.rendering.classic import gl_context

    robot = load_robot(None)
    model = load_model(robot)
    gl_context.GLContext = mujoco.egl.GLContext  # MuJoCo picked its class from MUJOCO_GL at import
    renderer = mujoco.Renderer(model, preset.height, preset.width)
    data = mujoco.MjData(model)
    home = np.asarray(robot.home)
    renderer.update_scene(data, camera="front")
    renderer.render()
    started = time.perf_counter()
    for k in range(frames):
        data.qpos[:6] = home + 0.01 * k
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera="front")
        renderer.render()
    elapsed = time.perf_counter() - started
    renderer.close()
    return 1e3 * elapsed / frames


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--seconds", type=float, default=4.0, help="seconds of the demo to render (default 4)"
    )
    parser.add_argument(
        "--repeats", type=int, default=3, help="runs per preset; medians are printed (default 3)"
    )
    add_options(parser)
    args = parser.parse_args()
    if args.quick:
        args.seconds, args.repeats = 1.0, 1
    report = Report("render", args.quick)
    reference_frames = 5 if args.quick else 30
    budget = 1e3 / FPS
    print(
        f"demo.yaml, first {args.seconds:g} s at {FPS:g} fps, ghost + HUD, PyAV; median of {args.repeats} runs"
    )
    header = f"{'preset':<8}{'size':>11}{'render':>9}{'hud':>7}{'encode':>8}{'physics':>9}{'total':>8}{'x real time':>13}{'cpu':>7}"
    print(header + f"{'ref render':>12}{'ours/ref':>10}{'preview.md':>12}")
    for preset in (DRAFT, REVIEW):
        runs = [one_run(preset, args.seconds) for _ in range(args.repeats)]
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        reference = statistics.median(
            reference_render_ms(preset, reference_frames) for _ in range(args.repeats)
        )
        print(
            f"{preset.name:<8}{preset.width:>6}x{preset.height:<4}{med['render']:>9.1f}{med['hud']:>7.1f}"
            f"{med['encode']:>8.1f}{med['physics']:>9.2f}{med['total']:>8.1f}{budget / med['total']:>12.2f}x{med['cpu']:>7.1f}"
            f"{reference:>12.1f}{med['render'] / reference:>9.2f}x{PREVIEW_MD_RENDER_MS[preset.name]:>11.1f}"
        )
        report.add(
            f"{preset.name} render", med["render"], "ms/frame", reference=("mujoco.Renderer", reference)
        )
        report.add(
            f"{preset.name} speed, all stages",
            budget / med["total"],
            "x real time",
            better="higher",
            target=Target(">=", 4.0) if preset is DRAFT else None,
        )
    print(
        "ms per frame (wall); 'x real time' = video seconds per wall second (target: draft >= 4x idle); 'cpu' = CPU ms"
        " per frame of the render loop, all threads;\n'ref render' = mujoco.Renderer at the model's default"
        " quality, same size; 'preview.md' = render ms measured earlier on this kind of machine"
    )
    print()
    print_figures(report)
    report.write(args.json)


if __name__ == "__main__":
    main()
