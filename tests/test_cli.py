"""The ``foilpath`` command line as a person meets it (issue 14 §3, §6): one error line and
exit status 2 for every bad input, output paths checked before the work, a summary
instead of hundreds of inline plans, flags for high wind and fallbacks, ``--version``."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from foilpath import __version__
from foilpath.cli import main

BASE = {"schema_version": 1, "name": "drop",
        "handoff": {"north_m": 30.48, "east_m": 106.68, "altitude_m": 152.4, "heading_deg": 0},
        "wind": {"speed_mps": 3.048, "from_deg": 180}}


@pytest.fixture
def scenario(tmp_path):
    p = tmp_path / "drop.json"
    p.write_text(json.dumps(BASE))
    return p


@pytest.fixture
def no_flight(monkeypatch):
    """Fail the test if anything is planned or flown."""
    def boom(*a, **k):
        raise AssertionError("the work started before the output path was checked")
    monkeypatch.setattr("foilpath.sim.closed_loop.simulate", boom)
    monkeypatch.setattr("foilpath.guidance.planner.plan", boom)


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


def test_version(capsys):
    with pytest.raises(SystemExit) as ei:
        main(["--version"])
    assert ei.value.code == 0
    assert capsys.readouterr().out.strip() == f"foilpath {__version__}"


@pytest.mark.parametrize("cmd", ["simulate", "plan"])
def test_out_under_a_file_is_refused_before_the_work(cmd, scenario, tmp_path, capsys,
                                                     no_flight):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("x")
    assert main([cmd, str(scenario), "--out", str(a_file / "res.json")]) == 2
    line = _one_error_line(capsys)
    assert line.startswith(f"error: --out {a_file / 'res.json'}") and "is a file" in line


def test_out_and_plot_paths_that_cannot_be_written(scenario, tmp_path, capsys, no_flight):
    assert main(["simulate", str(scenario), "--out", "/proc/foilpath/res.json"]) == 2
    assert "cannot write there" in _one_error_line(capsys)
    a_file = tmp_path / "f"
    a_file.write_text("")
    assert main(["simulate", str(scenario), "--plot", str(a_file / "x.png")]) == 2
    assert _one_error_line(capsys).startswith("error: --plot ")
    # a trailing separator asks for a folder; "f" is a file
    assert main(["plan", str(scenario), "--out", str(tmp_path / "f") + os.sep]) == 2
    assert "is a file, not a folder" in _one_error_line(capsys)


def test_missing_output_folders_are_made(scenario, tmp_path, capsys):
    out = tmp_path / "new" / "deeper" / "res.json"
    png = tmp_path / "plots" / "drop.png"
    assert main(["simulate", str(scenario), "--out", str(out), "--plot", str(png)]) == 0
    assert json.loads(out.read_text())["scenario"] == "drop"
    assert png.stat().st_size > 10_000


def test_input_errors_name_the_file_and_the_field(tmp_path, capsys):
    bad = tmp_path / "typo.json"
    bad.write_text(json.dumps(dict(BASE, handoff=dict(BASE["handoff"], altitude_m=True))))
    assert main(["simulate", str(bad)]) == 2
    line = _one_error_line(capsys)
    assert line == (f"error: {bad}: handoff.altitude_m: must be a JSON number, not a "
                    "boolean (true)")
    utf16 = tmp_path / "windows.json"
    utf16.write_bytes(json.dumps(BASE).encode("utf-16"))
    assert main(["plan", str(utf16)]) == 0
    capsys.readouterr()
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 200_000 + "]" * 200_000)
    assert main(["plan", str(deep)]) == 2
    assert _one_error_line(capsys).startswith(f"error: {deep}: (file): ")


def test_a_bad_input_exits_2_without_a_traceback(tmp_path):
    """As a real process: stderr is the one error line."""
    junk = tmp_path / "junk.json"
    junk.write_bytes(b"\xff\xfe\x00\xd8 broken")
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "foilpath.cli", "simulate", str(junk)],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().startswith(f"error: {junk}: (file): ")


def test_simulate_prints_a_summary_and_events_on_request(scenario, capsys):
    assert main(["simulate", str(scenario)]) == 0
    out = capsys.readouterr().out
    assert len(out.splitlines()) <= 5 and "@" not in out
    assert "plans: bezier1 x" in out and "by reason: " in out and "initial x1" in out
    assert "-0.0" not in out and "horizontal miss" in out
    assert main(["simulate", str(scenario), "--events"]) == 0
    full = capsys.readouterr().out
    plan_lines = [ln for ln in full.splitlines() if re.match(r"\s+\d+\s+[\d.]+ s  ", ln)]
    n_plans = int(out.split(" plans:")[0].split()[-1])
    assert len(plan_lines) == n_plans  # one numbered line per plan
    assert "ground contact" in full and "-0.0" not in full


def test_high_wind_and_fallbacks_are_flagged(capsys):
    assert main(["plan", "high-wind"]) == 0
    cap = capsys.readouterr()
    assert "HIGH WIND" in cap.err and "HIGH WIND" in cap.out
    assert main(["plan", "too-low"]) == 0
    out = capsys.readouterr().out
    assert "FALLBACK (dubins)" in out
    assert "predicted horizontal miss at ground contact" in out
    assert "clearance=0.0" not in out and "terrain clearance: not computed" in out
    assert main(["plan", "paper-nominal"]) == 0
    out = capsys.readouterr().out
    assert "predicted altitude miss over the target" in out and "FALLBACK" not in out


def test_planner_kinematics_override_is_named(tmp_path, capsys):
    p = tmp_path / "fast.json"
    p.write_text(json.dumps(dict(BASE, vehicle={"v_ss_mps": 9.0})))
    assert main(["plan", str(p)]) == 0
    err = capsys.readouterr().err
    # a version-1 file's old spelling: read as planner.kinematics, with a deprecation note
    assert "note: deprecated: 'vehicle': {...} with the planner's kinematics" in err
    assert "planner.kinematics: changes the planner's kinematic model only" in err
    assert "6DOF plant flies the scenario's vehicle (foilpath-reference" in err


def test_campaign_out_is_checked_before_flying(tmp_path, capsys, no_flight):
    a_file = tmp_path / "f"
    a_file.write_text("")
    assert main(["campaign", "paper-flat", "-n", "2", "--out", str(a_file / "c")]) == 2
    assert "is a file" in _one_error_line(capsys)
    assert not Path(a_file).is_dir()


def test_the_high_wind_approach_is_not_called_a_fallback(capsys):
    assert main(["plan", "high-wind"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("high-wind: drift; predicted horizontal miss at ground contact")
    assert "FALLBACK" not in out and "HIGH WIND" in out
