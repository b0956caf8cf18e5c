"""The airspeed a heading-aided wind estimator subtracts (``Flight._identified_airspeed``)
against the plant's own horizontal airspeed, |v_ground − w| of the 6DOF state and the
wind sampled at the vehicle (the independent answer: the truth of the simulation).

The turn polar is identified from turns flown with one brake down (δ_s = |δ_a|/2,
``vehicle.identify``), so only the symmetric brake beyond that may slow it further.
Before that was taken into account the turn's brake was counted twice: on the sensed
``crosswind`` sample the error was 0.76 m/s RMS, 1.06 m/s in turns with a mean of
−0.87 m/s (measured); now 0.46 and 0.58 m/s, mean +0.18 m/s."""

import math

import numpy as np

from foilpath.scenario import build, load_scenario
from foilpath.sim import closed_loop as cl
from foilpath.vehicle import sixdof as sd


def test_identified_airspeed_follows_the_plants_in_turns(monkeypatch):
    rows = []
    real = cl.Flight._identified_airspeed

    def spy(self, r):
        v = real(self, r)
        vel = sd.ned_velocity_tuple(self.s.x)
        w = self.s.wind
        rows.append((v, math.hypot(vel[0] - w.w_n, vel[1] - w.w_e),
                     abs(self.s.brakes[1] - self.s.brakes[0])))
        return v

    monkeypatch.setattr(cl.Flight, "_identified_airspeed", spy)
    sc = load_scenario("crosswind")
    assert sc.estimator.kind == "gnss-heading" and sc.sensors.enabled
    cl.simulate(build(sc))
    a = np.array(rows)
    err = a[:, 0] - a[:, 1]
    turn = a[:, 2] > 0.3
    assert len(a) > 100 and turn.sum() > 30
    assert math.sqrt(np.mean(err ** 2)) < 0.6  # m/s, all samples (0.76 before)
    assert math.sqrt(np.mean(err[turn] ** 2)) < 0.75  # in turns (1.06 before)
    assert abs(np.mean(err[turn])) < 0.4  # no systematic slow-down in turns (−0.87)
