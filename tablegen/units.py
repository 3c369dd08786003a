"""Unit conversions used at the edges (CLI options, manoeuvre files, reports); the model itself is SI."""

#: One knot in m/s (1852 m per hour, exact).
KT = 1852.0 / 3600.0
