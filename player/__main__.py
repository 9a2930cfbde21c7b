"""``python -m player``: the same as the ``player`` command."""

from player.cli import entry_point

entry_point()
