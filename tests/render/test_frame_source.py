"""Frames sampled from a run: count = duration x fps, states interpolated between ticks, worst error so far."""

from __future__ import annotations

import numpy as np
import pytest

from player.errors import OptionError
from player.render.frame_source import FrameSource
from player.render.run_log import RunLog


def ramp_log(dt=0.01, t0=-0.2, t1=3.0):
    """Measured = t rad on joint a, command = 2t on b; errors known in closed form."""
    t = np.arange(round((t1 - t0) / dt) + 1) * dt + t0
    commands = np.column_stack([t * 0.5, 2 * t])
    measured = np.column_stack([t, 2 * t + np.sin(3 * t)])
    return RunLog(("a", "b"), t, np.zeros_like(t), commands, measured)


def test_frame_count_and_times():
    frames = FrameSource(ramp_log(), 30, start=0.0, end=2.0)
    assert len(frames) == 60
    assert frames[0].t == 0.0 and frames[59].t == pytest.approx(59 / 30)
    assert [f.number for f in frames] == list(range(60))
    assert len(FrameSource(ramp_log(), 24, start=0.5, end=1.5)) == 24


def test_default_span_is_from_zero_to_the_end_of_the_log():
    frames = FrameSource(ramp_log(), 10)
    assert frames.start == 0.0 and frames.end == pytest.approx(3.0) and len(frames) == 30


def test_states_between_ticks_are_interpolated():
    frames = FrameSource(ramp_log(), 30, start=0.0, end=2.0)
    for frame in frames:
        # measured a = t exactly (linear in t, so linear interpolation is exact)
        assert frame.measured[0] == pytest.approx(frame.t, abs=1e-12)
        assert frame.commanded[1] == pytest.approx(2 * frame.t, abs=1e-12)


def test_worst_error_so_far_against_a_brute_force_scan():
    log = ramp_log()
    frames = FrameSource(log, 30, start=0.25, end=2.5)
    for frame in frames:
        seen = (log.times >= 0.25 - 1e-12) & (log.times <= frame.t + 1e-12)
        errors = np.abs(log.errors[seen])
        worst = errors.max()
        assert frame.worst_error == pytest.approx(worst)
        assert frame.worst_joint == log.joint_names[int(np.unravel_index(errors.argmax(), errors.shape)[1])]
    # It never decreases.
    assert np.all(np.diff([f.worst_error for f in frames]) >= 0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"start": 5.0}, "start"), ({"start": -1.0}, "start"), ({"start": 1.0, "end": 0.5}, "end"),
     ({"end": 9.0}, "end"), ({"fps": 0.0}, "fps")],
)  # fmt: skip
def test_bad_spans_name_the_parameter(kwargs, field):
    fps = kwargs.pop("fps", 30)
    with pytest.raises(OptionError) as info:
        FrameSource(ramp_log(), fps, **kwargs)
    assert info.value.field == field
