"""The HUD: drawn on its two bands only, with the time, the worst error, and the keys as they pass."""

from __future__ import annotations

import math

import numpy as np

from player.render.frame_source import VideoFrame
from player.render.hud import Hud


def frame(t, worst_deg=1.0, joint="elbow"):
    return VideoFrame(0, t, np.zeros(2), np.zeros(2), math.radians(worst_deg), joint)


def draw(hud, f, value=120):
    pixels = np.full((hud.height, hud.width, 3), value, dtype=np.uint8)
    hud.draw(pixels, f)
    return pixels


def test_only_the_top_and_bottom_bands_change():
    hud = Hud(640, 360, 0.0, 4.0, [0.0, 1.0, 2.0, 4.0], ghost=True, title="x.yaml")
    pixels = draw(hud, frame(1.5))
    changed_rows = np.flatnonzero(np.any(pixels != 120, axis=(1, 2)))
    assert changed_rows.min() == 0 and changed_rows.max() == 359
    middle = pixels[hud._top : 360 - hud._bottom]
    assert np.all(middle == 120)


def test_text_follows_time_and_error():
    hud = Hud(640, 360, 0.0, 4.0)
    top = slice(0, hud._top)
    a, b = draw(hud, frame(1.0))[top], draw(hud, frame(2.0))[top]
    assert np.any(a != b)
    assert np.array_equal(draw(hud, frame(1.0))[top], a)  # deterministic
    assert np.any(draw(hud, frame(1.0, worst_deg=3.0))[top] != a)
    # The same text at 720p is drawn larger.
    big = Hud(1280, 720, 0.0, 4.0)
    lit = np.count_nonzero(draw(big, frame(1.0), value=0)[: big._top].max(axis=2) > 128)
    assert lit > 2.5 * np.count_nonzero(draw(hud, frame(1.0), value=0)[top].max(axis=2) > 128)


def test_a_key_flashes_as_the_playhead_passes_it():
    hud = Hud(640, 360, 0.0, 4.0, [2.0])
    bottom = slice(360 - hud._bottom, 360)

    def amber(pixels):  # the flash colour (255, 200, 60) on a half-darkened grey
        p = pixels[bottom].astype(int)
        return int(np.count_nonzero((p[..., 0] > 200) & (p[..., 2] < 100)))

    assert amber(draw(hud, frame(1.9))) == 0  # not yet
    assert amber(draw(hud, frame(2.1))) > 10  # just passed
    assert amber(draw(hud, frame(2.6))) == 0  # passed a while ago: plain white


def test_keys_outside_the_span_are_not_drawn():
    hud = Hud(640, 360, 1.0, 2.0, [0.0, 1.5, 3.0])
    assert hud.key_times.tolist() == [1.5]
