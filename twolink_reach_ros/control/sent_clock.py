"""
When a joint state was sent, on our monotonic clock, from its DDS times (no ROS).

The reach_server extrapolates the arm's clock from the latest joint state
by the time since it was sent. A DDS sample carries two times: the
writer's system clock when it was sent (``source_timestamp``) and ours when
DDS received it (``received_timestamp``). Neither alone says it:

- the reception is late whenever this node was held up (a stopped or
  starved process receives what came meanwhile in a burst, each sample
  "just now"), and the first of them would be taken for the arm's state now;
- the source time is on the writer's clock, which on another machine may
  be apart from ours.

Their difference is the transport delay plus the offset between the two
clocks (zero on one machine). Its smallest value over the last ``WINDOW``
seconds is that offset plus the quickest transport: added to a sample's
source time it gives when the sample was sent, on our clock, in both cases.
"""

from collections import deque

from twolink_reach_ros.core.units import NS

#: How long a smallest delay is remembered (s): clocks that are stepped are learned again.
WINDOW = 10.0
#: The oldest a sample may be (s); an older one, or one from the future, is wrong
#: (a clock stepped meanwhile): it is taken as sent now.
MAX_AGE = 5.0


class SentClock:
    """The instant each sample of one writer was sent, on our monotonic clock."""

    def __init__(self, window: float = WINDOW) -> None:
        self.window_ns = int(round(window * NS))
        # (received, delay) ns, delays increasing: the smallest in the window is the first
        self.lows: deque[tuple[int, int]] = deque()

    def wall(self, source_ns: int, received_ns: int, clock_ns: int, now: float) -> float:
        """
        Return when a sample was sent, on the monotonic clock that reads ``now`` (s).

        ``source_ns``, ``received_ns``: its DDS times (0 when missing);
        ``clock_ns``: our system clock now.
        """
        if received_ns <= 0:
            return now
        sent = received_ns
        if source_ns > 0:
            delay = received_ns - source_ns
            lows = self.lows
            while lows and lows[-1][1] >= delay:
                lows.pop()
            lows.append((received_ns, delay))
            while lows[0][0] < received_ns - self.window_ns:
                lows.popleft()
            sent = source_ns + lows[0][1]
        age = (clock_ns - sent) / NS
        return now - age if 0.0 <= age <= MAX_AGE else now
