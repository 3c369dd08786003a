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


def test_the_periodic_work_waits_while_a_state_is_due_but_never_long(tmp_path):
    """The work loop's periodic work (status, heartbeat, NAMED_VALUE_FLOAT, sphere: 1-5 ms under the work lock)
    is put off while a periodic state is due within its budget, so that it cannot hold the lock the state's
    prediction needs; after the state it runs, and it is never put off for more than MAX_DEFER_S."""
    from service.config import load_service_config
    from service.daemon import MAX_DEFER_S, PERIODIC_BUDGET_S, Daemon
    from tests.test_replay import CONFIG

    cfg = tmp_path / "service.toml"
    cfg.write_text(CONFIG)
    d = Daemon(load_service_config(str(cfg)))  # not started: no links, the schedule alone
    pw = d.prewarm["mavlink"]
    clock = {"t": 50.0}
    pw.clock = lambda: clock["t"]
    for k in range(10):  # 50 Hz, the last state at t = 50 s
        pw.predicted(50.0 - (9 - k) * 0.02, b"", None)
    assert not d._periodic_deferred(0.0)  # the next state is 20 ms away: room for the periodic work
    clock["t"] = 50.02 - pw.lead_s - PERIODIC_BUDGET_S + 1e-4
    assert d._periodic_deferred(0.0)  # too close to the next state
    assert d._periodic_deferred(MAX_DEFER_S - 0.01)
    assert not d._periodic_deferred(MAX_DEFER_S)  # put off long enough: it runs
    clock["t"] = 50.02 + 0.5 * pw.window_s
    pw.predicted(clock["t"], b"", None)  # the state came
    assert not d._periodic_deferred(1.0)
    d.prewarm.clear()  # [daemon] prewarm = false: nothing is known about the next state, nothing waits
    clock["t"] = 50.04 - pw.lead_s
    assert not d._periodic_deferred(2.0)
