"""Winds aloft from files (issue 30; foilpath.io.winds_aloft): a Wyoming TEXT:LIST
sounding, a CSV table and a GRIB2 file on pressure levels, each written here, read back
and checked against the values written; the scenario's ``wind.profile`` of kind
``file``; clear errors naming the file and the line or field."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from foilpath.io.winds_aloft import WindFileError, read_winds_aloft, target_lat_lon
from foilpath.scenario import ScenarioError, build, load_scenario, parse_scenario
from foilpath.units import KT, wind_vector

COLS = ("PRES", "HGHT", "TEMP", "DWPT", "RELH", "MIXR", "DRCT", "SKNT", "THTA", "THTE",
        "THTV")


def _row(vals: dict) -> str:
    return "".join(f"{'' if vals.get(c) is None else vals[c]:>7}" for c in COLS)


def wyoming_text(levels) -> str:
    """A TEXT:LIST page as the University of Wyoming prints it (7-character columns)."""
    rule = "-" * 77
    lines = ["<H2>91165 PHLI Lihue Observations at 00Z 24 Dec 2026</H2>", "<PRE>", rule,
             "".join(f"{c:>7}" for c in COLS),
             "".join(f"{u:>7}" for u in ("hPa", "m", "C", "C", "%", "g/kg", "deg", "knot",
                                          "K", "K", "K")), rule]
    lines += [_row(v) for v in levels]
    lines += ["</PRE><H3>Station information and sounding indices</H3><PRE>",
              "                         Station identifier: PHLI",
              "                             Station number: 91165", "</PRE>"]
    return "\n".join(lines) + "\n"


LEVELS = [
    # a surface level without wind, then levels with blanks in the lower columns
    {"PRES": "1016.0", "HGHT": "36", "TEMP": "24.0", "DWPT": "19.0"},
    {"PRES": "1000.0", "HGHT": "178", "TEMP": "22.6", "DRCT": "60", "SKNT": "12"},
    {"PRES": "925.0", "HGHT": "856", "DRCT": "75", "SKNT": "18", "THTA": "296.1"},
    {"PRES": "850.0", "HGHT": "1570", "TEMP": "14.8", "DWPT": "6.8", "RELH": "59",
     "MIXR": "7.2", "DRCT": "90", "SKNT": "15", "THTA": "301.3", "THTE": "323.4",
     "THTV": "302.6"},
    {"PRES": "700.0", "HGHT": "3180", "TEMP": "6.2", "DRCT": "250", "SKNT": "8"},
]


def test_wyoming_sounding(tmp_path):
    p = tmp_path / "phli.txt"
    p.write_text(wyoming_text(LEVELS))
    prof = read_winds_aloft(p, "wyoming", ground_elevation_m=100.0)
    # heights MSL - 100 m; the surface level has no wind and is skipped
    assert prof.altitudes_m == (78.0, 756.0, 1470.0, 3080.0)
    exp = wind_vector(18 * KT, 75.0)
    assert prof.at(756.0) == pytest.approx(exp, abs=1e-12)
    # linear between levels, component by component
    mid = [(a + b) / 2 for a, b in zip(wind_vector(18 * KT, 75.0), wind_vector(15 * KT, 90.0))]
    assert prof.at((756.0 + 1470.0) / 2) == pytest.approx(tuple(mid), abs=1e-12)


def test_wyoming_errors_name_file_and_line(tmp_path):
    p = tmp_path / "bad.txt"
    bad = [dict(LEVELS[1]), dict(LEVELS[2], SKNT="1x")]
    p.write_text(wyoming_text(bad))
    with pytest.raises(WindFileError, match=r"bad\.txt: line 8: SKNT '1x' is not a number"):
        read_winds_aloft(p, "wyoming")
    p.write_text("PRES HGHT TEMP\n")
    with pytest.raises(WindFileError, match="no DRCT column"):
        read_winds_aloft(p, "wyoming")
    p.write_text("hello\n")
    with pytest.raises(WindFileError, match="not a University of Wyoming"):
        read_winds_aloft(p, "wyoming")


CSV_MSL = """# heights: msl
# a forecast for the drop zone
height_m,from_deg,speed_mps,note
300,350,4.0,surface layer
1300,10,6.5,
2300,30,9.0,
"""


def test_csv_msl_and_target(tmp_path):
    p = tmp_path / "w.csv"
    p.write_text(CSV_MSL)
    prof = read_winds_aloft(p, "csv", ground_elevation_m=254.0)
    assert prof.altitudes_m == (46.0, 1046.0, 2046.0)
    assert prof.at(1046.0) == pytest.approx(wind_vector(6.5, 10.0), abs=1e-12)
    p.write_text(CSV_MSL.replace("msl", "target"))
    prof = read_winds_aloft(p, "csv", ground_elevation_m=254.0)
    assert prof.altitudes_m == (300.0, 1300.0, 2300.0)


@pytest.mark.parametrize("text, match", [
    ("height_m,speed_mps,from_deg\n0,1,2\n", r"line 1: a '# heights: msl'"),
    ("# heights: feet\n", r"line 1: heights must be 'msl' or 'target'"),
    ("# heights: msl\nheight_m,speed_mps\n", r"line 2: no from_deg column"),
    ("# heights: msl\nheight_m,speed_mps,from_deg\n0,3,90\n100,x,90\n",
     r"w\.csv: line 4: speed_mps 'x' is not a number"),
    ("# heights: msl\nheight_m,speed_mps,from_deg\n0,3,90\n100,4,400\n",
     r"line 4: from_deg 400 out of"),
    ("# heights: msl\nheight_m,speed_mps,from_deg\n100,3,90\n50,4,90\n",
     r"line 4: heights must increase"),
    ("# heights: msl\nheight_m,speed_mps,from_deg\n100,3,90\n", "at least two levels"),
])
def test_csv_errors(tmp_path, text, match):
    p = tmp_path / "w.csv"
    p.write_text(text)
    with pytest.raises(WindFileError, match=match):
        read_winds_aloft(p, "csv")


def write_grib2(path, levels, lat0=23.0, lon0=200.0, z_instead=False):
    """GRIB2 u, v, gh on isobaric levels over a 3 x 3 grid, written with eccodes
    (``codes_grib_new_from_samples``); each grid point's u carries its column index so
    the nearest-point selection can be checked."""
    eccodes = pytest.importorskip("eccodes")
    with open(path, "wb") as f:
        for lev, gh, (u, v) in levels:
            for name, val in (("u", u), ("v", v), ("z" if z_instead else "gh", gh)):
                h = eccodes.codes_grib_new_from_samples("regular_ll_pl_grib2")
                eccodes.codes_set_key_vals(h, {
                    "Ni": 3, "Nj": 3, "latitudeOfFirstGridPointInDegrees": lat0,
                    "longitudeOfFirstGridPointInDegrees": lon0,
                    "latitudeOfLastGridPointInDegrees": lat0 - 2.0,
                    "longitudeOfLastGridPointInDegrees": lon0 + 2.0,
                    "iDirectionIncrementInDegrees": 1.0, "jDirectionIncrementInDegrees": 1.0})
                eccodes.codes_set(h, "shortName", name)
                eccodes.codes_set(h, "typeOfFirstFixedSurface", 100)
                eccodes.codes_set(h, "level", lev)
                eccodes.codes_set(h, "dataDate", 20261224)
                eccodes.codes_set(h, "dataTime", 0)
                vals = np.full(9, float(val if name != "z" else val * 9.80665))
                if name == "u":
                    vals = vals + np.tile([0.0, 100.0, 200.0], 3)  # by longitude column
                eccodes.codes_set_values(h, vals)
                eccodes.codes_write(h, f)
                eccodes.codes_release(h)


GRIB_LEVELS = [(1000, 110.0, (3.0, 1.0)), (850, 1500.0, (5.0, 2.0)), (700, 3100.0, (8.0, -1.0))]


@pytest.mark.parametrize("z_instead", [False, True])
def test_grib2_pressure_levels(tmp_path, z_instead):
    pytest.importorskip("cfgrib")
    p = tmp_path / "gfs.grib2"
    write_grib2(p, GRIB_LEVELS, z_instead=z_instead)
    # the target at 22.07 N, 159.66 W = 200.34 E: nearest grid point 22 N, 200 E (column 0)
    prof = read_winds_aloft(p, "grib2", ground_elevation_m=10.0, lat_lon=(22.07, -159.66))
    assert prof.altitudes_m == pytest.approx((100.0, 1490.0, 3090.0), abs=1e-3)
    # u east, v north: (w_n, w_e) = (v, u)
    assert prof.at(1490.0) == pytest.approx((2.0, 5.0), abs=1e-4)
    # a point nearer the second column gets that column's u (+100)
    prof = read_winds_aloft(p, "grib2", lat_lon=(22.0, -158.9))
    assert prof.at(1500.0)[1] == pytest.approx(105.0, abs=1e-3)


def test_grib2_errors(tmp_path):
    pytest.importorskip("cfgrib")
    p = tmp_path / "x.grib2"
    p.write_bytes(b"not grib at all")
    with pytest.raises(WindFileError, match=r"x\.grib2: not a readable GRIB2"):
        read_winds_aloft(p, "grib2", lat_lon=(22.0, -159.0))
    write_grib2(p, GRIB_LEVELS)
    with pytest.raises(WindFileError, match="needs the target's latitude"):
        read_winds_aloft(p, "grib2")


def test_target_lat_lon():
    ll = target_lat_lon({"ref_lat_deg": 22.07, "ref_lon_deg": -159.66}, (1111.95, 0.0))
    assert ll[0] == pytest.approx(22.08, abs=1e-5) and ll[1] == -159.66
    assert target_lat_lon({}, (0, 0)) is None


def _scenario_with_file(tmp_path, fname, fmt, text):
    (tmp_path / fname).write_text(text)
    doc = load_scenario("waimea-canyon-release").to_json()
    doc["wind"] = {"gusts": {"model": "none"},
                   "profile": {"kind": "file", "file": fname, "format": fmt}}
    sp = tmp_path / "s.json"
    sp.write_text(json.dumps(doc))
    return sp


def test_scenario_file_profile_relative_and_msl(tmp_path):
    """A relative path resolves from the scenario's folder; MSL heights are made
    relative to the target's ground (254.04 m on the canyon floor)."""
    sp = _scenario_with_file(tmp_path, "w.csv", "csv", CSV_MSL)
    setup = build(load_scenario(sp))
    prof = setup.flight.mean_wind
    assert prof.altitudes_m == pytest.approx((300 - 254.04, 1300 - 254.04, 2300 - 254.04),
                                             abs=0.01)
    assert setup.flight.forecast_wind is None  # the guidance believes the truth's profile


def test_scenario_file_profile_bad_file(tmp_path):
    sp = _scenario_with_file(tmp_path, "w.csv", "csv", "# heights: msl\nheight_m\n")
    with pytest.raises(ScenarioError, match=r"wind\.profile\.file: .*w\.csv: line 2: no "
                                            "speed_mps column"):
        build(load_scenario(sp))
    doc = load_scenario("paper-flat-release").to_json()
    doc["wind"]["profile"] = {"kind": "file", "file": "w.csv"}
    with pytest.raises(ScenarioError, match="needs 'file' and 'format'"):
        parse_scenario(doc)


def test_forecast_from_a_file(tmp_path):
    (tmp_path / "f.csv").write_text(CSV_MSL.replace("msl", "target"))
    doc = load_scenario("paper-flat-release").to_json()
    doc["forecast"] = {"profile": {"kind": "file", "file": "f.csv", "format": "csv"}}
    doc["forecast_error"] = {"speed_factor": 1.2, "direction_offset_deg": 20.0,
                             "height_shift_m": 0.0}
    sp = tmp_path / "s.json"
    sp.write_text(json.dumps(doc))
    fc = build(load_scenario(sp)).flight.forecast_wind
    assert fc.at(1300.0) == pytest.approx(wind_vector(6.5 * 1.2, 30.0), abs=1e-9)
    assert math.isfinite(fc.at(0.0)[0])


def test_cli_wind_prints_and_plots(tmp_path, capsys):
    from foilpath.cli import main

    p = tmp_path / "w.csv"
    p.write_text(CSV_MSL)
    png = tmp_path / "w.png"
    assert main(["wind", str(p), "--ground-elevation-m", "254", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "3 levels" in out and "1046.0" in out and png.stat().st_size > 1000
    assert main(["wind", str(tmp_path / "missing.txt")]) == 2
    assert "missing.txt: cannot read" in capsys.readouterr().err
