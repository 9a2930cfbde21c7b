"""Render presets: frame size and the quality knobs that decide what a frame costs on a CPU.

Costs measured with llvmpipe on 2 cores (``shared/reference/preview.md`` section 1.2): 4x MSAA triples the cost
at 720p and the default 4096-square shadow map is the single most expensive item, so neither preset uses MSAA,
and only ``review`` draws shadows, from a 1024-square map. Measured here (CPU time of a 720p frame with the
ghost): shadows double it (79 to 177 ms), the floor's reflection adds a fifth more (217 ms).
"""

from __future__ import annotations

from dataclasses import dataclass

from player.errors import UnknownOptionError

__all__ = ["DRAFT", "PRESETS", "REVIEW", "RenderPreset", "preset_named"]


@dataclass(frozen=True)
class RenderPreset:
    """How frames are drawn.

    Attributes:
        name: ``draft`` or ``review``.
        width: Frame width (pixels).
        height: Frame height (pixels).
        offsamples: Multisampling of the offscreen buffer (MuJoCo's ``visual/quality/offsamples``; 0 = none).
        shadowsize: Side of the shadow map (pixels, ``visual/quality/shadowsize``).
        shadows: Draw shadows.
        reflection: Draw reflections on reflective materials (the floor).
        numslices: Slices of round geoms (``visual/quality/numslices``; MuJoCo's default 28).
        numstacks: Stacks of round geoms (``visual/quality/numstacks``; default 16).
        numquads: Quads per box face side (``visual/quality/numquads``; default 4), for per-vertex lighting.
    """

    name: str
    width: int
    height: int
    offsamples: int
    shadowsize: int
    shadows: bool
    reflection: bool
    numslices: int = 28
    numstacks: int = 16
    numquads: int = 4


#: 640x360, no shadows, no reflection, no MSAA, coarser round geoms (llvmpipe transforms vertices on one core;
#: this cut the CPU time of a frame with the ghost by a third here, at 360p the facets do not show).
DRAFT = RenderPreset(
    "draft", 640, 360, offsamples=0, shadowsize=1024, shadows=False, reflection=False,
    numslices=12, numstacks=6, numquads=1,
)  # fmt: skip
#: 1280x720 with shadows (1024-square map), no MSAA, no reflection: the floor's mirror image is a second pass
#: over the scene, a fifth of the CPU time of a 720p frame here, for a faint image in the floor.
REVIEW = RenderPreset("review", 1280, 720, offsamples=0, shadowsize=1024, shadows=True, reflection=False)
PRESETS = {p.name: p for p in (DRAFT, REVIEW)}


def preset_named(name: str) -> RenderPreset:
    """The preset called ``name``.

    Raises:
        UnknownOptionError: No preset has that name (the message lists them).
    """
    if name not in PRESETS:
        raise UnknownOptionError("preset", name, PRESETS, field="preset")
    return PRESETS[name]
