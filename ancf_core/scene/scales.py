"""Checks that a scene's numbers can be computed at all: the sizes a double holds, the mesh a
model can be built from, the section a beam can have.

Each value here is legal on its own (a length > 0, a rate >= 0); these checks refuse the
combinations whose arithmetic fails in double precision (products that overflow, a mass matrix
whose entries span more than the 16 digits of a double), the meshes whose build would run for
hours, and sections that are not a beam's. Called by :func:`ancf_core.scene.checks.cross_checks`
after every key has been checked on its own; plain numbers only, no casadi.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from ancf_core.scene.messages import show_value
from casadi_models.vocabulary import COORDS_PER_NODE

EPS = sys.float_info.epsilon

MASS_SPAN_MAX = 1.0 / EPS
"""Largest span (-) of the blocks of an element's mass matrix in SI units: rho b h l times 1
(positions, m), l^2 (the slopes r_x, -) and h^2 / 12 (the cross-section vector r_y of the shear
elements, -). Positions in metres and slopes in 1 share one matrix, so a beam far from 1 m spans
decades: beyond 1 / eps (4.5e15) the small block is below the rounding of the large one and the
matrix is singular in floating point. Measured on the 4-element pendulum: cond(M) = 4-11 times
this span (4.7e13 at h = 1e-6 m; l = 1e-9 m and h = 1e-9 m, spans 1.6e19 and 1.2e17, failed)."""

FREQUENCY_SQUARED_MAX = 1e290
"""Largest (E / rho) max(1 / l^2, 12 / h^2) ((rad/s)^2), the scale of an element's fastest
vibration squared: the eigenvalue problem K phi = omega^2 M phi overflows near 1e308, and the
element matrices carry factors of 1e3-1e4 beyond this scale (rho = 1e-300 kg/m^3 gave 1e309)."""

MASS_ENTRY_MIN = 1e-280
"""Smallest rho b h l min(1, l^2, h^2 / 12) (kg): the mass matrix's smallest entries must stay
normal doubles (above 2.2e-308, with the 1e-28 of the shape-function products below it)."""

ELEMENTS_MAX = 2000
"""Most elements a scene may have. The symbolic build grows faster than the mesh (0.5, 3, 10 and
14 s at 12, 100, 200 and 400 shear elements, interpreted, measured on a shared 2-core machine);
gcc ran over 10 minutes at 1000 elements without finishing; the interpreted engine held 4.8 GB
at 2000 (:data:`ancf_core.run.simulation.DENSE_COPIES`). 2000 is the largest mesh measured to run;
10000 would build for over an hour and hold over 100 GB, silently."""

BUILD_SECONDS_PER_ELEMENT = 0.036
"""Build time per element (s) at 400 elements (14.3 s measured): a lower bound beyond it."""


def check_scales(clean: dict[str, Any], problems: list[str]) -> None:
    """Append the problems of a checked scene mapping that double precision cannot compute."""
    beam, material = clean["beam"], clean["material"]
    _check_elements(beam, problems)
    section = _section(beam)
    if section is None or not beam.get("length") or not beam.get("elements"):
        return
    width, height = section
    if not _check_is_beam(beam, width, height, problems):
        return
    _check_mass_span(beam, height, problems)
    if material.get("rho") and material.get("E"):
        _check_magnitudes(beam, material, width, height, problems)
    _check_baumgarte(clean["solver"], problems)


def _section(beam: dict[str, Any]) -> tuple[float, float] | None:
    """Width and height (m) of the section as given, or of the equivalent rectangle of A and I."""
    if beam.get("width") and beam.get("height"):
        return beam["width"], beam["height"]
    area, inertia = beam.get("area"), beam.get("second_moment")
    if area and inertia:
        height = math.sqrt(12.0 * inertia / area) if math.isfinite(inertia / area) else math.inf
        return area / height, height
    return None


def _check_elements(beam: dict[str, Any], problems: list[str]) -> None:
    n = beam.get("elements")
    if n is None or n <= ELEMENTS_MAX:
        return
    per_node = COORDS_PER_NODE.get(beam.get("element"), max(COORDS_PER_NODE.values()))
    unknowns = 2 * per_node * (n + 1)
    problems.append(
        f"beam.elements = {n}: more than {ELEMENTS_MAX}, the largest mesh measured to run; its "
        f"model would build for at least {n * BUILD_SECONDS_PER_ELEMENT / 60:.0f} min (the build "
        f"grows faster than the mesh), the interpreted engine would hold about "
        f"{8.0 * unknowns ** 2 / 1e9:.3g} GB of Newton matrix ({unknowns} unknowns) and a "
        f"compile takes longer still; use at most {ELEMENTS_MAX} elements (docs/scenes.md)")


def _given(beam: dict[str, Any]) -> str:
    keys = ("width", "height") if beam.get("width") else ("area", "second_moment")
    return ", ".join(f"beam.{k} = {show_value(beam[k])}" for k in keys)


def _check_is_beam(beam: dict[str, Any], width: float, height: float,
                   problems: list[str]) -> bool:
    """A beam is longer than its section is high: radius of gyration sqrt(I / A) = h / sqrt(12)
    at most L / sqrt(12). Beyond, the line model of the section (plane sections, one centreline)
    does not describe the body; A = 1e-6 m^2 with I = 1e3 m^4 is a rectangle 110 km high."""
    length = beam["length"]
    if math.isfinite(height) and height <= length:
        return True
    gyration = height / math.sqrt(12.0)
    problems.append(
        f"{_given(beam)}: radius of gyration sqrt(I / A) = {gyration:.3g} m, a section "
        f"{height:.3g} m high and {width:.3g} m wide, higher than beam.length = "
        f"{show_value(length)} m: not a beam (a beam's sqrt(I / A) is at most "
        f"beam.length / sqrt(12) = {length / math.sqrt(12.0):.3g} m); check the units")
    return False


def _check_mass_span(beam: dict[str, Any], height: float, problems: list[str]) -> None:
    l = beam["length"] / beam["elements"]
    blocks = {"positions": 1.0, "slopes (l^2)": l * l}
    if COORDS_PER_NODE.get(beam.get("element", "shear"), 6) == 6:
        blocks["cross-section (h^2/12)"] = height * height / 12.0
    large, small = max(blocks, key=blocks.get), min(blocks, key=blocks.get)
    span = blocks[large] / blocks[small] if blocks[small] > 0 else math.inf
    if span <= MASS_SPAN_MAX:
        return
    problems.append(
        f"beam.length = {show_value(beam['length'])} ({beam['elements']} elements of {l:.3g} m), "
        f"{_given(beam)}: mass matrix singular in doubles: its {large} and "
        f"{small} blocks differ by {span:.3g} (at most {MASS_SPAN_MAX:.2g}); "
        "use a unit of length near the beam's size")


def _check_magnitudes(beam: dict[str, Any], material: dict[str, Any], width: float,
                      height: float, problems: list[str]) -> None:
    l = beam["length"] / beam["elements"]
    rho, E = material["rho"], material["E"]
    keys = (f"material.rho = {show_value(rho)}, material.E = {show_value(E)}, "
            f"beam.length = {show_value(beam['length'])}, {_given(beam)}")
    shortest = min(l, height / math.sqrt(12.0))
    try:
        omega2 = E / rho / shortest ** 2
        entry = rho * width * height * l * min(1.0, l * l, height * height / 12.0)
    except (OverflowError, ZeroDivisionError):
        omega2, entry = math.inf, 0.0
    if not omega2 <= FREQUENCY_SQUARED_MAX:
        problems.append(f"{keys}: the element's fastest vibration squared, about "
                        f"(E / rho) / {shortest:.3g}^2 = {omega2:.3g} (rad/s)^2, overflows a "
                        "double (above 1e290 with the element's factors); raise the density")
    elif not entry >= MASS_ENTRY_MIN:
        problems.append(f"{keys}: the mass matrix's smallest entries, about {entry:.3g} kg, "
                        f"fall below the doubles' normal range (1e-280 with the shape "
                        "functions' factors); the density or section is too small to compute")


def _check_baumgarte(solver: dict[str, Any], problems: list[str]) -> None:
    """A rate whose time scale 1 / rate is below the rounding of the time at t_end (eps t_end)
    acts on no step an integrator can take; its square (in the stabilised constraint) would
    overflow from 1.3e154 1/s."""
    rate, t_end = solver.get("baumgarte"), solver.get("t_end")
    if not rate or not t_end:
        return
    limit = min(1.0 / (EPS * t_end), math.sqrt(sys.float_info.max) / 10.0)
    if rate > limit:
        problems.append(
            f"solver.baumgarte = {show_value(rate)}: above {limit:.3g} 1/s, a time scale "
            f"1 / rate below eps * solver.t_end = {EPS * t_end:.3g} s, shorter than any step "
            "the integrator can take (and from 1.3e154 1/s its square overflows); Baumgarte "
            "rates are of the order of the motion's frequencies (1-1000 1/s)")
