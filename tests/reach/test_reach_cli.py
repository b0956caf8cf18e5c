"""``foilpath reach``: bad input is one line on stderr with exit status 2; a small map
writes reach.json / reach.png (and decision.png with several altitudes) with no progress
bar when stderr is not a terminal; Ctrl-C stops it cleanly."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from foilpath.cli import main as cli_main


@pytest.mark.parametrize(("argv", "field"), [
    (["--grid", "1"], "--grid"),
    (["--grid", "abc"], "--grid"),
    (["--headings", "0"], "--headings"),
    (["--altitudes", "-5"], "--altitudes"),
    (["--altitudes", "100", "x"], "--altitudes"),
    (["--altitudes", "100,100"], "--altitudes"),
    (["--fly", "-1"], "--fly"),
    (["--radius", "0"], "--radius"),
    (["--radius", "nan"], "--radius"),
    (["--half-width", "-3"], "--half-width"),
    (["--workers", "0"], "--workers"),
])
def test_bad_option_is_one_line_and_exit_2(argv, field, tmp_path, capsys):
    status = cli_main(["reach", "paper-nominal", "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith(f"error: {field}: ")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("argv", "start"), [
    (["paper-nominal"], "error: --out: required"),
    (["paper-nominal", "--out", "x", "--executor", "foo"], "error: --executor: invalid choice"),
])
def test_argparse_errors_are_one_line_and_exit_2(argv, start, capsys):
    with pytest.raises(SystemExit) as stop:
        cli_main(["reach", *argv])
    err = capsys.readouterr().err
    assert stop.value.code == 2
    assert err.count("\n") == 1 and err.startswith(start), err


def test_bad_scenario_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"schema_version": 1, "handoff": {
        "north_m": 0, "east_m": 0, "altitude_m": -1, "heading_deg": 0}}))
    for src, field in ((str(bad), "handoff.altitude_m"), ("no-such-scenario", "(file)")):
        assert cli_main(["reach", src, "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("error: ") and field in err


def test_out_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert cli_main(["reach", "paper-nominal", "--out", str(f)]) == 2
    assert capsys.readouterr().err.startswith("error: --out: ")


def test_small_map_writes_json_and_pngs_quietly(tmp_path, capsys):
    """stderr is captured here (not a terminal): no progress bar, nothing on stderr."""
    out = tmp_path / "map"
    status = cli_main(["reach", "paper-nominal", "--out", str(out), "--grid", "3",
                       "--headings", "2", "--altitudes", "120,152.4", "--executor", "serial"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    assert captured.err == ""
    assert captured.out.startswith("paper-nominal: reach map on serial (1 worker)\n")
    assert "3x3 positions x 2 headings x 2 altitude(s) = 36 cells" in captured.out
    doc = json.loads((out / "reach.json").read_text())
    assert doc["schema_version"] == 1 and len(doc["cells"]) == 36
    assert doc["grid"]["altitudes_m"] == [120.0, 152.4]
    for name in ("reach.png", "decision.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "landing.png").exists()


def test_ctrl_c_stops_cleanly_and_writes_nothing(tmp_path):
    """SIGINT to the whole process group (what a terminal's Ctrl-C does) while a default
    map runs on a one-process pool: exit 130, no traceback (the worker ignores it), no
    reach.json.  About 10 s.  The child starts with SIGINT at its default: a process that
    inherits SIGINT *ignored* (from a test process where something left it so) gets no
    KeyboardInterrupt at all, and the full map ran on past the timeout (three full-suite
    CI runs on 2026-12-22; the test alone passed)."""
    out = tmp_path / "map"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "foilpath.cli", "reach", "paper-nominal", "--out", str(out),
         "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=env, start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    first = proc.stdout.readline()  # printed once the workers run
    assert "reach map on local (1 worker)" in first, (first, proc.communicate())
    time.sleep(1.0)
    assert proc.poll() is None, proc.communicate()
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    assert not (out / "reach.json").exists()
