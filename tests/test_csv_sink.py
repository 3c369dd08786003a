"""The live ``csv`` sink (service/links/csv_sink.py): rate limit, append after a restart, refusals."""

from __future__ import annotations

import csv
import math

import pytest

from service.links.csv_sink import CsvSink, header, row
from tablegen.errors import InputRangeError


def _row(t):
    return row(t=t, airspeed=38.0, flight_path=0.0, pitch=0.03, q=0.0, mu=0.15, alpha_tpp=-0.05, ct=0.0035,
               theta0=0.25, B1=0.04, a1=0.02, stale=False, outside_model=False, outside_envelope=False,
               outside_reason="", observers=[(80.0, 70.0, 60.0, 75.0, math.pi, -0.5, 100.0, math.nan)],
               advisory="")  # fmt: skip


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def test_rate_limit_and_append_after_a_restart(tmp_path):
    path = tmp_path / "live.csv"
    sink = CsvSink(path, ["school"], rate_hz=10.0)
    written = [sink.write(t, _row(t)) for t in (0.0, 0.02, 0.05, 0.1, 0.15, 0.2)]
    assert written == [True, False, False, True, False, True]  # at most 10 rows per second of vehicle time
    sink.close()
    again = CsvSink(path, ["school"], rate_hz=10.0)  # a restarted daemon appends, with no second header
    again.write(5.0, _row(5.0))
    again.close()
    rows = _read(path)
    assert rows[0] == header(["school"]) and len(rows) == 1 + 4
    assert rows[1][:3] == ["0.000", "38.000", "0.000"] and rows[-1][0] == "5.000"
    assert rows[1][header(["school"]).index("school_t_heard_s")] == ""  # not a number -> empty cell


def test_a_file_with_other_columns_or_no_directory_is_refused(tmp_path):
    path = tmp_path / "live.csv"
    CsvSink(path, ["school"], rate_hz=10.0).close()
    with pytest.raises(InputRangeError, match="exists with other columns"):
        CsvSink(path, ["school", "helipad"], rate_hz=10.0)
    with pytest.raises(InputRangeError, match=r"output\.csv"):
        CsvSink(tmp_path / "missing" / "live.csv", ["school"], rate_hz=10.0)
    assert _read(path)[0] == header(["school"])  # the refused start changed nothing
