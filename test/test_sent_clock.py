"""The instant a joint state was sent, on our clock, from its two DDS times (sent_clock)."""

import pytest
from twolink_reach_ros.control.sent_clock import MAX_AGE, SentClock, WINDOW

NS = 10**9
MS = 10**6
NOW = 1000.0                    # our monotonic clock (s)
CLOCK = 1_700_000_000 * NS      # our system clock now (ns)


def feed(clock, samples, offset=0):
    """
    Give ``clock`` samples (sent, delay): sent ms before CLOCK, received delay ms later.

    ``offset``: the writer's clock minus ours (ns). Returns how long before
    NOW the last was sent by ``clock`` (s): the estimate is the sending plus
    the quickest delay seen, the earliest it could have been received.
    """
    wall = None
    for sent_ms, delay_ms in samples:
        sent = CLOCK - int(round(sent_ms * MS))
        wall = clock.wall(sent + offset, sent + int(round(delay_ms * MS)), CLOCK, NOW)
    return NOW - wall


def test_a_sample_received_at_once_was_sent_when_received():
    # on one machine, 0.2 ms on the way, sent 30.2 ms ago: 30 ms ago
    assert feed(SentClock(), [(30.2, 0.2)]) == pytest.approx(0.030, abs=1e-9)


@pytest.mark.parametrize('offset', [0, 3 * NS, -3 * NS])
def test_a_burst_after_a_hold_up_is_dated_by_its_sending_whatever_the_clocks(offset):
    # 100 Hz, 0.2 ms on the way, then this node held up for 0.4 s: the samples sent
    # meanwhile are received in a burst, 5 ms ago; the first was sent 0.4 s ago. The
    # writer's clock may be 3 s apart from ours: the smallest delay takes it away
    clock = SentClock()
    before = [(1000 - 10 * k, 0.2) for k in range(60)]         # 1.0 s to 0.41 s ago
    assert feed(clock, before, offset) == pytest.approx(0.41 - 0.0002, abs=1e-9)
    burst = [(400 - 10 * k, 395 - 10 * k) for k in range(40)]  # sent 0.40 ... 0.01 s ago
    assert feed(clock, burst[:1], offset) == pytest.approx(0.4 - 0.0002, abs=1e-9)
    assert feed(clock, burst[1:], offset) == pytest.approx(0.01 - 0.0002, abs=1e-9)


def test_the_smallest_delay_is_forgotten_after_the_window():
    # the writer's clock stepped back by 50 ms: a sample sent 10 ms ago seems 50 ms more
    # on the way. Within WINDOW of the old smallest delay it is dated by that one...
    sent, stepped = CLOCK - 10 * MS, -50 * MS
    clock = SentClock()
    feed(clock, [(WINDOW * 1000 / 2, 0.2)])
    assert NOW - clock.wall(sent + stepped, sent, CLOCK, NOW) == pytest.approx(
        0.01 + 0.05 - 0.0002, abs=1e-9)
    # ... and after WINDOW by the new ones alone
    clock = SentClock()
    feed(clock, [(WINDOW * 1000 + 500, 0.2)])
    assert NOW - clock.wall(sent + stepped, sent, CLOCK, NOW) == pytest.approx(0.01, abs=1e-9)


def test_times_that_make_no_sense_are_taken_as_now():
    for age in (-1.0, MAX_AGE + 1.0):
        stamp = CLOCK - int(age * NS)
        assert SentClock().wall(stamp, stamp, CLOCK, NOW) == NOW
    assert SentClock().wall(0, 0, CLOCK, NOW) == NOW           # no times at all
    # no source time: since the reception
    assert NOW - SentClock().wall(0, CLOCK - 30 * MS, CLOCK, NOW) == pytest.approx(0.03)
