"""No per-run state shared through module caches (issue 13 §4): MPC gains are frozen
and shared per configuration, each controller keeps its own command hold, the trim
cache is keyed by the vehicle's value, and flights run in threads at once equal the
same flights run one after the other, bit for bit."""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from foilpath.control.mpc import MPCConfig, MPCController, mpc_gains
from foilpath.scenario import build, load_scenario
from foilpath.sim import glide_control
from foilpath.sim.closed_loop import simulate
from foilpath.vehicle.reference import REFERENCE_VEHICLE


def test_controllers_share_frozen_gains_but_not_their_state():
    cfg = MPCConfig(dt_s=0.04, preturn_s=1.4)
    a, b = MPCController(cfg), MPCController(MPCConfig(dt_s=0.04, preturn_s=1.4))
    assert a.gains is b.gains is mpc_gains(cfg)  # equal configurations: one computation
    with pytest.raises(ValueError):
        a.gain[0, 0] = 1.0  # read-only
    des = np.full(cfg.n_horizon, 0.3)
    ua = a.command(0.0, 0.0, 0.0, des)
    assert a.delta_a == ua != 0.0 and a.n_updates == 1
    assert b.delta_a == 0.0 and b.t_last is None and b.n_updates == 0
    assert MPCController(MPCConfig(dt_s=0.04, preturn_s=1.0)).gains is not a.gains


def test_trim_cache_is_keyed_by_value_and_hands_out_copies():
    twin = dataclasses.replace(REFERENCE_VEHICLE)
    assert twin is not REFERENCE_VEHICLE and twin == REFERENCE_VEHICLE
    tr1, arr1 = glide_control.vehicle_trim(REFERENCE_VEHICLE)
    tr2, arr2 = glide_control.vehicle_trim(twin)
    assert tr1 is tr2 and arr1 is not arr2
    np.testing.assert_array_equal(arr1, arr2)
    heavier = dataclasses.replace(REFERENCE_VEHICLE, mass_kg=REFERENCE_VEHICLE.mass_kg * 1.2)
    assert glide_control.vehicle_trim(heavier)[0].airspeed_mps != tr1.airspeed_mps


def _key(r):
    return (r.miss_distance_m, r.flight_time_s,
            tuple(np.asarray(r.histories["yaw_rad"], float).tolist()))


def test_flights_in_threads_equal_serial_flights():
    fs = build(load_scenario("paper-nominal")).flight
    flights = [fs, dataclasses.replace(fs, guidance=fs.guidance.replace(
        mpc_preturn_s=1.0))]
    serial = [_key(simulate(f)) for f in flights]
    with ThreadPoolExecutor(max_workers=2) as ex:
        threaded = [_key(r) for r in ex.map(simulate, flights * 2)]
    assert threaded == serial * 2
    assert serial[0] != serial[1]
