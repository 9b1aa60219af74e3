"""Scenes: what to simulate (beam, material, gravity, joints, loads, solver options, outputs),
as frozen dataclasses; read from TOML by :mod:`ancf_core.scene.load`, written by
:mod:`ancf_core.scene.dump`.

Keys, types and units are those of :data:`ancf_core.scene.schema.SCHEMA` (documented in
``docs/scenes.md``); defaults are the dataclass defaults below. A :class:`Scene` is validated
once on construction, however it is built (:func:`ancf_core.scene.parse_scene` checks the
mapping it builds from), so no model is built from a broken scene. A scene holds what its file
says: a ``[solver]`` key left to ``solver.accuracy`` stays None here and is chosen where the
engine's options are made (:meth:`ancf_core.engine.options.SolverOptions.of`). This module does
not import casadi.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, InitVar, dataclass, field, fields
from typing import Any

from casadi_models import vocabulary
from ancf_core.scene.dump import scene_to_mapping
from ancf_core.scene.messages import SceneError
from ancf_core.scene.validation import check_mapping

__all__ = [
    "SceneError", "BeamSpec", "MaterialSpec", "GravitySpec", "JointSpec", "LoadSpec",
    "InputSignal", "SolverSpec", "OutputSpec", "FmuSpec", "Scene", "equivalent_rectangle",
    "node_index", "DEFAULT_ACCURACY"]

DEFAULT_ACCURACY = 1e-5
"""Default ``solver.accuracy`` (m). On the default pendulum it gives 3.2e-8 m: better than the
1.3e-7 m of the earlier fixed defaults (rtol 1e-5, atol 1e-7), at about their cost; the margin
is what the stiff steel cantilever needs at the same request."""

Node = int | str
"""A node: its index 0..elements, or the name ``"root"`` (node 0) or ``"tip"`` (last node)."""


def _as_tuple(obj: Any, name: str) -> None:
    """Store a list given for a sequence field as a tuple, so frozen specs compare and hash."""
    if isinstance(getattr(obj, name), list):
        object.__setattr__(obj, name, tuple(getattr(obj, name)))


@dataclass(frozen=True)
class BeamSpec:
    """Geometry and mesh of a straight, prismatic beam with a rectangular cross-section.

    Attributes
    ----------
    length : float
        Undeformed length L (m).
    width, height : float
        Cross-section b (out of plane) and h (in plane, across the beam) (m).
    elements : int
        Number of elements; the nodes are 0 (``"root"``) .. elements (``"tip"``).
    element : str
        ``"shear"`` (Omar & Shabana 2001, 6 coordinates per node), ``"cable"`` (4 per node) or
        ``"shear_locking_free"`` (the shear element's 6 coordinates with a structural energy free
        of locking; docs/theory.md section 16).
    angle : float
        Counter-clockwise angle of the undeformed beam from the +x axis (rad).
    origin : tuple of float
        Position of the root node (m).
    area, second_moment : float or None
        A (m^2) and I (m^4) when the scene gave them instead of b and h (kept as provenance; b and
        h are then their equivalent rectangle, see :func:`equivalent_rectangle`).
    """

    length: float
    width: float
    height: float
    elements: int
    element: str = "shear"
    angle: float = 0.0
    origin: tuple[float, float] = field(default_factory=lambda: (0.0, 0.0))
    area: float | None = None
    second_moment: float | None = None

    def __post_init__(self) -> None:
        _as_tuple(self, "origin")
        given = (self.area, self.second_moment)
        if all(isinstance(v, float) and v > 0 for v in given) and \
                (self.width, self.height) != equivalent_rectangle(*given):
            raise SceneError([f"beam.width = {self.width!r}, beam.height = {self.height!r}: not "
                              f"the equivalent rectangle of beam.area = {self.area!r}, "
                              f"beam.second_moment = {self.second_moment!r} (which are written)"])


def equivalent_rectangle(area: float, second_moment: float) -> tuple[float, float]:
    """Width and height (m) of the rectangle with area ``area`` (m^2) and ``second_moment`` (m^4).

    From A = b h and I = b h^3 / 12: h = sqrt(12 I / A), b = A / h.
    """
    height = math.sqrt(12.0 * second_moment / area)
    return area / height, height


@dataclass(frozen=True)
class MaterialSpec:
    """Isotropic elastic material.

    Attributes
    ----------
    E : float
        Young's modulus (Pa), > 0.
    nu : float
        Poisson's ratio (-), in (-1, 0.5).
    rho : float
        Mass density (kg/m^3), > 0.
    law : str
        Strain energy: ``"svk"`` (St. Venant-Kirchhoff) or ``"paper"`` (eq. 13 as printed,
        half the svk shear energy; see ``docs/theory.md``).
    damping : float
        Stiffness-proportional Rayleigh coefficient beta (s), >= 0; 0 is undamped.
    """

    E: float
    nu: float
    rho: float
    law: str = "svk"
    damping: float = 0.0


@dataclass(frozen=True)
class GravitySpec:
    """Uniform gravity ``g`` (m/s^2) acting along -y (a negative value pulls along +y)."""

    g: float = 9.81


@dataclass(frozen=True)
class JointSpec:
    """A joint at one node.

    Attributes
    ----------
    kind : str
        ``"pin"`` (position fixed), ``"clamp"`` (position and cross-section orientation fixed),
        ``"crank"`` (node pinned to the tip of a rigid crank turning at a prescribed speed) or
        ``"slider"`` (node moves on a fixed line through its reference position).
    at : Node
        The node.
    center : tuple of float or None
        Crank: its centre of rotation (m).
    length : float or None
        Crank: its length (m), the distance of the node's reference position from ``center``.
    speed : float or None
        Crank: final angular speed (rad/s, counter-clockwise positive).
    ramp_time : float or None
        Crank: duration (s) of the (1 - cos) start-up from rest to ``speed``
        (:func:`casadi_models.constraints.crank_angle`).
    direction : tuple of float or None
        Slider: direction of its line (-, any length but zero).
    """

    kind: str
    at: Node
    center: tuple[float, float] | None = None
    length: float | None = None
    speed: float | None = None
    ramp_time: float | None = None
    direction: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        _as_tuple(self, "center")
        _as_tuple(self, "direction")


@dataclass(frozen=True)
class LoadSpec:
    """A constant nodal load.

    Attributes
    ----------
    kind : str
        ``"force"`` or ``"moment"``.
    at : Node
        The node it acts on.
    value : tuple of float or float
        ``(Fx, Fy)`` (N) for a force, ``M`` (N m, counter-clockwise positive) for a moment.
    """

    kind: str
    at: Node
    value: tuple[float, float] | float

    def __post_init__(self) -> None:
        _as_tuple(self, "value")


@dataclass(frozen=True)
class InputSignal:
    """An input driven by a signal in a direct run: piecewise linear through (t, value), held
    at its first value before ``t[0]`` and at its last after ``t[-1]``.

    Attributes
    ----------
    name : str
        The input (``tip_force_x``, ``tip_force_y`` (N), ``root_torque`` (N m)).
    t : tuple of float
        Times (s), increasing from >= 0.
    value : tuple of float
        Values at those times (units of the input).
    """

    name: str
    t: tuple[float, ...]
    value: tuple[float, ...]

    def __post_init__(self) -> None:
        _as_tuple(self, "t")
        _as_tuple(self, "value")


@dataclass(frozen=True)
class SolverSpec:
    """Time integration options (the engine's IDA, or CVODE for ``eliminate``, or a one-step
    integrator).

    Attributes
    ----------
    t_end : float
        End time (s), > 0; the run starts at 0.
    dt_out : float
        Output interval (s), in (0, t_end].
    accuracy : float
        The largest node-position error (m) accepted over the run, > 0: it chooses ``max_order``,
        ``rtol``, ``atol`` and ``atol_v`` where they are None, when the engine's options are made
        (:meth:`ancf_core.engine.options.SolverOptions.of`, :mod:`ancf_core.engine.accuracy`).
    rtol, atol : float or None
        Relative (-) and absolute (units of the states) tolerances, > 0; None: chosen from
        ``accuracy``.
    atol_v : float or None
        Absolute tolerance of the velocities (m/s), >= 0; 0 uses ``atol`` for them too; None:
        chosen from ``accuracy``. A looser value lets the integrator step over the stiff axial
        and cross-section vibrations.
    method : str
        Constraint treatment: ``"index1"`` (acceleration level), ``"ggl"`` (stabilised index 2)
        or ``"eliminate"`` (joint coordinates removed).
    baumgarte : float
        Baumgarte stabilisation rate (1/s), >= 0; 0 switches it off.
    max_order : int or None
        Maximum BDF order, 1..5; None: chosen from ``accuracy``.
    compiled : bool or str
        Compile the model with a C compiler: ``True``, ``False`` or ``"auto"`` (if one is found).
    max_steps : int
        Maximum number of integrator steps between two output times, >= 1.
    integrator : str or None
        ``"ida"`` (SUNDIALS' variable-order BDF), ``"bathe"`` (Bathe's composite TR-BDF2) or
        ``"generalized_alpha"`` (:data:`casadi_models.vocabulary.INTEGRATORS`); None: chosen
        from ``accuracy`` (:func:`ancf_core.engine.accuracy.integrator_for`).
    rho_inf : float or None
        Spectral radius at infinity (-) of generalized-alpha, in [0, 1] (1 leaves the highest
        frequencies undamped, 0 damps them out in one step); only with ``integrator =
        "generalized_alpha"``. None: 0.6.
    step : float or None
        Fixed step (s), > 0, of a one-step integrator (``"bathe"``, ``"generalized_alpha"``);
        None: the integrator chooses its steps.
    """

    t_end: float = 1.0
    dt_out: float = 0.01
    accuracy: float = DEFAULT_ACCURACY
    rtol: float | None = None
    atol: float | None = None
    atol_v: float | None = None
    method: str = "index1"
    baumgarte: float = 0.0
    max_order: int | None = None
    compiled: bool | str = "auto"
    max_steps: int = 100000
    integrator: str | None = None
    rho_inf: float | None = None
    step: float | None = None


@dataclass(frozen=True)
class OutputSpec:
    """Extra outputs: ``ry_norm_at`` lists arc lengths (m) from the root of centreline points
    whose |r_y| (-), the stretch of the cross-section, is reported as ``ry_norm_<x>mm`` (x in
    mm; shear element only; any point of any mesh, interpolated between nodes);
    ``midspan_deflection`` adds the deflection (m) of the beam's mid-point from its root-tip
    chord (:meth:`casadi_models.beam.BeamModel.midspan_deflection`)."""

    ry_norm_at: tuple[float, ...] = field(default_factory=tuple)
    midspan_deflection: bool = False

    def __post_init__(self) -> None:
        _as_tuple(self, "ry_norm_at")


@dataclass(frozen=True)
class FmuSpec:
    """What the FMU exposes: ``inputs`` names the FMU inputs the model gets (a subset of
    ``tip_force_x``, ``tip_force_y`` (N), ``root_torque`` (N m), ``pivot_ax``, ``pivot_ay``
    (m/s^2)); the model carries no term for an input that is not listed."""

    inputs: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        _as_tuple(self, "inputs")


@dataclass(frozen=True)
class Scene:
    """Everything one simulation needs; validated once on construction (raises
    :class:`SceneError`).

    Attributes
    ----------
    name : str
        Short name (results and plots are labelled with it).
    beam, material, gravity, joints, loads, solver, outputs
        See :class:`BeamSpec`, :class:`MaterialSpec`, :class:`GravitySpec`, :class:`JointSpec`,
        :class:`LoadSpec`, :class:`SolverSpec`, :class:`OutputSpec`. No joints is a free beam.
    description : str
        One line on what the scene is for.
    fmu : FmuSpec
        The FMU's inputs.
    inputs : tuple of InputSignal
        Inputs driven by a signal in a direct run (``[[inputs]]``).
    _checked : bool
        Init-only, for :func:`ancf_core.scene.parse_scene`: the mapping the scene is built from
        was checked, the scene is not checked again. Any other construction leaves it False.
    """

    name: str
    beam: BeamSpec
    material: MaterialSpec
    gravity: GravitySpec = field(default_factory=GravitySpec)
    joints: tuple[JointSpec, ...] = field(default_factory=tuple)
    loads: tuple[LoadSpec, ...] = field(default_factory=tuple)
    solver: SolverSpec = field(default_factory=SolverSpec)
    outputs: OutputSpec = field(default_factory=OutputSpec)
    description: str = ""
    fmu: FmuSpec = field(default_factory=FmuSpec)
    inputs: tuple[InputSignal, ...] = field(default_factory=tuple)
    _checked: InitVar[bool] = False

    def __post_init__(self, _checked: bool) -> None:
        _as_tuple(self, "joints")
        _as_tuple(self, "loads")
        _as_tuple(self, "inputs")
        if not _checked:
            check_mapping(scene_to_mapping(self), scene_defaults(self.name))

    def node_index(self, at: Node) -> int:
        """Index 0..elements of a node given by index or name (``"root"``, ``"tip"``)."""
        return node_index(at, self.beam.elements)


def node_index(at: Node, elements: int) -> int:
    """Index of a node given by index or name: ``"root"`` is node 0, ``"tip"`` node ``elements``
    (:func:`casadi_models.vocabulary.node_index`, which raises ValueError for a missing node)."""
    return vocabulary.node_index(at, elements)


TABLE_SPECS = {"beam": BeamSpec, "material": MaterialSpec, "gravity": GravitySpec,
               "solver": SolverSpec, "outputs": OutputSpec, "fmu": FmuSpec}
"""The dataclass of each table of a scene that is one table (not an array of tables)."""


def scene_defaults(name: str) -> dict[str, dict[str, Any]]:
    """Default of every optional key per table, taken from the dataclass fields (the
    ``defaults`` of :func:`ancf_core.scene.validation.check_mapping`); ``name`` is the scene's
    name when it gives none."""
    def default(f: Any) -> Any:  # None for required fields and for the provenance fields
        if f.default is MISSING:
            return None if f.default_factory is MISSING else f.default_factory()
        return f.default
    optional = {table: {f.name: default(f) for f in fields(spec) if default(f) is not None}
                for table, spec in TABLE_SPECS.items()}
    return {"scene": {"name": name, "description": ""}, **optional}
