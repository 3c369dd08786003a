"""The one online chain (service/pipeline.py): its single-sample fast path gives the predictions of the series.

``Pipeline.run`` takes a replayed log's whole state series through the vectorised stages (``map_states``,
``observer_geometry``, ``Table.harmonics_series``); ``Pipeline.predict`` of one sample at a time takes their scalar
twins (``map_sample``, ``observer_geometry_one``, ``Table.harmonics``), as the live daemon does. Fed the same
inputs, sample by sample, both give the same Predictions: the Q-SAM state, the geometry, the levels, the flags, the
advisory text and events, on the simulated cyclic pull-up (a ground microphone with a hard ground and an advisory
it crosses) and on real logs of others (stale stretches, non-finite inputs, states the rotor cannot fly).

Limit, tested too: a state the rotor equations do not solve (``not converged``) or solve twice (``flapping not
determined by the force``) is flagged outside the model with no levels in both; its numbers are where the solver
stopped, which depends on its starting point (the series starts each sample cold, the live path from the last
sample).
"""

from __future__ import annotations

import numpy as np
import pytest

from service.qsam import AMBIGUOUS, NOT_CONVERGED
from tests.test_pipeline_live import GROUND
from tests.test_replay import CONFIG, FLIGHTLOGS

pytest.importorskip("pymavlink")

STATE = ("mu", "alpha_tpp", "ct", "theta0", "B1", "a1")
GEOMETRY = ("azimuth", "elevation", "distance", "t_heard")
FLAGS = ("outside_model", "outside_reason", "outside_envelope", "stale", "predicted", "advisory")


def _pipelines(table, tmp_path, ground: bool):
    from service.config import load_service_config
    from service.pipeline import Pipeline

    cfg = tmp_path / "service.toml"
    cfg.write_text(CONFIG.replace("[propagation]\nabsorption = true\n", "") + GROUND if ground else CONFIG)
    config = load_service_config(str(cfg))
    return Pipeline(table, config), Pipeline(table, config)


def _both(table_path, log, tmp_path, ground=False):
    """(the series' Predictions, the per-sample Predictions concatenated field by field, the series' inputs)."""
    from service.pipeline import Inputs
    from service.state import build_state
    from service.telemetry import read_log
    from tablegen.table import open_table

    with open_table(table_path) as table:
        series, single = _pipelines(table, tmp_path, ground)
        state = build_state(read_log(log), aircraft=series.aircraft)
        x = Inputs.from_state(state)
        ser = series.run(state)
        ones = [single.predict(x.row(i)) for i in range(len(x))]
    assert all(len(o) == 1 for o in ones) and len(ones) == len(ser) > 100

    def cat(name):
        return np.concatenate([getattr(o, name) for o in ones])

    one = {f: cat(f) for f in (*STATE, *GEOMETRY, *FLAGS)}
    one["levels"] = {m: np.concatenate([o.levels[m] for o in ones]) for m in ser.levels}
    one["events"] = [e for o in ones for e in o.events]
    return ser, one


def _assert_same(ser, one, rows):
    for f in STATE:
        np.testing.assert_allclose(one[f][rows], getattr(ser, f)[rows], rtol=1e-8, atol=1e-10, err_msg=f)
    for f in GEOMETRY:
        np.testing.assert_allclose(one[f][rows], getattr(ser, f)[rows], rtol=1e-8, atol=1e-9, err_msg=f)
    for m, v in ser.levels.items():  # the table's float32 harmonics: the two read paths round apart by ~1e-5 dB
        np.testing.assert_allclose(one["levels"][m][rows], v[rows], rtol=0, atol=1e-4, err_msg=m)


def test_one_sample_at_a_time_is_the_series_on_the_simulated_pull_up(replay_table, cyclic_climb_tlog, tmp_path):
    ser, one = _both(replay_table, cyclic_climb_tlog, tmp_path, ground=True)
    assert ser.predicted.sum() > 200 and np.isfinite(ser.t_heard[:, 2]).all()  # the microphone is heard
    for f in FLAGS:
        np.testing.assert_array_equal(one[f], getattr(ser, f), err_msg=f)
    _assert_same(ser, one, np.arange(len(ser)))
    assert ser.events, "the microphone's advisory is raised in the pull-up"
    assert [(e.kind, e.observer, e.time, e.message) for e in one["events"]] == \
        [(e.kind, e.observer, e.time, e.message) for e in ser.events]
    np.testing.assert_allclose([e.level_db for e in one["events"]], [e.level_db for e in ser.events], atol=1e-4)


@pytest.mark.parametrize("log", ["tradheli_brownout.log", "log171.bin"])
def test_one_sample_at_a_time_is_the_series_on_a_real_log(log, replay_table, tmp_path):
    """A traditional helicopter's log with a brownout (stale stretches, non-finite inputs) and a multicopter's
    (thrust near zero: states the rotor equations do not solve)."""
    path = FLIGHTLOGS / log
    if not path.exists():
        pytest.skip(f"real flight log not found: expected {path} (see the repository's flightlogs sources)")
    ser, one = _both(replay_table, path, tmp_path)
    unsolved = ((ser.outside_reason | one["outside_reason"]) & (NOT_CONVERGED | AMBIGUOUS)) != 0
    solved = np.nonzero(~unsolved)[0]
    assert solved.size > 0.4 * len(ser) and ser.stale.any()
    for f in FLAGS:
        if f == "outside_reason":  # the solver's own verdict where it did not solve
            np.testing.assert_array_equal(one[f][solved], ser.outside_reason[solved], err_msg=f)
        else:
            np.testing.assert_array_equal(one[f], getattr(ser, f), err_msg=f)
    _assert_same(ser, one, solved)
    for f in GEOMETRY[2:]:  # the distances and times heard do not depend on the rotor state
        np.testing.assert_allclose(one[f], getattr(ser, f), rtol=1e-12, err_msg=f)
    assert ser.outside_model[unsolved].all() and not ser.predicted[unsolved].any()
    assert not one["predicted"][unsolved].any()
    assert np.isnan(one["levels"]["oaspl_db"][unsolved]).all()
