"""Unit conversions used at the edges (JSON, CLI, plots). Inside: SI only."""

import math

FT = 0.3048
"""One international foot in metres (exact)."""
KT = 1852.0 / 3600.0
"""One knot in m/s (exact)."""


def ft(x: float) -> float:
    """Feet → metres."""
    return x * FT


def to_ft(x_m: float) -> float:
    """Metres → feet."""
    return x_m / FT


def wind_vector(speed_mps: float, from_deg: float) -> tuple[float, float]:
    """Meteorological wind (speed, direction it blows *from*) → (w_n, w_e) in m/s.

    The vector points where the air goes (docs/conventions.md, "Wind").
    """
    a = math.radians(from_deg)
    return (-speed_mps * math.cos(a), -speed_mps * math.sin(a))


def wind_from(w_n: float, w_e: float) -> tuple[float, float]:
    """(w_n, w_e) in m/s → (speed_mps, from_deg in [0, 360))."""
    speed = math.hypot(w_n, w_e)
    if speed == 0.0:
        return 0.0, 0.0
    return speed, math.degrees(math.atan2(-w_e, -w_n)) % 360.0


def wrap_deg(a: float) -> float:
    """Angle in degrees to [0, 360) (a value that rounds to 360 maps to 0)."""
    r = float(a) % 360.0
    return 0.0 if r >= 360.0 else r
