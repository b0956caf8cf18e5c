"""Properties of the angle wraps (geometry.angles): each range, near its ends too, and the
compiled copy equal to the Python one bit for bit."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from foilpath.geometry.angles import (
    unwrap_near,
    wrap_angle,
    wrap_angle_kernel,
    wrap_from_minus_pi,
)

ANGLES = st.floats(-60.0, 60.0)
# multiples of pi and their neighbours one or a few ulps away: where the ranges end
EDGES = st.builds(lambda k, u: float(np.nextafter(k * math.pi, math.copysign(math.inf, u)))
                  if u else k * math.pi,
                  st.integers(-9, 9), st.integers(-3, 3))


def _same_direction(a: float, b: float) -> bool:
    return (math.isclose(math.cos(a), math.cos(b), abs_tol=1e-9)
            and math.isclose(math.sin(a), math.sin(b), abs_tol=1e-9))


@given(a=ANGLES | EDGES)
def test_wrap_angle_range_and_direction(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    assert _same_direction(w, a)


@given(a=ANGLES | EDGES)
def test_wrap_angle_scalar_array_and_kernel_agree_bit_for_bit(a):
    w = wrap_angle(a)
    assert float(wrap_angle(np.array([a]))[0]) == w
    assert wrap_angle_kernel(a) == w


@given(a=ANGLES | EDGES)
def test_wrap_from_minus_pi_range_and_direction(a):
    w = wrap_from_minus_pi(a)
    assert -math.pi <= w < math.pi
    assert _same_direction(w, a)


@given(a=st.floats(-math.pi, math.pi, exclude_max=True))
def test_wrap_from_minus_pi_leaves_its_range_alone(a):
    assert wrap_from_minus_pi(a) == a


@given(a=ANGLES)
def test_wrap_from_minus_pi_is_the_floor_formula_inside_its_range(a):
    """Away from the ends it is a - 2 pi floor((a + pi) / 2 pi), bit for bit (the MPC's
    wrap before the two were one)."""
    ref = a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))
    if -math.pi <= ref < math.pi:
        assert wrap_from_minus_pi(a) == ref


def test_the_ends_of_the_ranges():
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-1e-300) > -math.pi  # the modulo rounds to 2 pi: folded, not -pi
    assert wrap_from_minus_pi(math.pi) == -math.pi
    assert wrap_from_minus_pi(-math.pi) == -math.pi
    assert wrap_from_minus_pi(3.0 * math.pi) == -math.pi


@given(a=ANGLES, ref=ANGLES)
def test_unwrap_near_is_on_the_reference_branch(a, ref):
    u = unwrap_near(a, ref)
    assert abs(u - ref) <= math.pi + 1e-9
    assert _same_direction(u, a)
