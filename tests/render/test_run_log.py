"""Reading telemetry logs back: the columns Telemetry writes, and one-line errors for anything else."""

from __future__ import annotations

import math

import numpy as np
import pytest

from player.errors import InputError
from player.playback.telemetry import Telemetry
from player.render.run_log import RunLog, read_run_log


def test_reads_what_telemetry_writes(tmp_path):
    path = tmp_path / "run.csv"
    telemetry = Telemetry(("a", "b"), path)
    rng = np.random.default_rng(3)
    rows = []
    for k in range(50):
        t = -0.1 + 0.01 * k
        cmd, meas = rng.normal(size=2), rng.normal(size=2)
        late = abs(rng.normal()) * 1e-4
        telemetry.record(t, late, list(cmd), list(meas))
        rows.append((t, late, cmd, meas))
    telemetry.write()
    log = read_run_log(path)
    assert log.joint_names == ("a", "b") and log.source == str(path)
    assert np.array_equal(log.times, [round(r[0], 6) for r in rows])  # times are logged to the microsecond
    assert np.array_equal(log.lateness_s, [r[1] for r in rows])  # the rest round-trips exactly (repr)
    assert np.array_equal(log.commands, [r[2] for r in rows])
    assert np.array_equal(log.measured, [r[3] for r in rows])
    assert np.array_equal(log.errors, log.measured - log.commands)
    with pytest.raises(ValueError):
        log.times[0] = 1.0  # read-only


def test_extra_columns_are_ignored_and_order_is_free(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text("b.measured,t,note,b.command\n1.5,0.0,x,1.0\n2.5,0.01,y,2.0\n")
    log = read_run_log(path)
    assert log.joint_names == ("b",)
    assert log.commands[:, 0].tolist() == [1.0, 2.0] and log.measured[:, 0].tolist() == [1.5, 2.5]
    assert log.lateness_s.tolist() == [0.0, 0.0]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("", "empty file"),
        ("time,a.command,a.measured\n0,1,1\n", "no 't' column"),
        ("t,a.command\n0,1\n0.1,1\n", "missing a.measured"),
        ("t,lateness_s\n0,0\n0.1,0\n", "found no <joint>.command column"),
        (
            "t,a.command,a.measured\n0,1,1\n0.01,nan,1\n",
            "line 3, a.command: expected a finite number, found 'nan'",
        ),
        ("t,a.command,a.measured\n0,1,1\n0.01,1\n", "line 3, a.measured: expected a finite number, found ''"),
        ("t,a.command,a.measured\n0,1,1\n", "expected at least 2 rows"),
        ("t,a.command,a.measured\n0,1,1\n0.02,1,1\n0.01,1,1\n", "line 4, t: the times go backwards"),
    ],
)
def test_bad_logs(tmp_path, text, expected):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_run_log(path)
    assert expected in str(info.value) and str(info.value).startswith(str(path))


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="cannot read the log"):
        read_run_log(tmp_path / "none.csv")


def test_from_rows_shapes():
    log = RunLog.from_rows(("a",), [0.0, 0.1], [0.0, 0.0], [[1.0], [2.0]], [[1.5], [2.5]])
    assert log.commands.shape == (2, 1) and math.isclose(float(log.errors[1, 0]), 0.5)
