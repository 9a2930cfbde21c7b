import time

from player.playback.clock import FakeClock, MonotonicClock, Ticker


def test_fake_clock_ticker_has_absolute_deadlines_without_drift():
    clock = FakeClock(10.0)
    ticker = Ticker(clock, 0.002)
    for k in range(1000):
        tick = ticker.wait()
        assert tick.number == k
        assert tick.deadline == 10.0 + k * 0.002  # t0 + k*dt exactly, never accumulated
        assert tick.lateness == 0.0
        clock.advance(0.0015)  # work shorter than a period never makes a tick late


def test_late_tick_is_reported_and_overrun_ticks_are_skipped_not_burst():
    clock = FakeClock(0.0)
    ticker = Ticker(clock, 0.01)
    assert ticker.wait().number == 0
    clock.advance(0.0123)  # overran tick 1's deadline by 2.3 ms: late, nothing missed
    tick = ticker.wait()
    assert (tick.number, tick.missed) == (1, 0)
    assert abs(tick.lateness - 0.0023) < 1e-12
    clock.advance(0.0351)  # now at 47.4 ms: ticks 2, 3 overrun; run tick 4 at its own schedule
    tick = ticker.wait()
    assert tick.missed == 2
    assert tick.number == 4
    assert abs(tick.deadline - 0.04) < 1e-12
    assert 0 <= tick.lateness < 0.01
    assert ticker.wait().number == 5


def test_monotonic_clock_waits_until_the_deadline():
    clock = MonotonicClock(spin_s=0.0005)
    for _ in range(20):
        deadline = clock.now() + 0.002
        clock.sleep_until(deadline)
        assert time.perf_counter() >= deadline
