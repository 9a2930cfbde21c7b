from __future__ import annotations

import json
import math
import os
import re

import pytest

from player.errors import InputError, JournalInTheWayError
from player.playback import FakeClock
from player.teach import journal as take_journal
from player.teach.journal import (
    TakeJournal,
    journal_path_for,
    raw_take_csv,
    read_journal,
    write_atomic,
)

JOINTS = ("shoulder", "elbow", "wrist_pitch")


def _write(path, n, clock=None, dt=0.01):
    clock = clock or FakeClock()
    with TakeJournal(path, robot="arm", joints=JOINTS, rate_hz=100.0, clock=clock) as journal:
        for i in range(n):
            clock.sleep_until(i * dt)
            positions = None if i == 3 else (0.1 * i, -0.2 * i, math.sin(i))
            journal.append(i * dt, positions, dropped=(i == 3))
    return journal


def test_round_trip(tmp_path):
    path = tmp_path / "take.yaml.journal"
    _write(path, 50)
    contents = read_journal(path)
    assert contents.header.joints == JOINTS
    assert contents.header.robot == "arm"
    assert contents.header.rate_hz == 100.0
    assert contents.header.mode == "continuous"
    assert not contents.torn
    assert len(contents.samples) == 50
    for i, sample in enumerate(contents.samples):
        assert sample.t == i * 0.01
        assert sample.dropped == (i == 3)
        if i == 3:
            assert all(math.isnan(p) for p in sample.positions)
        else:
            assert sample.positions == (0.1 * i, -0.2 * i, math.sin(i))  # exact: JSON floats round-trip


def test_header_line_is_json_with_units(tmp_path):
    path = tmp_path / "t.journal"
    _write(path, 2)
    header = json.loads(path.read_text().splitlines()[0])
    assert header["units"] == "rad" and header["joints"] == list(JOINTS)
    assert header["format"] == take_journal.JOURNAL_FORMAT and header["version"] == 1
    assert "start_wall_time" in header and header["start_unix_s"] > 1e9


@pytest.mark.parametrize("cut", [2, 5, 11])
def test_torn_last_line_is_dropped(tmp_path, cut):
    path = tmp_path / "t.journal"
    _write(path, 20)
    data = path.read_bytes()
    path.write_bytes(data[:-cut])  # a crash in the middle of the last line
    contents = read_journal(path)
    assert contents.torn
    assert len(contents.samples) == 19
    assert contents.samples[-1].t == pytest.approx(0.18)


def test_complete_last_line_without_newline_is_kept(tmp_path):
    path = tmp_path / "t.journal"
    _write(path, 20)
    path.write_bytes(path.read_bytes()[:-1])
    contents = read_journal(path)
    assert not contents.torn and len(contents.samples) == 20


def test_damage_before_the_last_line_is_an_error(tmp_path):
    path = tmp_path / "t.journal"
    _write(path, 20)
    lines = path.read_text().splitlines(keepends=True)
    lines[5] = lines[5][:7] + "\n"
    path.write_text("".join(lines))
    with pytest.raises(InputError, match="line 6"):
        read_journal(path)


def test_not_a_journal(tmp_path):
    path = tmp_path / "x.journal"
    path.write_text('{"hello": 1}\n')
    with pytest.raises(InputError, match="not a take journal"):
        read_journal(path)
    with pytest.raises(InputError, match="not found"):
        read_journal(tmp_path / "missing")


def test_existing_journal_is_never_overwritten(tmp_path):
    path = tmp_path / "t.journal"
    _write(path, 3)
    before = path.read_bytes()
    with pytest.raises(JournalInTheWayError, match="in the way; recover it or delete it") as info:
        TakeJournal(path, robot="arm", joints=JOINTS, rate_hz=100.0)
    assert info.value.journal == str(path)  # the CLI says the command that recovers it
    assert path.read_bytes() == before


def test_undo_removes_the_previous_key(tmp_path):
    path = tmp_path / "t.journal"
    with TakeJournal(path, robot="arm", joints=("a",), rate_hz=10.0, mode="keyframes") as journal:
        journal.append(0.0, [1.0])
        journal.append(1.0, [2.0])
        journal.undo()
        journal.append(1.5, [3.0])
    samples = read_journal(path).samples
    assert [(s.t, s.positions) for s in samples] == [(0.0, (1.0,)), (1.5, (3.0,))]


@pytest.mark.parametrize("dt", [0.001, 0.01, 0.1, 0.3])
def test_fsync_cadence_bounds_the_loss(tmp_path, monkeypatch, dt):
    """Whatever the sample period, no sample waits more than 0.5 s of clock time for its fsync."""
    synced_at: list[float] = []
    clock = FakeClock()
    real_fsync = os.fsync
    monkeypatch.setattr(take_journal.os, "fsync", lambda fd: (synced_at.append(clock.now()), real_fsync(fd)))
    path = tmp_path / "t.journal"
    journal = TakeJournal(path, robot="arm", joints=("a",), rate_hz=1 / dt, clock=clock)
    sample_times = []
    for i in range(int(5.0 / dt)):
        clock.sleep_until(i * dt)
        journal.append(clock.now(), [0.0])
        sample_times.append(clock.now())
        # Everything appended before the last fsync is on disk; check the oldest unsynced sample's age.
        unsynced = [t for t in sample_times if t > synced_at[-1]] if synced_at else sample_times
        if unsynced:
            assert clock.now() - unsynced[0] <= take_journal.MAX_SYNC_INTERVAL_S + 1e-9
    journal.close()
    assert synced_at[-1] == clock.now()  # close syncs
    gaps = [b - a for a, b in zip(synced_at, synced_at[1:], strict=False)]
    assert max(gaps) <= take_journal.MAX_SYNC_INTERVAL_S + dt + 1e-9
    # And it does not fsync on every sample at high rates (that would stall a 100 Hz loop on a slow disk).
    if dt <= 0.01:
        assert len(synced_at) < 0.1 * len(sample_times)


def test_fsync_happens_on_disk_not_only_in_python_buffer(tmp_path):
    clock = FakeClock()
    path = tmp_path / "t.journal"
    journal = TakeJournal(path, robot="arm", joints=("a",), rate_hz=100.0, clock=clock)
    for i in range(30):
        clock.sleep_until(i * 0.01)
        journal.append(clock.now(), [float(i)])
    # 0.29 s passed: one sync at >= 0.25 s has pushed those lines to the file (read by another handle).
    on_disk = read_journal(path).samples
    assert len(on_disk) >= 26
    journal.close()
    assert len(read_journal(path).samples) == 30


def test_write_atomic_replaces_whole_file_and_leaves_no_temp(tmp_path, monkeypatch):
    target = tmp_path / "take.yaml"
    target.write_text("old")
    write_atomic(target, "new content\n")
    assert target.read_text() == "new content\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["take.yaml"]

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(take_journal.os, "replace", boom)
    with pytest.raises(OSError):
        write_atomic(target, "half")
    assert target.read_text() == "new content\n"  # the old file survives a failed write
    assert sorted(p.name for p in tmp_path.iterdir()) == ["take.yaml"]


def test_write_atomic_fsyncs_before_rename(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(take_journal.os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd)))
    monkeypatch.setattr(
        take_journal.os, "replace", lambda a, b: (events.append("replace"), real_replace(a, b))
    )
    write_atomic(tmp_path / "f.txt", "x")
    assert events.index("fsync") < events.index("replace")


def test_raw_csv(tmp_path):
    path = tmp_path / "t.journal"
    _write(path, 5)
    contents = read_journal(path)
    text = raw_take_csv(contents.header, contents.samples)
    lines = text.splitlines()
    assert lines[0] == "t_s,shoulder_deg,elbow_deg,wrist_pitch_deg,dropped"
    assert lines[4] == "0.03,,,,1"
    assert float(lines[2].split(",")[1]) == pytest.approx(math.degrees(0.1))


def test_journal_path_for(tmp_path):
    assert journal_path_for(tmp_path / "take.yaml") == tmp_path / "take.yaml.journal"


@pytest.mark.parametrize(
    ("line", "replacement", "message"),
    [
        (7, '[0.06, "x", 0.1, 0.2, 0]', "line 7: bad position 'x'; expected a number"),  # ValueError before
        (7, "[0.06, [1], 0.1, 0.2, 0]", "line 7: bad position [1]"),  # TypeError before
        (7, "[true, 0.1, 0.1, 0.2, 0]", "line 7: bad time True"),
        (7, "[" * 100_000 + "]" * 100_000, "line 7: damaged line (not JSON)"),  # RecursionError before
        (21, "[" * 100_000, None),  # a torn last line, however deep
    ],
)
def test_damaged_values_are_input_errors_naming_the_line(tmp_path, line, replacement, message):
    path = tmp_path / "t.journal"
    _write(path, 20)
    lines = path.read_text().splitlines()
    lines[line - 1] = replacement
    path.write_text("\n".join(lines) + ("" if message is None else "\n"))
    if message is None:
        assert read_journal(path).torn
        return
    with pytest.raises(InputError, match=re.escape(message)):
        read_journal(path)


@pytest.mark.parametrize("name", ["rate_hz", "start_unix_s"])
def test_a_header_number_that_is_not_a_number_is_an_input_error(tmp_path, name):
    path = tmp_path / "t.journal"
    _write(path, 5)
    lines = path.read_text().splitlines(keepends=True)
    header = json.loads(lines[0])
    header[name] = "fast"
    lines[0] = json.dumps(header) + "\n"
    path.write_text("".join(lines))
    with pytest.raises(InputError, match=rf"line 1: header: expected a number for '{name}', found 'fast'"):
        read_journal(path)


def test_non_finite_positions_read_as_failed_reads(tmp_path):
    path = tmp_path / "t.journal"
    _write(path, 5)
    with path.open("a") as handle:
        handle.write("[0.05, NaN, Infinity, -Infinity, 0]\n")
    sample = read_journal(path).samples[-1]
    assert sample.t == 0.05 and all(math.isnan(p) for p in sample.positions)


def test_a_header_repeating_a_joint_name_is_an_input_error(tmp_path):
    path = tmp_path / "t.journal"
    _write(path, 5)
    lines = path.read_text().splitlines(keepends=True)
    header = json.loads(lines[0])
    header["joints"] = ["shoulder", "elbow", "shoulder"]
    lines[0] = json.dumps(header) + "\n"
    path.write_text("".join(lines))
    with pytest.raises(InputError, match=r"line 1: header: a joint name repeats"):
        read_journal(path)
