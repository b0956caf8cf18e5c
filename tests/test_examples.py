"""The numbered examples run and return what they print about (style.md, habit 14)."""

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_01_plan_a_path():
    p = _load("01_plan_a_path").main()
    assert p.kind == "bezier" and p.n_curves == 1 and p.predicted_miss_m < 0.61


def test_02_fly_a_drop(tmp_path):
    png = tmp_path / "flight.png"
    r = _load("02_fly_a_drop").main(str(png))
    assert r.events[-1].kind == "ground contact"
    assert png.stat().st_size > 10_000
    assert r.plans[0].reason == "initial"


@pytest.mark.slow
def test_03_small_campaign():
    s = _load("03_small_campaign").main(runs=4)
    assert s.ok_runs == 4
    assert 0.0 < s.cep50_m <= s.cep90_m


@pytest.mark.slow
def test_05_payload_mass_campaign():
    s = _load("05_payload_mass_campaign").main(runs=3)
    assert s.ok_runs == 3
    assert 0.0 < s.cep50_m <= s.cep90_m
