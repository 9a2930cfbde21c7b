"""Previews people look at: the arm rendered headless at each frame's state, with a ghost, a HUD and an encoder.

The flat API below. The renderer modules (:mod:`player.render.offscreen`, :mod:`player.render.gl_context`)
import MuJoCo and are imported from there by name, so that reading a log (``player plot`` of a run) does not load
MuJoCo.

- :mod:`~player.render.run_log`: a telemetry CSV read back as arrays (:class:`RunLog`).
- :mod:`~player.render.frame_source`: the state of each video frame, sampled from a run (:class:`FrameSource`).
- :mod:`~player.render.presets`: ``draft`` and ``review``.
- :mod:`~player.render.offscreen`: :class:`~player.render.offscreen.OffscreenRenderer`, state in, RGB out.
- :mod:`~player.render.hud`: the overlay. :mod:`~player.render.encoders`: PyAV, ffmpeg pipe, PNG folder.
- :mod:`~player.render.simulated_run`: a fast run kept in memory. :mod:`~player.render.video`: the loop.
- :mod:`~player.render.preview`: :func:`~player.render.preview.render_preview`, the whole preview from a script
  (what ``player render`` runs).
"""

from player.render.frame_source import FrameSource, VideoFrame
from player.render.presets import DRAFT, PRESETS, REVIEW, RenderPreset, preset_named
from player.render.run_log import RunLog, read_run_log

__all__ = [
    "DRAFT",
    "PRESETS",
    "REVIEW",
    "FrameSource",
    "RenderPreset",
    "RunLog",
    "VideoFrame",
    "preset_named",
    "read_run_log",
]
