"""ControlTimer: a control loop's timer that stays quiet while commands step the loop themselves.

Under the EventsExecutor a timer tick costs ~60-75 us of CPU even with an empty callback (the timers thread wakes,
hands over to the executor thread, the GIL, the Python call; measured at 1 kHz on the project's 2-core machine), as
much again as resolving a command. A node that steps on receipt of each command tells ``stepped()``; the next tick
then comes (1 + SLACK) periods after that step instead of on the fixed grid, so a command stream at the rate or
faster (with jitter up to SLACK of a period) costs no ticks, and once it stops or slows the ticks resume within
(1 + SLACK) periods of the last step, then every period. ``stepped()`` costs one timer reset (~20 us).
"""

SLACK = 0.25  # of a period: how late a command may be before the timer steps in


class ControlTimer:
    """``callback`` every ``period`` s on ``node``, except while ``stepped()`` is called at least every
    (1 + SLACK) periods."""

    def __init__(self, node, period, callback, what="control step"):
        self._node = node
        self._period_ns = int(round(period * 1e9))
        self._pushed_ns = int(round(period * (1.0 + SLACK) * 1e9))
        self._pushed = False
        self._callback = callback
        self.timer = node.create_timer(period, node.safe(self._tick, what))  # node: a VelkinNode

    def stepped(self):
        """The loop was stepped now (by a command): the next tick is (1 + SLACK) periods from now."""
        if not self._pushed:
            self.timer.timer_period_ns = self._pushed_ns
            self._pushed = True
        self.timer.reset()

    def _tick(self):
        if self._pushed:  # the first tick after commands stopped stepping the loop: back to the period from now on
            self.timer.timer_period_ns = self._period_ns
            self.timer.reset()
            self._pushed = False
        self._callback()

    def destroy(self):
        self._node.destroy_timer(self.timer)
