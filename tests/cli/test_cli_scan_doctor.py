"""`player scan` and `player doctor` against the bus emulator (real dynamixel-sdk over a pty)."""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from player.backends.dynamixel import port as bus_port
from player.backends.dynamixel.backend import DynamixelBackend
from player.cli import main
from player.errors import OptionError
from player.robot import configs_dir, load_robot
from sim.bus.testing import EmulatorHandle, start_emulator

#: Tests of other checks ask for a rate any loaded machine reaches: the round trip is measured, not assumed.
ANY_RATE = ("--rate", "1")


def _failures_but_the_round_trip(out: str) -> list[str]:
    """FAIL lines other than the measured round trip (which a loaded machine may fail honestly)."""
    return [line for line in out.splitlines() if "[FAIL]" in line and "round trip" not in line]


#: A scan that expects servos to answer allows each reply 50 ms (the default on a pseudo-terminal is 10 ms): with
#: both cores busy, the pty's own buffer pushes (kernel workers at normal priority) can take that long, and a reply
#: that comes after its timeout is a servo reported absent. What the tests prove is unchanged: exactly the IDs that
#: are there, each once, at the baud they answer at.
PATIENT = ("--latency-ms", "50")


@pytest.fixture(scope="module")
def emu() -> Iterator[EmulatorHandle]:
    with start_emulator() as handle:
        yield handle


@pytest.fixture(autouse=True)
def all_servos_attached(emu: EmulatorHandle) -> Iterator[None]:
    yield
    emu.remove_servo()


def test_scan_lists_every_servo(emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scan", "--port", emu.port, "--ids", "0-8", *PATIENT]) == 0
    out = capsys.readouterr().out
    found = [line for line in out.splitlines() if " ID " in line]
    assert [int(line.split("ID")[1].split()[0]) for line in found] == [1, 2, 3, 4, 5, 6]
    assert all("XM430-W350" in line and "model 1020" in line and "firmware 48" in line for line in found)
    assert "6 servo(s) found" in out


def test_scan_skips_missing_ids_and_fails_when_empty(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    emu.remove_servo(3)
    assert main(["scan", "--port", emu.port, "--ids", "2-4", *PATIENT]) == 0
    out = capsys.readouterr().out
    assert "ID   2" in out and "ID   4" in out and "ID   3" not in out
    emu.remove_servo(1, 2, 3, 4, 5, 6)
    assert main(["scan", "--port", emu.port, "--ids", "1-6"]) == 1
    assert "0 servo(s) found" in capsys.readouterr().out


def test_scan_all_bauds(emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scan", "--port", emu.port, "--ids", "1-6", "--all-bauds", *PATIENT]) == 0
    out = capsys.readouterr().out
    found = [line for line in out.splitlines() if " ID " in line]
    # Each servo once, at the speed its Baud Rate register says (the emulator's 1 Mbps), as on a real bus.
    assert len(found) == 6 and all(line.startswith(" 1000000 baud: ID") for line in found)
    for baud in (9600, 57600, 115200, 2_000_000, 3_000_000, 4_000_000):
        assert f"{baud:>8} baud: pinging 6 ID(s)" in out
    assert "4500000 baud: skipped" in out and "6 servo(s) found" in out


def test_scan_rejects_bad_ids(emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["scan", "--port", emu.port, "--ids", "1-300"])
    assert info.value.code == 2
    assert "within 0-252" in capsys.readouterr().err


def test_scan_refuses_a_port_in_use(emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]) -> None:
    with DynamixelBackend(load_robot(), port=emu.port, latency_ms=5.0):
        assert main(["scan", "--port", emu.port, "--ids", "1"]) == 2
    assert f"in use by another player (pid {os.getpid()}" in capsys.readouterr().err


def test_doctor_on_the_emulator(emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]) -> None:
    main(["doctor", "--port", emu.port, "--cycles", "30", *ANY_RATE])
    out = capsys.readouterr().out
    assert "latency timer  none: a pseudo-terminal" in out
    assert out.count("XM430-W350 firmware 48") == 6
    assert "SW + SR:" in out and "SW + FSR:" in out and "wire-time limit" in out
    # The round trip is measured: on a loaded machine some cycles fail, and doctor says so. Every other check
    # passes, whatever the load.
    assert not _failures_but_the_round_trip(out)


def test_doctor_fails_on_missing_servo(emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]) -> None:
    emu.remove_servo(3)
    assert main(["doctor", "--port", emu.port, "--cycles", "10"]) == 1
    out = capsys.readouterr().out
    assert "[FAIL] servo          servo 3 (elbow) does not answer" in out
    assert "result: FAILED" in out


def test_doctor_fails_when_the_rate_cannot_be_reached(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["doctor", "--port", emu.port, "--cycles", "10", "--rate", "100000"]) == 1
    out = capsys.readouterr().out
    # The same rule and the same numbers as play's pre-flight refusal.
    rate_line = next(line for line in out.splitlines() if line.startswith("[FAIL] rate"))
    assert "the highest rate that fits is" in rate_line and "play refuses it" in rate_line
    robot = load_robot()
    with pytest.raises(OptionError) as refused:
        DynamixelBackend(robot, dt=1.0 / 100000.0)
    assert refused.value.problem.split(";")[0] in rate_line


def test_doctor_passes_a_23_servo_bus_that_play_runs_at_100_hz(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    from tests.backends.chain_robot import write_chain_robot

    robot_path = write_chain_robot(tmp_path, 23)
    DynamixelBackend(load_robot(robot_path), dt=0.01)  # the backend lets play run at 100 Hz
    with start_emulator(robot_path) as handle:
        code = main(
            ["doctor", "--port", handle.port, "--robot", str(robot_path), "--cycles", "10", "--rate", "100"]
        )
    out = capsys.readouterr().out
    assert "[  ok] rate           100 Hz fits" in out
    assert not _failures_but_the_round_trip(out), out
    # A round trip fails only for lost cycles (a loaded machine may lose some), never for its measured speed.
    for line in out.splitlines():
        if line.startswith("[FAIL] round trip"):
            failed = int(line.split(" failed of ")[0].rsplit(" ", 1)[1])
            assert failed > 0.05 * 10, line
    assert code == (1 if "[FAIL]" in out else 0)


@pytest.mark.parametrize(
    ("latency", "status", "code"),
    [("16", "[FAIL] latency timer  16 ms", 1), ("1", "[  ok] latency timer  1 ms", 0)],
)
def test_doctor_reads_the_adapter_latency_timer(
    emu: EmulatorHandle,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    latency: str,
    status: str,
    code: int,
) -> None:
    # A fake sysfs tree in place of /sys/bus/usb-serial/devices/<tty>/latency_timer.
    device = tmp_path / Path(os.path.realpath(emu.port)).name
    device.mkdir()
    (device / "latency_timer").write_text(latency + "\n")
    monkeypatch.setattr(bus_port, "SYSFS_USB_SERIAL", tmp_path)
    result = main(["doctor", "--port", emu.port, "--cycles", "10", *ANY_RATE])
    out = capsys.readouterr().out
    assert status in out
    assert result == 1 if code else not _failures_but_the_round_trip(out)
    if code:
        assert f"echo 1 | sudo tee {device / 'latency_timer'}" in out


@pytest.mark.parametrize(
    "args",
    [
        ["scan", "--latency-ms", "nan", "--ids", "1"],  # used to wait forever
        ["scan", "--latency-ms", "-5", "--ids", "1"],
        ["doctor", "--cycles", "0"],
        ["doctor", "--cycles", "-3"],
        ["doctor", "--rate", "0"],
        ["doctor", "--rate", "nan"],
    ],
)
def test_bad_numbers_are_refused_before_the_bus_is_touched(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str], args: list[str]
) -> None:
    with pytest.raises(SystemExit) as info:
        main([*args, "--port", emu.port])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {args[1]}: expected" in err and "Traceback" not in err


def test_scan_at_a_baud_the_sdk_cannot_open_is_bad_input(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["scan", "--port", emu.port, "--baud", "250000", "--ids", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "baud 250000 is not supported by dynamixel-sdk" in err


def test_doctor_p99_is_never_below_the_typical_cycle() -> None:
    from player.backends.dynamixel.diagnosis import percentile

    assert percentile([1.0, 1.0, 1.0, 1.0, 9.0], 0.99) == 9.0  # 5 cycles: the worst one
    assert percentile([float(i) for i in range(1, 201)], 0.99) == 198.0
    assert percentile([3.0], 0.99) == 3.0


def _set_status_return_level(emu: EmulatorHandle, servo_id: int, level: int) -> None:
    from player.backends.dynamixel.bus import ServoBus
    from player.backends.dynamixel.control_table import STATUS_RETURN_LEVEL

    bus = ServoBus(emu.port, 1_000_000, latency_ms=5.0)
    bus.open()
    try:
        bus.write_unacknowledged(servo_id, STATUS_RETURN_LEVEL, level)
    finally:
        bus.close()


def test_doctor_reports_a_servo_that_answers_ping_only_and_checks_the_rest(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    _set_status_return_level(emu, 3, 0)  # answers Ping only
    try:
        main(["doctor", "--port", emu.port, "--cycles", "10", *ANY_RATE])
    finally:
        _set_status_return_level(emu, 3, 2)
    captured = capsys.readouterr()
    assert not _failures_but_the_round_trip(captured.out)
    assert "error" not in captured.err
    assert "servo 3 (elbow) XM430-W350 firmware 48 answers Ping but not Read" in captured.out
    assert captured.out.count("XM430-W350 firmware 48, return delay") == 5  # the others are still checked
    assert "SW + SR:" in captured.out


def test_doctor_at_a_bad_baud_leaves_the_port_free(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["doctor", "--port", emu.port, "--baud", "123"]) == 2
    assert "baud 123 is not supported" in capsys.readouterr().err
    assert main(["scan", "--port", emu.port, "--ids", "1", *PATIENT]) == 0  # the lock was not left behind


@pytest.mark.parametrize(
    ("port", "message"),
    [
        ("/dev/ttyUSB-none-such", "no such device (is the adapter plugged in?"),
        ("/dev/null", "is a device but not a serial port (not a terminal"),
        ("configs/robots/sim_arm.yaml", "is a regular file, not a serial port"),
    ],
)
@pytest.mark.parametrize("command", [["scan", "--ids", "1"], ["doctor", "--cycles", "5"]])
def test_a_port_that_is_no_serial_device_is_bad_input_and_leaves_no_lock_file(
    capsys: pytest.CaptureFixture[str], port: str, message: str, command: list[str]
) -> None:
    from player.backends.dynamixel.lock import lock_path

    lock = lock_path(port)
    existed = lock.exists()
    assert main([command[0], "--port", port, *command[1:]]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{port}: {message}" in err
    assert "Errno" not in err and "ioctl" not in err  # our words, not pyserial's
    assert lock.exists() == existed  # nothing created in /tmp


def test_the_lock_file_of_a_port_goes_away_with_its_holder(emu: EmulatorHandle) -> None:
    from player.backends.dynamixel.lock import PortLock, lock_path

    assert main(["scan", "--port", emu.port, "--ids", "1", *PATIENT]) == 0
    assert not lock_path(emu.port).exists()  # emulator ptys come and go: their locks must not pile up
    first, second = PortLock(emu.port), PortLock(emu.port)
    first.acquire()
    first.release()
    second.acquire()  # a new holder after an unlink gets a fresh file, held
    assert lock_path(emu.port).exists()
    second.release()


def test_scan_says_a_reversed_id_range_is_reversed(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as info:
        main(["scan", "--port", emu.port, "--ids", "5-1"])
    assert info.value.code == 2
    assert "the range '5-1' is reversed; expected low-high, e.g. 1-5" in capsys.readouterr().err


KILLED_PLAYER = """
import sys, time
from player.backends.dynamixel.backend import DynamixelBackend
from player.robot import configs_dir, load_robot
DynamixelBackend(load_robot(), port=sys.argv[1]).open()
print("open", flush=True)
time.sleep(60)
"""


def test_doctor_reports_the_watchdogs_a_killed_player_tripped(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    import signal
    import subprocess
    import sys
    import time

    player = subprocess.Popen([sys.executable, "-c", KILLED_PLAYER, emu.port], stdout=subprocess.PIPE)
    try:
        assert player.stdout is not None and player.stdout.readline() == b"open\n"
    finally:
        player.send_signal(signal.SIGKILL)
        player.wait()
    deadline = time.monotonic() + 10.0
    while not all(emu.servo_state(i)["watchdog_tripped"] for i in range(1, 7)):
        assert time.monotonic() < deadline, "the servos' watchdogs never tripped"
        time.sleep(0.02)
    main(["doctor", "--port", emu.port, "--cycles", "5", *ANY_RATE])
    out = capsys.readouterr().out
    assert not _failures_but_the_round_trip(out)  # safe: a warning, not a failure
    assert out.count("bus watchdog tripped (reads 255)") == 6
    assert "ignores goals until 0 is written to Bus Watchdog (98)" in out and "clear it on connect" in out
    assert "all checks passed" not in out
    # What it says clears it does: the next player connects and plays.
    with DynamixelBackend(load_robot(), port=emu.port) as backend:
        backend.send(list(backend.read().positions))
        backend.read()
    assert not any(emu.servo_state(i)["watchdog_tripped"] for i in range(1, 7))


def test_a_servo_that_answers_late_is_named_as_late_with_the_delay_measured(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    from player.errors import PlayerWarning

    emu.set_faults("latency_ms=6")
    try:
        # Allow 0.5 ms of latency (a reply timeout of about 3.3 ms): the 6 ms the emulator adds is beyond it. The
        # servos are there: their late replies are taken (not mistaken for the next answer), the allowance grows
        # to cover them, and the warning says what was measured -- not "does not answer".
        with pytest.warns(PlayerWarning, match=r"came late while connecting") as caught:
            with DynamixelBackend(load_robot(), port=emu.port, latency_ms=0.5) as backend:
                backend.send(list(backend.read().positions))
                backend.read()
        capsys.readouterr()
        main(["doctor", "--port", emu.port, "--cycles", "5", *ANY_RATE])
    finally:
        emu.set_faults("latency_ms=0")
    message = next(str(w.message) for w in caught if "came late" in str(w.message))
    found = re.search(r"answered ([0-9.]+) ms after the request, ([0-9.]+) ms", message)
    assert found is not None, message
    late, allowed = map(float, found.groups())
    assert late >= 6.0 > allowed
    out = capsys.readouterr().out
    assert "does not answer" not in out


def test_doctor_fails_on_a_hardware_error_and_its_reboot_clears_it(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    emu.raise_hardware_error(2, "overload")
    try:
        assert main(["doctor", "--port", emu.port, "--cycles", "5", *ANY_RATE]) == 1
        out = capsys.readouterr().out
        assert "servo 2 (shoulder): hardware error overload" in out
        assert f"power-cycle it, or run `player doctor --port {emu.port} --reboot 2`" in out
        assert [line for line in _failures_but_the_round_trip(out) if "hardware" not in line] == []
        # play refuses it, and says the same two ways to clear it.
        assert (
            main(
                [
                    "play",
                    str(configs_dir() / "animations" / "wave.yaml"),
                    "--backend",
                    "dynamixel",
                    "--port",
                    emu.port,
                ]
            )
            == 1
        )
        err = capsys.readouterr().err
        assert "servo 2 (shoulder) reported a hardware error: overload" in err
        assert "power-cycle it" in err and f"`player doctor --port {emu.port} --reboot 2`" in err
        assert emu.servo_state(2)["hardware_error"]  # still latched: neither doctor nor play cleared it
        # What doctor says clears it does: the emulated servo reboots (Protocol 2.0 Reboot) and its error is gone.
        main(["doctor", "--port", emu.port, "--cycles", "5", "--reboot", "2", *ANY_RATE])
        out = capsys.readouterr().out
        assert (
            "[  ok] reboot         servo 2 (shoulder) rebooted (RAM back to defaults, hardware error overload cleared)"
            in out
        )
        assert "hardware error overload (Hardware" not in out
        assert not emu.servo_state(2)["hardware_error"]
    finally:
        main(["doctor", "--port", emu.port, "--cycles", "1", "--reboot", "2", *ANY_RATE])
        capsys.readouterr()


def test_doctor_reboot_of_a_servo_the_robot_lacks_is_bad_input(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["doctor", "--port", emu.port, "--reboot", "9"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert (
        "--reboot: servo 9 is not in" in captured.err and "expected one of: 1, 2, 3, 4, 5, 6" in captured.err
    )


def test_doctor_prints_nothing_before_its_error_for_a_missing_port(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["doctor", "--port", "/dev/nonexistent-serial-port"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1


def test_play_with_a_servo_missing_suggests_a_scan_of_every_baud(
    emu: EmulatorHandle, capsys: pytest.CaptureFixture[str]
) -> None:
    emu.remove_servo(3)
    wave = str(configs_dir() / "animations" / "wave.yaml")
    assert main(["play", wave, "--backend", "dynamixel", "--port", emu.port]) == 1
    err = capsys.readouterr().err
    assert "servo 3 (elbow) does not answer" in err
    assert f"(try `player scan --port {emu.port} --all-bauds`)" in err


def test_diagnose_is_a_library_call(emu: EmulatorHandle) -> None:
    from player.backends.dynamixel import diagnose

    seen = []
    emu.remove_servo(3)
    report = diagnose(load_robot(), emu.port, rate=1.0, cycles=5, on_finding=seen.append)
    assert report.findings == tuple(seen) and report.failed
    missing = next(f for f in report.findings if f.status == "FAIL" and f.check == "servo")
    assert missing.remedy == "scan_every_baud"
    assert (
        missing.describe()
        == "servo 3 (elbow) does not answer at 1000000 baud (scan the port with every baud rate)"
    )
    assert not any("--" in f.describe() for f in report.findings)
    with pytest.raises(OptionError, match="servo 9 is not in"):
        diagnose(load_robot(), emu.port, reboot=[9])
