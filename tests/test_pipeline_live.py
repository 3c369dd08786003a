"""``Pipeline.step_many`` (a burst of live samples, vectorised) gives what ``Pipeline.step`` gives one sample at a
time: the daemon may take either path depending on how far it is behind, so they must not differ."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.test_replay import CONFIG

pytest.importorskip("pymavlink")

GROUND = """
[reference]
latitude_deg = 38.99
longitude_deg = -76.94
altitude_m = 0.0

[[observers]]
name = "mic ahead"
kind = "ground"
ned_m = [600.0, 0.0, -1.2]
bvispl_on_db = 60.0

[propagation]
ground = "hard"
ground_altitude_m = 0.0
"""


@pytest.fixture(scope="module")
def samples(cyclic_climb_tlog):
    from service.live import LiveState
    from service.telemetry._common import Counters
    from service.telemetry.tlog import _decode_all

    live = LiveState(align="extrapolate")
    got = []
    for m in _decode_all(cyclic_climb_tlog.read_bytes(), Counters()):
        got += live.add_message(m)
    return [s for s in got if not s.stale]


def _pipeline(table_path, tmp_path):
    from service.config import load_service_config
    from service.pipeline import Pipeline
    from tablegen.table import open_table

    cfg = tmp_path / "service.toml"
    cfg.write_text(CONFIG.replace("[propagation]\nabsorption = true\n", "") + GROUND)
    table = open_table(table_path)
    return table, Pipeline(table, load_service_config(str(cfg)))


def test_a_burst_gives_the_predictions_of_one_sample_at_a_time(replay_table, samples, tmp_path):
    """The cyclic pull-up's live samples (two directions, one ground microphone with its ground image and an
    advisory threshold it crosses), once through ``step`` and once in bursts of 1 to 40 through ``step_many``:
    the same Q-SAM state, levels and advisory events."""
    t1, one = _pipeline(replay_table, tmp_path)
    t2, many = _pipeline(replay_table, tmp_path)
    try:
        ref = [one.step(s.t, **s.inputs) for s in samples]
        rng = np.random.default_rng(7)
        got, i = [], 0
        while i < len(samples):
            k = int(rng.integers(1, 41))
            got += many.step_many([(s.t, s.inputs) for s in samples[i:i + k]])
            i += k
    finally:
        t1.close()
        t2.close()
    assert len(got) == len(ref) == len(samples) > 100
    with_levels = 0
    for a, b in zip(ref, got, strict=True):
        assert a.keys() == b.keys()
        for key in ("t", "mu", "alpha_tpp", "ct", "theta0", "B1", "a1"):
            assert b[key] == pytest.approx(a[key], rel=1e-7, abs=1e-9), key
        assert (a["outside_model"], a["outside_envelope"], a.get("advisory")) == \
            (b["outside_model"], b["outside_envelope"], b.get("advisory"))
        assert a["levels"].keys() == b["levels"].keys()
        for name, lv in a["levels"].items():
            for m, v in lv.items():
                assert math.isfinite(v) and b["levels"][name][m] == pytest.approx(v, abs=1e-4), (name, m)
        for name, geo in a["geometry"].items():
            np.testing.assert_allclose(b["geometry"][name], geo, rtol=1e-9, atol=1e-9, err_msg=name)
        with_levels += bool(a["levels"])
        assert [(e.kind, e.observer, e.time) for e in a["events"]] == \
            [(e.kind, e.observer, e.time) for e in b["events"]]
    assert with_levels > 100
    assert any(a["events"] for a in ref)  # the ground microphone's advisory is raised in the pull-up


def test_a_rehearsal_changes_nothing_that_follows(replay_table, samples, tmp_path):
    """The daemon's pre-warm runs ``Pipeline.rehearse`` on the last sample (and here also on a loud one, which
    would raise the ground microphone's advisory) before each next sample: every following ``step`` gives
    exactly what it gives without the rehearsals (the advisory states and the solver's warm start kept)."""
    t1, plain = _pipeline(replay_table, tmp_path)
    t2, warmed = _pipeline(replay_table, tmp_path)
    try:
        ref = [plain.step(s.t, **s.inputs) for s in samples]
        loud = max(range(len(ref)), key=lambda i: max((lv["bvispl_db"] for lv in ref[i]["levels"].values()),
                                                      default=-1.0))  # fmt: skip
        got = []
        for i, s in enumerate(samples):
            if i:
                warmed.rehearse(samples[i - 1].t, **samples[i - 1].inputs)
                warmed.rehearse(samples[loud].t, **samples[loud].inputs)
            got.append(warmed.step(s.t, **s.inputs))
    finally:
        t1.close()
        t2.close()
    assert any(a["events"] for a in ref)
    for a, b in zip(ref, got, strict=True):
        np.testing.assert_equal({k: v for k, v in b.items() if k != "events"},
                                {k: v for k, v in a.items() if k != "events"})  # NaN equal to NaN
        assert [(e.kind, e.observer, e.time, e.level_db) for e in a["events"]] == \
            [(e.kind, e.observer, e.time, e.level_db) for e in b["events"]]


def test_sideslip_moves_the_ground_observer_the_same_way_in_a_burst_and_one_at_a_time(replay_table, samples,
                                                                                      tmp_path):
    """With 5 m/s of sideslip in the air velocity (a crosswind), the ground microphone's emission geometry
    moves (the rotor moves through the air sideways, docs/frames.md), identically in ``step`` and
    ``step_many``; without ``air_velocity`` the samples give the geometry of (u, 0, w)."""
    t1, one = _pipeline(replay_table, tmp_path)
    t2, many = _pipeline(replay_table, tmp_path)
    t3, plain = _pipeline(replay_table, tmp_path)
    try:
        slipped = []
        for s in samples[:60]:
            n, e, d = s.inputs["air_velocity"]
            psi = s.inputs["heading"]
            slipped.append((s.t, {**s.inputs, "air_velocity": (n - 5.0 * math.sin(psi), e + 5.0 * math.cos(psi), d)}))
        ref = [one.step(t, **ins) for t, ins in slipped]
        got = many.step_many(slipped)
        base = [plain.step(t, **{**ins, "air_velocity": None}) for t, ins in slipped]
    finally:
        t1.close()
        t2.close()
        t3.close()
    moved = []
    for a, b, c in zip(ref, got, base, strict=True):
        np.testing.assert_allclose(b["geometry"]["mic ahead"], a["geometry"]["mic ahead"], rtol=1e-9, atol=1e-9)
        for m, v in a["levels"]["mic ahead"].items():
            assert b["levels"]["mic ahead"][m] == pytest.approx(v, abs=1e-4)
        moved.append(abs(a["geometry"]["mic ahead"][0] - c["geometry"]["mic ahead"][0]))
    assert min(moved) > 1e-4  # rad: the sideslip turns the emission direction
    assert all(math.isfinite(a["geometry"]["mic ahead"][0]) for a in ref)
