"""Hostile rigs: whatever a rig file holds, it is refused in one line naming the file, or every channel it makes
gives finite targets inside its `to` range for any input (the oracle: no NaN, no value outside what was asked)."""

import math
import warnings

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from player.errors import InputError
from player.playback.clock import FakeClock
from player.puppet import PuppetOptions, PuppetRun, ScriptedInput
from player.puppet.channel import Channel
from player.puppet.rig import parse_rig
from tests.conftest import LagServo, make_robot

extreme = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1.7e308, -1.7e308, 5e-324, 1.0, -1.0]),
    st.integers(-(2**70), 2**70),
    st.booleans(),
    st.none(),
    st.text(max_size=5),
)


def mostly(valid):
    """Valid values most of the time, a hostile one now and then: so that accepted rigs are explored too."""
    hostile = extreme.map(
        lambda x: x
    )  # mapped: one_of would otherwise flatten its branches and outweigh valid
    return st.one_of(valid.map(lambda x: x), valid.map(lambda x: x), valid.map(lambda x: x), hostile)


number = st.one_of(st.floats(-1e3, 1e3), st.sampled_from([1e-300, 1.7e308, -1.7e308, 5e-324, 1e300, 0.0]))
positive = st.one_of(st.floats(1e-6, 1e3), st.sampled_from([1e-300, 5e-324, 1.7e308, 1e300]))
pair = mostly(
    st.one_of(
        st.lists(number, min_size=2, max_size=2),
        st.sampled_from([[-1.7e308, 1.7e308], [1.7e308, -1.7e308], [-1e308, 1e308]]),  # spans that overflow
    )
)
channel = st.fixed_dictionaries(
    {"source": st.just("osc:/a"), "to": pair},
    optional={
        "range": pair,
        "center": mostly(number),
        "curve": mostly(st.sampled_from(["linear", "smoothstep", "expo 0.5", "expo 1e-300", "expo 1"])),
        "deadzone": mostly(st.floats(0, 0.999999)),
        "invert": mostly(st.booleans()),
        "filter": st.one_of(
            st.sampled_from(["none", "one-euro"]),
            st.fixed_dictionaries(
                {},
                optional={
                    "type": st.sampled_from(["one-euro"]),
                    "min_cutoff": mostly(positive),
                    "beta": mostly(st.one_of(st.just(0.0), positive)),
                    "d_cutoff": mostly(positive),
                    "spring_ms": mostly(st.one_of(st.just(0.0), positive)),
                },
            ),
        ),
        "mode": st.sampled_from(["override", "add"]),
        "on_loss": st.sampled_from(["hold", "clip", "home"]),
        "timeout_s": mostly(positive),
    },
)
rig_doc = st.fixed_dictionaries(
    {
        "version": st.just(1),  # hostile versions: test_rig.BAD
        "inputs": st.just({"osc": {}}),
        "channels": st.dictionaries(st.sampled_from(["j0", "j1"]), channel, min_size=1, max_size=2),
    },
    optional={"fade_s": mostly(positive), "units": st.sampled_from(["deg", "rad"])},
)
raw_inputs = st.lists(
    st.one_of(st.floats(allow_nan=False), st.sampled_from([1.7e308, -1.7e308, 5e-324, 0.0])),
    min_size=1,
    max_size=8,
)


def check(doc, raws):
    try:
        rig = parse_rig(doc, "fuzz.yaml")
    except InputError as exc:
        assert str(exc).startswith("fuzz.yaml") and "\n" not in str(exc)
        return
    assert rig.fade_s > 0 and math.isfinite(rig.fade_s)
    for spec in rig.channels:
        low, high = min(spec.to), max(spec.to)
        channel = Channel(spec)
        for k, raw in enumerate(raws):
            now = 0.01 * k
            channel.feed(now, (raw,))
            channel.update(now, 0.01)
            for value in (channel.input, channel.value):
                assert value is not None and math.isfinite(value), (spec, raw, value)
                assert low - 1e-9 * max(1.0, abs(low)) <= value <= high + 1e-9 * max(1.0, abs(high))
    # Through the layers (transitions) and the safety filter: every target finite, every command in limits.
    robot = make_robot(2)
    clock = FakeClock()
    events = [(0.01 * k, "osc:/a", (raw,)) for k, raw in enumerate(raws)]
    loop = PuppetRun(
        rig,
        robot,
        LagServo(robot, 0.01),
        clock,
        [ScriptedInput(events, clock.now, name="osc")],
        PuppetOptions(duration=0.01 * len(raws) + 0.3),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = loop.run()
    assert loop.layers is not None and all(math.isfinite(x) for x in loop.layers.outputs)
    for command in loop.telemetry.commands:
        for q, joint in zip(command, robot.joints, strict=True):
            assert joint.lower - 1e-12 <= q <= joint.upper + 1e-12
    assert all(c.state in ("live", "lost", "wait", "clip") for c in summary.channels)


def issue_22(**channel):
    """The rigs of issue 22.10, which froze a channel on NaN while the summary said live."""
    return {
        "version": 1,
        "units": "rad",
        "inputs": {"osc": {}},
        "channels": {"j0": {"source": "osc:/a", **channel}},
    }


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rig_doc, raw_inputs)
@example(issue_22(to=[-1.7e308, 1.7e308]), [0.1, -1.0, 1.0])
@example(issue_22(to=[-0.2, 0.2], filter={"spring_ms": 1e-300}), [0.1, -0.5, 0.9])
@example(issue_22(to=[0.0, 1.7e308]), [0.0])  # found by the slow run: the transitions overflowed to NaN
def test_hostile_rigs_are_refused_or_give_finite_targets(doc, raws):
    check(doc, raws)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rig_doc)
def test_hostile_rig_files_round_trip_through_yaml(tmp_path_factory, doc):
    from player.puppet.rig import load_rig

    path = tmp_path_factory.mktemp("rig") / "rig.yaml"
    try:
        path.write_text(yaml.safe_dump(doc))
    except (yaml.YAMLError, ValueError):
        return
    try:
        load_rig(path)
    except InputError as exc:
        assert str(exc).startswith(str(path)) and "\n" not in str(exc)


@pytest.mark.slow
@settings(max_examples=10_000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rig_doc, raw_inputs)
def test_hostile_rigs_longer_run(doc, raws):
    check(doc, raws)
