"""Segment parameters of the leg from body mass and height (Winter, *Biomechanics and Motor
Control of Human Movement*, 4th ed., Wiley 2009, Table 4.1; segment lengths as fractions of
height after Drillis & Contini, in the same source, Fig. 4.1).

Thigh: 0.100 of body mass, centre of mass 0.433 of its length from the hip, radius of
gyration about the centre of mass 0.323 of its length, length 0.245 H. Leg (shank): 0.0465,
0.433, 0.302, 0.246 H. Foot: 0.0145, 0.50, 0.475, length 0.152 H.
"""

from __future__ import annotations

from dataclasses import dataclass

from myodrive.errors import ParameterError


@dataclass(frozen=True)
class Segment:
    """A rigid segment: mass [kg], length [m], centre of mass from the proximal joint [m],
    moment of inertia about the centre of mass [kg m^2]."""

    name: str
    mass_kg: float
    length_m: float
    com_m: float
    inertia_kgm2: float


_TABLE = {
    # name: (mass fraction, length / height, com / length, radius of gyration / length)
    "thigh": (0.100, 0.245, 0.433, 0.323),
    "shank": (0.0465, 0.246, 0.433, 0.302),
    "foot": (0.0145, 0.152, 0.50, 0.475),
}


def segment(name: str, body_mass_kg: float, height_m: float) -> Segment:
    """One segment of a person of ``body_mass_kg`` [kg] and ``height_m`` [m]."""
    if name not in _TABLE:
        raise ParameterError(f"unknown segment {name!r}; known: {sorted(_TABLE)}")
    if not (20.0 <= body_mass_kg <= 250.0 and 1.0 <= height_m <= 2.3):
        raise ParameterError(f"body mass {body_mass_kg} kg / height {height_m} m out of range")
    mass_frac, length_frac, com_frac, gyration_frac = _TABLE[name]
    length = length_frac * height_m
    mass = mass_frac * body_mass_kg
    return Segment(name, mass, length, com_frac * length, mass * (gyration_frac * length) ** 2)


def leg(body_mass_kg: float = 75.0, height_m: float = 1.75) -> list[Segment]:
    """Thigh, shank and foot of one leg."""
    return [segment(name, body_mass_kg, height_m) for name in ("thigh", "shank", "foot")]
