"""Rectangular cross-sections."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Section:
    """A rectangular cross-section, centred on the beam axis.

    Attributes
    ----------
    b : float
        Width, out of the plane of motion (m).
    h : float
        Height, in the plane of motion along the local y axis (m).
    """

    b: float
    h: float

    def __post_init__(self) -> None:
        if not (self.b > 0 and self.h > 0):
            raise ValueError(f"section width b={self.b!r} and height h={self.h!r} must be > 0")

    @property
    def area(self) -> float:
        """Cross-section area A = b h (m^2)."""
        return self.b * self.h

    @property
    def second_moment(self) -> float:
        """Second moment of area about the centreline, I = b h^3 / 12 (m^4)."""
        return self.b * self.h**3 / 12.0
