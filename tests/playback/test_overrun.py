"""The falling-behind rule shared by play and puppet, on tick sequences counted by hand."""

from player.playback.overrun import OVERRUN_SECONDS, OverrunWatch


def feed(watch, seconds, missed_per_second, per_second=100):
    """Ticks of ``seconds`` seconds in which ``missed_per_second`` deadlines are skipped (at the second's start)."""
    started = []
    number = 0
    for _ in range(seconds):
        run = per_second - missed_per_second
        for i in range(run):
            skipped = missed_per_second if i == 0 else 0
            number += skipped
            started.append(watch.tick(number, skipped))
            number += 1
    return started


def test_three_seconds_behind_are_an_overrun_and_each_further_one_adds():
    watch = OverrunWatch(0.01)
    started = feed(watch, 6, 30)  # 30 % missed every second: behind
    assert started.count(True) == 1
    assert watch.overrun_s == 6 - 1  # judged at the start of seconds 2..6: 5 seconds judged, all behind


def test_a_quarter_or_less_missed_is_not_behind_and_a_good_second_resets_the_count():
    watch = OverrunWatch(0.01)
    feed(watch, 6, 25)
    assert watch.overrun_s == 0
    watch = OverrunWatch(0.01)
    feed(watch, OVERRUN_SECONDS, 50)
    feed(watch, 1, 0)
    feed(watch, OVERRUN_SECONDS - 1, 50)
    assert watch.overrun_s == 0
