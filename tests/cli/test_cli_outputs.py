"""No output may destroy an input or an earlier take; outputs are checked before anything moves."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from player.cli import main
from player.robot import configs_dir

NOD = configs_dir() / "animations" / "nod.yaml"


def test_a_log_that_names_the_animation_is_refused_and_the_animation_kept(tmp_path, capsys):
    anim = tmp_path / "g.yaml"
    shutil.copy(NOD, anim)
    before = anim.read_text()
    assert main(["play", str(anim), "--fast", "--quiet", "--log", str(anim)]) == 2
    err = capsys.readouterr().err
    assert "--log" in err and "reads" in err and len(err.strip().splitlines()) == 1
    assert anim.read_text() == before


def test_a_log_that_names_the_robot_file_is_refused(tmp_path, capsys):
    robot = tmp_path / "r.yaml"
    shutil.copy(configs_dir() / "robots" / "sim_arm.yaml", robot)
    before = robot.read_text()
    assert main(["play", str(NOD), "--robot", str(robot), "--fast", "--quiet", "--log", str(robot)]) == 2
    assert robot.read_text() == before


def test_an_unwritable_log_is_refused_before_the_run(tmp_path, capsys):
    assert main(["play", str(NOD), "--fast", "--log", "/proc/x.csv"]) == 2
    out, err = capsys.readouterr()
    assert "finished" not in out and "--log" in err  # nothing played


def test_a_sim_run_refuses_a_serial_port(capsys):
    assert main(["play", str(NOD), "--fast", "--quiet", "--port", "/dev/ttyUSB0"]) == 2
    assert "--port is for --backend dynamixel" in capsys.readouterr().err


@pytest.mark.parametrize("continuous", [False, True])
def test_teach_keeps_an_earlier_take_unless_forced(tmp_path, capsys, continuous):
    take = tmp_path / "take.yaml"
    take.write_text("version: 1\ntracks: {base: {keys: [[0, 0]]}}\n")
    mode = ["--continuous"] if continuous else ["--spacing", "0.1"]
    command = ["teach", "--backend", "sim", "--duration", "0.3", *mode, "--out", str(take)]
    assert main(command) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "--force" in err
    assert take.read_text().startswith("version: 1\ntracks: {base")
    assert main([*command, "--force"]) == 0
    assert "Taught with `player teach" in take.read_text()


def test_teach_checks_every_option_before_it_says_anything(tmp_path, capsys):
    code = main(["teach", "--backend", "sim", "--duration", "0.3", "--out", str(tmp_path / "t.yaml")])
    out, err = capsys.readouterr()
    assert code == 2 and "--spacing" in err
    assert "torque off" not in out and "recording" not in out


# --- issue 22.2: an output replaces only a regular file or creates one; a symlink is written through -----------

WAVE = configs_dir() / "animations" / "wave.yaml"


def _fifo(path):
    import os

    os.mkfifo(path)
    return path


@pytest.mark.parametrize(
    "command",
    [
        ["sample", str(WAVE), "--out", "{out}"],
        ["robot", "init", str(configs_dir().parent / "sim" / "scene.xml"), "--out", "{out}", "--force"],
        ["teach", "--backend", "sim", "--duration", "0.2", "--continuous", "--out", "{out}", "--force"],
    ],
    ids=["sample", "robot-init", "teach"],
)
def test_an_output_on_a_fifo_or_a_link_to_one_is_refused_and_left_alone(tmp_path, capsys, command):
    fifo = _fifo(tmp_path / "device")  # stands for /dev/null: a node that is not a regular file
    link = tmp_path / "link.out"
    link.symlink_to(fifo)
    for out in (fifo, link):
        assert main([part.format(out=out) for part in command]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "--out" in err and "FIFO" in err, err
        assert fifo.is_fifo() and link.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["device", "link.out"]


def test_sample_writes_through_a_symlink_to_its_target(tmp_path):
    target = tmp_path / "real.csv"
    target.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    assert main(["sample", str(WAVE), "--rate", "10", "--out", str(link)]) == 0
    assert link.is_symlink() and target.read_text().startswith("t,base,")


def test_sample_out_dash_is_stdout(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["sample", str(WAVE), "--rate", "10", "--out", "-"]) == 0
    assert capsys.readouterr().out.startswith("t,base,")
    assert list(tmp_path.iterdir()) == []  # no file named "-"


# --- issue 22.5: a log that fails mid-run is reported once; the run goes on; exit 1 -----------------------------


def test_a_log_that_fills_the_disk_mid_run_ends_the_log_not_the_run(tmp_path, capsys, full_disk_logs):
    made = full_disk_logs(writes=3)  # the header, then two batches of rows
    log = tmp_path / "run.csv"
    assert main(["play", str(NOD), "--fast", "--log", str(log)]) == 1
    out, err = capsys.readouterr()
    assert "finished:" in out and "Traceback" not in err
    assert err.count("No space left on device") == 1 and "goes on without it" in err
    assert "log INCOMPLETE" in out and "log written" not in out
    assert made[0].failures == 1  # never written to again
    rows = log.read_text().splitlines()
    assert rows[0].startswith("t,lateness_s,") and len(rows) > 2  # what was written before stays


def test_a_log_whose_header_cannot_be_written_fails_before_anything_moves(tmp_path, capsys, full_disk_logs):
    full_disk_logs(writes=0)
    assert main(["play", str(NOD), "--fast", "--log", str(tmp_path / "run.csv")]) == 2
    out, err = capsys.readouterr()
    assert "finished" not in out and "--log" in err and len(err.strip().splitlines()) == 1


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full here")
def test_stdout_to_a_full_device_is_one_line():
    import subprocess
    import sys

    with open("/dev/full", "w") as full:
        done = subprocess.run(
            [sys.executable, "-m", "player", "sample", str(WAVE)],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
        )
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [
        "player sample: error: cannot write to stdout: No space left on device"
    ]


# --- issue 22.6: --log to a pipe streams to it (no fsync); a pipe nobody reads is refused before moving ----------


def test_a_log_to_a_fifo_streams_every_tick_to_its_reader(tmp_path, capsys):
    import threading

    fifo = _fifo(tmp_path / "pipe")
    received: list[str] = []

    def read() -> None:
        with open(fifo) as pipe:  # blocks until the player opens its end
            received.append(pipe.read())

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    code = 2
    for _ in range(500):  # the reader may not have opened its end yet: nothing moved, try again
        code = main(["play", str(NOD), "--fast", "--quiet", "--log", str(fifo)])
        if code != 2:
            break
        threading.Event().wait(0.01)
    reader.join(timeout=30)
    assert code == 0, capsys.readouterr().err
    lines = received[0].splitlines()
    expected = tmp_path / "file.csv"
    assert main(["play", str(NOD), "--fast", "--quiet", "--log", str(expected)]) == 0
    assert len(lines) == len(expected.read_text().splitlines()) > 100  # the same rows as to a file
    assert fifo.is_fifo()


def test_a_log_to_a_fifo_without_a_reader_is_refused_before_anything_moves(tmp_path, capsys):
    fifo = _fifo(tmp_path / "pipe")
    assert main(["play", str(NOD), "--fast", "--log", str(fifo)]) == 2
    out, err = capsys.readouterr()
    assert "finished" not in out and "--log" in err and "no process reads" in err


def test_teach_stops_when_its_journal_fills_the_disk_and_keeps_what_reached_it(tmp_path, capsys, monkeypatch):
    import builtins

    from player.teach import journal as journal_module
    from player.teach.journal import journal_path_for, read_journal
    from tests.conftest import FullDisk

    made: list[FullDisk] = []

    def full_open(path, mode="r", **kwargs):
        made.append(FullDisk(builtins.open(path, mode, **kwargs), writes=20))  # the header and a few samples
        return made[-1]

    monkeypatch.setattr(journal_module, "open", full_open, raising=False)
    out = tmp_path / "take.yaml"
    command = ["teach", "--backend", "sim", "--continuous", "--duration", "5", "--joints", "elbow"]
    assert main([*command, "--out", str(out)]) == 1
    printed, err = capsys.readouterr()
    assert "Traceback" not in err and err.count("No space left on device") == 1
    assert "--recover" in err and "stopped: journal failed" in printed
    assert made[0].failures == 1 and not out.exists()
    samples = read_journal(journal_path_for(out)).samples  # the samples before the failure, for --recover
    assert 0 < len(samples) <= 19 and samples[-1].t < 1.0  # it stopped at once, not after --duration


def test_a_take_that_cannot_be_written_at_the_end_is_a_failure_not_bad_input_and_keeps_the_journal(
    tmp_path, capsys, monkeypatch
):
    """The folder was checked before anything moved; a full disk at the end is exit 1 (it moved), journal kept."""
    import errno

    from player.teach import take_file
    from player.teach.journal import journal_path_for

    def full(path, text):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(take_file, "write_atomic", full)
    take = tmp_path / "take.yaml"
    code = main(["teach", "--backend", "sim", "--continuous", "--duration", "0.3", "--out", str(take)])
    err = capsys.readouterr().err
    assert code == 1
    assert err.count("\n") == 1 and "No space left on device" in err and "--recover" in err
    assert journal_path_for(take).exists() and not take.exists()


def test_robot_init_on_a_full_disk_is_one_line(tmp_path, capsys, monkeypatch):
    import errno

    from player import files

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "r.yaml"))

    monkeypatch.setattr(files.os, "fsync", full)
    model = Path(__file__).resolve().parents[1] / "robots" / "five_joint" / "model.xml"
    code = main(["robot", "init", str(model), "--out", str(tmp_path / "r.yaml")])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "Traceback" not in err and "No space left on device" in err
    assert not (tmp_path / "r.yaml").exists()
