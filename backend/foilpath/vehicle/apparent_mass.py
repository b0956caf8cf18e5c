"""Apparent (added) mass and inertia of a ram-air canopy, Lissaman & Brown (1993).

A parafoil canopy accelerates a mass of air comparable to its own mass, so the 6DOF
plant (``foilpath.vehicle.sixdof``) adds the fluid's momentum to the body's.  The
estimates here are those of

    P. B. S. Lissaman and G. J. Brown, "Apparent Mass Effects on Parafoil Dynamics",
    AIAA Paper 93-1236, 1993,

in the form restated by T. M. Barrows, "Apparent Mass of Parafoils with Spanwise
Camber", J. Aircraft 39(3), 2002.  With span b, chord c, arc height a (the depth of
the spanwise arc, m), inflated thickness t, relative arc a* = a/b, relative thickness
t* = t/c and aspect ratio AR = b/c, in the canopy frame (x forward along the chord,
y right, z down):

    A   = 0.666 ρ (1 + 8/3 a*²) t² b                              (surge, 0.666 = 0.848 π/4)
    B   = 0.267 ρ (1 + 2 a*²/t*² AR² (1 − t*²)) t² c              (sway,  0.267 = 0.339 π/4)
        = 0.267 ρ (t² + 2 a² (1 − t*²)) c                         (same, since a*·AR·c = a)
    C   = 0.785 ρ √(1 + 2 a*² (1 − t*²)) AR/(1 + AR) c² b         (heave, 0.785 = π/4)
    I_A = 0.055  ρ AR/(1 + AR) c² b³                              (roll)
    I_B = 0.0308 ρ AR/(1 + AR) (1 + π/6 (1 + AR) AR a*² t*²) c⁴ b (pitch)
    I_C = 0.0555 ρ (1 + 8 a*²) t² b³                              (yaw)

Errors seen in public code (so each formula has a test against a hand calculation in
``tests/test_apparent_mass.py``):

* an open Python parafoil simulator in the public code index (a module with
  ``apparent_mass_matrices(veh, rho)``; the index does not name its repository) uses the
  *yaw* formula 0.0555 ρ (1 + 8 a*²) t² b³ for the *roll* term I_A — ≈ 34× too small
  for a Snowflake-size canopy — puts AR/(1 + AR) under the square root in C, and drops
  the arc corrections of C, I_B and I_C;
* extraser/parawing_simulator_6DOF (an early ``Parameters_6DOF.m``) writes a³ for a*² in
  A and uses the dimensional a, t where a*, t* belong in B, C, I_B and I_C;
* yuliangzhong/6dof_parafoil_simulation (``ImIiCompute.m``) leaves ρ out of all six
  (the caller has to supply it).

The roll and pitch centres of Lissaman & Brown (which differ from the canopy reference
point) are not modelled: the plant applies all six terms at the canopy aerodynamic point,
the "plane of symmetry" approximation used by Fowler & Rogers Sec. III.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

RHO_SEA_LEVEL = 1.225
"""ISA sea-level air density, kg/m³."""


@dataclass(frozen=True)
class CanopyGeometry:
    """Inflated canopy shape used by the Lissaman–Brown estimates.

    Attributes
    ----------
    span_m : float
        Inflated span b, m.
    chord_m : float
        Mean chord c, m.
    arc_height_m : float
        Depth a of the spanwise arc (anhedral), m.
    thickness_m : float
        Inflated thickness t, m.
    """

    span_m: float
    chord_m: float
    arc_height_m: float
    thickness_m: float

    def __post_init__(self) -> None:
        for name in ("span_m", "chord_m", "thickness_m"):
            v = getattr(self, name)
            if not (v > 0.0 and math.isfinite(v)):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        if not (self.arc_height_m >= 0.0 and math.isfinite(self.arc_height_m)):
            raise ValueError(f"arc_height_m must be >= 0 and finite, got {self.arc_height_m!r}")
        if self.thickness_m >= self.chord_m:
            raise ValueError("thickness_m must be smaller than chord_m")

    @property
    def aspect_ratio(self) -> float:
        """AR = b / c (dimensionless)."""
        return self.span_m / self.chord_m

    @property
    def relative_arc(self) -> float:
        """a* = a / b (dimensionless)."""
        return self.arc_height_m / self.span_m

    @property
    def relative_thickness(self) -> float:
        """t* = t / c (dimensionless)."""
        return self.thickness_m / self.chord_m


@dataclass(frozen=True)
class ApparentMass:
    """Diagonal apparent mass and inertia in the canopy frame.

    Attributes
    ----------
    a_kg, b_kg, c_kg : float
        Apparent masses A (surge, x), B (sway, y), C (heave, z), kg.
    i_a_kgm2, i_b_kgm2, i_c_kgm2 : float
        Apparent moments of inertia I_A (roll), I_B (pitch), I_C (yaw), kg·m².
    """

    a_kg: float
    b_kg: float
    c_kg: float
    i_a_kgm2: float
    i_b_kgm2: float
    i_c_kgm2: float

    @property
    def masses(self) -> tuple[float, float, float]:
        """(A, B, C), kg."""
        return (self.a_kg, self.b_kg, self.c_kg)

    @property
    def inertias(self) -> tuple[float, float, float]:
        """(I_A, I_B, I_C), kg·m²."""
        return (self.i_a_kgm2, self.i_b_kgm2, self.i_c_kgm2)

    def to_json(self) -> dict:
        return {"A_kg": self.a_kg, "B_kg": self.b_kg, "C_kg": self.c_kg,
                "I_A_kgm2": self.i_a_kgm2, "I_B_kgm2": self.i_b_kgm2,
                "I_C_kgm2": self.i_c_kgm2}


def surge_mass(g: CanopyGeometry, rho: float = RHO_SEA_LEVEL) -> float:
    """Apparent mass A along the chord, kg: A = 0.666 ρ (1 + 8/3 a*²) t² b.

    ``g``: the canopy; ``rho``: air density, kg/m³.
    """
    a_s = g.relative_arc
    return 0.666 * rho * (1.0 + 8.0 / 3.0 * a_s**2) * g.thickness_m**2 * g.span_m


def sway_mass(g: CanopyGeometry, rho: float = RHO_SEA_LEVEL) -> float:
    """Apparent mass B sideways, kg: B = 0.267 ρ (1 + 2 a*²/t*² AR² (1 − t*²)) t² c.

    ``g``: the canopy; ``rho``: air density, kg/m³.
    """
    a_s, t_s, ar = g.relative_arc, g.relative_thickness, g.aspect_ratio
    return (0.267 * rho * (1.0 + 2.0 * a_s**2 / t_s**2 * ar**2 * (1.0 - t_s**2))
            * g.thickness_m**2 * g.chord_m)


def heave_mass(g: CanopyGeometry, rho: float = RHO_SEA_LEVEL) -> float:
    """Apparent mass C normal to the canopy, kg: C = 0.785 ρ √(1 + 2a*²(1 − t*²)) AR/(1+AR) c² b.

    ``g``: the canopy; ``rho``: air density, kg/m³.
    """
    a_s, t_s, ar = g.relative_arc, g.relative_thickness, g.aspect_ratio
    return (0.785 * rho * math.sqrt(1.0 + 2.0 * a_s**2 * (1.0 - t_s**2)) * ar / (1.0 + ar)
            * g.chord_m**2 * g.span_m)


def roll_inertia(g: CanopyGeometry, rho: float = RHO_SEA_LEVEL) -> float:
    """Apparent roll inertia I_A, kg·m²: I_A = 0.055 ρ AR/(1 + AR) c² b³.

    ``g``: the canopy; ``rho``: air density, kg/m³.
    """
    ar = g.aspect_ratio
    return 0.055 * rho * ar / (1.0 + ar) * g.chord_m**2 * g.span_m**3


def pitch_inertia(g: CanopyGeometry, rho: float = RHO_SEA_LEVEL) -> float:
    """Apparent pitch inertia I_B, kg·m²: I_B = 0.0308 ρ AR/(1+AR) (1 + π/6 (1+AR) AR a*² t*²) c⁴ b.

    ``g``: the canopy; ``rho``: air density, kg/m³.
    """
    a_s, t_s, ar = g.relative_arc, g.relative_thickness, g.aspect_ratio
    return (0.0308 * rho * ar / (1.0 + ar)
            * (1.0 + math.pi / 6.0 * (1.0 + ar) * ar * a_s**2 * t_s**2)
            * g.chord_m**4 * g.span_m)


def yaw_inertia(g: CanopyGeometry, rho: float = RHO_SEA_LEVEL) -> float:
    """Apparent yaw inertia I_C, kg·m²: I_C = 0.0555 ρ (1 + 8 a*²) t² b³.

    ``g``: the canopy; ``rho``: air density, kg/m³.
    """
    a_s = g.relative_arc
    return 0.0555 * rho * (1.0 + 8.0 * a_s**2) * g.thickness_m**2 * g.span_m**3


def lissaman_brown(g: CanopyGeometry, rho: float = RHO_SEA_LEVEL) -> ApparentMass:
    """All six Lissaman–Brown terms for a canopy.

    Parameters
    ----------
    g : CanopyGeometry
    rho : float
        Air density, kg/m³ (sea level by default).

    Returns
    -------
    ApparentMass
        Diagonal terms in the canopy frame (kg, kg·m²).
    """
    if not (rho >= 0.0 and math.isfinite(rho)):
        raise ValueError(f"rho must be >= 0 and finite, got {rho!r}")
    return ApparentMass(
        a_kg=surge_mass(g, rho), b_kg=sway_mass(g, rho), c_kg=heave_mass(g, rho),
        i_a_kgm2=roll_inertia(g, rho), i_b_kgm2=pitch_inertia(g, rho),
        i_c_kgm2=yaw_inertia(g, rho),
    )
