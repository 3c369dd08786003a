"""``tablegen wake``: miss distance and BVI locations on the command line (seed §4.2, Fig. 4.3)."""

from __future__ import annotations

import json

import pytest

from tablegen.cli import main


def _json(capsys, *argv):
    assert main(["wake", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_wake_json_for_a_table_point_reports_miss_distance_and_interactions(capsys):
    out = _json(capsys, "--mu", "0.15", "--alpha-tpp-deg", "-6", "--ct", "0.0033", "--turns", "3")
    for key in ("mu", "alpha_tpp_deg", "ct", "miss_distance_m", "miss_distance_chords", "miss_psi_deg",
                "miss_r_over_R", "interactions"):
        assert key in out
    assert out["turns"] == 3
    assert out["miss_distance_m"] < 0  # TPP tilted forward: the wake passes below the blades
    assert out["interactions"]
    for it in out["interactions"]:
        assert 0.5 <= it["r_over_R_closest"] <= 1.0
        assert 0.0 <= it["psi_closest_deg"] < 360.0


def test_wake_moves_up_through_the_blades_with_descent_angle(capsys):
    """Seed §4.2.1: at low descent angles the wake is below the TPP, for steep descents above it."""
    shallow = _json(capsys, "--airspeed-kt", "60", "--flight-path-deg", "0")
    steep = _json(capsys, "--airspeed-kt", "60", "--flight-path-deg", "-10")
    assert shallow["mean_height_advancing_m"] < 0 < steep["mean_height_advancing_m"]
    assert steep["flight_path_deg"] == pytest.approx(-10.0)


def test_wake_text_output_and_plot(tmp_path, capsys):
    png = tmp_path / "wake.png"
    assert main(["wake", "--airspeed-kt", "60", "--flight-path-deg", "-4.5", "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "closest miss distance" in text and "BVI interaction traces" in text
    assert png.stat().st_size > 20_000


def test_no_wake_crossing_gives_null_not_nan(capsys):
    """A quarter-turn wake at high speed never reaches the outer half span: JSON null (NaN is not JSON)."""
    argv = ["wake", "--mu", "0.4", "--alpha-tpp-deg", "-15", "--ct", "0.0033", "--turns", "0.25"]
    assert main([*argv, "--json"]) == 0
    text = capsys.readouterr().out
    out = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c} in the output"))
    assert out["n_crossings"] == 0 and out["miss_distance_m"] is None and out["mean_height_advancing_m"] is None
    assert main(argv) == 0
    assert "nan" not in capsys.readouterr().out.lower()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--mu", "0.15", "--alpha-tpp-deg", "0", "--ct", "0.0033", "--turns", "0"], "turns: 0.0; expected 0.25..20"),
        (["--mu", "0.15", "--alpha-tpp-deg", "0", "--ct", "0.0033", "--dpsi-deg", "7"], "dpsi: 7.0 deg; expected"),
        (["--mu", "0.15", "--alpha-tpp-deg", "0"], "all three of --mu M --alpha-tpp-deg A --ct C"),
        (["--mu", "0.15", "--alpha-tpp-deg", "0", "--ct", "0.0033", "--plot", "no/such/dir/wake.png"],
         "--plot: directory 'no/such/dir' does not exist"),
    ],
)
def test_bad_input_is_one_line_error_with_exit_code_2(argv, message, capsys):
    assert main(["wake", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tablegen wake: error:") and err.count("\n") == 1
    assert message in err  # names the field, the value and the expectation


def test_noise_sources_option_adds_the_bvi_source_by_default(capsys):
    """``tablegen noise --sources``: bvi on by default; off, the total is thickness + low-frequency loading."""
    base = ["noise", "--airspeed-kt", "60", "--flight-path-deg", "-4.5", "--observer", "180,-30,300", "--json"]
    assert main(base) == 0
    on = json.loads(capsys.readouterr().out)["observers"][0]
    assert main([*base, "--sources", "thickness,loading"]) == 0
    off = json.loads(capsys.readouterr().out)["observers"][0]
    assert set(on["sources"]) == {"thickness", "loading", "bvi"}
    assert set(off["sources"]) == {"thickness", "loading"}
    assert on["bvispl_db"] > off["bvispl_db"] + 20.0  # BVI dominates the 6-40 harmonic band (seed §4.2)
    assert main([*base, "--sources", "thickness,quadrupole"]) == 2
    assert "--sources" in capsys.readouterr().err
