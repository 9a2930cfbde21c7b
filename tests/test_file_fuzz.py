"""Hostile robot files, MJCF models and run logs: each is refused in one line (exit 2, no traceback) or works.

The oracle for every case is the CLI contract: the exit code is 0, 1 or 2; a refusal is exactly one error line on
stderr that names the file (warnings may come before it, each a line of its own); nothing raises out of ``main``. A bounded number of examples runs by default; ``-m slow``
runs many more.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from player.cli import main

ROBOT_TEXT = (Path(__file__).resolve().parents[1] / "configs" / "robots" / "sim_arm.yaml").read_text()
ROBOT = yaml.safe_load(ROBOT_TEXT)
MODEL = str((Path(__file__).resolve().parents[1] / "sim" / "scene.xml").resolve())
ANIMATION = "version: 1\ntracks:\n  base: {keys: [[0, 0], [1, 10]]}\n"

hostile = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(
        [0, -1, 1e308, -1e308, 5e-324, 2**63, "", "x", [], {}, None, True, "package://sim/../../x"]
    ),
    st.integers(-(2**70), 2**70),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=True), max_size=3),
)

FUZZ = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
SLOW = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def one_line_or_success(code: int, err: str, file_name: str) -> None:
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err
    if code == 2:
        # One error line naming the file; warnings before it (MuJoCo's "XML contains a 'NaN'") are lines of their own.
        lines = [line for line in err.strip().splitlines() if not line.startswith("warning: ")]
        assert len(lines) == 1, err
        assert ": error: " in lines[0] and file_name in lines[0], lines[0]


def mutated_robot(draw: st.DrawFn) -> dict:
    doc = yaml.safe_load(ROBOT_TEXT)
    doc["model"] = MODEL
    joint = draw(st.sampled_from(sorted(doc["joints"])))
    where = draw(st.sampled_from(["top", "joint", "limits", "servo", "bus"]))
    if where == "top":
        doc[draw(st.sampled_from(["version", "units", "model", "name", "base", "tracking_time_ms"]))] = draw(
            hostile
        )
    elif where == "joint":
        doc["joints"][joint][
            draw(st.sampled_from(["home", "type", "units", "lag_s", "tracking_tolerance"]))
        ] = draw(hostile)
    elif where == "limits":
        doc["joints"][joint]["limits"][
            draw(st.sampled_from(["lower", "upper", "velocity", "acceleration"]))
        ] = draw(hostile)
    elif where == "servo":
        doc["joints"][joint].setdefault("servo", {})[
            draw(st.sampled_from(["id", "model", "offset", "direction", "scale"]))
        ] = draw(hostile)
    else:
        doc.setdefault("bus", {})[draw(st.sampled_from(["port", "baud", "watchdog_ms", "give_up_ms"]))] = (
            draw(hostile)
        )
    return doc


@st.composite
def robot_documents(draw: st.DrawFn) -> dict:
    return mutated_robot(draw)


def run_check_on(tmp_path: Path, doc: dict, capsys: pytest.CaptureFixture[str]) -> None:
    robot = tmp_path / "robot.yaml"
    try:
        robot.write_text(yaml.safe_dump(doc, allow_unicode=True))
    except (OverflowError, ValueError):
        return  # not writable as YAML at all: nothing to read
    anim = tmp_path / "a.yaml"
    anim.write_text(ANIMATION)
    capsys.readouterr()
    code = main(["check", str(anim), "--robot", str(robot)])
    one_line_or_success(code, capsys.readouterr().err, "robot.yaml")


@FUZZ
@given(doc=robot_documents())
def test_hostile_robot_files_are_one_line_or_work(tmp_path, capsys, doc):
    run_check_on(tmp_path, doc, capsys)


@pytest.mark.slow
@SLOW
@given(doc=robot_documents())
def test_hostile_robot_files_long_run(tmp_path, capsys, doc):
    run_check_on(tmp_path, doc, capsys)


number_text = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["inf", "-inf", "nan", "1e308", "-1e308", "0", "-1", "", "x", "1 2"]),
)


@st.composite
def joint_models(draw: st.DrawFn) -> str:
    """One hinge on one body, with hostile numbers in the attributes robot init and check read."""
    joint = {
        "range": f"{draw(number_text)} {draw(number_text)}",
        "damping": draw(number_text),
        "armature": draw(number_text),
    }
    actuator = {"kp": draw(number_text), "forcerange": f"{draw(number_text)} {draw(number_text)}"}
    mass = draw(number_text)
    keep = draw(st.sets(st.sampled_from(sorted(joint)), max_size=3))
    attributes = " ".join(f'{k}="{v}"' for k, v in joint.items() if k in keep)
    act = " ".join(f'{k}="{v}"' for k, v in actuator.items() if draw(st.booleans()))
    return f"""<mujoco model="fuzz"><compiler autolimits="true"/>
  <worldbody><body name="a"><joint name="j" axis="0 1 0" {attributes}/><geom size="0.05" mass="{mass}"/>
  </body></worldbody>
  <actuator><position name="j" joint="j" {act}/></actuator>
</mujoco>"""


def run_init_and_check(tmp_path: Path, text: str, capsys: pytest.CaptureFixture[str]) -> None:
    model = tmp_path / "model.xml"
    model.write_text(text)
    out = tmp_path / "draft.yaml"
    capsys.readouterr()
    code = main(["robot", "init", str(model), "--out", str(out), "--force"])
    err = capsys.readouterr().err
    one_line_or_success(code, err, "model.xml")
    if code != 0:
        return
    # What robot init drafts, check accepts (issue 22.11): the joint held at home.
    from player.robot import load_robot

    robot = load_robot(out)
    joint = robot.joints[0]
    home = joint.display(joint.home)
    assert math.isfinite(home)
    anim = tmp_path / "a.yaml"
    anim.write_text(
        f"version: 1\ntracks:\n  j: {{units: {joint.unit}, keys: [[0, {home!r}], [1, {home!r}]]}}\n"
    )
    assert main(["check", str(anim), "--robot", str(out)]) == 0, capsys.readouterr().err


@FUZZ
@given(text=joint_models())
def test_hostile_mjcf_is_refused_in_one_line_or_drafted_into_a_file_check_accepts(tmp_path, capsys, text):
    run_init_and_check(tmp_path, text, capsys)


@pytest.mark.slow
@SLOW
@given(text=joint_models())
def test_hostile_mjcf_long_run(tmp_path, capsys, text):
    run_init_and_check(tmp_path, text, capsys)


@st.composite
def run_logs(draw: st.DrawFn) -> str:
    """A play log's header and a few rows, with hostile cells now and then."""
    header = "t,lateness_s,base.command,base.measured"
    rows = []
    t = -0.1
    for _ in range(draw(st.integers(1, 6))):
        t += draw(st.sampled_from([0.01, 0.01, 0.0, -0.01, 1e6, 1e300]))
        cells = [repr(t), "0.0", "0.1", "0.1"]
        if draw(st.integers(0, 3)) == 0:
            cells[draw(st.integers(0, 3))] = draw(number_text)
        rows.append(",".join(cells))
    bom = "\ufeff" if draw(st.booleans()) else ""
    return bom + header + "\n" + "\n".join(rows) + "\n"


def run_plot_log(tmp_path: Path, text: str, capsys: pytest.CaptureFixture[str]) -> None:
    from player.render import read_run_log

    log = tmp_path / "run.csv"
    log.write_text(text, encoding="utf-8")
    try:
        read_run_log(log)
    except Exception as exc:  # the library's refusal must be ours, naming the file
        from player.errors import InputError

        assert isinstance(exc, InputError), repr(exc)
        assert "run.csv" in str(exc) and "\n" not in str(exc)


@FUZZ
@given(text=run_logs())
def test_hostile_run_logs_are_read_or_refused_in_one_line(tmp_path, capsys, text):
    run_plot_log(tmp_path, text, capsys)


@pytest.mark.slow
@SLOW
@given(text=run_logs())
def test_hostile_run_logs_long_run(tmp_path, capsys, text):
    run_plot_log(tmp_path, text, capsys)
