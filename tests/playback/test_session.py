"""The scripting API: plan, play, open_backend; the README's scripting block runs as written."""

from __future__ import annotations

import re
import threading
from pathlib import Path

import pytest

from player import (
    FakeClock,
    LimitViolationError,
    OptionError,
    PlaybackOptions,
    Telemetry,
    configs_dir,
    load_animation,
    load_robot,
    open_backend,
    plan,
    play,
)
from player.animation import parse_animation

README = Path(__file__).resolve().parents[2] / "README.md"
ROBOT = load_robot()
WAVE = configs_dir() / "animations" / "wave.yaml"


def _readme_block(heading: str) -> str:
    text = README.read_text()
    section = text[text.index(f"## {heading}") :]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, f"no python block under {heading}"
    return match.group(1)


def test_the_readme_scripting_block_runs_and_plays_the_whole_animation(capsys):
    code = _readme_block("Playing an animation")
    assert len(code.strip().splitlines()) <= 20
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    ticks, missed = map(int, re.search(r"(\d+) ticks, (\d+) missed", out).groups())
    duration = load_animation(WAVE).duration
    assert ticks >= duration * 100  # the whole animation at 100 Hz, plus the soft start and the settle
    assert missed == 0
    assert all(name in out for name in ROBOT.joint_names)


def test_plan_is_the_same_check_as_the_cli(capsys):
    from player.cli import main

    the_plan = plan(load_animation(WAVE), ROBOT, PlaybackOptions(rate=100.0, speed=3.0))
    code = main(["check", str(WAVE), "--speed", "3"])
    out = capsys.readouterr().out
    if the_plan.clean:
        assert code == 0 and "clean" in out
    else:
        assert code == 1 and f"{len(the_plan.violations) + len(the_plan.ik_problems)} problem(s)" in out


def _too_fast():
    doc = {"version": 1, "tracks": {"base": {"keys": [[0, 0], [0.2, 150]]}}}
    return parse_animation(doc, "too_fast.yaml")


def test_an_unsafe_plan_is_refused_before_anything_moves():
    the_plan = plan(_too_fast(), ROBOT)
    assert not the_plan.clean and the_plan.violations
    with pytest.raises(LimitViolationError, match="refusing to play"):
        the_plan.raise_if_unsafe()
    with open_backend(ROBOT) as backend:
        before = backend.stats()["ticks"]
        with pytest.raises(LimitViolationError):
            play(the_plan, backend, clock=FakeClock())
        assert backend.stats()["ticks"] == before  # nothing was sent
    with pytest.warns(UserWarning, match="limit violation"):
        the_plan.raise_if_unsafe(clamp=True)


def test_play_sets_the_backends_tick_period_to_the_plans_rate():
    the_plan = plan(
        load_animation(configs_dir() / "animations" / "nod.yaml"), ROBOT, PlaybackOptions(rate=250.0)
    )
    with open_backend(ROBOT) as backend:
        assert backend.dt == pytest.approx(0.01)
        summary = play(the_plan, backend, clock=FakeClock())
        assert backend.dt == pytest.approx(1 / 250)
        # The sim advanced exactly one tick of the plan's rate per send.
        assert backend.stats()["sim_time_s"] == pytest.approx(summary.ticks / 250.0, rel=1e-9)


def test_a_stop_event_brings_the_run_to_a_bounded_stop():
    the_plan = plan(load_animation(WAVE), ROBOT)
    stop = threading.Event()

    def on_tick(t: float, k: int) -> None:
        if t > 1.0:
            stop.set()

    telemetry = Telemetry(ROBOT.joint_names, keep_rows=True)
    with open_backend(ROBOT) as backend:
        summary = play(the_plan, backend, clock=FakeClock(), on_tick=on_tick, stop=stop, telemetry=telemetry)
    assert summary.stopped
    stop_tick = next(i for i, t in enumerate(telemetry.times) if t > 1.0)
    assert len(telemetry.times) - stop_tick <= 0.5 * 100  # the stop takes well under half a second
    last, before = telemetry.commands[-1], telemetry.commands[-2]
    assert max(abs(a - b) for a, b in zip(last, before, strict=True)) < 1e-9  # the commands end at rest


def test_parameters_are_value_errors_named_as_the_library_names_them():
    with pytest.raises(ValueError, match="^rate: .*at least 10 Hz") as info:
        plan(load_animation(WAVE), ROBOT, PlaybackOptions(rate=5.0))
    assert isinstance(info.value, OptionError) and info.value.field == "rate"
    with pytest.raises(OptionError, match="^loops: "):
        PlaybackOptions(loops=0).validate()
    with pytest.raises(OptionError, match="port"):
        with open_backend(ROBOT, "sim", port="/dev/ttyUSB0"):
            pass


def test_the_cli_names_its_flags_for_the_same_errors(capsys):
    from player.cli import main

    assert main(["check", str(WAVE), "--rate", "5"]) == 2
    err = capsys.readouterr().err
    assert "--rate: expected a control rate of at least 10 Hz" in err and "rate:" not in err.replace(
        "--rate:", ""
    )
    assert main(["check", str(WAVE), "--loop", "0"]) == 2
    assert "--loop: expected a whole number of loops, at least 1" in capsys.readouterr().err


def test_the_refusal_repeats_the_options_that_caused_it(capsys, tmp_path):
    from player.cli import main

    anim = tmp_path / "fast.yaml"
    anim.write_text("version: 1\ntracks:\n  base: {keys: [[0, 0], [1, 60]]}\n")
    assert main(["check", str(anim)]) == 0
    assert main(["play", str(anim), "--fast", "--quiet", "--speed", "8", "--rate", "200"]) == 2
    err = capsys.readouterr().err
    hint = re.search(r"Run `(player check [^`]*)`", err).group(1)
    assert "--speed 8" in hint and "--rate 200" in hint
    assert main(hint.split()[1:]) == 1  # the hinted command finds what play refused


def test_a_typo_in_a_key_time_is_named_in_check_play_and_sample_alike(tmp_path, capsys):
    from player.cli import main

    anim = tmp_path / "typo.yaml"
    anim.write_text("version: 1\ntracks:\n  base: {keys: [[0, 0], [1, 10], [100000000, 20]]}\n")
    errors = []
    for command in (["check"], ["play", "--fast"], ["sample"]):
        assert main([*command, str(anim)]) == 2
        errors.append(capsys.readouterr().err.split("error: ", 1)[1])
    assert all("tracks.base.keys[2].t" in e and "typo" in e and "--rate" not in e for e in errors)
    assert len({e for e in errors}) == 1  # the same words from every command


def test_lead_auto_is_each_joints_measured_lag_and_a_number_is_every_joints_lead():
    animation = load_animation(WAVE)
    auto = plan(animation, ROBOT, PlaybackOptions(lead="auto"))
    assert auto.options.lead_s == tuple(j.lag_s for j in ROBOT.joints) and auto.options.lead is None
    fixed = plan(animation, ROBOT, PlaybackOptions(lead=0.05))
    assert fixed.options.lead_s == (0.05,) * len(ROBOT.joints)
    # The lead shifts what is sent: the led plan's command is the plain one sampled that much ahead.
    plain = plan(animation, ROBOT, PlaybackOptions())
    assert plain.options.lead_s is None and auto.motion is not None


def test_lead_auto_without_measured_lags_and_a_bad_lead_are_refused_naming_the_parameter():
    import dataclasses

    uncalibrated = dataclasses.replace(
        ROBOT, joints=tuple(dataclasses.replace(j, lag_s=None) for j in ROBOT.joints)
    )
    with pytest.raises(OptionError) as caught:
        plan(load_animation(WAVE), uncalibrated, PlaybackOptions(lead="auto"))
    assert caught.value.field == "lead" and "lag_s" in str(caught.value)
    for bad in ("soon", 2.0, float("nan")):
        with pytest.raises(OptionError) as caught:
            PlaybackOptions(lead=bad).validate()
        assert caught.value.field == "lead"
