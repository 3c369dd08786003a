"""The daemon's counters and structured logs (service/health.py)."""

from __future__ import annotations

import json
import math

from service.health import Health, log


def test_a_log_line_is_strict_json_with_null_for_non_finite_numbers_at_any_depth(capsys):
    log("x", level="warning", a=1.5, b=math.nan, nested={"c": [1.0, math.inf, {"d": -math.inf}]}, e="text")
    line = capsys.readouterr().err.strip()
    rec = json.loads(line, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))  # NaN tokens refused
    assert rec["a"] == 1.5 and rec["b"] is None and rec["nested"] == {"c": [1.0, None, {"d": None}]}
    assert rec["e"] == "text" and rec["level"] == "warning" and rec["event"] == "x"


def test_the_snapshot_gives_the_latency_percentiles_per_link():
    h = Health()
    for k in range(100):
        h.predicted("mavlink", (k + 1) * 1e-5)  # 0.01 .. 1.00 ms
    h.predicted("zenoh", 2e-3)
    snap = h.snapshot()
    m = snap["latency_by_link"]["mavlink"]
    assert m["n"] == 100 and m["max_ms"] == 1.0 and abs(m["p50_ms"] - 0.505) < 1e-9
    assert snap["latency_by_link"]["zenoh"] == {"p50_ms": 2.0, "p99_ms": 2.0, "max_ms": 2.0, "n": 1}
    assert snap["latency"]["n"] == 101 and snap["predictions"] == 101
