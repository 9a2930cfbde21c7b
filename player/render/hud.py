"""Hud: the small overlay on each frame: animation time, keyframe markers as they pass, worst tracking error.

Drawn with Pillow on two bands of the frame only (a top line of text and a timeline along the bottom), so a
720p frame is not converted whole. Sizes scale with the frame height: the same layout at 360p and 720p.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from player.render.frame_source import VideoFrame

__all__ = ["Hud"]

#: How long (s) a key's marker stays highlighted after the playhead passes it.
KEY_FLASH_S = 0.3
_TEXT = (255, 255, 255)
_DIM = (150, 160, 175)
_KEY = (255, 200, 60)
_GHOST = (60, 255, 120)


class Hud:
    """Draws the overlay in place on RGB frames of one size.

    Args:
        width: Frame width (pixels).
        height: Frame height (pixels).
        start: The timeline's left edge, animation time (s): the animation's start (a clip may start later).
        end: The timeline's right edge (s): the animation's end.
        key_times: Animation times of the keys (s), marked on the timeline; empty when unknown (a log alone).
        ghost: Whether the frames show the ghost (adds a legend).
        title: Text at the top right (the animation or log's name), or empty.
    """

    def __init__(
        self,
        width: int,
        height: int,
        start: float,
        end: float,
        key_times: Sequence[float] = (),
        *,
        ghost: bool = False,
        title: str = "",
    ) -> None:
        self.width, self.height = width, height
        self.start, self.end = start, end
        self.key_times = np.unique(np.asarray([t for t in key_times if start <= t <= end], dtype=float))
        self.ghost = ghost
        self.title = title
        size = max(10, round(height / 24))
        self._glyphs = _Glyphs(_font(size))
        self._size = size
        self._top = size + size // 2 + 4  # the text band
        self._bottom = max(12, round(height / 20))  # the timeline band
        self._margin = max(6, round(width / 64))

    def draw(self, pixels: np.ndarray, frame: VideoFrame) -> None:
        """Draw the overlay for ``frame`` onto ``pixels`` (``(height, width, 3)`` uint8, changed in place)."""
        self._text_band(pixels[: self._top], frame)
        self._timeline(pixels[self.height - self._bottom :], frame.t)

    def _text_band(self, band: np.ndarray, frame: VideoFrame) -> None:
        band //= 2  # darken: the text stays readable over the sky and the floor
        x, y = self._margin, max(0, (self._top - self._glyphs.line_height) // 2)
        label = "soft start  " if frame.t < self.start - 1e-9 else ""
        x = self._glyphs.draw(band, (x, y), f"{label}t {frame.t:6.2f} / {self.end:.2f} s    ", _TEXT)
        error = f"worst error {math.degrees(frame.worst_error):.1f}\N{DEGREE SIGN} ({frame.worst_joint})    "
        x = self._glyphs.draw(band, (x, y), error, _TEXT)
        if self.ghost:
            self._glyphs.draw(band, (x, y), "ghost = commanded", _GHOST)
        if self.title:
            width = self._glyphs.length(self.title)
            self._glyphs.draw(band, (self.width - self._margin - width, y), self.title, _DIM)

    def _timeline(self, band: np.ndarray, t: float) -> None:
        band //= 2
        image = Image.fromarray(band)
        draw = ImageDraw.Draw(image)
        left, right = self._margin, self.width - self._margin
        mid = self._bottom // 2
        draw.line([(left, mid), (right, mid)], fill=_DIM, width=1)

        def x_at(time: float) -> float:
            span = max(self.end - self.start, 1e-9)
            return left + (right - left) * min(max((time - self.start) / span, 0.0), 1.0)

        half = max(3, self._bottom // 3)
        for key in self.key_times:
            passed = key <= t + 1e-9
            flash = passed and t - key < KEY_FLASH_S
            colour = _KEY if flash else _TEXT if passed else _DIM
            grow = 2 if flash else 0
            x = x_at(float(key))
            draw.rectangle([x - 1 - grow, mid - half - grow, x + 1 + grow, mid + half + grow], fill=colour)
        x = x_at(t)
        draw.polygon([(x - half, 0), (x + half, 0), (x, mid)], fill=_GHOST if self.ghost else _TEXT)
        band[:] = np.asarray(image)


class _Glyphs:
    """Text drawn from cached per-character masks, blended with numpy.

    FreeType renders each character once, not every frame (a string costs about a millisecond here, and the
    time changes every frame), and one numpy blend per string replaces Pillow's per-call overhead. A HUD line is
    short, so kerning between characters is not missed.
    """

    def __init__(self, font: ImageFont.FreeTypeFont | ImageFont.ImageFont) -> None:
        self.font = font
        _, _, _, bottom = (int(v) for v in font.getbbox("Ag\N{DEGREE SIGN}(|"))
        self.line_height = bottom + 2
        self._glyphs: dict[str, tuple[np.ndarray, int]] = {}
        self._strings: dict[str, np.ndarray] = {}

    def _glyph(self, char: str) -> tuple[np.ndarray, int]:
        cached = self._glyphs.get(char)
        if cached is None:
            advance = round(self.font.getlength(char))
            right = int(self.font.getbbox(char)[2]) if not char.isspace() else advance
            cell = Image.new("L", (max(1, right, advance), self.line_height))
            ImageDraw.Draw(cell).text((0, 0), char, font=self.font, fill=255)
            cached = (np.asarray(cell, dtype=np.uint16), advance)
            self._glyphs[char] = cached
        return cached

    def mask(self, text: str) -> np.ndarray:
        """Coverage of ``text`` (0-255), ``(line_height, width)``."""
        cached = self._strings.get(text)
        if cached is not None:
            return cached
        glyphs = [self._glyph(c) for c in text]
        width = sum(advance for _, advance in glyphs) + max((g.shape[1] for g, _ in glyphs[-1:]), default=0)
        out = np.zeros((self.line_height, max(1, width)), dtype=np.uint16)
        x = 0
        for glyph, advance in glyphs:
            region = out[:, x : x + glyph.shape[1]]
            np.maximum(region, glyph[:, : region.shape[1]], out=region)
            x += advance
        if len(self._strings) > 256:  # the time string is new every frame: keep the cache small
            self._strings.clear()
        self._strings[text] = out
        return out

    def length(self, text: str) -> int:
        """Advance of ``text`` in pixels."""
        return sum(self._glyph(c)[1] for c in text)

    def draw(self, band: np.ndarray, xy: tuple[int, int], text: str, fill: tuple[int, int, int]) -> int:
        """Blend ``text`` onto ``band`` with its top left at ``xy``; return the x where the next text starts."""
        x, y = xy
        mask = self.mask(text)
        height = min(mask.shape[0], band.shape[0] - y)
        width = min(mask.shape[1], band.shape[1] - x)
        if height > 0 and width > 0:
            alpha = mask[:height, :width, None]
            region = band[y : y + height, x : x + width]
            colour = np.asarray(fill, dtype=np.uint16)
            region[:] = ((region * (255 - alpha) + colour * alpha) // 255).astype(np.uint8)
        return x + self.length(text)


def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):  # Pillow < 10.1, or built without FreeType: the fixed bitmap font
        return ImageFont.load_default()
