"""Teach and replay: hand-guide the robot with torque off, capture poses or a continuous take, keep it as keys.

:mod:`~player.teach.session` runs a take, :mod:`~player.teach.journal` keeps it crash-safe on disk while it is
recorded, :mod:`~player.teach.take_file` writes it (or recovers a journal), and :mod:`~player.teach.reduction`
turns a continuous take into a few editable keys.
"""

from player.teach.journal import TakeJournal, read_journal
from player.teach.reduction import Reduction, reduce_take
from player.teach.session import TeachResult, TeachSession, TeachStatus
from player.teach.take_file import TakeFiles, recover, write_take

__all__ = [
    "Reduction",
    "TakeFiles",
    "TakeJournal",
    "TeachResult",
    "TeachSession",
    "TeachStatus",
    "read_journal",
    "recover",
    "reduce_take",
    "write_take",
]
