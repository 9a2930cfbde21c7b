import math
import random
import re
import warnings

import pytest

from player.playback import Playback, PlaybackOptions
from player.playback.clock import FakeClock
from player.playback.schedule import animation_times
from player.playback.telemetry import Telemetry, estimate_lag
from tests.conftest import LagServo, make_robot


class SineMotion:
    """A smooth test motion on every joint of a robot."""

    def __init__(self, names, duration=3.0, amp=0.4, freq=0.5, offset=0.3):
        self.joint_names = tuple(names)
        self.duration = duration
        self.amp, self.freq, self.offset = amp, freq, offset

    def positions(self, t):
        # starts and ends at rest (sin^2 envelope of a whole number of half periods)
        t = min(max(t, 0.0), self.duration)
        s = math.sin(math.pi * t / self.duration) ** 2
        return [
            self.offset + s * self.amp * math.sin(2 * math.pi * self.freq * t + i)
            for i in range(len(self.joint_names))
        ]


def _play(robot, motion, options, initial, stop_at=None, log=None):
    backend = LagServo(robot, options.dt, initial)
    telemetry = Telemetry(robot.joint_names, log, keep_rows=True)
    playback = Playback(motion, robot, backend, FakeClock(), options, telemetry)
    if stop_at is not None:
        playback.on_tick = lambda t, k: playback.request_stop() if t >= stop_at else None
    return playback.run(), backend, telemetry


def test_animation_times_cover_start_to_end_inclusive_at_scaled_steps():
    opts = PlaybackOptions(rate=100, speed=2.0, loops=2, start=0.5)
    times = animation_times(opts, 1.5)
    assert times[0] == 0.5 and times[50] == 1.5 and len(times) == 101
    assert times[51] == pytest.approx(
        0.52
    )  # the second loop goes on from the tick after start: no repeated tick
    assert times[1] - times[0] == pytest.approx(0.02)


def test_soft_start_ramps_at_negative_time_and_reaches_first_frame_at_zero(robot3):
    motion = SineMotion(robot3.joint_names)
    opts = PlaybackOptions(rate=100)
    initial = [-1.0, 1.2, 0.0]
    summary, backend, tel = _play(robot3, motion, opts, initial)
    times = tel.times
    assert times[0] < 0 and any(t == 0.0 for t in times)
    first_anim = times.index(0.0)
    assert all(t < 0 for t in times[:first_anim])
    assert tel.commands[first_anim] == pytest.approx(motion.positions(0.0), abs=1e-9)
    # no step above the velocity limit anywhere, including the first tick after the present pose
    prev = initial
    for cmd in backend.sent:
        for j, spec in enumerate(robot3.joints):
            assert abs(cmd[j] - prev[j]) <= spec.velocity_limit * opts.dt + 1e-12
        prev = cmd
    assert summary.ticks == len(backend.sent) and summary.late_ticks == 0 and not summary.stopped


def test_motion_within_limits_is_sent_unchanged_and_tracks_with_the_servo_lag(robot3):
    motion = SineMotion(robot3.joint_names, duration=4.0, amp=0.3)
    opts = PlaybackOptions(rate=100)
    summary, backend, tel = _play(robot3, motion, opts, motion.positions(0.0))
    anim_rows = [i for i, t in enumerate(tel.times) if t >= 0]
    for i in anim_rows:
        assert tel.commands[i] == pytest.approx(motion.positions(tel.times[i]), abs=1e-9)
    assert summary.clamps == {}
    for tr in summary.tracking:
        # first-order servo with tau 30 ms sampled before each send: lag about tau + one tick
        assert 0.025 <= tr.lag_s <= 0.05
        assert tr.max_error < 0.05


@pytest.mark.parametrize("seed", range(5))
def test_stop_mid_play_decelerates_without_jump(seed):
    rng = random.Random(seed)
    robot = make_robot(3, vel_deg=rng.uniform(60, 200), acc_deg=rng.uniform(300, 1500))
    motion = SineMotion(robot.joint_names, duration=5.0, amp=0.8, freq=0.3)
    opts = PlaybackOptions(rate=200)
    stop_at = rng.uniform(1.0, 4.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # some of these limits are slower than the sine: the filter says so
        summary, backend, tel = _play(robot, motion, opts, motion.positions(0.0), stop_at=stop_at)
    assert summary.stopped
    i_stop = next(i for i, t in enumerate(tel.times) if t >= stop_at)
    tail = backend.sent[i_stop:]
    bound = max(0.3, max(j.velocity_limit / j.acceleration_limit for j in robot.joints)) + 2 * opts.dt
    assert len(tail) * opts.dt <= bound
    cmds = backend.sent
    for k in range(2, len(cmds)):
        for j, spec in enumerate(robot.joints):
            v1 = (cmds[k - 1][j] - cmds[k - 2][j]) / opts.dt
            v2 = (cmds[k][j] - cmds[k - 1][j]) / opts.dt
            assert abs(v2) <= spec.velocity_limit * (1 + 1e-9)
            assert abs(v2 - v1) <= spec.acceleration_limit * opts.dt * (1 + 1e-6) + 1e-9
    last_v = [(cmds[-1][j] - cmds[-2][j]) / opts.dt for j in range(3)]
    assert last_v == pytest.approx([0, 0, 0], abs=1e-6)


def test_end_pose_home_returns_home_smoothly(robot3):
    motion = SineMotion(robot3.joint_names)
    summary, backend, tel = _play(robot3, motion, PlaybackOptions(end_pose="home"), motion.positions(0.0))
    assert backend.sent[-1] == pytest.approx(list(robot3.home), abs=1e-12)
    assert tel.times[-1] > motion.duration


def test_lead_samples_ahead_and_reduces_error_against_the_animation(robot3):
    motion = SineMotion(robot3.joint_names, duration=6.0, amp=0.3, freq=0.8)
    base, _, _ = _play(robot3, motion, PlaybackOptions(), motion.positions(0.0))
    lag = base.tracking[0].lag_s
    led, _, tel = _play(robot3, motion, PlaybackOptions(lead_s=(lag,) * 3), motion.positions(lag))
    i = tel.times.index(1.0)
    assert tel.commands[i] == pytest.approx(motion.positions(1.0 + lag), abs=1e-9)
    before = base.tracking[0].rms_error  # without lead, command == animation
    after = led.tracking[0].rms_error_vs_target
    assert after < before / 3


def test_two_runs_with_the_fake_clock_give_identical_telemetry(robot3, tmp_path):
    motion = SineMotion(robot3.joint_names)
    _, _, a = _play(robot3, motion, PlaybackOptions(), [0.5, -0.5, 0.1], log=tmp_path / "a.csv")
    _, _, b = _play(robot3, motion, PlaybackOptions(), [0.5, -0.5, 0.1], log=tmp_path / "b.csv")
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    header = (tmp_path / "a.csv").read_text().splitlines()[0]
    assert header == "t,lateness_s,j0.command,j0.measured,j1.command,j1.measured,j2.command,j2.measured"


def test_estimate_lag_recovers_a_known_delay():
    dt = 0.002
    cmd = [math.sin(2 * math.pi * 0.7 * k * dt) for k in range(3000)]
    import numpy as np

    delay = 0.047
    meas = [math.sin(2 * math.pi * 0.7 * (k * dt - delay)) for k in range(3000)]
    assert estimate_lag(np.array(cmd), np.array(meas), dt) == pytest.approx(delay, abs=0.001)
    sagged = np.array(meas) - 0.5  # a static offset (gravity sag) larger than the motion is not lag
    assert estimate_lag(np.array(cmd), sagged, dt) == pytest.approx(delay, abs=0.001)


def test_bad_options_are_input_errors(robot3):
    from player.errors import InputError

    for opts in (
        PlaybackOptions(rate=0),
        PlaybackOptions(speed=-1),
        PlaybackOptions(loops=0),
        PlaybackOptions(end_pose="x"),
    ):
        with pytest.raises(InputError):
            Playback(SineMotion(robot3.joint_names), robot3, LagServo(robot3, 0.01), FakeClock(), opts)


@pytest.mark.parametrize("seed", range(6))
def test_random_animations_including_violating_ones_never_send_beyond_the_limits(seed):
    """Random keyframed tracks (real JointCurves, every interpolation), some far beyond the limits, played from
    a random present pose: every command within position limits, every step within speed and acceleration."""
    from player.interpolation.joint_curve import INTERPOLATIONS, JointCurve, Key
    from player.playback.motion import TrackMotion

    rng = random.Random(seed)
    robot = make_robot(3, vel_deg=rng.uniform(40, 250), acc_deg=rng.uniform(300, 2500))

    class Track:
        def __init__(self, name, curve):
            self.name, self.curve, self.scale = name, curve, 1.0

    tracks = []
    for name in robot.joint_names:
        t = 0.0
        keys = []
        for _ in range(rng.randint(2, 7)):
            keys.append(Key(t, rng.uniform(-2.5, 2.5)))  # up to 143 deg: beyond the +-90 deg limits
            t += rng.uniform(0.1, 1.0)
        tracks.append(Track(name, JointCurve(keys, interpolation=rng.choice(INTERPOLATIONS))))
    motion = TrackMotion(tracks, max(tr.curve.end for tr in tracks))
    initial = [rng.uniform(j.lower, j.upper) for j in robot.joints]
    opts = PlaybackOptions(rate=100, speed=rng.choice([0.5, 1.0, 2.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary, backend, _ = _play(
            robot, motion, opts, initial, stop_at=rng.choice([None, 0.5 * motion.duration])
        )
    prev, prev_v = initial, [0.0] * 3
    for cmd in backend.sent:
        for j, spec in enumerate(robot.joints):
            assert spec.lower - 1e-12 <= cmd[j] <= spec.upper + 1e-12
            v = (cmd[j] - prev[j]) / opts.dt
            assert abs(v) <= spec.velocity_limit * (1 + 1e-9) + 1e-12
            assert abs(v - prev_v[j]) <= spec.acceleration_limit * opts.dt * (1 + 1e-6) + 1e-9
            prev_v[j] = v
        prev = cmd


def test_the_log_writes_numpy_scalars_as_plain_numbers(tmp_path):
    import numpy as np

    log = tmp_path / "run.csv"
    telemetry = Telemetry(["a"], log)
    telemetry.record(np.float64(0.5), np.float64(0.0), [np.float64(1.25)], [np.float32(0.5)])
    telemetry.write()
    assert log.read_text().splitlines()[1] == "0.5,0.0,1.25,0.5"


@pytest.mark.parametrize(("speed", "end"), [(3.0, None), (4.0, 10.5), (1.3, 2.0), (1.0, 0.004)])
def test_animation_times_land_on_the_end_when_the_span_is_not_a_whole_number_of_steps(speed, end):
    """The last key is played (a step key at the end used to be skipped), every tick within half a step."""
    opts = PlaybackOptions(rate=100, speed=speed, end=end)
    times = animation_times(opts, 10.5)
    step = opts.dt * speed
    assert times[0] == 0.0 and times[-1] == (10.5 if end is None else end)
    assert len(times) >= 2
    for k, t in enumerate(times[:-1]):
        assert abs(t - k * step) <= step / 2 + 1e-12
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    assert max(gaps) - min(gaps) < 1e-9, "evenly spaced: no short last tick"


@pytest.mark.parametrize(
    ("options", "duration", "field"),
    [
        (PlaybackOptions(start=20.0), 10.5, "start"),
        (PlaybackOptions(start=0.5), 0.0, "start"),
        (PlaybackOptions(rate=1e9), 10.5, "rate/speed/loops"),
        (PlaybackOptions(speed=1e-9), 10.5, "rate/speed/loops"),
        (PlaybackOptions(speed=1e-320), 10.5, "rate/speed/loops"),
        (PlaybackOptions(loops=10**9), 10.5, "rate/speed/loops"),
        (PlaybackOptions(loops=10**8), 0.0, "rate/speed/loops"),
    ],
)
def test_a_start_past_the_end_or_an_endless_run_is_an_input_error(options, duration, field):
    from player.errors import InputError

    with pytest.raises(InputError) as info:
        animation_times(options, duration)
    assert info.value.field == field


def test_a_control_rate_too_low_to_limit_a_servo_is_an_input_error(robot3):
    from player.errors import InputError
    from player.playback.options import MIN_RATE_HZ

    with pytest.raises(InputError, match="at least"):
        PlaybackOptions(rate=MIN_RATE_HZ / 2).validate()
    PlaybackOptions(rate=MIN_RATE_HZ).validate()


@pytest.mark.parametrize("speed", [0.5, 2.0])
def test_lead_is_servo_lag_in_wall_time_so_it_scales_with_speed(robot3, speed):
    """At speed 2 the animation clock runs twice as fast, so a 30 ms servo lag is 60 ms of animation."""
    motion = SineMotion(robot3.joint_names, duration=6.0, amp=0.3, freq=0.4)
    base, _, _ = _play(robot3, motion, PlaybackOptions(speed=speed), motion.positions(0.0))
    lag = base.tracking[0].lag_s
    opts = PlaybackOptions(speed=speed, lead_s=(lag,) * 3)
    led, _, tel = _play(robot3, motion, opts, motion.positions(lag * speed))
    i = tel.times.index(next(t for t in tel.times if t >= 1.0))
    assert tel.commands[i] == pytest.approx(motion.positions(tel.times[i] + lag * speed), abs=1e-9)
    assert led.tracking[0].rms_error_vs_target < base.tracking[0].rms_error / 3


class JumpAtTheEnd:
    """Holds 0 until its last key, then a jump far beyond what a slow joint covers in the settle time."""

    joint_names = ("j0", "j1", "j2")
    duration = 1.0

    def positions(self, t):
        return [1.5 if t >= self.duration else 0.0, 0.0, 0.0]


@pytest.mark.parametrize("end_pose", ["hold", "home"])
def test_a_clamped_jump_still_being_caught_up_on_when_the_settle_time_runs_out_ends_at_rest(end_pose):
    robot = make_robot(3, vel_deg=20, acc_deg=100)  # 86 deg at 20 deg/s: longer than the 2 s settle time
    opts = PlaybackOptions(rate=100, end_pose=end_pose)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary, backend, _ = _play(robot, JumpAtTheEnd(), opts, [0.0, 0.0, 0.0])
    cmds = [[0.0] * 3, [0.0] * 3, *backend.sent]
    for k in range(2, len(cmds)):
        for j, spec in enumerate(robot.joints):
            v1 = (cmds[k - 1][j] - cmds[k - 2][j]) / opts.dt
            v2 = (cmds[k][j] - cmds[k - 1][j]) / opts.dt
            assert abs(v2) <= spec.velocity_limit * (1 + 1e-9)
            assert abs(v2 - v1) <= spec.acceleration_limit * opts.dt * (1 + 1e-6) + 1e-9
    assert (cmds[-1][0] - cmds[-2][0]) / opts.dt == pytest.approx(0.0, abs=1e-9), "at rest when the run ends"
    assert not summary.stopped, "nobody asked for a stop"


def test_tracking_with_a_start_time_leaves_the_soft_start_ramp_out(robot3):
    import numpy as np

    motion = SineMotion(robot3.joint_names, duration=4.0)
    opts = PlaybackOptions(rate=100, start=2.5)
    summary, _, tel = _play(robot3, motion, opts, [-1.0, 1.2, 0.0])
    t = np.asarray(tel.times)
    ramp = t < 2.5
    assert ramp.sum() > 10 and np.all(t[ramp] > 0), "a ramp long enough to matter, all of it at t > 0"
    cmd, meas = np.asarray(tel.commands), np.asarray(tel.measured)
    for j, tr in enumerate(summary.tracking):
        err = meas[~ramp, j] - cmd[~ramp, j]
        assert tr.rms_error == pytest.approx(float(np.sqrt(np.mean(err**2))), rel=1e-12)
        assert tr.max_error == pytest.approx(float(np.max(np.abs(err))), rel=1e-12)


class StartsMoving:
    """Starts at 0.5 rad/s from the first frame and comes to rest at its end."""

    joint_names = ("j0", "j1", "j2")
    duration = 2.0

    def positions(self, t):
        t = min(max(t, 0.0), self.duration)
        return [0.3 + 0.5 * t * (1 - t / self.duration) ** 2, -0.2, 0.0]


def test_a_motion_that_starts_moving_from_the_present_pose_gets_a_run_up(robot3, recwarn):
    """Standing on the first frame used to mean no ramp, and the first tick's jump in speed was limited: the
    animation played was not the one checked."""
    motion = StartsMoving()
    summary, backend, tel = _play(robot3, motion, PlaybackOptions(rate=100), motion.positions(0.0))
    assert tel.times[0] < 0, "a run-up before t = 0"
    for t, cmd in zip(tel.times, tel.commands, strict=True):
        if 0 <= t <= motion.duration:
            assert cmd == pytest.approx(motion.positions(t), abs=1e-9)
    assert summary.clamps == {}
    assert not [w for w in recwarn if "safety filter" in str(w.message)]
    prev, prev_v = motion.positions(0.0), [0.0] * 3
    for cmd in backend.sent:
        for j, spec in enumerate(robot3.joints):
            v = (cmd[j] - prev[j]) / 0.01
            assert spec.lower <= cmd[j] <= spec.upper
            assert abs(v - prev_v[j]) <= spec.acceleration_limit * 0.01 * (1 + 1e-6)
            prev_v[j] = v
        prev = cmd


def test_a_cyclic_animation_loops_through_its_seam_without_a_stall(robot3):
    """Last frame = first frame, moving at the seam: looping must not repeat that frame (a one-tick stall)."""
    from player.playback.safety import preflight

    class Cycle:
        joint_names = robot3.joint_names
        duration = 2.0

        def positions(self, t):
            return [0.5 * math.sin(math.pi * t) for _ in range(3)]  # period 2 s, 90 deg/s at the seam

    opts = PlaybackOptions(rate=100, loops=3)
    times = animation_times(opts, 2.0)
    assert preflight(Cycle().positions, robot3.joints, times, opts.dt) == []


def test_per_joint_leads_sample_each_joint_at_its_own_time(robot3):
    from player.interpolation.joint_curve import JointCurve, Key
    from player.playback.motion import CombinedMotion, RobotFrame, TrackMotion

    class Track:
        def __init__(self, name, keys):
            self.name, self.curve, self.scale = name, JointCurve([Key(t, v) for t, v in keys]), 1.0

    tracks = [Track("j0", [(0, 0), (1, 1), (2, 0)]), Track("j2", [(0, 0.5), (2, -0.5)])]
    other = SineMotion(("j1",))
    motion = CombinedMotion([TrackMotion(tracks, 2.0), other])
    leads = (0.05, 0.1, 0.2)
    frame = RobotFrame(motion, robot3, hold=[0.0] * 3, lead_s=leads)
    for t in (0.0, 0.33, 1.0, 1.9):
        q = frame(t)
        assert q[0] == tracks[0].curve.position(t + 0.05)
        assert q[2] == tracks[1].curve.position(t + 0.2)
        assert q[1] == other.positions(t + 0.1)[0]


def test_a_limit_after_missed_ticks_says_the_host_fell_behind(robot3):
    """A stall skips animation time; the jump the filter then limits is explained, not just reported."""

    class StallingClock(FakeClock):
        def sleep_until(self, deadline):
            super().sleep_until(deadline)
            if 0.6 < self.now() < 0.62:
                self.advance(0.2)  # the host was descheduled for 20 ticks

    motion = SineMotion(robot3.joint_names, duration=2.0)
    opts = PlaybackOptions()
    backend = LagServo(robot3, opts.dt, motion.positions(0.0))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        Playback(motion, robot3, backend, FakeClock(), opts, Telemetry(robot3.joint_names)).run()
    assert not caught  # smooth on an idle host: nothing to limit
    with pytest.warns(UserWarning, match="after 2[0-9] missed tick"):
        Playback(motion, robot3, backend, StallingClock(), opts, Telemetry(robot3.joint_names)).run()


def test_a_rate_the_host_cannot_keep_is_reported_as_it_starts_and_in_the_summary(robot3):
    class SlowHost(FakeClock):
        """Every tick's work takes 1.6 periods: more than half the deadlines are missed."""

        def sleep_until(self, deadline):
            super().sleep_until(deadline)
            self.advance(0.016)

    motion = SineMotion(robot3.joint_names, duration=6.0)
    opts = PlaybackOptions()
    backend = LagServo(robot3, opts.dt, motion.positions(0.0))
    with pytest.warns(UserWarning, match="falling behind"):
        summary = Playback(motion, robot3, backend, SlowHost(), opts, Telemetry(robot3.joint_names)).run()
    assert summary.overrun_s >= 3 and summary.missed_ticks > 0.4 * (summary.ticks + summary.missed_ticks)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a host that keeps up: no word of it
        summary = Playback(motion, robot3, backend, FakeClock(), opts, Telemetry(robot3.joint_names)).run()
    assert summary.overrun_s == 0


@pytest.mark.parametrize(
    "counter, cause",
    [
        (None, "late ticks (the host fell behind)"),
        ("failed_ticks", "bus reads that failed (dropped or corrupt replies)"),
        ("read_retries", "bus reads retried (dropped or corrupt replies)"),
        ("late_replies", "a servo answering late"),
    ],
)
def test_missed_ticks_name_their_cause_from_the_backend_counters(robot3, counter, cause):
    """One stall of 20 ticks at t = 0.6 s: in the host (no counter moves) or in a read (its counter moves)."""
    clock = FakeClock()

    class StallingServo(LagServo):
        def __init__(self, *args):
            super().__init__(*args)
            self.counts = {"failed_ticks": 0, "read_retries": 0, "late_replies": 0}
            self.stalled = False

        def read(self):
            if not self.stalled and clock.now() > 0.6:
                self.stalled = True
                clock.advance(0.2)  # the read (or the host, with no counter) took 20 periods
                if counter is not None:
                    self.counts[counter] += 1
                    if counter == "late_replies":
                        self.counts["failed_ticks"] += 1  # a late reply fails its read too: still "late"
            return super().read()

        def stats(self):
            return {k: float(v) for k, v in self.counts.items()}

    motion = SineMotion(robot3.joint_names, duration=2.0)
    opts = PlaybackOptions()
    backend = StallingServo(robot3, opts.dt, motion.positions(0.0))
    with pytest.warns(UserWarning, match=re.escape(f"missed tick(s): {cause}")):
        summary = Playback(motion, robot3, backend, clock, opts, Telemetry(robot3.joint_names)).run()
    assert summary.missed_causes == {cause: summary.missed_ticks}
    assert 19 <= summary.missed_ticks <= 21
