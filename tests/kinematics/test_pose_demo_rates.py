"""The shipped pose demo passes `player check` at every control rate (its compiled joint motion is C1).

With slerp (C0 in angular velocity) the check found 8 problems at 200 Hz, 55 at 500 and 132 at 1000: each key
stepped the joints' velocity, an acceleration spike of step x rate. The default squad and the C1 table fix it.
"""

from __future__ import annotations

import pytest

from player.cli import main
from player.robot import configs_dir

DEMO = str(configs_dir() / "animations" / "pose_demo.yaml")


@pytest.mark.parametrize("rate", [50, 100, 200, 500, 1000])
def test_pose_demo_is_clean_at_every_rate(rate, capsys):
    code = main(["check", DEMO, "--rate", str(rate)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "clean" in out and "every pose reached" in out


def test_pose_demo_is_clean_with_a_time_lead_sampling_between_rows(capsys):
    # --lead samples the table between its rows: straight lines there would put a velocity corner at each row.
    code = main(["check", DEMO, "--rate", "500", "--lead", "auto"])
    assert code == 0, capsys.readouterr().out


def test_the_same_demo_with_slerp_is_not_clean_at_500_hz(tmp_path, capsys):
    # The oracle that the test above can fail: the identical keys with slerp break the acceleration limits.
    text = (configs_dir() / "animations" / "pose_demo.yaml").read_text()
    path = tmp_path / "slerp.yaml"
    path.write_text(
        text.replace("    tangents: catmull-rom", "    orientation: slerp\n    tangents: catmull-rom")
    )
    code = main(["check", str(path), "--rate", "500"])
    out = capsys.readouterr().out
    assert code == 1 and "acceleration" in out, out
