"""Issue 22.9: `render --log` and hostile rows: streamed, times strictly increasing, frames capped, blame the log."""

from __future__ import annotations

import pytest

from player.cli import main
from player.errors import InputError
from player.render.run_log import read_run_log

HEADER = "t,lateness_s,base.command,base.measured\n"


def _log(tmp_path, rows, header=HEADER, prefix=""):
    path = tmp_path / "run.csv"
    path.write_text(prefix + header + "".join(f"{t},0,0.1,0.1\n" for t in rows), encoding="utf-8")
    return path


def test_a_bom_is_not_part_of_the_t_header(tmp_path):
    log = read_run_log(_log(tmp_path, [0.0, 0.01, 0.02], prefix="\ufeff"))
    assert log.times.tolist() == [0.0, 0.01, 0.02] and log.joint_names == ("base",)


@pytest.mark.parametrize("bad", ["0.01", "0.005", "nan", "inf", "-inf"])
def test_times_that_do_not_increase_or_are_not_finite_are_refused_with_their_line(tmp_path, bad):
    with pytest.raises(InputError) as caught:
        read_run_log(_log(tmp_path, ["0.0", "0.01", bad, "0.03"]))
    assert caught.value.field == "line 4, t"


def test_many_rows_read_in_chunks_exactly(tmp_path):
    n = 200_001  # more than three chunks
    log = read_run_log(_log(tmp_path, [k / 100 for k in range(n)]))
    assert len(log.times) == n and log.times[-1] == (n - 1) / 100 and log.times[65_536] == 65_536 / 100


def test_render_refuses_a_row_far_in_the_future_before_rendering(tmp_path, capsys):
    log = _log(tmp_path, [0.0, 0.01, 1e300])
    assert main(["render", "--log", str(log), "--out", str(tmp_path / "v.mp4")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{log}: t:" in err and "frames" in err
    assert not (tmp_path / "v.mp4").exists()


def test_render_blames_a_joint_the_robot_lacks_on_the_logs_header(tmp_path, capsys):
    log = _log(tmp_path, [0.0, 0.01], header="t,lateness_s,nosuch.command,nosuch.measured\n")
    assert main(["render", "--log", str(log), "--out", str(tmp_path / "v.mp4")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"player render: error: {log}: header: unknown joint 'nosuch'"), err
    assert "scene.xml" not in err
