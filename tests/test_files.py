import os
import threading
from pathlib import Path

import pytest

from player.errors import InputError
from player.files import atomic_write, open_stream, output_target, write_text_atomic


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "take.yaml"
    target.write_text("old\n")
    with pytest.raises(RuntimeError):
        with atomic_write(target) as f:
            f.write("half of the new")
            raise RuntimeError("crash mid-write")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["take.yaml"]


def test_a_completed_write_replaces_the_file(tmp_path):
    target = tmp_path / "log.csv"
    write_text_atomic(target, "new\n")
    write_text_atomic(target, "newer\n")
    assert target.read_text() == "newer\n"
    assert len(list(tmp_path.iterdir())) == 1


# --- what an output may replace (issue 22.2): a regular file or nothing; a symlink is written through -----------


def test_a_fifo_is_refused_and_stays_a_fifo(tmp_path):
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="FIFO") as caught:
        write_text_atomic(fifo, "rows\n")
    assert caught.value.source == str(fifo)
    assert fifo.is_fifo()
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]  # no temporary left either


def test_a_symlink_is_written_through_and_stays_a_link(tmp_path):
    (tmp_path / "data").mkdir()
    target = tmp_path / "data" / "take.yaml"
    target.write_text("old\n")
    link = tmp_path / "take.yaml"
    link.symlink_to(Path("data") / "take.yaml")
    write_text_atomic(link, "new\n")
    assert link.is_symlink() and os.readlink(link) == str(Path("data") / "take.yaml")
    assert target.read_text() == "new\n"
    assert sorted(p.name for p in (tmp_path / "data").iterdir()) == ["take.yaml"]


def test_a_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "out.csv"
    link.symlink_to(tmp_path / "new.csv")
    write_text_atomic(link, "x\n")
    assert link.is_symlink() and (tmp_path / "new.csv").read_text() == "x\n"


def test_a_symlink_to_a_device_like_path_is_refused(tmp_path):
    fifo = tmp_path / "device"  # a stand-in for /dev/null: the tests never touch real device nodes
    os.mkfifo(fifo)
    link = tmp_path / "out.csv"
    link.symlink_to(fifo)
    with pytest.raises(InputError, match="through the symlink"):
        output_target(link)
    assert link.is_symlink() and fifo.is_fifo()


def test_a_symlink_loop_and_a_folder_are_refused(tmp_path):
    loop = tmp_path / "a"
    loop.symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(loop)
    with pytest.raises(InputError):
        output_target(loop)
    with pytest.raises(InputError, match="folder"):
        output_target(tmp_path)


def test_the_character_device_dev_null_is_refused_as_an_output():
    with pytest.raises(InputError, match="character device"):
        output_target("/dev/null")  # only looked at (stat), never written


# --- streams (issue 22.6): a log may go to a FIFO with a reader, or to a terminal ---------------------------------


def test_a_stream_to_a_fifo_with_a_reader_delivers_every_line(tmp_path):
    fifo = tmp_path / "log"
    os.mkfifo(fifo)
    received: list[str] = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_text()))
    reader.start()
    try:
        for _ in range(500):  # the reader opens its end when the thread runs
            try:
                handle, regular = open_stream(fifo)
                break
            except InputError:
                threading.Event().wait(0.01)
        else:
            pytest.fail("the reader never opened the FIFO")
        handle.write("t,x\n0,1\n")
        handle.close()
    finally:
        reader.join(timeout=10)
    assert not regular and received == ["t,x\n0,1\n"]


def test_a_stream_to_a_fifo_without_a_reader_is_refused_at_once(tmp_path):
    fifo = tmp_path / "log"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="no process reads"):
        open_stream(fifo)
