"""Rendering a whole video: each frame drawn, overlaid and encoded, with the time each stage took."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import NamedTuple

from player.render.encoders import BackgroundEncoder, Encoder
from player.render.frame_source import FrameSource
from player.render.hud import Hud
from player.render.offscreen import OffscreenRenderer

__all__ = ["RenderTimings", "render_video"]


class RenderTimings(NamedTuple):
    """Where a video's time went (s, totals over all frames).

    Attributes:
        frames: Frames written.
        render_s: Scene update, rasterisation and readback.
        hud_s: Drawing the overlay.
        encode_s: Encoding, and finishing the file. With a :class:`BackgroundEncoder` this is the worker's
            time, which overlaps with rendering: the stages then add up to more than ``wall_s``.
        wall_s: The whole video, start to finished file.
    """

    frames: int
    render_s: float
    hud_s: float
    encode_s: float
    wall_s: float

    def per_frame_ms(self) -> dict[str, float]:
        """Milliseconds per frame, per stage."""
        n = max(self.frames, 1)
        return {
            "render": 1e3 * self.render_s / n,
            "hud": 1e3 * self.hud_s / n,
            "encode": 1e3 * self.encode_s / n,
        }


def render_video(
    frames: FrameSource,
    renderer: OffscreenRenderer,
    encoder: Encoder,
    *,
    hud: Hud | None = None,
    ghost: bool = False,
    progress: Callable[[int], None] | None = None,
) -> RenderTimings:
    """Render every frame of ``frames`` into ``encoder`` and finish it.

    The encoder is closed here: the file is complete when this returns; on an error it is removed.

    Args:
        frames: The states to show.
        renderer: Draws a state.
        encoder: Takes the frames.
        hud: The overlay, or None for bare frames.
        ghost: Draw the commanded pose translucent over the measured one.
        progress: Called with 1 after each frame (a progress bar's ``update``).
    """
    render_s = hud_s = encode_s = 0.0
    clock = time.perf_counter
    started = clock()
    with encoder:
        for frame in frames:
            t0 = clock()
            pixels = renderer.render(frame.measured, frame.commanded if ghost else None)
            t1 = clock()
            if hud is not None:
                hud.draw(pixels, frame)
            t2 = clock()
            encoder.write(pixels)
            t3 = clock()
            render_s += t1 - t0
            hud_s += t2 - t1
            encode_s += t3 - t2
            if progress is not None:
                progress(1)
        t4 = clock()
        encoder.close()
        encode_s += clock() - t4
    if isinstance(encoder, BackgroundEncoder):
        encode_s = encoder.busy_s
    return RenderTimings(len(frames), render_s, hud_s, encode_s, clock() - started)
