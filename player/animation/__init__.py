"""The animation file format (version 1): the values, the reader that validates, the writer that saves.

The reader and the writer import the model; the model imports neither.
"""

from player.animation.model import FORMAT_VERSION, UNITS, Animation, JointTrack, PoseTrack, sample_times
from player.animation.reader import load_animation, parse_animation
from player.animation.writer import animation_document, animation_text, save_animation

__all__ = [
    "FORMAT_VERSION",
    "UNITS",
    "Animation",
    "JointTrack",
    "PoseTrack",
    "animation_document",
    "animation_text",
    "load_animation",
    "parse_animation",
    "sample_times",
    "save_animation",
]
