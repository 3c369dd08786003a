"""The pre-warm's schedule (service/daemon.py ``Prewarm``): when the thread that takes a periodic input may
sleep, when it rehearses (once per due time) and polls, and when it assumes no period. The rehearsal itself
runs against the real daemon in tests/test_daemon.py and against the pipeline in tests/test_pipeline_live.py.
The clock is the test's, so that a slow machine cannot change the result."""

from __future__ import annotations

import pytest

from service.daemon import Prewarm


class Counting(Prewarm):
    """The schedule alone: the rehearsal is counted instead of run; time is ``self.now``."""

    def __init__(self):
        super().__init__(daemon=None, link="mavlink")
        self.count, self.now = 0, 100.0
        self.clock = lambda: self.now

    def rehearse(self):
        self.count += 1


def _periodic(pw, period, n):
    """n states ``period`` apart, the last one now."""
    for k in range(n):
        pw.predicted(pw.now - (n - 1 - k) * period, b"", None)


def test_no_period_and_no_rehearsal_before_four_states():
    pw = Counting()
    _periodic(pw, 0.02, 3)
    assert pw.next_due() is None and pw.wait(0.1) == 0.1 and pw.count == 0
    pw.now += 0.02
    pw.predicted(pw.now, b"", None)
    assert pw.period == pytest.approx(0.02) and pw.next_due() == pytest.approx(pw.now + 0.02)


def test_sleep_until_the_lead_then_rehearse_once_and_poll_until_the_window_ends():
    pw = Counting()
    _periodic(pw, 0.02, 10)  # the latest state just came: the next is due in 20 ms
    due = pw.next_due()
    assert pw.wait(0.1) == pytest.approx(0.02 - pw.lead_s) and pw.count == 0
    assert pw.wait(0.001) == 0.001  # never longer than the caller's own limit
    pw.now = due - pw.lead_s
    assert pw.wait(0.1) == 0.0 and pw.count == 1  # the lead: rehearsed, then poll
    pw.now = due + 0.5 * pw.window_s
    assert pw.wait(0.1) == 0.0 and pw.count == 1  # once per due time
    pw.now = due + pw.window_s
    assert pw.wait(0.1) == 0.1 and pw.count == 1  # the window is over: sleep as usual
    pw.predicted(pw.now, b"", None)  # the late state came: a new due time, a new rehearsal before it
    assert pw.next_due() == pytest.approx(pw.now + 0.02)
    pw.now = pw.next_due() - 0.5 * pw.lead_s
    assert pw.wait(0.1) == 0.0 and pw.count == 2


def test_fast_slow_or_gone_inputs_get_no_rehearsal_and_outliers_do_not_move_the_period():
    fast = Counting()
    _periodic(fast, 0.001, 17)  # 1 kHz: a thread that never sleeps long needs no warming
    assert fast.period is None and fast.wait(0.1) == 0.1
    slow = Counting()
    _periodic(slow, 1.0, 17)  # 1 Hz: outside the range
    assert slow.period is None
    gone = Counting()
    _periodic(gone, 0.02, 17)
    gone.now += 0.5  # silent for 25 periods
    assert gone.period is not None and gone.next_due() is None and gone.wait(0.1) == 0.1
    mixed = Counting()
    times = [mixed.now - 0.02 * (16 - k) for k in range(17)]
    times[5] += 0.015  # a late packet
    del times[9]  # a lost one
    for t in times:
        mixed.predicted(t, b"", None)
    assert mixed.period == pytest.approx(0.02)
